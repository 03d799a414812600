//! Held-out rows of Table 2: does the calibrated model predict a condition it was not fitted to?
//!
//! A *condition* is one insertion of Table 2. The reference insertion (roll 0, pitch 30 deg,
//! 10 mm/s) appears once per factor (three times in the simulation columns, twice in vitro):
//! it is one condition, and leaving out any of its rows leaves out all of them. The simulation
//! columns have 10 conditions, the in vitro ones 6.
//!
//! [`cross_validate`] refits the profile once per condition without it ([`fit_rows_with`],
//! the same deterministic fit as `vena calibrate` and compares the left-out row with the paper,
//! beside the same row's error in the fit to every row.

use crate::calibrate::{Fit, Optimiser, ParamError, Tolerances, fit_rows_with};
use vena_sim::profile::Profile;
use vena_sim::table2::{Columns, Factor, PaperRow, Table2Error, VenaRow, paper_rows, run_row_as};

/// Whether `(factor, value)` is Table 2's reference insertion: roll 0, pitch 30 deg, 10 mm/s.
pub fn is_reference(factor: Factor, value: f64) -> bool {
    let reference = match factor {
        Factor::Roll => 0.0,
        Factor::Pitch => 30.0,
        Factor::Speed => 10.0,
    };
    value == reference
}

/// One condition of Table 2: its rows (the reference insertion has one per factor).
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    /// The rows, in Table 2's order; all of them the same insertion.
    pub rows: Vec<PaperRow>,
}

impl Condition {
    /// Whether it is the reference insertion.
    pub fn is_reference(&self) -> bool {
        self.rows.iter().any(|r| is_reference(r.factor, r.value))
    }

    /// A label: `pitch=10`, or `reference (roll=0, pitch=30, speed=10)`.
    pub fn label(&self) -> String {
        let names: Vec<String> = self
            .rows
            .iter()
            .map(|r| format!("{}={}", r.factor.as_str(), r.value))
            .collect();
        if self.is_reference() {
            format!("reference ({})", names.join(", "))
        } else {
            names.join(", ")
        }
    }
}

/// The conditions of `rows`, in the order of their first row; the reference rows grouped.
pub fn conditions_of(rows: &[PaperRow]) -> Vec<Condition> {
    let mut out: Vec<Condition> = Vec::new();
    let mut reference: Option<usize> = None;
    for row in rows {
        if is_reference(row.factor, row.value) {
            match reference {
                Some(i) => out[i].rows.push(*row),
                None => {
                    reference = Some(out.len());
                    out.push(Condition { rows: vec![*row] });
                }
            }
        } else {
            out.push(Condition { rows: vec![*row] });
        }
    }
    out
}

/// The conditions of `columns` of Table 2.
pub fn conditions(columns: Columns) -> Vec<Condition> {
    conditions_of(&paper_rows(columns))
}

/// A `--leave-out` list that does not name rows of the table.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LeaveOutError {
    /// An item is not `FACTOR=VALUE`.
    #[error("--leave-out: '{item}' is not FACTOR=VALUE (e.g. pitch=10)")]
    Syntax {
        /// The item.
        item: String,
    },
    /// The factor is not one of Table 2's.
    #[error("--leave-out: unknown factor '{factor}' (Table 2's are roll, pitch, speed)")]
    Factor {
        /// The factor given.
        factor: String,
    },
    /// No row of the columns has that factor and value.
    #[error("--leave-out: the {columns} columns of Table 2 have no row {item} (they have: {rows})")]
    NoRow {
        /// The item.
        item: String,
        /// The columns' name.
        columns: &'static str,
        /// The rows there are, comma-separated.
        rows: String,
    },
    /// Nothing would be left to fit.
    #[error("--leave-out: that leaves no row to fit")]
    Everything,
}

impl LeaveOutError {
    /// Whether the user's input is at fault: always.
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// The columns' name as the CLI spells it.
fn columns_name(columns: Columns) -> &'static str {
    match columns {
        Columns::Simulation => "simulation",
        Columns::InVitro => "in-vitro",
    }
}

/// Splits `columns` by a `--leave-out` list (`pitch=10,speed=5`): the rows to fit and the
/// conditions left out (a reference row leaves out the whole reference condition).
pub fn split(
    columns: Columns,
    leave_out: &str,
) -> Result<(Vec<PaperRow>, Vec<Condition>), LeaveOutError> {
    let all = conditions(columns);
    let mut out = vec![false; all.len()];
    for item in leave_out.split(',').map(str::trim) {
        let Some((factor, value)) = item.split_once('=') else {
            return Err(LeaveOutError::Syntax { item: item.into() });
        };
        let factor = match factor.trim() {
            "roll" => Factor::Roll,
            "pitch" => Factor::Pitch,
            "speed" => Factor::Speed,
            other => {
                return Err(LeaveOutError::Factor {
                    factor: other.into(),
                });
            }
        };
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| LeaveOutError::Syntax { item: item.into() })?;
        let Some(i) = all.iter().position(|c| {
            c.rows
                .iter()
                .any(|r| r.factor == factor && (r.value - value).abs() < 1e-9)
        }) else {
            let rows: Vec<String> = paper_rows(columns)
                .iter()
                .map(|r| format!("{}={}", r.factor.as_str(), r.value))
                .collect();
            return Err(LeaveOutError::NoRow {
                item: item.into(),
                columns: columns_name(columns),
                rows: rows.join(", "),
            });
        };
        out[i] = true;
    }
    let (held, kept): (Vec<_>, Vec<_>) = all.into_iter().zip(out).partition(|(_, o)| *o);
    let kept: Vec<PaperRow> = kept.into_iter().flat_map(|(c, _)| c.rows).collect();
    if kept.is_empty() {
        return Err(LeaveOutError::Everything);
    }
    Ok((kept, held.into_iter().map(|(c, _)| c).collect()))
}

/// A row's errors against the paper: peak and deformation in percent, drop in points.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RowError {
    /// vena's values.
    pub vena: VenaRow,
    /// Peak error, % of the paper's.
    pub peak_pct: f64,
    /// Drop error, percentage points.
    pub drop_pts: f64,
    /// Deformation error, % of the paper's (none in vitro).
    pub deformation_pct: Option<f64>,
    /// Whether all three are within the tolerances.
    pub within: bool,
}

impl RowError {
    /// The errors of `profile`'s reproduction of `paper`.
    pub fn of(profile: &Profile, columns: Columns, paper: &PaperRow) -> Result<Self, Table2Error> {
        let vena = run_row_as(profile, columns, paper.factor, paper.value)?;
        let tol = Tolerances::of(columns);
        let peak_pct = 100.0 * (vena.peak_force_n - paper.peak_force_n) / paper.peak_force_n;
        let drop_pts = vena.drop_pct - paper.drop_pct;
        let deformation_pct = paper
            .vessel_deformation_mm
            .map(|d| 100.0 * (vena.vessel_deformation_mm - d) / d);
        let within = peak_pct.abs() <= 100.0 * tol.peak_rel
            && drop_pts.abs() <= tol.drop_pts
            && deformation_pct.is_none_or(|e| e.abs() <= 100.0 * tol.deformation_rel);
        Ok(Self {
            vena,
            peak_pct,
            drop_pts,
            deformation_pct,
            within,
        })
    }
}

/// Why a held-out fit could not run.
#[derive(Debug, thiserror::Error)]
pub enum HoldoutError {
    /// A fitted parameter is not in the profile.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A row cannot be reproduced on the profile.
    #[error(transparent)]
    Table2(#[from] Table2Error),
    /// The leave-out list is not usable.
    #[error(transparent)]
    LeaveOut(#[from] LeaveOutError),
}

impl HoldoutError {
    /// Whether the user's input is at fault.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Param(e) => e.is_bad_input(),
            Self::Table2(e) => e.is_bad_input(),
            Self::LeaveOut(e) => e.is_bad_input(),
        }
    }
}

/// One condition of a cross-validation.
#[derive(Clone, Debug, serde::Serialize)]
pub struct HeldOut {
    /// `pitch=10`, `reference (...)`.
    pub condition: String,
    /// The paper's row (the first of the condition).
    pub paper: PaperRow,
    /// The row predicted by the fit without it.
    pub held_out: RowError,
    /// The row as the fit to every row reproduces it.
    pub in_fit: RowError,
    /// The held-out fit's objective (over the rows it kept) and its evaluations.
    pub cost: f64,
    /// Objective evaluations of the held-out fit.
    pub evaluations: usize,
}

/// Leave-one-condition-out over a set of columns.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CrossValidation {
    /// The profile.
    pub profile: String,
    /// One entry per condition, in Table 2's order.
    pub conditions: Vec<HeldOut>,
    /// Conditions within the tolerances when held out.
    pub held_out_within: usize,
    /// Conditions within the tolerances in the fit to every row.
    pub in_fit_within: usize,
}

/// How many fit stages [`cross_validate`] runs (its progress bar's length).
pub fn cross_validate_stages(columns: Columns, optimiser: Optimiser) -> u64 {
    (conditions(columns).len() as u64 + 1) * optimiser.stages(columns)
}

/// Fits `profile` to `columns` without the conditions `held`; the fit and each held condition's
/// errors.
pub fn fit_without(
    profile: &Profile,
    columns: Columns,
    kept: &[PaperRow],
    held: &[Condition],
    optimiser: Optimiser,
    on_stage: &(dyn Fn() + Sync),
) -> Result<(Fit, Vec<RowError>), HoldoutError> {
    let fit = fit_rows_with(profile, columns, kept, optimiser, on_stage)?;
    let errors = held
        .iter()
        .map(|c| RowError::of(&fit.profile, columns, &c.rows[0]))
        .collect::<Result<_, _>>()?;
    Ok((fit, errors))
}

/// Leave-one-condition-out: one fit per condition without it, and the fit to every row, on
/// `columns`. Deterministic (each fit is); the fits run in parallel.
pub fn cross_validate(
    profile: &Profile,
    columns: Columns,
    optimiser: Optimiser,
    on_stage: &(dyn Fn() + Sync),
) -> Result<CrossValidation, HoldoutError> {
    use rayon::prelude::*;
    let all = conditions(columns);
    let rows = paper_rows(columns);
    let full = fit_rows_with(profile, columns, &rows, optimiser, on_stage)?;
    let entries: Vec<HeldOut> = (0..all.len())
        .into_par_iter()
        .map(|i| -> Result<HeldOut, HoldoutError> {
            let kept: Vec<PaperRow> = all
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .flat_map(|(_, c)| c.rows.iter().copied())
                .collect();
            let held = std::slice::from_ref(&all[i]);
            let (fit, mut errors) =
                fit_without(profile, columns, &kept, held, optimiser, on_stage)?;
            let paper = all[i].rows[0];
            Ok(HeldOut {
                condition: all[i].label(),
                paper,
                held_out: errors.remove(0),
                in_fit: RowError::of(&full.profile, columns, &paper)?,
                cost: fit.cost,
                evaluations: fit.evaluations,
            })
        })
        .collect::<Result<_, _>>()?;
    Ok(CrossValidation {
        profile: profile.name.clone(),
        held_out_within: entries.iter().filter(|e| e.held_out.within).count(),
        in_fit_within: entries.iter().filter(|e| e.in_fit.within).count(),
        conditions: entries,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_rows_are_one_condition() {
        let sim = conditions(Columns::Simulation);
        assert_eq!(sim.len(), 10);
        let reference: Vec<&Condition> = sim.iter().filter(|c| c.is_reference()).collect();
        assert_eq!(reference.len(), 1);
        assert_eq!(reference[0].rows.len(), 3);
        assert_eq!(conditions(Columns::InVitro).len(), 6);
    }

    #[test]
    fn leaving_out_a_reference_row_leaves_out_all_of_them() {
        let (kept, held) = split(Columns::Simulation, "speed=10").unwrap();
        assert_eq!(kept.len(), 9);
        assert_eq!(held.len(), 1);
        assert!(held[0].is_reference());
        let (kept, held) = split(Columns::Simulation, "pitch=10, pitch=20").unwrap();
        assert_eq!((kept.len(), held.len()), (10, 2));
        assert!(
            kept.iter()
                .all(|r| r.factor != Factor::Pitch || r.value == 30.0)
        );
    }

    #[test]
    fn a_bad_leave_out_list_is_refused_with_the_reason() {
        for (list, want) in [
            ("pitch", "FACTOR=VALUE"),
            ("yaw=10", "unknown factor 'yaw'"),
            ("pitch=ten", "FACTOR=VALUE"),
            ("pitch=15", "no row pitch=15"),
            ("roll=45", "no row roll=45"),
        ] {
            let columns = if list.starts_with("roll") {
                Columns::InVitro
            } else {
                Columns::Simulation
            };
            let e = split(columns, list).unwrap_err();
            assert!(e.is_bad_input());
            assert!(e.to_string().contains(want), "{list}: {e}");
        }
        let all = "pitch=10,pitch=20,pitch=30,speed=5,speed=15,speed=20";
        assert_eq!(
            split(Columns::InVitro, all).unwrap_err(),
            LeaveOutError::Everything
        );
    }
}
