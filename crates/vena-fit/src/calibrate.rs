//! Calibration: fits a profile's free parameters to the paper's Table 2, reproducibly.
//!
//! The fit minimises, over the rows of the chosen columns, the squared errors scaled by the
//! acceptance tolerances (peak 10%, drop 5 points (8 in vitro), deformation 15%), plus a penalty
//! on any error past 80% of its tolerance and on any trend of Table 2 reversed (peak falls with
//! pitch and speed). The default optimiser is a plain Nelder-Mead simplex from fixed starting
//! values, restarted a few times ([`mod@crate::nelder_mead`]); [`Optimiser::Cmaes`] is the
//! alternative ([`crate::cmaes`]).
//! Both are deterministic, so the same command always gives the same numbers. (A general crate
//! such as argmin would bring a second copy of rand for one small routine.) A fit may leave
//! rows out ([`fit_rows_with`]; [`crate::holdout`] predicts them).

use crate::nelder_mead::nelder_mead;
use vena_sim::profile::{Profile, TissueSpec};
use vena_sim::table2::{Columns, Factor, PaperRow, paper_rows, run_row_as};

/// A fitted parameter: a field of the profile, its starting value and its bounds.
#[derive(Clone, Copy, Debug)]
pub struct FitParam {
    /// Where it lives in the TOML, e.g. `vessel.wall.rupture_force_n`.
    pub key: &'static str,
    /// Starting value.
    pub start: f64,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// The acceptance tolerances of a set of columns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Peak force, relative.
    pub peak_rel: f64,
    /// Drop, in percentage points.
    pub drop_pts: f64,
    /// Vessel deformation, relative.
    pub deformation_rel: f64,
}

impl Tolerances {
    /// Those of the issue: simulation columns (10%, 5 points, 15%) or in vitro (10%, 8 points).
    pub fn of(columns: Columns) -> Self {
        match columns {
            Columns::Simulation => Self {
                peak_rel: 0.10,
                drop_pts: 5.0,
                deformation_rel: 0.15,
            },
            Columns::InVitro => Self {
                peak_rel: 0.10,
                drop_pts: 8.0,
                deformation_rel: f64::INFINITY,
            },
        }
    }
}

/// The parameters vena fits for each calibrated profile.
pub fn fit_params(columns: Columns) -> Vec<FitParam> {
    let p = |key, start, lo, hi| FitParam { key, start, lo, hi };
    let mut params = vec![
        p("friction.kinetic_coefficient", 0.3, 0.01, 0.6),
        p("friction.stribeck_speed_mm_s", 10.0, 0.5, 100.0),
        p("layers.skin.winkler_kpa_per_mm", 100.0, 0.0, 5000.0),
        p("layers.skin.puncture_grip_n", 0.2, 0.0, 3.0),
        p("layers.fat.winkler_kpa_per_mm", 100.0, 0.0, 5000.0),
        p("vessel.wall.rupture_force_n", 0.2, 0.01, 3.0),
        p("vessel.wall.shear_weight", 0.5, 0.0, 1.0),
        p("vessel.wall.modulus_factor", 0.5, 0.01, 1.0),
        p("vessel.wall.puncture_grip_n", 0.05, 0.0, 3.0),
        p("vessel.wall.rupture_rate_exponent", 0.1, 0.0, 1.0),
    ];
    if columns == Columns::Simulation {
        params.push(p("vessel.roll_deflection_gain", 0.2, 0.0, 3.0));
        params.push(p("vessel.roll_extra_grip_n", 0.1, 0.0, 3.0));
    }
    params
}

/// Why a fit parameter cannot be set on a profile.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParamError {
    /// The key names no field vena can fit.
    #[error(
        "unknown fit parameter '{key}' (allowed: friction.kinetic_coefficient, \
         friction.stribeck_speed_mm_s, vessel.roll_deflection_gain, vessel.roll_extra_grip_n, \
         vessel.wall.FIELD or layers.NAME.FIELD with FIELD one of {TISSUE_FIELDS}, \
         variability.NAME.PARAM)"
    )]
    Unknown {
        /// The key.
        key: String,
    },
    /// The key names a layer the profile does not have.
    #[error(
        "fit parameter '{key}': the profile has no layer named '{layer}' (its layers: {layers})"
    )]
    NoLayer {
        /// The key.
        key: String,
        /// The layer it names.
        layer: String,
        /// The profile's layers, comma-separated.
        layers: String,
    },
    /// The key names a distribution the profile's variability does not give.
    #[error("fit parameter '{key}': the profile's variability has no {name}")]
    NoDistribution {
        /// The key.
        key: String,
        /// The distribution it names.
        name: String,
    },
    /// The distribution is of a kind without that parameter.
    #[error("fit parameter '{key}': the {kind} distribution of {name} has no parameter '{param}'")]
    NotInDistribution {
        /// The key.
        key: String,
        /// The distribution.
        name: String,
        /// Its kind (`normal`, `log_normal` ...).
        kind: &'static str,
        /// The parameter the key names.
        param: String,
    },
}

impl ParamError {
    /// Whether the user's input (a profile, a key) is at fault: always, a key that does not fit
    /// the profile is.
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// The tissue fields a fit may set, as in the TOML.
const TISSUE_FIELDS: &str = "winkler_kpa_per_mm, puncture_grip_n, rupture_force_n, shear_weight, \
     modulus_factor, rupture_rate_exponent";

/// A parameter of one of the variability's distributions.
fn dist_slot<'a>(
    profile: &'a mut Profile,
    key: &str,
    name: &str,
    param: &str,
) -> Result<&'a mut f64, ParamError> {
    use vena_sim::variability::Dist;
    let v = &mut profile.variability;
    let slot = match name {
        "thickness_factor" => &mut v.thickness_factor,
        "vessel_depth_mm" => &mut v.vessel_depth_mm,
        "vessel_gap_mm" => &mut v.vessel_gap_mm,
        "vessel_outer_diameter_mm" => &mut v.vessel_outer_diameter_mm,
        "vessel_inner_ratio" => &mut v.vessel_inner_ratio,
        "modulus_factor" => &mut v.modulus_factor,
        "rupture_factor" => &mut v.rupture_factor,
        "friction_factor" => &mut v.friction_factor,
        "tether_n_per_mm" => &mut v.tether_n_per_mm,
        "targeting_error_mm" => &mut v.targeting_error_mm,
        "depth_estimate_error_mm" => &mut v.depth_estimate_error_mm,
        _ => return Err(ParamError::Unknown { key: key.into() }),
    };
    let Some(dist) = slot.as_mut() else {
        return Err(ParamError::NoDistribution {
            key: key.into(),
            name: name.into(),
        });
    };
    let target = match (dist, param) {
        (Dist::Fixed { value }, "value") => value,
        (Dist::Normal { mean, .. }, "mean") => mean,
        (Dist::Normal { sd, .. }, "sd") => sd,
        (Dist::Normal { min, .. } | Dist::Uniform { min, .. }, "min") => min,
        (Dist::Normal { max, .. } | Dist::Uniform { max, .. }, "max") => max,
        (Dist::LogNormal { median, .. }, "median") => median,
        (Dist::LogNormal { sigma, .. }, "sigma") => sigma,
        (dist, _) => {
            return Err(ParamError::NotInDistribution {
                key: key.into(),
                name: name.into(),
                kind: match dist {
                    Dist::Fixed { .. } => "fixed",
                    Dist::Normal { .. } => "normal",
                    Dist::Uniform { .. } => "uniform",
                    Dist::LogNormal { .. } => "log_normal",
                },
                param: param.into(),
            });
        }
    };
    Ok(target)
}

/// A fitted field of a tissue (a layer's or the vessel wall's).
fn tissue_slot<'a>(
    tissue: &'a mut TissueSpec,
    key: &str,
    field: &str,
) -> Result<&'a mut f64, ParamError> {
    let target = match field {
        "winkler_kpa_per_mm" => &mut tissue.winkler_kpa_per_mm,
        "puncture_grip_n" => &mut tissue.puncture_grip_n,
        "rupture_force_n" => &mut tissue.rupture_force_n,
        "shear_weight" => &mut tissue.shear_weight,
        "modulus_factor" => &mut tissue.modulus_factor,
        "rupture_rate_exponent" => &mut tissue.rupture_rate_exponent,
        _ => return Err(ParamError::Unknown { key: key.into() }),
    };
    Ok(target)
}

/// The fitted field of `profile` named by its TOML key (`vessel.wall.rupture_force_n`,
/// `layers.fat.winkler_kpa_per_mm`, `variability.rupture_factor.sigma` ...).
fn param_slot<'a>(profile: &'a mut Profile, key: &str) -> Result<&'a mut f64, ParamError> {
    let parts: Vec<&str> = key.split('.').collect();
    Ok(match parts.as_slice() {
        ["friction", "kinetic_coefficient"] => &mut profile.friction.kinetic_coefficient,
        ["friction", "stribeck_speed_mm_s"] => &mut profile.friction.stribeck_speed_mm_s,
        ["vessel", "roll_deflection_gain"] => &mut profile.vessel.roll_deflection_gain,
        ["vessel", "roll_extra_grip_n"] => &mut profile.vessel.roll_extra_grip_n,
        ["vessel", "wall", field] => tissue_slot(&mut profile.vessel.wall, key, field)?,
        ["layers", name, field] => {
            let layers = || {
                let names: Vec<&str> = profile.layers.iter().map(|l| l.name.as_str()).collect();
                names.join(", ")
            };
            let Some(i) = profile.layers.iter().position(|l| l.name == *name) else {
                return Err(ParamError::NoLayer {
                    key: key.into(),
                    layer: (*name).into(),
                    layers: layers(),
                });
            };
            tissue_slot(&mut profile.layers[i].tissue, key, field)?
        }
        ["variability", name, param] => dist_slot(profile, key, name, param)?,
        _ => return Err(ParamError::Unknown { key: key.into() }),
    })
}

/// Sets a fitted field of `profile`, named by its TOML key (`vessel.wall.rupture_force_n`,
/// `layers.fat.winkler_kpa_per_mm`, `variability.rupture_factor.sigma` ...).
pub fn set_param(profile: &mut Profile, key: &str, value: f64) -> Result<(), ParamError> {
    *param_slot(profile, key)? = value;
    Ok(())
}

/// The value of a fitted field of `profile`, named as in [`set_param`].
pub fn get_param(profile: &Profile, key: &str) -> Result<f64, ParamError> {
    let mut work = profile.clone();
    param_slot(&mut work, key).map(|v| *v)
}

/// Sets every parameter of `params` at its unit position in `x` (see [`from_unit`]).
pub fn set_params(profile: &mut Profile, params: &[FitParam], x: &[f64]) -> Result<(), ParamError> {
    for (p, &xi) in params.iter().zip(x) {
        set_param(profile, p.key, from_unit(p, xi))?;
    }
    Ok(())
}

/// Checks that every parameter of `params` names a field of `profile` (before a fit runs).
pub fn check_params(profile: &Profile, params: &[FitParam]) -> Result<(), ParamError> {
    let mut work = profile.clone();
    for p in params {
        set_param(&mut work, p.key, p.start)?;
    }
    Ok(())
}

/// Scaled errors of one reproduced row: (peak, drop, deformation), each in tolerances (an
/// absent deformation counts 0).
pub fn row_errors(
    paper: &PaperRow,
    peak: f64,
    drop: f64,
    deformation: f64,
    tol: Tolerances,
) -> [f64; 3] {
    [
        (peak - paper.peak_force_n) / paper.peak_force_n / tol.peak_rel,
        (drop - paper.drop_pct) / tol.drop_pts,
        paper
            .vessel_deformation_mm
            .map_or(0.0, |d| (deformation - d) / d / tol.deformation_rel),
    ]
}

/// The fit's objective for `profile` against `rows` of `columns`.
pub fn objective(profile: &Profile, columns: Columns, rows: &[PaperRow], tol: Tolerances) -> f64 {
    let mut cost = 0.0;
    let mut by_factor: Vec<(Factor, f64, f64)> = Vec::with_capacity(rows.len());
    for row in rows {
        let Ok(v) = run_row_as(profile, columns, row.factor, row.value) else {
            return 1e6;
        };
        for e in row_errors(
            row,
            v.peak_force_n,
            v.drop_pct,
            v.vessel_deformation_mm,
            tol,
        ) {
            cost += e * e + 20.0 * (e.abs() - 0.8).max(0.0).powi(2);
        }
        by_factor.push((row.factor, row.value, v.peak_force_n));
    }
    if tol.deformation_rel.is_finite() {
        // Table 2's trends: the peak falls with pitch and with speed.
        for f in [Factor::Pitch, Factor::Speed] {
            let mut pts: Vec<(f64, f64)> = by_factor
                .iter()
                .filter(|r| r.0 == f)
                .map(|r| (r.1, r.2))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            for w in pts.windows(2) {
                cost += 1e3 * (w[1].1 - w[0].1 + 0.002).max(0.0).powi(2) * 1e3;
            }
        }
    }
    cost
}

/// The outcome of a fit.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The profile with the fitted values.
    pub profile: Profile,
    /// (key, value) of every fitted parameter.
    pub values: Vec<(&'static str, f64)>,
    /// Final objective.
    pub cost: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
}

/// The position in [0, 1] of `v` within the parameter's bounds.
pub fn to_unit(p: &FitParam, v: f64) -> f64 {
    ((v - p.lo) / (p.hi - p.lo)).clamp(1e-6, 1.0 - 1e-6)
}

/// `x` reflected into [0, 1], so that the simplex may wander freely.
fn reflect_unit(x: f64) -> f64 {
    let x = x.rem_euclid(2.0);
    if x > 1.0 { 2.0 - x } else { x }
}

/// The value at unit position `x` (reflected into [0, 1]) within the parameter's bounds.
pub fn from_unit(p: &FitParam, x: f64) -> f64 {
    p.lo + (p.hi - p.lo) * reflect_unit(x)
}

/// Starts of the simplex: the parameters' own starts, then these many more drawn from a fixed
/// seed. The in vitro rows are measured on the 20 Hz sampled force, whose objective is rugged
/// (a rupture moves across a sampling instant), so one simplex stalls in a poor minimum there.
fn extra_starts(columns: Columns) -> usize {
    match columns {
        Columns::Simulation => 0,
        Columns::InVitro => 11,
    }
}

/// The step sizes of the restarts of each start's descent.
const RESTART_STEPS: [f64; 4] = [0.25, 0.1, 0.05, 0.02];

/// How many stages a fit to `columns` with the default optimiser runs: the length of its
/// progress bar ([`fit_with_progress`]).
pub fn fit_stages(columns: Columns) -> u64 {
    Optimiser::default().stages(columns)
}

/// The minimiser of a fit. Both are deterministic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Optimiser {
    /// Nelder-Mead simplexes from the parameters' starts (and, in vitro, 11 more starts from a
    /// fixed seed), each restarted with smaller steps.
    #[default]
    NelderMead,
    /// CMA-ES from the parameters' starts, restarted with a doubled population ([`crate::cmaes`]).
    Cmaes,
}

impl Optimiser {
    /// Its name on the command line.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::NelderMead => "nelder-mead",
            Self::Cmaes => "cma-es",
        }
    }

    /// How many stages (a descent at one step size; a CMA-ES run) a fit to `columns` runs.
    pub fn stages(&self, columns: Columns) -> u64 {
        match self {
            Self::NelderMead => ((1 + extra_starts(columns)) * RESTART_STEPS.len()) as u64,
            Self::Cmaes => (1 + cmaes_config(columns).restarts) as u64,
        }
    }
}

/// The CMA-ES settings of a fit (the same for both columns; measured in the README).
fn cmaes_config(_columns: Columns) -> crate::cmaes::CmaesConfig {
    crate::cmaes::CmaesConfig {
        sigma0: 0.25,
        max_evaluations: 30_000,
        restarts: 6,
        seed: 7,
        tol_x: 1e-5,
    }
}

/// Nelder-Mead from `x`, restarted with smaller steps; the best point and its cost, and the
/// evaluations used. `on_stage` is called after each restart.
fn descend(
    profile: &Profile,
    columns: Columns,
    params: &[FitParam],
    rows: &[PaperRow],
    tol: Tolerances,
    mut x: Vec<f64>,
    on_stage: &(dyn Fn() + Sync),
) -> Result<(Vec<f64>, f64, usize), ParamError> {
    let mut work = profile.clone();
    let mut evaluations = 0usize;
    let mut failed: Option<ParamError> = None;
    let mut eval = |x: &[f64]| -> f64 {
        evaluations += 1;
        if let Err(e) = set_params(&mut work, params, x) {
            failed.get_or_insert(e);
            return f64::INFINITY;
        }
        objective(&work, columns, rows, tol)
    };
    let mut cost = f64::INFINITY;
    for (restart, step) in RESTART_STEPS.into_iter().enumerate() {
        let (nx, c) = nelder_mead(&mut eval, &x, step, 1500 + 500 * restart);
        if c <= cost {
            x = nx;
            cost = c;
        }
        on_stage();
    }
    match failed {
        Some(e) => Err(e),
        None => Ok((x, cost, evaluations)),
    }
}

/// Fits `profile`'s free parameters to the `columns` of Table 2 (deterministic: the extra
/// starts come from a fixed seed, and ties go to the earlier start). Fails, before fitting,
/// when a parameter of [`fit_params`] names a field the profile does not have (a profile
/// without a `fat` layer, say).
pub fn fit(profile: &Profile, columns: Columns) -> Result<Fit, ParamError> {
    fit_with_progress(profile, columns, &|| {})
}

/// [`fit`], calling `on_stage` after each of its [`fit_stages`] stages (from the threads of the
/// parallel starts), for a progress bar.
pub fn fit_with_progress(
    profile: &Profile,
    columns: Columns,
    on_stage: &(dyn Fn() + Sync),
) -> Result<Fit, ParamError> {
    fit_rows_with_progress(profile, columns, &paper_rows(columns), on_stage)
}

/// [`fit_with_progress`] to only `rows` of `columns` (a leave-out fit, [`crate::holdout`]).
pub fn fit_rows_with_progress(
    profile: &Profile,
    columns: Columns,
    rows: &[PaperRow],
    on_stage: &(dyn Fn() + Sync),
) -> Result<Fit, ParamError> {
    fit_rows_with(profile, columns, rows, Optimiser::default(), on_stage)
}

/// [`fit_rows_with_progress`] with a chosen optimiser.
pub fn fit_rows_with(
    profile: &Profile,
    columns: Columns,
    rows: &[PaperRow],
    optimiser: Optimiser,
    on_stage: &(dyn Fn() + Sync),
) -> Result<Fit, ParamError> {
    let params = fit_params(columns);
    check_params(profile, &params)?;
    let tol = Tolerances::of(columns);
    let (x, evaluations) = match optimiser {
        Optimiser::NelderMead => multi_start(profile, columns, &params, rows, tol, on_stage)?,
        Optimiser::Cmaes => {
            let start: Vec<f64> = params.iter().map(|p| to_unit(p, p.start)).collect();
            let cost = |x: &[f64]| -> f64 {
                let mut work = profile.clone();
                match set_params(&mut work, &params, x) {
                    Ok(()) => objective(&work, columns, rows, tol),
                    Err(_) => f64::INFINITY,
                }
            };
            let m = crate::cmaes::minimise(&cost, &start, &cmaes_config(columns), on_stage);
            (m.x, m.evaluations)
        }
    };
    finish(profile, columns, &params, rows, tol, &x, evaluations)
}

/// Nelder-Mead from the parameters' starts and the extra ones: the best point, and the
/// evaluations used.
fn multi_start(
    profile: &Profile,
    columns: Columns,
    params: &[FitParam],
    rows: &[PaperRow],
    tol: Tolerances,
    on_stage: &(dyn Fn() + Sync),
) -> Result<(Vec<f64>, usize), ParamError> {
    use rand::{RngExt, SeedableRng};
    use rayon::prelude::*;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let own: Vec<f64> = params.iter().map(|p| to_unit(p, p.start)).collect();
    let mut starts = vec![own.clone()];
    for _ in 0..extra_starts(columns) {
        starts.push(params.iter().map(|_| rng.random::<f64>()).collect());
    }
    let results: Vec<(Vec<f64>, f64, usize)> = starts
        .into_par_iter()
        .map(|x| descend(profile, columns, params, rows, tol, x, on_stage))
        .collect::<Result<_, _>>()?;
    let evaluations = results.iter().map(|r| r.2).sum();
    let (x, _, _) = results
        .into_iter()
        .reduce(|best, r| if r.1 < best.1 { r } else { best })
        .unwrap_or((own, f64::INFINITY, 0));
    Ok((x, evaluations))
}

/// The fit at unit point `x`: values rounded to 4 digits (a bound within 0.01% is the bound),
/// and the objective at them.
fn finish(
    profile: &Profile,
    columns: Columns,
    params: &[FitParam],
    rows: &[PaperRow],
    tol: Tolerances,
    x: &[f64],
    evaluations: usize,
) -> Result<Fit, ParamError> {
    let mut fitted = profile.clone();
    let mut values = Vec::with_capacity(params.len());
    for (p, &xi) in params.iter().zip(x) {
        // A value within 0.01% of the range from a bound is the bound.
        let u = reflect_unit(xi);
        let v = if u < 1e-4 {
            p.lo
        } else if u > 1.0 - 1e-4 {
            p.hi
        } else {
            round_sig(from_unit(p, xi), 4)
        };
        set_param(&mut fitted, p.key, v)?;
        values.push((p.key, v));
    }
    let cost = objective(&fitted, columns, rows, tol);
    Ok(Fit {
        profile: fitted,
        values,
        cost,
        evaluations,
    })
}

/// Rounds to `digits` significant digits (the fitted values are written into profiles).
pub fn round_sig(v: f64, digits: i32) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    (v * scale).round() / scale
}
