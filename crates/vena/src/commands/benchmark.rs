//! `vena evaluate --traces DIR` (every detector on labelled traces) and
//! `vena evaluate --write-traces DIR` (a simulated set in that layout): parse, call
//! `vena_lab::benchmark`, print.

use std::path::Path;

use plotters::prelude::*;
use vena_api::evaluate::EvaluateRequest;
use vena_lab::benchmark::{BenchDetector, Benchmark, BenchmarkConfig, Interval, benchmark};
use vena_lab::labelled::{LabelledTrace, read_labelled};
use vena_lab::simulated_set::{layout_files, simulated_traces};
use vena_sim::Profile;

use crate::cli::EvaluateArgs;
use crate::error::bad;
use crate::output::{print_json, write_folder_atomic};
use crate::plot::{decimate, frame, legend};

/// Largest `--tolerance-ms`.
const MAX_TOLERANCE_MS: f64 = 10_000.0;

/// Runs `vena evaluate --traces` or `--write-traces`.
pub fn run(args: &EvaluateArgs) -> anyhow::Result<()> {
    if let Some(dir) = &args.write_traces {
        return write_traces(args, dir);
    }
    let Some(dir) = &args.traces else {
        return Ok(());
    };
    if !(args.tolerance_ms.is_finite() && (0.0..=MAX_TOLERANCE_MS).contains(&args.tolerance_ms)) {
        return Err(bad(format!(
            "--tolerance-ms {} is out of range: must be 0..={MAX_TOLERANCE_MS}",
            args.tolerance_ms
        )));
    }
    if args.bootstrap > vena_lab::benchmark::MAX_BOOTSTRAP {
        return Err(bad(format!(
            "--bootstrap {} is out of range: must be 0..={}",
            args.bootstrap,
            vena_lab::benchmark::MAX_BOOTSTRAP
        )));
    }
    let traces = read_labelled(dir).map_err(|e| {
        if e.is_bad_input() {
            bad(e.to_string())
        } else {
            anyhow::Error::new(e)
        }
    })?;
    let config = BenchmarkConfig {
        tolerance_s: args.tolerance_ms * 1e-3,
        bootstrap: args.bootstrap,
        seed: args.seed,
    };
    let detectors = BenchDetector::all();
    let result = benchmark(&traces, &detectors, &config).map_err(|e| bad(e.to_string()))?;
    if let Some(fig_dir) = &args.figures {
        let files = traces
            .iter()
            .zip(&result.per_trace)
            .map(|(t, r)| {
                let svg = figure(t, &r.detectors, &result)?;
                Ok((t.name.replace(".csv", ".svg"), svg.into_bytes()))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        write_folder_atomic(fig_dir, "", &files)?;
    }
    if args.json {
        return print_json(&result);
    }
    print_table(dir, &result)
}

fn write_traces(args: &EvaluateArgs, dir: &Path) -> anyhow::Result<()> {
    let request = EvaluateRequest {
        profile: args.profile.clone(),
        trials: args.trials,
        seed: args.seed,
        detectors: Vec::new(),
        rate_hz: args.rate,
        pitch_deg: args.pitch,
        speed_mm_s: args.speed,
        depth_bias_mm: 0.0,
    };
    let overrides = request.overrides()?;
    let trials = usize::try_from(args.trials)
        .ok()
        .filter(|n| (1..=vena_lab::evaluation::MAX_TRIALS).contains(n))
        .ok_or_else(|| {
            bad(format!(
                "--trials {} is out of range: must be 1..={}",
                args.trials,
                vena_lab::evaluation::MAX_TRIALS
            ))
        })?;
    // A set is written whole into a new or empty folder: no stale trace of an earlier set may
    // stay beside it.
    if std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some()) {
        return Err(bad(format!(
            "--write-traces {}: the folder is not empty (a benchmark set goes into a new or empty folder)",
            dir.display()
        )));
    }
    let profile = Profile::load(&args.profile)?;
    let set = simulated_traces(&profile, &overrides, trials, args.seed)
        .map_err(|e| bad(e.to_string()))?;
    let files: Vec<(String, Vec<u8>)> = layout_files(&set)
        .into_iter()
        .map(|(name, text)| (name, text.into_bytes()))
        .collect();
    write_folder_atomic(dir, "", &files)?;
    let entered = set.iter().filter(|t| !t.entries_s.is_empty()).count();
    eprintln!(
        "wrote {} traces ({entered} with an entry) of {} with seed {} to {}",
        set.len(),
        profile.name,
        args.seed,
        dir.display()
    );
    Ok(())
}

fn pct(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |x| format!("{:.1}", 100.0 * x))
}

fn with_ci(x: Option<f64>, ci: Option<Interval>) -> String {
    match ci {
        Some(ci) => format!("{} [{}, {}]", pct(x), pct(Some(ci.low)), pct(Some(ci.high))),
        None => pct(x),
    }
}

fn print_table(dir: &Path, b: &Benchmark) -> anyhow::Result<()> {
    outln!(
        "{}: {} traces ({} with an entry, {} entries); tolerance {} ms; {} bootstrap resamples of the traces, seed {}",
        dir.display(),
        b.traces,
        b.traces_with_entry,
        b.entries,
        b.tolerance_s * 1e3,
        b.bootstrap,
        b.seed
    )?;
    outln!()?;
    outln!(
        "| detector | events | true | false | missed | precision % [95% CI] | recall % [95% CI] | F1 % [95% CI] | latency p50 / p95 ms | false stops | fired, no entry |"
    )?;
    outln!("|---|---|---|---|---|---|---|---|---|---|---|")?;
    for d in &b.detectors {
        let ms = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |x| format!("{:.1}", x * 1e3));
        outln!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
            d.name,
            d.events,
            d.true_detections,
            d.false_detections,
            d.missed_entries,
            with_ci(d.precision, d.precision_ci),
            with_ci(d.recall, d.recall_ci),
            with_ci(d.f1, d.f1_ci),
            ms(d.latency_s.p50),
            ms(d.latency_s.p95),
            d.false_stops,
            d.fired_no_entry
        )?;
    }
    Ok(())
}

/// Colours of the detectors' events, in order.
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// One trace's figure: the force, the true entries (green lines), each detector's events (a
/// row of dots below the force, one row per detector).
fn figure(
    trace: &LabelledTrace,
    detections: &[vena_lab::benchmark::TraceDetection],
    b: &Benchmark,
) -> anyhow::Result<String> {
    let points: Vec<(f64, f64)> = trace.samples.iter().map(|s| (s.t_s, s.force_n)).collect();
    let (t0, t1) = (points[0].0, points[points.len() - 1].0);
    let t1 = if t1 > t0 { t1 } else { t0 + 1e-3 };
    let f_max = points.iter().map(|p| p.1).fold(0.05f64, f64::max) * 1.8; // room for the legend
    // The events' rows lie in a strip below the force, one row per detector.
    let floor = points.iter().map(|p| p.1).fold(0.0f64, f64::min);
    #[allow(clippy::cast_precision_loss)]
    let row_y = |k: usize| floor - 0.06 * f_max * (k + 1) as f64;
    let f_min = row_y(detections.len());
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 540)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = frame(
            &root,
            &format!("{}: true entries and detector events", trace.name),
            t0..t1,
            f_min..f_max,
            "time (s)",
            "axial force (N)",
        )?;
        chart
            .draw_series(LineSeries::new(
                decimate(&points, crate::plot::DISPLAY_COLUMNS),
                BLACK.stroke_width(1),
            ))?
            .label("force")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
        let green = RGBColor(44, 160, 44);
        for (i, &l) in trace.entries_s.iter().enumerate() {
            let s = chart.draw_series(std::iter::once(PathElement::new(
                [(l, f_min), (l, f_max)],
                green.stroke_width(2),
            )))?;
            if i == 0 {
                s.label(format!("true entry (+{} ms)", b.tolerance_s * 1e3))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], green));
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [(l, f_min), (l + b.tolerance_s, f_max)],
                green.mix(0.15).filled(),
            )))?;
        }
        for (k, (d, score)) in detections.iter().zip(&b.detectors).enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let y = row_y(k);
            chart
                .draw_series(
                    d.events
                        .iter()
                        .map(|e| Circle::new((e.t_s, y), 5, colour.filled())),
                )?
                .label(format!("{} ({} events)", score.name, d.events.len()))
                .legend(move |(x, y)| Circle::new((x + 8, y), 5, colour.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present()?;
    }
    Ok(svg)
}
