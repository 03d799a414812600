//! The paper's in vivo campaign (sections 3.3, 4.2) and the calibration of the `rabbit-ear`
//! profile to it.
//!
//! The campaign: rabbit ear veins, roll 0, pitch 10 deg, 10 mm/s, the force at 20 Hz, the paper's
//! rule, the robot stopping 0.162 s after the detection; 22 of 25 punctures succeeded (88%), the
//! failures being veins that rolled away; peak force 0.2326 +- 0.0452 N, mean drop 64%, detection
//! 0.196 s after the peak on average. The reference numbers are the paper's, copied into
//! `reference/paper-results.json`.
//!
//! The fit adjusts four values of the profile, from fixed starting values and a fixed cohort
//! (1000 subjects, seed 1), with the Nelder-Mead simplex of `vena_fit::calibrate`: the wall's
//! rupture load (the mean peak), the spread of the rupture loads (the peak's sd), the needle's
//! kinetic friction (the drop) and the median tether stiffness of the vein (how often it rolls
//! away, so the success rate).

use serde::Serialize;
use vena_detect::DetectorKind;
use vena_fit::calibrate::{
    FitParam, check_params, from_unit, round_sig, set_param, set_params, to_unit,
};
use vena_fit::nelder_mead;
use vena_sim::{InsertionOverrides, Profile};

use crate::cohort::{CohortConfig, CohortError, CohortReport, run_cohort};
use vena_control::TrialSettings;
use vena_rig::ClosedLoopConfig;

/// The paper's in vivo figures (section 4.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct InVivoTargets {
    /// Success rate (22 of 25).
    pub success_rate: f64,
    /// Mean peak force, in N.
    pub peak_mean_n: f64,
    /// Standard deviation of the peak force, in N.
    pub peak_sd_n: f64,
    /// Mean drop, in percent.
    pub drop_pct: f64,
    /// Mean detection time after the peak, in s.
    pub detection_after_peak_s: f64,
}

/// The paper's numbers.
pub const PAPER: InVivoTargets = InVivoTargets {
    success_rate: 0.88,
    peak_mean_n: 0.2326,
    peak_sd_n: 0.0452,
    drop_pct: 64.0,
    detection_after_peak_s: 0.196,
};

/// The paper's protocol on the simulated rig: its rule at 20 Hz, stop on detection, 0.162 s to
/// rest, no retry.
pub fn paper_protocol(trials: usize, seed: u64) -> (InsertionOverrides, CohortConfig) {
    let overrides = InsertionOverrides {
        pitch_deg: Some(10.0),
        roll_deg: Some(0.0),
        speed_mm_s: Some(10.0),
        rate_hz: Some(20.0),
        ..InsertionOverrides::default()
    };
    let config = CohortConfig {
        trials,
        seed,
        retries: 0,
        trial: ClosedLoopConfig {
            settings: TrialSettings {
                detector: DetectorKind::Paper,
                entry_advance: (0.0, 0.0),
                ..TrialSettings::default()
            },
            response: Some(0.162),
            ..ClosedLoopConfig::default()
        },
    };
    (overrides, config)
}

/// The fitted parameters and their starting values and bounds.
pub fn fit_params() -> Vec<FitParam> {
    let p = |key, start, lo, hi| FitParam { key, start, lo, hi };
    vec![
        p("vessel.wall.rupture_force_n", 0.12, 0.03, 0.5),
        p("variability.rupture_factor.sigma", 0.2, 0.0, 0.8),
        p("friction.kinetic_coefficient", 0.4, 0.05, 0.6),
        p("variability.tether_n_per_mm.median", 0.5, 0.01, 5.0),
    ]
}

/// Scaled misfit of a cohort to the targets.
fn misfit(r: &CohortReport) -> f64 {
    let (Some(mean), Some(sd), Some(drop)) =
        (r.peak_force_n.mean, r.peak_force_n.sd, r.drop_pct.mean)
    else {
        return 1e6;
    };
    let e = [
        (r.success_rate - PAPER.success_rate) / 0.015,
        (mean / PAPER.peak_mean_n - 1.0) / 0.05,
        (sd / PAPER.peak_sd_n - 1.0) / 0.15,
        (drop - PAPER.drop_pct) / 3.0,
    ];
    e.iter().map(|x| x * x).sum()
}

/// The result of a fit.
#[derive(Clone, Debug)]
pub struct InVivoFit {
    /// The profile with the fitted values.
    pub profile: Profile,
    /// (key, value) of each fitted parameter.
    pub values: Vec<(&'static str, f64)>,
    /// The cohort of the fitted profile.
    pub report: CohortReport,
    /// Objective evaluations.
    pub evaluations: usize,
}

/// Fits `profile` (the rabbit-ear set-up) to the paper's in vivo figures.
pub fn fit(profile: &Profile) -> Result<InVivoFit, CohortError> {
    fit_with_progress(profile, &|| {})
}

/// [`fit`], calling `on_cohort` after each cohort of 1000 it runs, for a progress display.
pub fn fit_with_progress(
    profile: &Profile,
    on_cohort: &dyn Fn(),
) -> Result<InVivoFit, CohortError> {
    let params = fit_params();
    check_params(profile, &params)?;
    let (overrides, config) = paper_protocol(1000, 1);
    let mut work = profile.clone();
    let mut evaluations = 0;
    let mut failed = None;
    let mut eval = |x: &[f64]| -> f64 {
        evaluations += 1;
        if let Err(e) = set_params(&mut work, &params, x) {
            failed.get_or_insert(e);
            return f64::INFINITY;
        }
        let cost = run_cohort(&work, &overrides, &config, &|| {}).map_or(1e6, |(r, _)| misfit(&r));
        on_cohort();
        cost
    };
    let mut x: Vec<f64> = params.iter().map(|p| to_unit(p, p.start)).collect();
    let mut best = f64::INFINITY;
    for step in [0.2, 0.05] {
        let (nx, c) = nelder_mead(&mut eval, &x, step, 150);
        if c <= best {
            best = c;
            x = nx;
        }
    }
    if let Some(e) = failed {
        return Err(e.into());
    }
    let mut fitted = profile.clone();
    let mut values: Vec<(&'static str, f64)> = Vec::with_capacity(params.len());
    for (p, &xi) in params.iter().zip(&x) {
        let v = round_sig(from_unit(p, xi), 4);
        set_param(&mut fitted, p.key, v)?;
        values.push((p.key, v));
    }
    let (report, _) = run_cohort(&fitted, &overrides, &config, &|| {})?;
    Ok(InVivoFit {
        profile: fitted,
        values,
        report,
        evaluations,
    })
}
