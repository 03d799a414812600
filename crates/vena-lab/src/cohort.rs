//! Cohorts of closed-loop trials on the simulated rig: subjects sampled from a profile's
//! variability, each tried once or, with retries, re-aimed and tried again after a miss or a
//! false stop (the needle is withdrawn in between).

use std::sync::Arc;

use rand::RngExt;
use rayon::prelude::*;
use serde::Serialize;
use vena_control::{Outcome, SuccessBy};
use vena_model::ModelError;
use vena_rig::{
    ClosedLoopConfig, SimTrial, TrialResult, plan_for, run_trial, target_for, wall_plan,
};
use vena_sim::{InsertionOverrides, Profile};

use crate::evaluation::{DelayStats, MAX_TRIALS, trial_rng};

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct CohortConfig {
    /// Number of subjects (default: 1000).
    pub trials: usize,
    /// Seed (default: 1).
    pub seed: u64,
    /// Attempts after a failed first one (a miss or a false stop) (default: 0, the paper's
    /// protocol).
    pub retries: usize,
    /// The closed-loop settings.
    pub trial: ClosedLoopConfig,
}

impl Default for CohortConfig {
    fn default() -> Self {
        Self {
            trials: 1000,
            seed: 1,
            retries: 0,
            trial: ClosedLoopConfig::default(),
        }
    }
}

/// Why a cohort could not run.
#[derive(Debug, thiserror::Error)]
pub enum CohortError {
    /// Trials out of range.
    #[error("trials = {0} is out of range: must be 1..={MAX_TRIALS}")]
    Trials(usize),
    /// Retries out of range.
    #[error("retries = {0} is out of range: must be 0..=5")]
    Retries(usize),
    /// The profile with the overrides is invalid.
    #[error(transparent)]
    Setup(#[from] ModelError),
    /// The detector rejected its configuration.
    #[error(transparent)]
    Detector(#[from] vena_detect::ConfigError),
    /// A fitted parameter names a field the profile does not have.
    #[error(transparent)]
    FitParam(#[from] vena_fit::calibrate::ParamError),
    /// The robot cannot make the nominal insertion.
    #[error("the robot cannot make this insertion: {0}")]
    Plan(#[from] vena_control::PlanError),
}

/// One subject's attempts.
#[derive(Clone, Debug, PartialEq)]
pub struct SubjectRecord {
    /// Index in the cohort.
    pub index: usize,
    /// Each attempt, in order.
    pub attempts: Vec<TrialResult>,
}

impl SubjectRecord {
    /// The first attempt's outcome; none when the robot could not plan the subject (no
    /// attempt was made: it is counted apart, [`CohortReport::unplanned`], not as a fault).
    pub fn first(&self) -> Option<Outcome> {
        self.attempts.first().map(|a| a.outcome)
    }

    /// The last attempt's outcome; none when no attempt was made.
    pub fn last(&self) -> Option<Outcome> {
        self.attempts.last().map(|a| a.outcome)
    }
}

/// Mean and standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanSd {
    /// Number of values.
    pub count: usize,
    /// Mean.
    pub mean: Option<f64>,
    /// Sample standard deviation.
    pub sd: Option<f64>,
}

impl MeanSd {
    /// Of `values`.
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = (n > 1).then(|| {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        });
        Self {
            count: n,
            mean: Some(mean),
            sd,
        }
    }
}

/// The figures of a cohort.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CohortReport {
    /// Number of subjects.
    pub trials: usize,
    /// Subjects whose last attempt succeeded, over all subjects.
    pub success_rate: f64,
    /// Subjects whose first attempt succeeded, over all subjects.
    pub first_attempt_success_rate: f64,
    /// Last-attempt outcomes: `{"success": n, ...}` (subjects with an attempt).
    pub outcomes: std::collections::BTreeMap<&'static str, usize>,
    /// Subjects the robot could not plan (outside its workspace or ranges): no attempt, in
    /// neither outcome count.
    pub unplanned: usize,
    /// Last-attempt successes by what they came from: `{"detection": n, "planned_advance": n}`
    /// ([`vena_control::SuccessBy`]); the two add up to `outcomes["success"]`.
    pub success_by: std::collections::BTreeMap<&'static str, usize>,
    /// Of the planned advance's successes, those after a detection before the wall's rupture
    /// (an earlier layer's; the others had no detection): what `vena evaluate` counts as false
    /// stops of the detector alone.
    pub success_after_early_detection: usize,
    /// First-attempt outcomes.
    pub first_attempt_outcomes: std::collections::BTreeMap<&'static str, usize>,
    /// Detection time minus the wall's true rupture, in s (first attempts with a detection).
    pub detection_delay_s: DelayStats,
    /// Detection time minus the sensed peak, in s (first-attempt successes; the paper's
    /// "peak detection time", 0.196 s).
    pub detection_after_peak_s: DelayStats,
    /// Detection to rest, in s (first attempts with a detection).
    pub response_s: DelayStats,
    /// Past the intended rest position, in mm (first attempts with a detection).
    pub overshoot_mm: DelayStats,
    /// Past the wall's true rupture, in mm (first attempts that entered).
    pub past_rupture_mm: DelayStats,
    /// Sensed peak force, in N (first-attempt successes).
    pub peak_force_n: MeanSd,
    /// Drop from the peak, in percent (first-attempt successes).
    pub drop_pct: MeanSd,
    /// Redirections made in first attempts (the feed-forward's, [`ClosedLoopConfig::predictive`]:
    /// under the same skin puncture), in all.
    pub first_attempt_redirections: usize,
    /// First attempts with at least one redirection.
    pub first_attempts_redirected: usize,
    /// First-attempt successes after at least one redirection.
    pub first_attempt_successes_redirected: usize,
}

/// One attempt of a cohort, planned, as [`run_cohort_with`] hands it to its runner.
#[derive(Clone, Debug)]
pub struct Attempt {
    /// The subject's index in the cohort.
    pub subject: usize,
    /// The attempt, from 1.
    pub attempt: usize,
    /// The subject, planned.
    pub trial: SimTrial,
    /// What the plan aimed at ([`vena_rig::target_for`]).
    pub target: vena_control::Target,
}

/// How an attempt is run: [`vena_rig::run_trial`] by default; a front-end's trial session
/// (which records it) in `vena cohort`. An error ends the subject's attempts.
pub type RunAttempt<'a> =
    &'a (dyn Fn(&Attempt) -> Result<TrialResult, vena_control::RunError> + Sync);

/// Runs the cohort; `on_subject` is called after each subject (for a progress bar).
pub fn run_cohort(
    profile: &Profile,
    overrides: &InsertionOverrides,
    config: &CohortConfig,
    on_subject: &(dyn Fn() + Sync),
) -> Result<(CohortReport, Vec<SubjectRecord>), CohortError> {
    run_cohort_with(profile, overrides, config, on_subject, &|a| {
        run_trial(&a.trial, &config.trial)
    })
}

/// [`run_cohort`], each attempt run by `run_attempt`.
pub fn run_cohort_with(
    profile: &Profile,
    overrides: &InsertionOverrides,
    config: &CohortConfig,
    on_subject: &(dyn Fn() + Sync),
    run_attempt: RunAttempt<'_>,
) -> Result<(CohortReport, Vec<SubjectRecord>), CohortError> {
    if !(1..=MAX_TRIALS).contains(&config.trials) {
        return Err(CohortError::Trials(config.trials));
    }
    if config.retries > 5 {
        return Err(CohortError::Retries(config.retries));
    }
    let setup = profile.setup(overrides)?;
    let nominal_radius = setup.scenario.vessel.outer_radius;
    let limits = config.trial.rig.limits();
    plan_for(
        &limits,
        &setup.scenario,
        setup.scenario.vessel.centre_depth,
        nominal_radius,
        setup.approach,
    )?;
    config
        .trial
        .settings
        .detector
        .build(&vena_detect::DetectorConfig::default())?;
    let records: Vec<SubjectRecord> = (0..config.trials)
        .into_par_iter()
        .map(|index| {
            let mut rng = trial_rng(config.seed, index);
            let subject = profile.variability.sample(&setup.scenario, &mut rng);
            let mut scenario = subject.scenario;
            let mut attempts = Vec::with_capacity(1 + config.retries);
            for attempt in 0..=config.retries {
                if attempt > 0 {
                    profile.variability.reaim(&mut scenario, &mut rng);
                }
                let Ok(plan) = plan_for(
                    &limits,
                    &scenario,
                    subject.planned_depth,
                    nominal_radius,
                    setup.approach,
                ) else {
                    break; // an unreachable subject: no attempt
                };
                let trial = SimTrial {
                    scenario: Arc::new(scenario.clone()),
                    sensor: setup.sensor,
                    speed: setup.speed,
                    approach: setup.approach,
                    plan,
                    seed: rng.random(),
                    wall: config
                        .trial
                        .predictive
                        .then(|| wall_plan(&setup, subject.planned_depth))
                        .flatten(),
                };
                let attempt = Attempt {
                    subject: index,
                    attempt: attempt + 1,
                    trial,
                    target: target_for(&limits, &scenario, subject.planned_depth, nominal_radius),
                };
                let Ok(result) = run_attempt(&attempt) else {
                    break;
                };
                let retry = matches!(result.outcome, Outcome::Miss | Outcome::FalseStop);
                attempts.push(result);
                if !retry {
                    break;
                }
            }
            on_subject();
            SubjectRecord { index, attempts }
        })
        .collect();
    Ok((report(&records), records))
}

fn report(records: &[SubjectRecord]) -> CohortReport {
    let n = records.len().max(1) as f64;
    let count = |f: &dyn Fn(&SubjectRecord) -> Option<Outcome>| {
        let mut m: std::collections::BTreeMap<&'static str, usize> =
            Outcome::ALL.iter().map(|o| (o.as_str(), 0)).collect();
        for o in records.iter().filter_map(f) {
            *m.entry(o.as_str()).or_default() += 1;
        }
        m
    };
    let outcomes = count(&|r| r.last());
    let first_attempt_outcomes = count(&|r| r.first());
    let lasts: Vec<&TrialResult> = records.iter().filter_map(|r| r.attempts.last()).collect();
    let mut success_by: std::collections::BTreeMap<&'static str, usize> =
        [SuccessBy::Detection, SuccessBy::PlannedAdvance]
            .iter()
            .map(|b| (b.as_str(), 0))
            .collect();
    for b in lasts.iter().filter_map(|t| t.success_by()) {
        *success_by.entry(b.as_str()).or_default() += 1;
    }
    let success_after_early_detection = lasts
        .iter()
        .filter(|t| {
            t.success_by() == Some(SuccessBy::PlannedAdvance) && SuccessBy::early(t.detection_delay)
        })
        .count();
    let firsts: Vec<&TrialResult> = records.iter().filter_map(|r| r.attempts.first()).collect();
    let collect = |f: &dyn Fn(&TrialResult) -> Option<f64>| -> Vec<f64> {
        firsts.iter().filter_map(|t| f(t)).collect()
    };
    let successes = |f: &dyn Fn(&TrialResult) -> Option<f64>| -> Vec<f64> {
        firsts
            .iter()
            .filter(|t| t.outcome == Outcome::Success)
            .filter_map(|t| f(t))
            .collect()
    };
    CohortReport {
        trials: records.len(),
        success_rate: outcomes["success"] as f64 / n,
        first_attempt_success_rate: first_attempt_outcomes["success"] as f64 / n,
        outcomes,
        success_by,
        success_after_early_detection,
        unplanned: records.iter().filter(|r| r.attempts.is_empty()).count(),
        first_attempt_outcomes,
        detection_delay_s: DelayStats::of(&collect(&|t| t.detection_delay)),
        detection_after_peak_s: DelayStats::of(&successes(&|t| {
            t.log.detection.map(|e| e.t_s - e.peak_t_s)
        })),
        response_s: DelayStats::of(&collect(&|t| t.detection_t.and(t.response))),
        overshoot_mm: DelayStats::of(&collect(&|t| t.overshoot.map(|o| o * 1e3))),
        past_rupture_mm: DelayStats::of(&collect(&|t| t.past_rupture.map(|o| o * 1e3))),
        peak_force_n: MeanSd::of(&successes(&|t| t.peak.map(|p| p.force))),
        drop_pct: MeanSd::of(&successes(&|t| t.drop_pct)),
        first_attempt_redirections: firsts.iter().map(|t| t.log.redirections.len()).sum(),
        first_attempts_redirected: firsts
            .iter()
            .filter(|t| !t.log.redirections.is_empty())
            .count(),
        first_attempt_successes_redirected: firsts
            .iter()
            .filter(|t| t.outcome == Outcome::Success && !t.log.redirections.is_empty())
            .count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A subject the robot could not plan made no attempt: it is `unplanned`, not a fault.
    #[test]
    fn an_unplanned_subject_is_counted_apart_not_as_a_fault() {
        let unplanned = SubjectRecord {
            index: 0,
            attempts: Vec::new(),
        };
        assert_eq!(unplanned.first(), None);
        assert_eq!(unplanned.last(), None);
        let r = report(&[unplanned]);
        assert_eq!(r.trials, 1);
        assert_eq!(r.unplanned, 1);
        assert_eq!(r.outcomes["fault"], 0);
        assert_eq!(r.first_attempt_outcomes["fault"], 0);
        assert_eq!(r.outcomes.values().sum::<usize>(), 0);
        assert_eq!(r.success_rate, 0.0);
    }
}
