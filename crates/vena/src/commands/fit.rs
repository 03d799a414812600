//! `vena fit`: a profile's free parameters identified from recorded force traces (the logic is
//! `vena_lab::trace_fit`).

use std::path::Path;

use anyhow::Context;
use vena_detect::{ForceSample, read_trace};
use vena_lab::trace_fit::{FitOptions, Trace, TraceFit, fit_traces_with_progress};
use vena_sim::{InsertionOverrides, Profile};

use crate::cli::FitArgs;
use crate::error::bad;
use crate::output::{num, print_json, write_atomic};
use crate::range;

/// The traces of the files and trials, and the insertion of the first trial.
fn load_traces(args: &FitArgs) -> anyhow::Result<(Vec<Trace>, InsertionOverrides)> {
    let mut traces = Vec::new();
    for path in &args.traces {
        let file = std::fs::File::open(path)
            .map_err(|e| bad(format!("cannot read trace {}: {e}", path.display())))?;
        let samples = read_trace(std::io::BufReader::new(file))
            .with_context(|| format!("trace {}", path.display()))?;
        traces.push(Trace {
            name: path.display().to_string(),
            samples,
        });
    }
    let mut pose = InsertionOverrides::default();
    if !args.trial.is_empty() {
        let store = super::trials::open_for_reading(&args.db)?;
        for (i, &id) in args.trial.iter().enumerate() {
            let summary = store.show(id).map_err(super::trials::store_error)?;
            if i == 0 {
                let c = &summary.config;
                pose.pitch_deg = c.pitch_deg;
                pose.roll_deg = c.roll_deg;
                pose.yaw_deg = c.yaw_deg;
            }
            let samples = store
                .samples(id)
                .map_err(super::trials::store_error)?
                .iter()
                .map(|s| ForceSample {
                    t_s: s.t_s,
                    force_n: s.fz_n,
                    depth_m: s.depth_mm.map(|d| d * 1e-3),
                })
                .collect();
            traces.push(Trace {
                name: format!("trial {id}"),
                samples,
            });
        }
    }
    if traces.is_empty() {
        return Err(bad("vena fit: give at least one TRACE.csv or --trial ID"));
    }
    Ok((traces, pose))
}

/// Runs `vena fit`.
pub fn run(args: &FitArgs) -> anyhow::Result<()> {
    range::check("speed-mm-s", args.speed_mm_s, &vena_sim::limits::SPEED_MM_S)?;
    range::check("pitch", args.pitch, &vena_sim::limits::PITCH_DEG)?;
    range::check("roll", args.roll, &vena_sim::limits::ROLL_DEG)?;
    if let Some(write) = &args.write {
        // --write edits a profile in place (it may be --profile): only the traces are kept off.
        let mut inputs: Vec<(&str, &Path)> =
            args.traces.iter().map(|t| ("trace", t.as_path())).collect();
        if !args.trial.is_empty() {
            inputs.push(("--db", &args.db));
        }
        crate::paths::check_outputs(&inputs, &[("--write", write)])?;
    }
    let base = Profile::load(&args.profile)?;
    // The file to write is checked before the fit: its text, or the base's.
    let target = match &args.write {
        Some(path) => Some((path, base_text(path, &args.profile)?)),
        None => None,
    };
    let (traces, mut pose) = load_traces(args)?;
    pose.pitch_deg = args.pitch.or(pose.pitch_deg);
    pose.roll_deg = args.roll.or(pose.roll_deg);
    let options = FitOptions {
        free: args.free.clone(),
        speed_mm_s: args.speed_mm_s,
        overrides: pose,
    };
    let bar = crate::progress::bar(Some(vena_lab::trace_fit::STAGES), "fit stages");
    let fit = fit_traces_with_progress(&base, &traces, &options, &|| bar.inc(1));
    bar.finish_and_clear();
    let fit = fit?;
    if let Some((path, text)) = &target {
        let values = fit
            .estimates
            .iter()
            .map(|e| (e.key.as_str(), vena_fit::calibrate::round_sig(e.value, 4)));
        let text = super::calibrate::with_values(text, path, values, Some("[fitted] vena fit"))?;
        write_atomic(path, text.as_bytes())?;
    }
    if args.json {
        return print_json(&fit);
    }
    print(&fit, &base)?;
    if let Some((path, _)) = &target {
        outln!("\nwrote the estimates into {}", crate::paths::display(path))?;
    }
    Ok(())
}

/// The text `--write PATH` starts from: the file when it exists, else the base profile's.
fn base_text(path: &Path, profile: &str) -> anyhow::Result<String> {
    if path.exists() {
        return std::fs::read_to_string(path)
            .map_err(|e| bad(format!("--write {}: cannot read it: {e}", path.display())));
    }
    match vena_sim::profile::BUILTIN
        .iter()
        .find(|(n, _)| *n == profile)
    {
        Some((_, text)) => Ok((*text).to_string()),
        None => std::fs::read_to_string(profile)
            .map_err(|e| bad(format!("--profile {profile}: cannot read it: {e}"))),
    }
}

/// The report as text.
fn print(fit: &TraceFit, base: &Profile) -> anyhow::Result<()> {
    outln!(
        "fitted {} to {} trace(s) ({} evaluations):",
        base.name,
        fit.traces.len(),
        fit.evaluations
    )?;
    for e in &fit.estimates {
        let sd = e.sd.map_or("not identifiable".to_string(), |sd| {
            format!("+- {:.4}", num(sd))
        });
        outln!(
            "  {} = {:.4} {sd} (base {:.4})",
            e.key,
            num(e.value),
            num(e.start)
        )?;
    }
    outln!("  uncertainty: {}", fit.uncertainty)?;
    outln!()?;
    for t in &fit.traces {
        let decimated = if t.stride > 1 {
            format!(" (every {}th of the advancing part)", t.stride)
        } else {
            String::new()
        };
        outln!(
            "  {}: {} samples{decimated}, RMSE {:.4} N ({:.1}% of its peak {:.3} N), skin contact at {:.3} mm",
            crate::paths::display(std::path::Path::new(&t.name)),
            t.samples,
            num(t.rmse_n),
            num(100.0 * t.relative),
            num(t.peak_n),
            num(t.contact_mm)
        )?;
    }
    outln!(
        "  overall: RMSE {:.4} N ({:.1}% of the largest peak)",
        num(fit.rmse_n),
        num(100.0 * fit.relative)
    )?;
    if fit.confounded.is_empty() {
        outln!("  every pair of free parameters is told apart by these traces")?;
    }
    for c in &fit.confounded {
        outln!(
            "  cannot tell apart: {} and {}{}",
            c.a,
            c.b,
            if c.correlation.is_nan() {
                " (no change in the force along a combination of them)".to_string()
            } else {
                format!(" (correlation {:.3})", num(c.correlation))
            }
        )?;
    }
    Ok(())
}
