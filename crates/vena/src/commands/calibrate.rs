//! `vena calibrate`: fits a profile to Table 2 and optionally writes the values into its TOML.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use serde::Serialize;
use toml_edit::{DocumentMut, Item, Value};
use vena_fit::calibrate::fit_params;
use vena_fit::holdout::{RowError, fit_without, split};
use vena_sim::Profile;
use vena_sim::table2::{PaperRow, paper_rows, run_table};

use crate::cli::CalibrateArgs;
use crate::error::bad;
use crate::output::{num, print_json, write_atomic};

#[derive(Serialize)]
struct Report<'a> {
    profile: &'a str,
    optimiser: &'static str,
    cost: f64,
    evaluations: usize,
    /// The fitted values by key (sorted by key).
    values: BTreeMap<&'static str, f64>,
    /// The rows left out (`--leave-out`) as the fit predicts them.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    held_out: &'a [RowError],
}

/// `vena calibrate --in-vivo --json`.
#[derive(serde::Serialize)]
struct InVivoReport<'a> {
    profile: &'a str,
    /// Cohorts of 1000 simulated.
    evaluations: usize,
    /// The fitted values by key (sorted by key).
    values: BTreeMap<&'static str, f64>,
    /// The fitted profile's cohort.
    cohort: &'a vena_lab::CohortReport,
    /// The paper's in vivo figures.
    paper: vena_lab::in_vivo::InVivoTargets,
}

/// Runs `vena calibrate`.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    let profile = Profile::load(&args.profile)?;
    if args.in_vivo || (args.columns.is_none() && profile.name == "rabbit-ear") {
        if args.leave_out.is_some() || args.cross_validate {
            let flag = if args.cross_validate {
                "--cross-validate"
            } else {
                "--leave-out"
            };
            return Err(bad(format!(
                "{flag} holds out rows of Table 2, and {} is fitted to the in vivo campaign \
                 (section 4.2), which has no rows: Table 2's rows are paper-ansys's (the \
                 simulation columns) and pork-phantom's (the in vitro ones), e.g. `vena \
                 calibrate paper-ansys {flag}{}`",
                profile.name,
                args.leave_out
                    .as_deref()
                    .map(|l| format!(" {l}"))
                    .unwrap_or_default()
            )));
        }
        return run_in_vivo(args, &profile);
    }
    let columns = super::columns_for(&profile, args.columns)?;
    // A profile without the layers Table 2's fit sets (rabbit-ear has no fat) is refused
    // before any fit, saying which profiles have them.
    vena_fit::calibrate::check_params(&profile, &fit_params(columns)).map_err(|e| {
        bad(format!(
            "{} cannot be fitted to Table 2's {} columns: {e}; Table 2's fit is for \
             paper-ansys (simulation) and pork-phantom (in vitro), or a profile with their layers",
            profile.name,
            match columns {
                vena_sim::table2::Columns::Simulation => "simulation",
                vena_sim::table2::Columns::InVitro => "in vitro",
            }
        ))
    })?;
    if args.cross_validate {
        return super::cross_validate::run(args, &profile, columns);
    }
    let (rows, held) = match &args.leave_out {
        Some(list) => split(columns, list)?,
        None => (paper_rows(columns), Vec::new()),
    };
    // The target is checked before the fit, which takes seconds to minutes.
    if let Some(path) = &args.write {
        let keys: Vec<&str> = fit_params(columns).iter().map(|p| p.key).collect();
        check_target(path, &keys)?;
    }
    let optimiser = args.optimiser.optimiser();
    let bar = crate::progress::bar(Some(optimiser.stages(columns)), "descents");
    let result = fit_without(&profile, columns, &rows, &held, optimiser, &|| bar.inc(1));
    bar.finish_and_clear();
    let (result, held_errors) = result?;
    if let Some(path) = &args.write {
        write_values(path, &result.values)?;
    }
    if args.json {
        let values = result.values.iter().copied().collect();
        return print_json(&Report {
            profile: &profile.name,
            optimiser: optimiser.as_str(),
            cost: result.cost,
            evaluations: result.evaluations,
            values,
            held_out: &held_errors,
        });
    }
    outln!(
        "fitted {} ({}, {} evaluations, objective {:.3}):",
        profile.name,
        optimiser.as_str(),
        result.evaluations,
        num(result.cost)
    )?;
    for (key, value) in &result.values {
        outln!("  {key} = {}", num(*value))?;
    }
    outln!()?;
    let held_out = |p: &PaperRow| held.iter().any(|c| c.rows.contains(p));
    for (p, v) in run_table(&result.profile, columns)? {
        outln!(
            "{} {:<5} {:>5}: peak {:.3} N (paper {:.3}), drop {:.1}% (paper {:.1}), deformation {:.3} mm{}",
            if held_out(&p) { "*" } else { " " },
            v.factor.as_str(),
            num(v.value),
            num(v.peak_force_n),
            num(p.peak_force_n),
            num(v.drop_pct),
            num(p.drop_pct),
            num(v.vessel_deformation_mm),
            p.vessel_deformation_mm
                .map_or(String::new(), |d| format!(" (paper {:.3})", num(d)))
        )?;
    }
    if !held.is_empty() {
        let within = held_errors.iter().filter(|e| e.within).count();
        outln!(
            "\n* held out (not fitted): {within} of {} within the tolerances",
            held.len()
        )?;
    }
    if let Some(path) = &args.write {
        outln!(
            "\nwrote the fitted values into {}",
            crate::paths::display(path)
        )?;
    }
    Ok(())
}

/// Fits to the in vivo campaign.
fn run_in_vivo(args: &CalibrateArgs, profile: &Profile) -> anyhow::Result<()> {
    if let Some(path) = &args.write {
        let keys: Vec<&str> = vena_lab::in_vivo::fit_params()
            .iter()
            .map(|p| p.key)
            .collect();
        check_target(path, &keys)?;
    }
    let bar = crate::progress::bar(None, "cohorts of 1000 simulated");
    let result = vena_lab::in_vivo::fit_with_progress(profile, &|| bar.inc(1));
    bar.finish_and_clear();
    let result = result.map_err(|e| bad(e.to_string()))?;
    if let Some(path) = &args.write {
        write_values(path, &result.values)?;
    }
    if args.json {
        return print_json(&InVivoReport {
            profile: &profile.name,
            evaluations: result.evaluations,
            values: result.values.iter().copied().collect(),
            cohort: &result.report,
            paper: vena_lab::in_vivo::PAPER,
        });
    }
    outln!(
        "fitted {} to the in vivo campaign ({} cohorts of 1000):",
        profile.name,
        result.evaluations
    )?;
    for (key, value) in &result.values {
        outln!("  {key} = {}", num(*value))?;
    }
    let r = &result.report;
    let p = vena_lab::in_vivo::PAPER;
    outln!(
        "  success {:.1}% (paper {:.0}%), peak {:.4} +- {:.4} N (paper {} +- {}), drop {:.1}% (paper {}), detection {:.3} s after the peak (paper {})",
        num(100.0 * r.success_rate),
        num(100.0 * p.success_rate),
        num(r.peak_force_n.mean.unwrap_or(f64::NAN)),
        num(r.peak_force_n.sd.unwrap_or(f64::NAN)),
        num(p.peak_mean_n),
        num(p.peak_sd_n),
        num(r.drop_pct.mean.unwrap_or(f64::NAN)),
        num(p.drop_pct),
        num(r.detection_after_peak_s.mean.unwrap_or(f64::NAN)),
        num(p.detection_after_peak_s)
    )?;
    if let Some(path) = &args.write {
        outln!(
            "\nwrote the fitted values into {}",
            crate::paths::display(path)
        )?;
    }
    Ok(())
}

/// Checks, before a fit, that `--write PATH` can take its result: the file reads, parses as
/// TOML and has a place for every fitted key (bad input, exit 2, naming the path).
fn check_target(path: &Path, keys: &[&str]) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("--write {}: cannot read it: {e}", path.display())))?;
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e| bad(format!("--write {}: not a profile: {e}", path.display())))?;
    for key in keys {
        if locate(&mut doc, key).is_none() {
            return Err(bad(format!(
                "--write {}: no place for '{key}' in this profile",
                path.display()
            )));
        }
    }
    Ok(())
}

/// Sets each fitted key in the TOML file at `path`, keeping comments and layout.
fn write_values(path: &Path, values: &[(&'static str, f64)]) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let text = with_values(&text, path, values.iter().map(|(k, v)| (*k, *v)), None)?;
    write_atomic(path, text.as_bytes())
}

/// `text` (a profile's TOML, to be written at `path`) with each key set to its value, comments
/// and layout kept. A value keeps its comment, or, with `tag`, gets ` # TAG` instead.
pub(super) fn with_values<'a>(
    text: &str,
    path: &Path,
    values: impl IntoIterator<Item = (&'a str, f64)>,
    tag: Option<&str>,
) -> anyhow::Result<String> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e| bad(format!("{}: {e}", path.display())))?;
    for (key, value) in values {
        let slot = locate(&mut doc, key).ok_or_else(|| {
            bad(format!(
                "{}: no place for '{key}' in this profile",
                path.display()
            ))
        })?;
        let decor = slot.as_value().map(|v| v.decor().clone());
        let mut new = Value::from(value);
        match (decor, tag) {
            (Some(decor), None) => *new.decor_mut() = decor,
            (Some(decor), Some(tag)) => {
                *new.decor_mut() = decor;
                new.decor_mut().set_suffix(format!(" # {tag}"));
            }
            (None, tag) => new
                .decor_mut()
                .set_suffix(format!(" # {}", tag.unwrap_or("[fitted]"))),
        }
        *slot = Item::Value(new);
    }
    Ok(doc.to_string())
}

/// The item for a dotted fitted key (`layers.NAME.field` looks the layer up by name).
fn locate<'a>(doc: &'a mut DocumentMut, key: &str) -> Option<&'a mut Item> {
    let parts: Vec<&str> = key.split('.').collect();
    match parts.as_slice() {
        ["layers", name, field] => {
            let layers = doc.get_mut("layers")?.as_array_of_tables_mut()?;
            let layer = layers
                .iter_mut()
                .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(*name))?;
            Some(layer.entry(field).or_insert(Item::None))
        }
        [table, field] => Some(
            doc.get_mut(table)?
                .as_table_mut()?
                .entry(field)
                .or_insert(Item::None),
        ),
        [table, sub, field] => doc
            .get_mut(table)?
            .as_table_like_mut()?
            .get_mut(sub)?
            .as_table_like_mut()?
            .get_mut(field),
        _ => None,
    }
}
