//! The confirmation channel on closed-loop cohorts: the same subjects, the same sensor noise,
//! run three ways on the simulated rig with its impedance meter ([`vena_rig::SimRig::with_impedance`]):
//!
//! - **force alone**: no channel (what the controller did before it had one);
//! - **verdict only** ([`ConfirmMode::Record`]): the force stops as alone (the trials are the
//!   same), the channel's verdict at rest is recorded; on the devices, without a ground truth,
//!   it judges the outcome (`success` on blood, `false_stop` on tissue, `unconfirmed` on
//!   neither). Counted here: of the true false stops and back walls, how many the verdict
//!   flags (not blood); of the true successes, how many it confirms (blood);
//! - **gated** ([`ConfirmMode::Gate`]): an entry's stop stands only on blood at rest, else the
//!   insertion resumes ([`vena_control::confirm`]).
//!
//! First attempts only (no retries): the outcome of each policy, by the simulator's ground
//! truth.

use std::collections::BTreeMap;

use serde::Serialize;
use vena_control::{ConfirmMode, ConfirmSettings, Outcome, Verdict};
use vena_sim::{InsertionOverrides, Profile};

use crate::cohort::{CohortConfig, CohortError, SubjectRecord, run_cohort};

/// The three policies' outcomes on one cohort.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GatedCohortReport {
    /// Subjects.
    pub trials: usize,
    /// Seed of the cohort.
    pub seed: u64,
    /// First-attempt outcomes without a channel.
    pub force_alone: BTreeMap<&'static str, usize>,
    /// First-attempt outcomes, verdict only (the same trials as force alone).
    pub verdict_only: BTreeMap<&'static str, usize>,
    /// First-attempt outcomes, gated.
    pub gated: BTreeMap<&'static str, usize>,
    /// Verdict only: the true false stops whose verdict at rest was not blood (flagged).
    pub false_stops_flagged: usize,
    /// Verdict only: the true back walls whose verdict at rest was not blood (flagged).
    pub back_walls_flagged: usize,
    /// Verdict only: the true successes whose verdict at rest was blood (confirmed).
    pub successes_confirmed: usize,
    /// Gated: force events the confirmation rejected, over the cohort.
    pub rejections: usize,
    /// Gated: stop to rest plus the wait for the deciding reading, p50, in ms (successes).
    pub gated_confirm_wait_ms_p50: Option<f64>,
}

/// Runs `config`'s cohort (its retries ignored: first attempts) three ways; see the
/// [module docs](self).
///
/// # Errors
/// [`CohortError`]: as [`run_cohort`].
pub fn run_gated_cohort(
    profile: &Profile,
    overrides: &InsertionOverrides,
    config: &CohortConfig,
) -> Result<GatedCohortReport, CohortError> {
    let with = |confirmation: Option<ConfirmSettings>| {
        let mut c = config.clone();
        c.retries = 0;
        c.trial.settings.confirmation = confirmation;
        run_cohort(profile, overrides, &c, &|| {}).map(|(_, records)| records)
    };
    let mode = |mode| {
        Some(ConfirmSettings {
            mode,
            ..config.trial.settings.confirmation.unwrap_or_default()
        })
    };
    let alone = with(None)?;
    let recorded = with(mode(ConfirmMode::Record))?;
    let gated = with(mode(ConfirmMode::Gate))?;
    let firsts = |r: &[SubjectRecord]| -> Vec<vena_rig::TrialResult> {
        r.iter()
            .filter_map(|s| s.attempts.first().cloned())
            .collect()
    };
    let (recorded_t, gated_t) = (firsts(&recorded), firsts(&gated));
    let flagged = |o: Outcome| {
        recorded_t
            .iter()
            .filter(|t| t.outcome == o && t.log.verdict_at_rest() != Some(Verdict::Blood))
            .count()
    };
    let mut waits: Vec<f64> = gated_t
        .iter()
        .filter(|t| t.outcome == Outcome::Success)
        .filter_map(|t| {
            let stop = t.log.stop_commanded_t?;
            let hold = t
                .log
                .transitions
                .iter()
                .find(|x| x.phase == vena_control::Phase::Hold)?;
            Some((hold.t - stop) * 1e3)
        })
        .collect();
    waits.sort_by(f64::total_cmp);
    Ok(GatedCohortReport {
        trials: config.trials,
        seed: config.seed,
        force_alone: outcomes(&firsts(&alone)),
        verdict_only: outcomes(&recorded_t),
        gated: outcomes(&gated_t),
        false_stops_flagged: flagged(Outcome::FalseStop),
        back_walls_flagged: flagged(Outcome::BackWall),
        successes_confirmed: recorded_t
            .iter()
            .filter(|t| {
                t.outcome == Outcome::Success && t.log.verdict_at_rest() == Some(Verdict::Blood)
            })
            .count(),
        rejections: gated_t.iter().map(|t| t.log.rejections.len()).sum(),
        gated_confirm_wait_ms_p50: waits.get(waits.len() / 2).copied(),
    })
}

fn outcomes(trials: &[vena_rig::TrialResult]) -> BTreeMap<&'static str, usize> {
    let mut m: BTreeMap<&'static str, usize> =
        Outcome::ALL.iter().map(|o| (o.as_str(), 0)).collect();
    for t in trials {
        *m.entry(t.outcome.as_str()).or_default() += 1;
    }
    m
}
