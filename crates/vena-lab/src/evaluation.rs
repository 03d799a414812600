//! Open-loop cohort evaluation of the entry detectors against the simulator's ground truth.
//!
//! # Method
//!
//! For trial `i` of `N`, with its own random stream `ChaCha8Rng::seed_from_u64(seed ^ i *
//! 0x9E3779B97F4A7C15)` (so the results depend on the seed and the trial index only, never on the
//! number of threads):
//!
//! 1. Subject: [`Variability::sample`](vena_sim::Variability::sample) around the profile's
//!    nominal scenario (tissue thicknesses, vessel depth and diameter, material factors, tether,
//!    targeting error, and the error of the vein depth the controller is given).
//! 2. Insertion: an *open-loop* feed at constant speed from `approach` above the skin to
//!    [`EvaluationConfig::past_centre`] past the vessel's centre (capped at the needle's length
//!    minus 0.5 mm). Nothing stops the needle, so the trace goes on past the entry, and the
//!    back wall may be punctured: the trace shows what a detector would have seen had it not
//!    stopped the robot. The sensor model is the profile's at the requested rate, its noise seeded
//!    from the trial's stream. A sample after the feed has stopped is dropped (the force at rest
//!    is the plant's relaxed one, not an insertion's).
//! 3. Detection: each detector, fresh for the trial, is fed every sample as
//!    `ForceSample { t_s, force_n: fz_n, depth_m: Some(vertical tip depth) }` and the planned depth
//!    of the vessel's **upper wall** (see below); detectors latch, so there is at most one event.
//! 4. Verdict ([`Verdict`]), from the first event and the ground truth, the true entry moment being
//!    the rupture of the vessel's upper wall at `t_r`:
//!    - `detected`: the event is at or after `t_r`, and before the next rupture after it (the back
//!      wall's, or for a path that only grazes the tube, the tissue's beyond it);
//!    - `false_stop`: the event is before `t_r` ("firing before the vessel");
//!    - `fired_no_entry`: the vessel was never entered (it rolled away, the path passed it) and
//!      the detector fired anyway: the trial fails whatever the detector does, and a stop is the
//!      right action there, so it is counted apart from the false stops;
//!    - `missed`: the vessel was entered and the detector never fired;
//!    - `late`: the event is at or after that next rupture (a failed venipuncture);
//!    - `silent_no_entry`: the vessel was never entered and the detector rightly stayed silent.
//!
//! The predictive detector ([`EvaluationConfig::predictive`], [`predictive_detector`]) plans
//! with the same believed centre depth on the profile's nominal subject (`vena_predict::Plan::
//! for_planned_vein`); where that path would miss the planned vein, it is the default rule.
//!
//! # Reported figures
//!
//! Rates are over **all** trials: `false_stop_rate = false_stop / trials`,
//! `fired_no_entry_rate = fired_no_entry / trials`,
//! `miss_rate = (missed + late) / trials`. Delays are over the `detected` trials only:
//! `detection_delay_s = t_event - t_r` (and `* rate_hz` in samples); for context also the delay after
//! the lumen entry (the tip's geometric entry into the lumen; the simulator perforates the wall
//! at its rupture, so the force drops at `t_r`, before it: see
//! [`DetectorReport::delay_after_lumen_entry_s`]) and after the detector's own peak (what the paper measured: 0.196 s on average at 20 Hz,
//! section 4.2). Percentiles are nearest-rank.
//!
//! # The planned depth given to the detectors
//!
//! [`DetectorConfig::planned_depth_m`] is the planned depth of the vessel's *upper wall*, and the
//! sudden-drop detector's gate opens `depth_gate_before_m` = 2 mm before it. The subject gives the
//! vessel *centre* depth the controller believes ([`Subject::planned_depth`](vena_sim::Subject),
//! plus [`EvaluationConfig::depth_bias`]),
//! true depth plus the depth-estimate error); the evaluation passes that minus the profile's
//! nominal outer radius of the vessel (the controller does not know the subject's own diameter).
//! Passing the centre instead would open the gate a radius later, closer to the wall than the
//! 2 mm margin the detector documents. Depths are vertical, below the skin, in m, both for the
//! samples and for the plan.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use vena_detect::{
    ConfigError, DetectorConfig, DetectorKind, EntryDetector, EntryEvent, ForceSample,
    SuddenDropConfig, run_detector,
};
use vena_model::ModelError;
use vena_predict::{Plan, PredictiveDetector, PredictorConfig};
use vena_sim::{
    Insertion, InsertionOverrides, Profile, Setup, SimOutcome, Stage, Subject, simulate,
};

/// Largest number of trials of one evaluation.
pub const MAX_TRIALS: usize = 1_000_000;

/// Golden-ratio increment that spreads the trial indices over the seed space.
const TRIAL_SEED_STRIDE: u64 = 0x9E37_79B9_7F4A_7C15;

/// What to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluationConfig {
    /// Number of subjects, 1..=1,000,000 (default: 1000).
    pub trials: usize,
    /// Seed of the cohort (default: 1).
    pub seed: u64,
    /// The detectors, reported in this order (default: the recommended one).
    pub detectors: Vec<DetectorKind>,
    /// Feed distance past the vessel's centre where the open-loop insertion ends, in m
    /// (default: 2.0e-3; capped so the feed stays 0.5 mm short of the needle's length).
    pub past_centre: f64,
    /// Systematic error added to every planned vein depth, in m (default: 0; positive: the
    /// plan puts the vein deeper than it is). Tests how a depth-gated detector degrades.
    pub depth_bias: f64,
    /// Also evaluate the predictive detector (`vena_predict::PredictiveDetector`: the default
    /// rule fed only the samples inside the model-based predictor's window), reported after
    /// [`EvaluationConfig::detectors`] as `predictive` (default: false).
    pub predictive: bool,
}

impl Default for EvaluationConfig {
    fn default() -> Self {
        Self {
            trials: 1000,
            seed: 1,
            detectors: vec![DetectorKind::DEFAULT],
            past_centre: 2.0e-3,
            depth_bias: 0.0,
            predictive: false,
        }
    }
}

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvaluationError {
    /// The number of trials is out of range.
    #[error("trials = {0} is out of range: must be 1..={MAX_TRIALS}")]
    Trials(usize),
    /// No detector was given.
    #[error("no detector to evaluate: give at least one")]
    NoDetector,
    /// The feed past the vessel centre is out of range.
    #[error("past_centre = {0} m is out of range: must be finite, 0..0.02 m")]
    PastCentre(f64),
    /// The depth bias is out of range.
    #[error("depth_bias = {0} m is out of range: must be finite, -0.01..0.01 m")]
    DepthBias(f64),
    /// The profile with the overrides is invalid (a pitch, speed or rate out of range).
    #[error(transparent)]
    Setup(#[from] ModelError),
    /// A detector rejected its configuration.
    #[error(transparent)]
    Detector(#[from] ConfigError),
}

/// The verdict on one detector in one trial; see the [module docs](self).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Fired at or after the wall's rupture, before the next rupture (back wall, or the tissue
    /// beyond a grazed tube).
    Detected,
    /// Fired before the wall's rupture: a stop short of the vessel.
    FalseStop,
    /// Fired although the vessel was never entered (it rolled away or was not on the path): a
    /// stop in a trial that fails either way, where stopping is what the controller should do.
    FiredNoEntry,
    /// Never fired although the vessel was entered.
    Missed,
    /// Fired only at or after the next rupture past the wall's.
    Late,
    /// Never fired, and the vessel was never entered.
    SilentNoEntry,
}

impl Verdict {
    /// The verdict on `event` given the ground-truth times, in s: the wall's rupture and the
    /// next rupture after it, which closes the entry window.
    #[must_use]
    pub fn of(
        event: Option<&EntryEvent>,
        wall_rupture_t_s: Option<f64>,
        window_end_t_s: Option<f64>,
    ) -> Self {
        match (wall_rupture_t_s, event) {
            (None, None) => Self::SilentNoEntry,
            (None, Some(_)) => Self::FiredNoEntry,
            (Some(_), None) => Self::Missed,
            (Some(t_r), Some(e)) if e.t_s < t_r => Self::FalseStop,
            (Some(_), Some(e)) if window_end_t_s.is_some_and(|t_b| e.t_s >= t_b) => Self::Late,
            (Some(_), Some(_)) => Self::Detected,
        }
    }
}

/// One detector in one trial.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DetectorTrial {
    /// The verdict.
    pub verdict: Verdict,
    /// The detector's (first) event.
    pub event: Option<EntryEvent>,
}

/// One trial: the subject's ground truth and each detector's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Trial {
    /// Index in the cohort.
    pub index: usize,
    /// Where the open-loop insertion ended.
    pub outcome: SimOutcome,
    /// Time of the vessel wall's rupture (the true entry moment), in s.
    pub wall_rupture_t_s: Option<f64>,
    /// Time of the lumen entry, in s.
    pub lumen_entry_t_s: Option<f64>,
    /// Time of the back wall's rupture, in s.
    pub back_wall_t_s: Option<f64>,
    /// Planned depth of the vessel's upper wall given to the detectors, in m.
    pub planned_wall_depth_m: f64,
    /// One result per detector, in [`EvaluationConfig::detectors`] order (then the predictive
    /// detector's, with [`EvaluationConfig::predictive`]).
    pub detectors: Vec<DetectorTrial>,
}

/// Summary of a delay sample: `None` everywhere when it is empty.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct DelayStats {
    /// Number of values.
    pub count: usize,
    /// Mean.
    pub mean: Option<f64>,
    /// Median (nearest rank).
    pub p50: Option<f64>,
    /// 95th percentile (nearest rank).
    pub p95: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

impl DelayStats {
    /// The statistics of `values` (any order).
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        #[allow(clippy::cast_precision_loss)] // counts far below 2^52
        let n = v.len() as f64;
        let rank = |p: f64| {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // in 1..=len
            let k = (p * n).ceil() as usize;
            v[k.clamp(1, v.len()) - 1]
        };
        Self {
            count: v.len(),
            mean: Some(v.iter().sum::<f64>() / n),
            p50: Some(rank(0.50)),
            p95: Some(rank(0.95)),
            max: v.last().copied(),
        }
    }

    /// The same statistics with every value multiplied by `factor` (> 0).
    #[must_use]
    pub fn scaled(&self, factor: f64) -> Self {
        let s = |x: Option<f64>| x.map(|x| x * factor);
        Self {
            count: self.count,
            mean: s(self.mean),
            p50: s(self.p50),
            p95: s(self.p95),
            max: s(self.max),
        }
    }
}

/// How many trials got each verdict.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct VerdictCounts {
    /// [`Verdict::Detected`].
    pub detected: usize,
    /// Of the detected, how many fired before the lumen entry (tip still in the wall).
    pub detected_in_wall: usize,
    /// [`Verdict::FalseStop`].
    pub false_stop: usize,
    /// [`Verdict::Missed`].
    pub missed: usize,
    /// [`Verdict::Late`].
    pub late: usize,
    /// [`Verdict::SilentNoEntry`].
    pub silent_no_entry: usize,
    /// [`Verdict::FiredNoEntry`].
    pub fired_no_entry: usize,
}

/// One detector over the cohort.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DetectorReport {
    /// Registry name.
    pub name: &'static str,
    /// Number of trials.
    pub trials: usize,
    /// Event time minus the wall's rupture time, in s, over the detected trials.
    pub detection_delay_s: DelayStats,
    /// The same in sample periods (`delay * rate_hz`).
    pub detection_delay_samples: DelayStats,
    /// Event time minus the lumen-entry time, in s (negative: fired in the wall), over the detected
    /// trials with a lumen entry.
    pub delay_after_lumen_entry_s: DelayStats,
    /// Event time minus the detector's own peak time, in s, over the detected trials (the paper's
    /// "detection time", 0.196 s on average at 20 Hz).
    pub delay_after_peak_s: DelayStats,
    /// False stops / trials.
    pub false_stop_rate: f64,
    /// Fired-with-no-entry / trials.
    pub fired_no_entry_rate: f64,
    /// (Missed + late) / trials.
    pub miss_rate: f64,
    /// The verdicts.
    pub counts: VerdictCounts,
}

/// Where the cohort's open-loop insertions ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Cohort {
    /// Trials whose vessel wall ruptured (the vessel was entered).
    pub entered: usize,
    /// Tip in the lumen at the end.
    pub lumen: usize,
    /// Back wall punctured.
    pub back_wall: usize,
    /// Vessel rolled away from under the tip.
    pub rolled_away: usize,
    /// The needle's path does not meet the vessel.
    pub missed_path: usize,
    /// The feed ended before the lumen.
    pub short: usize,
}

/// The result of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// Profile name.
    pub profile: String,
    /// Number of trials.
    pub trials: usize,
    /// Cohort seed.
    pub seed: u64,
    /// Sample rate, in Hz.
    pub rate_hz: f64,
    /// Pitch, in deg.
    pub pitch_deg: f64,
    /// Feed speed, in mm/s.
    pub speed_mm_s: f64,
    /// Feed past the vessel centre, in mm.
    pub past_centre_mm: f64,
    /// Where the insertions ended.
    pub cohort: Cohort,
    /// One report per detector, in [`EvaluationConfig::detectors`] order (then `predictive`).
    pub detectors: Vec<DetectorReport>,
    /// Every trial, in index order (not serialised).
    #[serde(skip)]
    pub records: Vec<Trial>,
}

/// Evaluates `config.detectors` on a cohort of `profile` with `overrides`; see the
/// [module docs](self).
///
/// # Errors
/// [`EvaluationError`]: a count or distance out of range, an invalid set-up or detector config.
pub fn evaluate(
    profile: &Profile,
    overrides: &InsertionOverrides,
    config: &EvaluationConfig,
) -> Result<Evaluation, EvaluationError> {
    evaluate_with_progress(profile, overrides, config, &|| {})
}

/// [`evaluate`], calling `on_trial` once after each trial (from any thread).
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_with_progress(
    profile: &Profile,
    overrides: &InsertionOverrides,
    config: &EvaluationConfig,
    on_trial: &(dyn Fn() + Sync),
) -> Result<Evaluation, EvaluationError> {
    if !(1..=MAX_TRIALS).contains(&config.trials) {
        return Err(EvaluationError::Trials(config.trials));
    }
    if config.detectors.is_empty() && !config.predictive {
        return Err(EvaluationError::NoDetector);
    }
    if !(config.past_centre.is_finite() && (0.0..=0.02).contains(&config.past_centre)) {
        return Err(EvaluationError::PastCentre(config.past_centre));
    }
    if !(config.depth_bias.is_finite() && config.depth_bias.abs() <= 0.01) {
        return Err(EvaluationError::DepthBias(config.depth_bias));
    }
    let setup = profile.setup(overrides)?;
    // Fail before the cohort if a detector rejects a plan (none of the built-ins does).
    for kind in &config.detectors {
        kind.build(&DetectorConfig {
            planned_depth_m: Some(setup.scenario.vessel.centre_depth),
        })?;
    }
    let records = (0..config.trials)
        .into_par_iter()
        .map(|i| {
            let trial = run_trial(profile, &setup, config, i);
            on_trial();
            trial
        })
        .collect::<Result<Vec<_>, _>>()?;
    let rate_hz = setup.sensor.rate_hz;
    let names = config.detectors.iter().map(|kind| kind.name());
    let names = names.chain(config.predictive.then_some(PREDICTIVE));
    let detectors = names
        .enumerate()
        .map(|(k, name)| report(name, k, &records, rate_hz))
        .collect();
    Ok(Evaluation {
        profile: profile.name.clone(),
        trials: config.trials,
        seed: config.seed,
        rate_hz,
        pitch_deg: setup.scenario.pose.pitch.to_degrees(),
        speed_mm_s: setup.speed * 1e3,
        past_centre_mm: config.past_centre * 1e3,
        cohort: cohort(&records),
        detectors,
        records,
    })
}

/// The trial's random stream: depends on the seed and the index only.
pub(crate) fn trial_rng(seed: u64, index: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ (index as u64).wrapping_mul(TRIAL_SEED_STRIDE))
}

/// One trial's subject, its open-loop insertion, and the samples the detectors see.
#[derive(Clone, Debug)]
pub struct TrialInsertion {
    /// The sampled subject.
    pub subject: Subject,
    /// The simulated insertion (trace and ground truth).
    pub insertion: Insertion,
    /// The trace as detector input (`fz_n` and the vertical tip depth).
    pub samples: Vec<ForceSample>,
}

/// Replays trial `index` of the cohort `config` describes on `setup` (from `profile` with the
/// evaluation's overrides): the same subject, insertion and samples as [`evaluate`] uses.
#[must_use]
pub fn trial_insertion(
    profile: &Profile,
    setup: &Setup,
    config: &EvaluationConfig,
    index: usize,
) -> TrialInsertion {
    let mut rng = trial_rng(config.seed, index);
    let subject = profile.variability.sample(&setup.scenario, &mut rng);
    let scenario = &subject.scenario;
    let insertion = simulate(
        scenario,
        &setup.open_loop(scenario, config.past_centre, rng.next_u64()),
    );
    // A sample at rest (the float rounding of `k / rate` can put the last one just past the
    // feed's end) reads the plant's force at rest, which is not modelled (zero): not fed.
    let samples = insertion
        .trace
        .iter()
        .filter(|s| s.stage != Stage::Rest)
        .map(|s| ForceSample::with_depth(s.t, s.wrench.force[2], s.depth))
        .collect();
    TrialInsertion {
        subject,
        insertion,
        samples,
    }
}

fn run_trial(
    profile: &Profile,
    setup: &Setup,
    config: &EvaluationConfig,
    index: usize,
) -> Result<Trial, ConfigError> {
    let TrialInsertion {
        subject,
        insertion,
        samples,
    } = trial_insertion(profile, setup, config, index);
    let planned_depth = subject.planned_depth + config.depth_bias;
    let truth = &insertion.truth;
    let wall_rupture_t_s = truth.vessel_rupture().map(|r| r.t_s);
    let back_wall_t_s = truth.back_wall_rupture().map(|r| r.t_s);
    // The entry window closes at the next rupture past the wall's: the back wall's, or for a
    // path that only grazes the tube, the tissue's beyond it.
    let window_end_t_s =
        wall_rupture_t_s.and_then(|t_r| truth.ruptures.iter().map(|r| r.t_s).find(|&t| t > t_r));
    let planned_wall_depth_m = planned_depth - setup.scenario.vessel.outer_radius;
    let detector_config = DetectorConfig {
        planned_depth_m: Some(planned_wall_depth_m),
    };
    let predictive = config
        .predictive
        .then(|| predictive_detector(setup, planned_depth, planned_wall_depth_m));
    let detectors = config
        .detectors
        .iter()
        .map(|kind| kind.build(&detector_config))
        .chain(predictive)
        .map(|detector| {
            let mut detector = detector?;
            let event = run_detector(&mut detector, &samples).into_iter().next();
            Ok(DetectorTrial {
                verdict: Verdict::of(event.as_ref(), wall_rupture_t_s, window_end_t_s),
                event,
            })
        })
        .collect::<Result<Vec<_>, ConfigError>>()?;
    Ok(Trial {
        index,
        outcome: SimOutcome::of(truth),
        wall_rupture_t_s,
        lumen_entry_t_s: truth.lumen_entry.map(|e| e.t),
        back_wall_t_s,
        planned_wall_depth_m,
        detectors,
    })
}

/// The predictive detector's name in reports.
pub const PREDICTIVE: &str = "predictive";

/// The predictive detector for a subject whose vein centre is planned at `planned_depth` (m),
/// on the nominal subject of `setup`; where that plan's path would miss the planned vein (no
/// window to predict), the default rule gated at `planned_wall_depth` (m), as without it.
///
/// # Errors
/// A rule's [`ConfigError`] (none for the built-in thresholds).
pub fn predictive_detector(
    setup: &Setup,
    planned_depth: f64,
    planned_wall_depth: f64,
) -> Result<Box<dyn EntryDetector>, ConfigError> {
    match Plan::for_planned_vein(&setup.scenario, planned_depth, setup.speed) {
        Ok(plan) => Ok(Box::new(PredictiveDetector::new(
            plan,
            PredictorConfig::default(),
            SuddenDropConfig::default(),
        )?)),
        Err(_) => DetectorKind::DEFAULT.build(&DetectorConfig {
            planned_depth_m: Some(planned_wall_depth),
        }),
    }
}

fn report(name: &'static str, k: usize, records: &[Trial], rate_hz: f64) -> DetectorReport {
    let mut counts = VerdictCounts::default();
    let mut after_rupture = Vec::new();
    let mut after_lumen = Vec::new();
    let mut after_peak = Vec::new();
    for trial in records {
        let result = &trial.detectors[k];
        match result.verdict {
            Verdict::Detected => counts.detected += 1,
            Verdict::FalseStop => counts.false_stop += 1,
            Verdict::Missed => counts.missed += 1,
            Verdict::Late => counts.late += 1,
            Verdict::SilentNoEntry => counts.silent_no_entry += 1,
            Verdict::FiredNoEntry => counts.fired_no_entry += 1,
        }
        if let (Verdict::Detected, Some(e), Some(t_r)) =
            (result.verdict, result.event, trial.wall_rupture_t_s)
        {
            after_rupture.push(e.t_s - t_r);
            after_peak.push(e.delay_after_peak_s());
            match trial.lumen_entry_t_s {
                Some(t_l) => {
                    after_lumen.push(e.t_s - t_l);
                    if e.t_s < t_l {
                        counts.detected_in_wall += 1;
                    }
                }
                None => counts.detected_in_wall += 1,
            }
        }
    }
    #[allow(clippy::cast_precision_loss)] // counts far below 2^52
    let rate = |n: usize| n as f64 / records.len() as f64;
    let detection_delay_s = DelayStats::of(&after_rupture);
    DetectorReport {
        name,
        trials: records.len(),
        detection_delay_s,
        detection_delay_samples: detection_delay_s.scaled(rate_hz),
        delay_after_lumen_entry_s: DelayStats::of(&after_lumen),
        delay_after_peak_s: DelayStats::of(&after_peak),
        false_stop_rate: rate(counts.false_stop),
        fired_no_entry_rate: rate(counts.fired_no_entry),
        miss_rate: rate(counts.missed + counts.late),
        counts,
    }
}

fn cohort(records: &[Trial]) -> Cohort {
    let mut c = Cohort::default();
    for t in records {
        if t.wall_rupture_t_s.is_some() {
            c.entered += 1;
        }
        match t.outcome {
            SimOutcome::Lumen => c.lumen += 1,
            SimOutcome::BackWall => c.back_wall += 1,
            SimOutcome::RolledAway => c.rolled_away += 1,
            SimOutcome::Missed => c.missed_path += 1,
            SimOutcome::Short => c.short += 1,
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(t_s: f64) -> EntryEvent {
        EntryEvent {
            t_s,
            force_n: 0.1,
            peak_force_n: 0.2,
            peak_t_s: t_s - 0.05,
            drop_pct: 50.0,
        }
    }

    #[test]
    fn verdicts_follow_the_ground_truth() {
        let e = event(1.0);
        assert_eq!(Verdict::of(None, None, None), Verdict::SilentNoEntry);
        assert_eq!(Verdict::of(Some(&e), None, None), Verdict::FiredNoEntry);
        assert_eq!(Verdict::of(None, Some(0.9), None), Verdict::Missed);
        assert_eq!(Verdict::of(Some(&e), Some(1.1), None), Verdict::FalseStop);
        assert_eq!(Verdict::of(Some(&e), Some(1.0), None), Verdict::Detected);
        assert_eq!(
            Verdict::of(Some(&e), Some(0.9), Some(1.2)),
            Verdict::Detected
        );
        assert_eq!(Verdict::of(Some(&e), Some(0.9), Some(1.0)), Verdict::Late);
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let s = DelayStats::of(&v);
        assert_eq!(s.count, 100);
        assert_eq!(s.p50, Some(50.0));
        assert_eq!(s.p95, Some(95.0));
        assert_eq!(s.max, Some(100.0));
        assert_eq!(s.mean, Some(50.5));
        assert_eq!(DelayStats::of(&[]), DelayStats::default());
        assert_eq!(DelayStats::of(&[3.0]).p95, Some(3.0));
    }

    #[test]
    fn trial_streams_differ_and_repeat() {
        let a = trial_rng(1, 0).next_u64();
        let b = trial_rng(1, 1).next_u64();
        assert_ne!(a, b);
        assert_eq!(a, trial_rng(1, 0).next_u64());
    }
}
