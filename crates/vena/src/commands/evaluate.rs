//! `vena evaluate`: entry detectors on a simulated cohort, against the ground truth.

use vena_api::evaluate::EvaluateRequest;
use vena_lab::evaluation::{DelayStats, DetectorReport, Evaluation};

use crate::cli::EvaluateArgs;
use crate::output::{num, print_json};

/// Runs `vena evaluate`.
pub fn run(args: &EvaluateArgs) -> anyhow::Result<()> {
    if args.traces.is_some() || args.write_traces.is_some() {
        return super::benchmark::run(args);
    }
    let request = EvaluateRequest {
        profile: args.profile.clone(),
        trials: args.trials,
        seed: args.seed,
        detectors: args.detectors.clone(),
        rate_hz: args.rate,
        pitch_deg: args.pitch,
        speed_mm_s: args.speed,
        depth_bias_mm: args.depth_bias_mm,
    };
    // Checked before the progress bar shows (`evaluate` checks them again, cheaply).
    request.config()?;
    request.overrides()?;
    let bar = crate::progress::bar(Some(args.trials), "trials");
    let result = vena_api::evaluate::evaluate(&request, &|| bar.inc(1));
    bar.finish_and_clear();
    let evaluation = result?;
    if args.json {
        return print_json(&evaluation);
    }
    print_table(&evaluation)
}

fn print_table(ev: &Evaluation) -> anyhow::Result<()> {
    let c = &ev.cohort;
    outln!(
        "{}: {} trials, seed {}, {} Hz, pitch {} deg, {} mm/s, open loop to {} mm past the vessel centre",
        ev.profile,
        ev.trials,
        ev.seed,
        num(ev.rate_hz),
        num(ev.pitch_deg),
        num(ev.speed_mm_s),
        num(ev.past_centre_mm)
    )?;
    outln!(
        "cohort: vessel entered {}; ended in lumen {}, back wall {}, rolled away {}, path missed {}, short {}",
        c.entered,
        c.lumen,
        c.back_wall,
        c.rolled_away,
        c.missed_path,
        c.short
    )?;
    outln!()?;
    let det = &ev.detectors;
    let mut rows = Rows::new(det);
    let pct = |n: usize, trials: usize| {
        #[allow(clippy::cast_precision_loss)] // counts far below 2^52
        let p = 100.0 * n as f64 / trials as f64;
        format!("{n} ({p:.2}%)")
    };
    rows.push("detected", |d| pct(d.counts.detected, d.trials));
    rows.push("  of which in the wall", |d| {
        d.counts.detected_in_wall.to_string()
    });
    rows.push("false stops", |d| pct(d.counts.false_stop, d.trials));
    rows.push("missed", |d| pct(d.counts.missed, d.trials));
    rows.push("late (after back wall)", |d| pct(d.counts.late, d.trials));
    rows.push("silent, no entry", |d| d.counts.silent_no_entry.to_string());
    rows.push("fired, no entry", |d| d.counts.fired_no_entry.to_string());
    rows.push("false-stop rate", |d| format!("{:.4}", d.false_stop_rate));
    rows.push("miss rate", |d| format!("{:.4}", d.miss_rate));
    rows.stats(
        "delay after wall rupture, ms",
        |d| &d.detection_delay_s,
        1e3,
        1,
    );
    rows.stats(
        "delay after wall rupture, samples",
        |d| &d.detection_delay_samples,
        1.0,
        2,
    );
    rows.stats(
        "delay after lumen entry, ms",
        |d| &d.delay_after_lumen_entry_s,
        1e3,
        1,
    );
    rows.stats("delay after peak, ms", |d| &d.delay_after_peak_s, 1e3, 1);
    let rows = rows.rows;

    let label_width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let widths: Vec<usize> = (0..det.len())
        .map(|k| {
            rows.iter()
                .map(|r| r.1[k].len())
                .chain(std::iter::once(det[k].name.len()))
                .max()
                .unwrap_or(0)
        })
        .collect();
    out!("{:label_width$}", "")?;
    for (d, w) in det.iter().zip(&widths) {
        out!("  {:>w$}", d.name)?;
    }
    outln!()?;
    for (label, cells) in &rows {
        out!("{label:label_width$}")?;
        for (cell, w) in cells.iter().zip(&widths) {
            out!("  {cell:>w$}")?;
        }
        outln!()?;
    }
    Ok(())
}

/// Table rows: a label and one cell per detector.
struct Rows<'a> {
    detectors: &'a [DetectorReport],
    rows: Vec<(String, Vec<String>)>,
}

impl<'a> Rows<'a> {
    fn new(detectors: &'a [DetectorReport]) -> Self {
        Self {
            detectors,
            rows: Vec::new(),
        }
    }

    fn push(&mut self, label: &str, cell: impl Fn(&DetectorReport) -> String) {
        let cells = self.detectors.iter().map(cell).collect();
        self.rows.push((label.to_owned(), cells));
    }

    /// Mean, p50, p95 and max of a delay, times `scale`, with `decimals`.
    fn stats(
        &mut self,
        label: &str,
        get: fn(&DetectorReport) -> &DelayStats,
        scale: f64,
        decimals: usize,
    ) {
        let fmt = |x: Option<f64>| {
            x.map_or_else(|| "-".to_owned(), |x| format!("{:.decimals$}", x * scale))
        };
        self.push(&format!("{label}: mean"), |d| fmt(get(d).mean));
        self.push("  p50", |d| fmt(get(d).p50));
        self.push("  p95", |d| fmt(get(d).p95));
        self.push("  max", |d| fmt(get(d).max));
    }
}
