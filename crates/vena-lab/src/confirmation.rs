//! What a second confirmation of entry, the bio-impedance at the tip, would do: force alone
//! against force gated by the impedance, replayed offline on the open-loop cohort of
//! [`evaluation`](crate::evaluation) (the closed loop, with the controller's own gate:
//! [`gated_cohort`](crate::gated_cohort)).
//!
//! # Method
//!
//! Trial `i` is trial `i` of the open-loop evaluation with the same profile, overrides and seed
//! (subject, force samples and ground truth); its impedance trace comes from
//! [`ImpedanceModel::trace`] on its own random stream (so the force is unchanged). The stop time
//! of three policies is taken on the same samples:
//!
//! - **force alone**: the first event of the force detector (what the controller does today);
//! - **force, confirmed**: on a force event, the impedance at that sample decides. Blood: stop.
//!   Tissue: the event is rejected, the detector re-armed and the advance goes on, now stopping
//!   at the first sample that reads blood (the tip was in the vessel's wall or short of it);
//! - **impedance alone**: the first sample that reads blood, for reference.
//!
//! The replay ignores the pause a rejected stop would cost (the open-loop trace goes on at
//! the feed speed).
//!
//! # Outcome of a stop
//!
//! With `t_r` the rupture of the vessel's upper wall and `t_n` the next rupture after it (the
//! back wall's, or the tissue's beyond a tube the path only grazes):
//!
//! | outcome | condition |
//! |---|---|
//! | success | stop at or after `t_r`, before `t_n` (`in_lumen` when also after the lumen entry) |
//! | false stop | stop before `t_r` |
//! | back wall | stop at or after `t_n` when that is the back wall, or no stop and the open-loop feed (to `past_centre` beyond the centre) punctured it |
//! | passed through | the same, for a grazed tube's exit |
//! | missed | the vessel was entered, no stop, nothing ruptured after it |
//! | fired, no entry | the vessel was never entered, a stop |
//! | silent, no entry | the vessel was never entered, no stop |

use rand::Rng as _;
use rayon::prelude::*;
use serde::Serialize;
use vena_detect::confirmation::{BloodConfirmation, DEFAULT_THRESHOLD_S_M};
use vena_detect::{ConfigError, DetectorConfig, DetectorKind, EntryDetector};
use vena_model::path::Surface;
use vena_sim::impedance::{FREQUENCY_HZ, ImpedanceModel};
use vena_sim::{InsertionOverrides, Profile, Stage};

use crate::evaluation::{
    DelayStats, EvaluationConfig, EvaluationError, MAX_TRIALS, TrialInsertion, trial_insertion,
    trial_rng,
};

/// Salt of the impedance's random streams: apart from the force's.
const IMPEDANCE_SALT: u64 = vena_sim::impedance::SEED_SALT;

/// What to replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfirmationConfig {
    /// Trials, 1..=1,000,000 (default: 1000).
    pub trials: usize,
    /// Seed of the cohort (default: 1; the same cohort as `vena evaluate --seed`).
    pub seed: u64,
    /// The force detector (default: vena's).
    pub detector: DetectorKind,
    /// The impedance channel (default: [`ImpedanceModel::default`]).
    pub impedance: ImpedanceModel,
    /// Blood above this apparent conductivity, in S/m (default: [`DEFAULT_THRESHOLD_S_M`]).
    pub threshold_s_m: f64,
}

impl Default for ConfirmationConfig {
    fn default() -> Self {
        Self {
            trials: 1000,
            seed: 1,
            detector: DetectorKind::DEFAULT,
            impedance: ImpedanceModel::default(),
            threshold_s_m: DEFAULT_THRESHOLD_S_M,
        }
    }
}

/// The outcomes of one policy over the cohort.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PolicyOutcomes {
    /// Stops in the vessel.
    pub success: usize,
    /// Of which with the tip in the lumen.
    pub in_lumen: usize,
    /// Stops short of the vessel.
    pub false_stop: usize,
    /// Back wall punctured.
    pub back_wall: usize,
    /// Out through a grazed tube.
    pub passed_through: usize,
    /// Entered, never stopped, nothing punctured after.
    pub missed: usize,
    /// Never entered, stopped.
    pub fired_no_entry: usize,
    /// Never entered, never stopped.
    pub silent_no_entry: usize,
    /// Stop time after the wall's rupture over the successes, in s.
    pub delay_after_rupture_s: DelayStats,
}

/// The replay's result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ConfirmationReport {
    /// Profile.
    pub profile: String,
    /// Trials.
    pub trials: usize,
    /// Seed.
    pub seed: u64,
    /// Force sample rate, in Hz.
    pub rate_hz: f64,
    /// The impedance's frequency, in Hz.
    pub frequency_hz: f64,
    /// The force detector.
    pub detector: &'static str,
    /// The threshold, in S/m.
    pub threshold_s_m: f64,
    /// Force alone.
    pub force_alone: PolicyOutcomes,
    /// Force, confirmed by the impedance.
    pub force_confirmed: PolicyOutcomes,
    /// Impedance alone.
    pub impedance_alone: PolicyOutcomes,
    /// Force events the impedance rejected (tissue), over the cohort.
    pub rejected_force_events: usize,
    /// Trials whose vessel wall ruptured.
    pub entered: usize,
    /// Trials whose tip entered the lumen in the open-loop feed (the others' "successes" of
    /// force alone leave the tip in the wall of a tube it never opens).
    pub lumen_entered: usize,
}

/// One trial's truth and stops.
struct TrialStops {
    wall_rupture_t_s: Option<f64>,
    next_rupture: Option<(f64, bool)>,
    lumen_entry_t_s: Option<f64>,
    stops: [Option<f64>; 3],
    rejected: usize,
}

/// Replays the cohort of `profile` with `overrides`; see the [module docs](self).
///
/// # Errors
/// [`EvaluationError`]: a count out of range, an invalid set-up or detector config.
pub fn evaluate_confirmation(
    profile: &Profile,
    overrides: &InsertionOverrides,
    config: &ConfirmationConfig,
) -> Result<ConfirmationReport, EvaluationError> {
    if !(1..=MAX_TRIALS).contains(&config.trials) {
        return Err(EvaluationError::Trials(config.trials));
    }
    let setup = profile.setup(overrides)?;
    let confirm = BloodConfirmation::new(
        config.impedance.cell_constant(&setup.scenario),
        config.threshold_s_m,
    )?;
    let eval = EvaluationConfig {
        trials: config.trials,
        seed: config.seed,
        detectors: vec![config.detector],
        ..EvaluationConfig::default()
    };
    let trials = (0..config.trials)
        .into_par_iter()
        .map(|i| replay(profile, &setup, &eval, config, &confirm, i))
        .collect::<Result<Vec<_>, ConfigError>>()?;
    let outcomes = |k: usize| outcomes(&trials, k);
    Ok(ConfirmationReport {
        profile: profile.name.clone(),
        trials: config.trials,
        seed: config.seed,
        rate_hz: setup.sensor.rate_hz,
        frequency_hz: FREQUENCY_HZ,
        detector: config.detector.name(),
        threshold_s_m: config.threshold_s_m,
        force_alone: outcomes(0),
        force_confirmed: outcomes(1),
        impedance_alone: outcomes(2),
        rejected_force_events: trials.iter().map(|t| t.rejected).sum(),
        entered: trials
            .iter()
            .filter(|t| t.wall_rupture_t_s.is_some())
            .count(),
        lumen_entered: trials
            .iter()
            .filter(|t| t.lumen_entry_t_s.is_some())
            .count(),
    })
}

/// The impedance at the tip for trial `index` of the cohort of `seed`, one value per force
/// sample of `trial` (its own random stream, salted apart from the force's), in ohm.
#[must_use]
pub fn trial_impedance(
    model: &ImpedanceModel,
    seed: u64,
    index: usize,
    trial: &TrialInsertion,
) -> Vec<f64> {
    let z_seed = trial_rng(seed ^ IMPEDANCE_SALT, index).next_u64();
    let z_all = model.trace(&trial.subject.scenario, &trial.insertion.trace, z_seed);
    // The same samples as the force's (`trial_insertion` drops those at rest).
    trial
        .insertion
        .trace
        .iter()
        .zip(z_all)
        .filter(|(s, _)| s.stage != Stage::Rest)
        .map(|(_, z)| z)
        .collect()
}

fn replay(
    profile: &Profile,
    setup: &vena_sim::Setup,
    eval: &EvaluationConfig,
    config: &ConfirmationConfig,
    confirm: &BloodConfirmation,
    i: usize,
) -> Result<TrialStops, ConfigError> {
    let trial = trial_insertion(profile, setup, eval, i);
    let z = trial_impedance(&config.impedance, config.seed, i, &trial);
    let samples = &trial.samples;
    let planned =
        trial.subject.planned_depth + eval.depth_bias - setup.scenario.vessel.outer_radius;
    let mut det = config.detector.build(&DetectorConfig {
        planned_depth_m: Some(planned),
    })?;
    let truth = &trial.insertion.truth;
    let wall_rupture_t_s = truth.vessel_rupture().map(|r| r.t_s);
    let next_rupture = wall_rupture_t_s.and_then(|t_r| {
        truth
            .ruptures
            .iter()
            .find(|r| r.t_s > t_r)
            .map(|r| (r.t_s, r.surface == Surface::BackWall))
    });

    let force_alone = vena_detect::run_detector(&mut det, samples)
        .first()
        .map(|e| e.t_s);
    det.reset();
    let (mut gated, mut rejected, mut seek_blood) = (None, 0, false);
    for (s, &z) in samples.iter().zip(&z) {
        if seek_blood && confirm.is_blood(z) {
            gated = Some(s.t_s);
            break;
        }
        if det.update(s).is_some() {
            if confirm.is_blood(z) {
                gated = Some(s.t_s);
                break;
            }
            rejected += 1;
            seek_blood = true;
            det.reset();
        }
    }
    let impedance_alone = samples
        .iter()
        .zip(&z)
        .find(|(_, z)| confirm.is_blood(**z))
        .map(|(s, _)| s.t_s);
    Ok(TrialStops {
        wall_rupture_t_s,
        next_rupture,
        lumen_entry_t_s: truth.lumen_entry.map(|e| e.t),
        stops: [force_alone, gated, impedance_alone],
        rejected,
    })
}

fn outcomes(trials: &[TrialStops], k: usize) -> PolicyOutcomes {
    let mut o = PolicyOutcomes::default();
    let mut delays = Vec::new();
    for t in trials {
        let stop = t.stops[k];
        let Some(t_r) = t.wall_rupture_t_s else {
            if stop.is_some() {
                o.fired_no_entry += 1;
            } else {
                o.silent_no_entry += 1;
            }
            continue;
        };
        let beyond = |back_wall: bool, o: &mut PolicyOutcomes| {
            if back_wall {
                o.back_wall += 1;
            } else {
                o.passed_through += 1;
            }
        };
        match (stop, t.next_rupture) {
            (Some(s), _) if s < t_r => o.false_stop += 1,
            (Some(s), Some((t_n, back_wall))) if s >= t_n => beyond(back_wall, &mut o),
            (Some(s), _) => {
                o.success += 1;
                delays.push(s - t_r);
                if t.lumen_entry_t_s.is_some_and(|t_l| s >= t_l) {
                    o.in_lumen += 1;
                }
            }
            (None, Some((_, back_wall))) => beyond(back_wall, &mut o),
            (None, None) => o.missed += 1,
        }
    }
    o.delay_after_rupture_s = DelayStats::of(&delays);
    o
}
