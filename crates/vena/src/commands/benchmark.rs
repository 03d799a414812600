//! `vena evaluate --traces DIR` (every detector on labelled traces) and
//! `vena evaluate --write-traces DIR` (a simulated set in that layout): parse, call
//! `vena_lab::benchmark`, print.

use std::path::Path;

use vena_api::evaluate::EvaluateRequest;
use vena_lab::benchmark::{BenchDetector, Benchmark, BenchmarkConfig, Interval, benchmark};
use vena_lab::labelled::read_labelled;
use vena_lab::simulated_set::{layout_files, simulated_traces};
use vena_sim::Profile;

use crate::cli::EvaluateArgs;
use crate::error::bad;
use crate::output::{print_json, write_folder_atomic};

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
    // The predictive detector plans on the profile's nominal subject at the flags' pitch.
    let request = EvaluateRequest {
        profile: args.profile.clone(),
        pitch_deg: args.pitch,
        speed_mm_s: args.speed,
        ..EvaluateRequest::default()
    };
    let setup = Profile::load(&args.profile)?
        .setup(&request.overrides()?)
        .map_err(|e| bad(format!("--profile {}: {e}", args.profile)))?;
    let mut detectors = BenchDetector::all();
    detectors.push(BenchDetector::predictive(setup));
    let result = benchmark(&traces, &detectors, &config).map_err(|e| bad(e.to_string()))?;
    if let Some(fig_dir) = &args.figures {
        let files = traces
            .iter()
            .zip(&result.per_trace)
            .map(|(t, r)| {
                let svg = vena_report::benchmark::figure(t, &r.detectors, &result)?;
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
