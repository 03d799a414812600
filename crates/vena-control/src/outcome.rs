//! How a trial ended: the outcomes of the paper's campaign, and the ones a stop decides alone.

use serde::{Deserialize, Serialize};

use crate::controller::{ControllerLog, Phase};
use crate::safety::StopReason;

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The tip is at rest in the lumen.
    Success,
    /// Stopped short of the lumen.
    FalseStop,
    /// The far wall was punctured.
    BackWall,
    /// The vein was not on the path (or the path only grazed its wall) or it rolled away.
    Miss,
    /// Aborted on the force limit.
    Overforce,
    /// Aborted on a sensor or axis fault or an operator stop.
    Fault,
    /// On the devices without a ground truth: the force detector saw the entry, the
    /// confirmation channel did not confirm it (no reading of blood or tissue at rest).
    Unconfirmed,
}

impl Outcome {
    /// All outcomes, in report order.
    pub const ALL: [Outcome; 7] = [
        Outcome::Success,
        Outcome::FalseStop,
        Outcome::BackWall,
        Outcome::Miss,
        Outcome::Overforce,
        Outcome::Fault,
        Outcome::Unconfirmed,
    ];

    /// Name as in reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Success => "success",
            Outcome::FalseStop => "false_stop",
            Outcome::BackWall => "back_wall",
            Outcome::Miss => "miss",
            Outcome::Overforce => "overforce",
            Outcome::Fault => "fault",
            Outcome::Unconfirmed => "unconfirmed",
        }
    }
}

/// The outcome a stop decides by itself: an overforce, or a fault for any other abort. `None`
/// when where the tip came to rest decides (an entry, no entry, the depth limit: an abort whose
/// outcome is still where the needle rests).
pub fn stop_outcome(stop: Option<StopReason>) -> Option<Outcome> {
    match stop {
        Some(StopReason::ForceLimit { .. }) => Some(Outcome::Overforce),
        Some(StopReason::DepthLimit { .. }) => None,
        Some(r) if r.is_abort() => Some(Outcome::Fault),
        _ => None,
    }
}

/// The outcome an abort decides, by the one rule of both rigs (`docs/control.md`, "Outcomes"):
/// an abort that stopped the feed, or came before the needle was at rest after an earlier stop
/// (during the stopping), decides the outcome as [`stop_outcome`] does: the insertion did not
/// end where its own stop put it. An abort after the needle was at rest (in the hold or the
/// withdrawal) cannot move where it came to rest: `None`, where it rests decides, and the abort
/// is reported beside the outcome. A depth-limit abort is always classified by where the needle
/// is (`None`).
pub fn abort_outcome(log: &ControllerLog) -> Option<Outcome> {
    if let Some(o) = stop_outcome(log.stop_reason) {
        return Some(o);
    }
    let reason = log.abort?;
    let aborted_at = log
        .transitions
        .iter()
        .find(|t| t.phase == Phase::Aborted)
        .map(|t| t.t);
    let rested_before = match (log.rest, aborted_at) {
        (Some(rest), Some(at)) => rest.t < at,
        // No time for the abort: the rest, if any, decides.
        (Some(_), None) => true,
        (None, _) => false,
    };
    if rested_before {
        None
    } else {
        stop_outcome(Some(reason))
    }
}

/// What a success came from (issue 26 item 13): the detector's stop on the wall's rupture, or
/// the planned advance, which carries the tip to the planned vein centre whatever stopped it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SuccessBy {
    /// The detector fired on the wall's rupture (or, where no ground truth tells, fired at
    /// all) and the feed stopped on it.
    Detection,
    /// The detector did not fire (the feed stopped at the end of the entry window), or fired
    /// before the wall's rupture (on an earlier layer's) and the advance to the planned centre
    /// carried the tip in.
    PlannedAdvance,
}

impl SuccessBy {
    /// Of a success whose detection, if any, was at `detection_t` (s), `detection_delay` (s)
    /// after the wall's true rupture where the ground truth tells.
    pub fn of(detection_t: Option<f64>, detection_delay: Option<f64>) -> SuccessBy {
        if detection_t.is_none() || detection_delay.is_some_and(|d| d < 0.0) {
            SuccessBy::PlannedAdvance
        } else {
            SuccessBy::Detection
        }
    }

    /// Whether the detection came before the wall's rupture (an earlier layer's).
    pub fn early(detection_delay: Option<f64>) -> bool {
        detection_delay.is_some_and(|d| d < 0.0)
    }

    /// Name as in reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            SuccessBy::Detection => "detection",
            SuccessBy::PlannedAdvance => "planned_advance",
        }
    }
}
