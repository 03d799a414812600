//! `vena sweep`: Table 2, or any grid of pitch x speed x roll, in parallel.

use std::io::IsTerminal;

use anyhow::Context;
use rayon::prelude::*;
use serde::Serialize;
use vena_sim::table2::{Columns, PaperRow, VenaRow, run_table};
use vena_sim::{InsertionOverrides, Profile, entry_metrics};

use crate::cli::{Format, SweepArgs};
use crate::output::{json_text, num, write_atomic};
use crate::range;

/// Runs `vena sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<()> {
    let format = if args.json {
        Format::Json
    } else {
        args.format
            .unwrap_or(if std::io::stdout().is_terminal() && args.out.is_none() {
                Format::Table
            } else {
                Format::Csv
            })
    };
    if let Some(out) = &args.out {
        let profile = std::path::Path::new(&args.profile);
        crate::paths::check_outputs(&[("--profile", profile)], &[("--out", out)])?;
    }
    let profile = Profile::load(&args.profile)?;
    let text = if args.table2 {
        let columns = super::columns_for(&profile, args.columns)?;
        let rows = run_table(&profile, columns).context("reproducing Table 2")?;
        render_table2(&profile.name, columns, &rows, format)?
    } else {
        render_grid(&grid(args, &profile)?, format)?
    };
    match &args.out {
        Some(path) => write_atomic(path, text.as_bytes()),
        None => {
            out!("{text}")?;
            Ok(())
        }
    }
}

#[derive(Serialize)]
struct Table2Json<'a> {
    profile: &'a str,
    columns: &'static str,
    rows: Vec<Table2JsonRow>,
}

#[derive(Serialize)]
struct Table2JsonRow {
    factor: &'static str,
    value: f64,
    peak_force_n: f64,
    drop_pct: f64,
    vessel_deformation_mm: f64,
    paper: PaperRow,
}

fn render_table2(
    profile: &str,
    columns: Columns,
    rows: &[(PaperRow, VenaRow)],
    format: Format,
) -> anyhow::Result<String> {
    let col_name = match columns {
        Columns::Simulation => "simulation",
        Columns::InVitro => "in-vitro",
    };
    let mut out = String::new();
    match format {
        Format::Json => {
            let doc = Table2Json {
                profile,
                columns: col_name,
                rows: rows
                    .iter()
                    .map(|(p, v)| Table2JsonRow {
                        factor: v.factor.as_str(),
                        value: v.value,
                        peak_force_n: v.peak_force_n,
                        drop_pct: v.drop_pct,
                        vessel_deformation_mm: v.vessel_deformation_mm,
                        paper: *p,
                    })
                    .collect(),
            };
            out = json_text(&doc)?;
        }
        Format::Csv => {
            out.push_str("factor,value,paper_peak_force_n,peak_force_n,paper_drop_pct,drop_pct,paper_vessel_deformation_mm,vessel_deformation_mm\n");
            for (p, v) in rows {
                let paper_def = p
                    .vessel_deformation_mm
                    .map_or(String::new(), |d| num(d).to_string());
                out.push_str(&format!(
                    "{},{},{},{:.4},{},{:.3},{},{:.4}\n",
                    v.factor.as_str(),
                    num(v.value),
                    num(p.peak_force_n),
                    num(v.peak_force_n),
                    num(p.drop_pct),
                    num(v.drop_pct),
                    paper_def,
                    num(v.vessel_deformation_mm)
                ));
            }
        }
        Format::Markdown => {
            out.push_str(
                "| row | peak N paper / vena | drop % paper / vena | deformation mm paper / vena |\n",
            );
            out.push_str("|---|---|---|---|\n");
            for (p, v) in rows {
                let paper_def = p
                    .vessel_deformation_mm
                    .map_or("-".to_string(), |d| format!("{:.3}", num(d)));
                out.push_str(&format!(
                    "| {} {} | {:.3} / {:.3} | {:.2} / {:.2} | {paper_def} / {:.3} |\n",
                    v.factor.as_str(),
                    num(v.value),
                    num(p.peak_force_n),
                    num(v.peak_force_n),
                    num(p.drop_pct),
                    num(v.drop_pct),
                    num(v.vessel_deformation_mm)
                ));
            }
        }
        Format::Table => {
            let measured = match columns {
                Columns::Simulation => "exact events, as Ansys reports them",
                Columns::InVitro => {
                    "peak and drop on the force sampled at the sensor's rate, as measured"
                }
            };
            out.push_str(&format!(
                "Table 2, {col_name} columns: paper vs vena ({profile}; {measured})\n\n"
            ));
            out.push_str("factor  value |  peak force (N)        |  drop (%)              |  vessel deformation (mm)\n");
            out.push_str("              |  paper   vena    err   |  paper   vena   err    |  paper   vena    err\n");
            out.push_str("--------------+------------------------+------------------------+------------------------\n");
            for (p, v) in rows {
                let def = match p.vessel_deformation_mm {
                    Some(d) => format!(
                        "{:>6.3} {:>6.3} {:>+6.1}%",
                        num(d),
                        num(v.vessel_deformation_mm),
                        num(100.0 * (v.vessel_deformation_mm / d - 1.0))
                    ),
                    None => format!("     -  {:>6.3}      -", num(v.vessel_deformation_mm)),
                };
                out.push_str(&format!(
                    "{:<6} {:>6} | {:>6.3} {:>6.3} {:>+6.1}%  | {:>6.2} {:>6.2} {:>+5.1} pt | {}\n",
                    v.factor.as_str(),
                    num(v.value),
                    num(p.peak_force_n),
                    num(v.peak_force_n),
                    num(100.0 * (v.peak_force_n / p.peak_force_n - 1.0)),
                    num(p.drop_pct),
                    num(v.drop_pct),
                    num(v.drop_pct - p.drop_pct),
                    def
                ));
            }
        }
    }
    Ok(out)
}

#[derive(Serialize)]
struct GridPoint {
    pitch_deg: f64,
    speed_mm_s: f64,
    roll_deg: f64,
    entered: bool,
    peak_force_n: Option<f64>,
    drop_pct: Option<f64>,
    vessel_deformation_mm: Option<f64>,
}

fn grid(args: &SweepArgs, profile: &Profile) -> anyhow::Result<Vec<GridPoint>> {
    let nominal = &profile.insertion;
    let values = |flag: &str, given: &Option<String>, default: f64| match given {
        Some(text) => range::parse(flag, text),
        None => Ok(vec![default]),
    };
    let pitches = values("pitch", &args.pitch, nominal.pitch_deg)?;
    let speeds = values("speed", &args.speed, nominal.speed_mm_s)?;
    let rolls = values("roll", &args.roll, nominal.roll_deg)?;
    for (flag, given, values, limit) in [
        ("pitch", &args.pitch, &pitches, vena_sim::limits::PITCH_DEG),
        ("speed", &args.speed, &speeds, vena_sim::limits::SPEED_MM_S),
        ("roll", &args.roll, &rolls, vena_sim::limits::ROLL_DEG),
    ] {
        if given.is_some() {
            for &v in values {
                range::check(flag, Some(v), &limit)?;
            }
        }
    }
    let total = pitches
        .len()
        .saturating_mul(speeds.len())
        .saturating_mul(rolls.len());
    if total > range::MAX_VALUES {
        return Err(crate::error::bad(format!(
            "the grid has {total} points, more than {}",
            range::MAX_VALUES
        )));
    }
    let mut points: Vec<(f64, f64, f64)> = Vec::with_capacity(total);
    for &p in &pitches {
        for &s in &speeds {
            points.extend(rolls.iter().map(|&r| (p, s, r)));
        }
    }
    let bar = crate::progress::bar(Some(points.len() as u64), "insertions");
    let result: anyhow::Result<Vec<GridPoint>> = points
        .par_iter()
        .map(|&(pitch, speed, roll)| {
            let o = InsertionOverrides {
                pitch_deg: Some(pitch),
                speed_mm_s: Some(speed),
                roll_deg: Some(roll),
                ..InsertionOverrides::default()
            };
            let setup = profile.setup(&o).with_context(|| {
                format!(
                    "grid point pitch {} deg, speed {} mm/s, roll {} deg",
                    num(pitch),
                    num(speed),
                    num(roll)
                )
            })?;
            let m = entry_metrics(&setup.scenario, setup.speed);
            bar.inc(1);
            Ok(GridPoint {
                pitch_deg: pitch,
                speed_mm_s: speed,
                roll_deg: roll,
                entered: m.is_some(),
                peak_force_n: m.map(|m| m.peak_force_n),
                drop_pct: m.map(|m| m.drop_pct),
                vessel_deformation_mm: m.map(|m| m.vessel_deformation_mm),
            })
        })
        .collect();
    bar.finish_and_clear();
    result
}

/// A grid's JSON: `{"points": [...]}`.
#[derive(Serialize)]
struct Grid<'a> {
    points: &'a [GridPoint],
}

fn render_grid(points: &[GridPoint], format: Format) -> anyhow::Result<String> {
    let opt =
        |v: Option<f64>, digits: usize| v.map_or(String::new(), |v| format!("{:.digits$}", num(v)));
    Ok(match format {
        Format::Json => json_text(&Grid { points })?,
        Format::Csv => {
            let mut out = String::from(
                "pitch_deg,speed_mm_s,roll_deg,entered,peak_force_n,drop_pct,vessel_deformation_mm\n",
            );
            for p in points {
                out.push_str(&format!(
                    // The grid's values in full (data): a range's values are already the ones typed.
                    "{},{},{},{},{},{},{}\n",
                    p.pitch_deg,
                    p.speed_mm_s,
                    p.roll_deg,
                    p.entered,
                    opt(p.peak_force_n, 4),
                    opt(p.drop_pct, 2),
                    opt(p.vessel_deformation_mm, 4)
                ));
            }
            out
        }
        Format::Markdown | Format::Table => {
            let markdown = format == Format::Markdown;
            let mut out = if markdown {
                String::from(
                    "| pitch (deg) | speed (mm/s) | roll (deg) | entered | peak (N) | drop (%) | deformation (mm) |\n|---|---|---|---|---|---|---|\n",
                )
            } else {
                String::from(
                    "pitch (deg)  speed (mm/s)  roll (deg)  entered  peak (N)  drop (%)  deformation (mm)\n",
                )
            };
            let dash = |v: Option<f64>, digits: usize| {
                v.map_or("-".into(), |v| format!("{:.digits$}", num(v)))
            };
            for p in points {
                let [a, b, c, d, e, f, g] = [
                    num(p.pitch_deg).to_string(),
                    num(p.speed_mm_s).to_string(),
                    num(p.roll_deg).to_string(),
                    (if p.entered { "yes" } else { "no" }).to_string(),
                    dash(p.peak_force_n, 3),
                    dash(p.drop_pct, 2),
                    dash(p.vessel_deformation_mm, 3),
                ];
                out.push_str(&if markdown {
                    format!("| {a} | {b} | {c} | {d} | {e} | {f} | {g} |\n")
                } else {
                    format!("{a:>11}  {b:>12}  {c:>10}  {d:>7}  {e:>8}  {f:>8}  {g:>16}\n")
                });
            }
            out
        }
    })
}
