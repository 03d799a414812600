//! How a trial ended: the outcomes of the paper's campaign, and the ones a stop decides alone.

use serde::Serialize;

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
}

impl Outcome {
    /// All outcomes, in report order.
    pub const ALL: [Outcome; 6] = [
        Outcome::Success,
        Outcome::FalseStop,
        Outcome::BackWall,
        Outcome::Miss,
        Outcome::Overforce,
        Outcome::Fault,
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
