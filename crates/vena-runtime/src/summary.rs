//! A trial's summary, the record's [`TrialMetrics`], made in one place for every front-end: on
//! the simulated rig with its ground truth, on the devices with theirs (when `vena rig-sim`
//! tells it) and the link's counters. `vena run` (both rigs), `vena serve` and `vena ros2`
//! record the same summary for the same trial.

use vena_control::{ControllerLog, Outcome, RunResult, SuccessBy};
use vena_rig::TrialResult;
use vena_store::{LinkMetrics, OutcomeFrom, PositioningRecord, TrialMetrics};

use crate::hw::Truth;
use crate::recorder::trial_outcome;

/// The measures of the controller's `log` that ended as `outcome`, with the simulated rig's
/// ground-truth measures when `sim` is given.
pub fn of_log(log: &ControllerLog, outcome: Outcome, sim: Option<&TrialResult>) -> TrialMetrics {
    let peak = log.peak();
    TrialMetrics {
        outcome: Some(trial_outcome(outcome)),
        stop_reason: log.stop_reason.map(|s| s.name().to_owned()),
        abort: log.abort.map(|a| a.name().to_owned()),
        peak_force_n: peak.map(|p| p.force),
        peak_t_s: peak.map(|p| p.t),
        drop_pct: log.drop_pct(),
        contact_t_s: log.contact.map(|c| c.t),
        detection_t_s: log.detection.map(|e| e.t_s),
        stop_t_s: log.stop_commanded_t,
        rest_t_s: log.rest.map(|x| x.t),
        detection_delay_s: sim.and_then(|r| r.detection_delay),
        response_s: sim.and_then(|r| r.response),
        overshoot_mm: sim.and_then(|r| r.overshoot).map(|o| o * 1e3),
        past_rupture_mm: sim.and_then(|r| r.past_rupture).map(|o| o * 1e3),
        wall_rupture_t_s: sim.and_then(|r| r.truth.vessel_rupture()).map(|w| w.t_s),
        samples: Some(log.samples.len() as u64),
        verdict_at_detection: log.verdict_at_detection,
        verdict_at_rest: log.verdict_at_rest(),
        rejections: log
            .confirmation_channel
            .then_some(log.rejections.len() as u64),
        withdrawn_t_s: log.withdrawn.map(|w| w.t),
        positioning: sim
            .and_then(|r| r.positioning.as_ref())
            .map(PositioningRecord::of),
        success_by: (outcome == Outcome::Success).then(|| {
            SuccessBy::of(
                log.detection.map(|e| e.t_s),
                sim.and_then(|r| r.detection_delay),
            )
        }),
        ..TrialMetrics::empty()
    }
}

/// The summary of a trial on the simulated rig.
pub fn of_sim(result: &TrialResult) -> TrialMetrics {
    of_log(&result.log, result.outcome, Some(result))
}

/// The summary of a trial on the devices: `run` judged `outcome` (with the devices' `truth`
/// at rest, when they told it), its link's counters `link`.
pub fn of_devices(
    run: &RunResult,
    outcome: Outcome,
    truth: Option<&Truth>,
    link: LinkMetrics,
) -> TrialMetrics {
    TrialMetrics {
        outcome_from: Some(if truth.is_some() {
            OutcomeFrom::Devices
        } else {
            OutcomeFrom::Controller
        }),
        medium_at_rest: truth.map(|t| t.medium.clone()),
        phase: Some(run.phase.as_str().to_owned()),
        rest_axis_mm: run.log.rest.map(|r| r.position * 1e3),
        link: Some(link),
        positioning: run.positioning.as_ref().map(PositioningRecord::of),
        ..of_log(&run.log, outcome, None)
    }
}
