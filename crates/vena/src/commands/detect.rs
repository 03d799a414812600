//! `vena detect`: an entry detector on a recorded force trace.

use anyhow::Context;
use serde::Serialize;
use vena_detect::{EntryDetector, EntryEvent, read_trace, run_detector};

use crate::cli::DetectArgs;
use crate::error::bad;
use crate::output::print_json;

#[derive(Serialize)]
struct Report<'a> {
    trace: String,
    detector: &'static str,
    vein_depth_mm: Option<f64>,
    samples: usize,
    events: &'a [EntryEvent],
}

/// Runs `vena detect`.
pub fn run(args: &DetectArgs) -> anyhow::Result<()> {
    // The detector and its flags are checked before the trace is read (`vena_api`, as the
    // Python bindings check theirs).
    let (name, mut detector): (&'static str, Box<dyn EntryDetector>) = if args.predictive {
        let d = vena_api::detect::predictive_detector(
            &args.profile,
            args.pitch,
            args.speed,
            args.vein_depth_mm,
        )?;
        (d.name(), Box::new(d))
    } else {
        let (kind, d) = vena_api::detect::detector(&args.detector, args.vein_depth_mm)?;
        (kind.name(), d)
    };
    let path = &args.trace;
    let file = std::fs::File::open(path)
        .map_err(|e| bad(format!("cannot read trace {}: {e}", path.display())))?;
    let samples = read_trace(std::io::BufReader::new(file))
        .with_context(|| format!("trace {}", path.display()))?;
    if args.predictive && samples.iter().all(|s| s.depth_m.is_none()) {
        return Err(bad(format!(
            "{} has no depth_mm values: --predictive places each sample against the predicted window by its depth",
            crate::paths::display(path)
        )));
    }
    if args.vein_depth_mm.is_some() && samples.iter().all(|s| s.depth_m.is_none()) {
        eprintln!(
            "warning: {} has no depth_mm values: --vein-depth-mm has no effect (depth gate open)",
            crate::paths::display(path)
        );
    }
    let events = run_detector(detector.as_mut(), &samples);
    if args.json {
        return print_json(&Report {
            trace: path.display().to_string(),
            detector: name,
            vein_depth_mm: args.vein_depth_mm,
            samples: samples.len(),
            events: &events,
        });
    }
    let (first, last) = (samples[0].t_s, samples[samples.len() - 1].t_s);
    outln!(
        "{}: {} samples, {first:.3}..{last:.3} s; detector {}",
        crate::paths::display(path),
        samples.len(),
        name
    )?;
    if events.is_empty() {
        outln!("no entry detected")?;
    }
    for e in &events {
        outln!(
            "entry at {:.4} s: force {:.4} N, {:.1}% below the peak {:.4} N at {:.4} s ({:.4} s after it)",
            e.t_s,
            e.force_n,
            e.drop_pct,
            e.peak_force_n,
            e.peak_t_s,
            e.delay_after_peak_s()
        )?;
    }
    Ok(())
}
