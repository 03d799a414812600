//! `vena calibrate`: fits a profile to Table 2 and optionally writes the values into its TOML.

use std::path::Path;

use serde::Serialize;
use toml_edit::{DocumentMut, Item, Value};
use vena_sim::Profile;
use vena_sim::calibrate::fit;
use vena_sim::table2::run_table;

use crate::cli::CalibrateArgs;
use crate::error::bad;
use crate::output::{print_json, write_atomic};

#[derive(Serialize)]
struct Report<'a> {
    profile: &'a str,
    cost: f64,
    evaluations: usize,
    values: serde_json::Map<String, serde_json::Value>,
}

/// Runs `vena calibrate`.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<()> {
    let profile = Profile::load(&args.profile)?;
    // The file to write into is checked before the fit (which may take a while).
    if let Some(path) = &args.write {
        read_toml(path)?;
    }
    if args.in_vivo || (args.columns.is_none() && args.profile == "rabbit-ear") {
        return run_in_vivo(args, &profile);
    }
    let columns = super::columns_for(&args.profile, args.columns);
    let result = fit(&profile, columns)?;
    if let Some(path) = &args.write {
        write_values(path, &result.values)?;
    }
    if args.json {
        let values = result
            .values
            .iter()
            .map(|(k, v)| ((*k).to_string(), serde_json::json!(v)))
            .collect();
        return print_json(&Report {
            profile: &profile.name,
            cost: result.cost,
            evaluations: result.evaluations,
            values,
        });
    }
    outln!(
        "fitted {} ({} evaluations, objective {:.3}):",
        profile.name,
        result.evaluations,
        result.cost
    )?;
    for (key, value) in &result.values {
        outln!("  {key} = {value}")?;
    }
    outln!()?;
    for (p, v) in run_table(&result.profile, columns)? {
        outln!(
            "  {:<5} {:>5}: peak {:.3} N (paper {:.3}), drop {:.1}% (paper {:.1}), deformation {:.3} mm{}",
            v.factor.as_str(),
            v.value,
            v.peak_force_n,
            p.peak_force_n,
            v.drop_pct,
            p.drop_pct,
            v.vessel_deformation_mm,
            p.vessel_deformation_mm
                .map_or(String::new(), |d| format!(" (paper {d:.3})"))
        )?;
    }
    if let Some(path) = &args.write {
        outln!("\nwrote the fitted values into {}", path.display())?;
    }
    Ok(())
}

/// Fits to the in vivo campaign.
fn run_in_vivo(args: &CalibrateArgs, profile: &Profile) -> anyhow::Result<()> {
    let result = vena_lab::in_vivo::fit(profile).map_err(|e| bad(e.to_string()))?;
    if let Some(path) = &args.write {
        write_values(path, &result.values)?;
    }
    if args.json {
        let values = result
            .values
            .iter()
            .map(|(k, v)| ((*k).to_string(), serde_json::json!(v)))
            .collect::<serde_json::Map<_, _>>();
        return print_json(&serde_json::json!({
            "profile": profile.name,
            "evaluations": result.evaluations,
            "values": values,
            "cohort": result.report,
            "paper": vena_lab::in_vivo::PAPER,
        }));
    }
    outln!(
        "fitted {} to the in vivo campaign ({} cohorts of 1000):",
        profile.name,
        result.evaluations
    )?;
    for (key, value) in &result.values {
        outln!("  {key} = {value}")?;
    }
    let r = &result.report;
    let p = vena_lab::in_vivo::PAPER;
    outln!(
        "  success {:.1}% (paper {:.0}%), peak {:.4} +- {:.4} N (paper {} +- {}), drop {:.1}% (paper {}), detection {:.3} s after the peak (paper {})",
        100.0 * r.success_rate,
        100.0 * p.success_rate,
        r.peak_force_n.mean.unwrap_or(f64::NAN),
        r.peak_force_n.sd.unwrap_or(f64::NAN),
        p.peak_mean_n,
        p.peak_sd_n,
        r.drop_pct.mean.unwrap_or(f64::NAN),
        p.drop_pct,
        r.detection_after_peak_s.mean.unwrap_or(f64::NAN),
        p.detection_after_peak_s
    )?;
    if let Some(path) = &args.write {
        outln!("\nwrote the fitted values into {}", path.display())?;
    }
    Ok(())
}

/// The profile TOML given to --write, read and parsed: a file that cannot be read or parsed is
/// the user's (exit 2).
fn read_toml(path: &Path) -> anyhow::Result<DocumentMut> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("--write {}: cannot read it: {e}", path.display())))?;
    text.parse()
        .map_err(|e| bad(format!("--write {}: {e}", path.display())))
}

/// Sets each fitted key in the TOML file at `path`, keeping comments and layout.
fn write_values(path: &Path, values: &[(&'static str, f64)]) -> anyhow::Result<()> {
    let mut doc = read_toml(path)?;
    for (key, value) in values {
        let slot = locate(&mut doc, key).ok_or_else(|| {
            bad(format!(
                "{}: no place for '{key}' in this profile",
                path.display()
            ))
        })?;
        let decor = slot.as_value().map(|v| v.decor().clone());
        let mut new = Value::from(*value);
        match decor {
            Some(decor) => *new.decor_mut() = decor,
            None => new.decor_mut().set_suffix(" # [fitted]"),
        }
        *slot = Item::Value(new);
    }
    write_atomic(path, doc.to_string().as_bytes())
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
