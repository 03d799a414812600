//! The stage watch: from the tare to the end of the withdraw the positioning stages must stay
//! still, for the feed moves the needle along its own axis from where they put it. Safety
//! code, beside the supervisor and as simple: each cycle it takes the newest stage status (or
//! none), and the first of these latches a stop with its own reason ([`StageStop`]):
//! - the controller in alarm;
//! - a limit switch closed;
//! - an axis more than its accuracy from where it was at the tare (motion);
//! - no status for longer than the allowed age (lost status).
//!
//! A latched stop stays until the watch is disarmed; it never clears by itself.

use vena_hal::{STAGE_AXES, StageAxisModel, StageJoints, StageMotion, StageStatus};

/// One of the five stage axes, as a record names it (`x`, `y`, `z`, `yaw`, `pitch`: the names
/// of [`STAGE_AXES`], in its order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageAxis {
    /// Along the workspace's x.
    X,
    /// Along its y.
    Y,
    /// Along its z (height).
    Z,
    /// The needle's yaw.
    Yaw,
    /// The needle's pitch.
    Pitch,
}

impl StageAxis {
    /// The axes in the order of [`STAGE_AXES`].
    pub const ALL: [StageAxis; 5] = [
        StageAxis::X,
        StageAxis::Y,
        StageAxis::Z,
        StageAxis::Yaw,
        StageAxis::Pitch,
    ];

    /// The axis of a name of [`STAGE_AXES`] (an unknown name, which no positioner gives: x).
    pub fn named(name: &str) -> StageAxis {
        STAGE_AXES
            .iter()
            .position(|&a| a == name)
            .map_or(StageAxis::X, |i| StageAxis::ALL[i])
    }

    /// Its name, as in [`STAGE_AXES`].
    pub fn as_str(&self) -> &'static str {
        STAGE_AXES[*self as usize]
    }
}

/// Why the stage watch stopped the trial.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum StageStop {
    /// The stage controller went into alarm.
    #[error("stage controller in alarm {code}")]
    Alarm {
        /// Its code (0: none given).
        code: u16,
    },
    /// A limit switch closed.
    #[error("stage {axis}: limit switch")]
    Limit {
        /// Which axis.
        axis: &'static str,
    },
    /// An axis moved by more than its accuracy since the tare.
    #[error("stage {axis} moved {moved:.4} {unit} since the tare (accuracy {accuracy:.4})")]
    Motion {
        /// Which axis.
        axis: &'static str,
        /// How far, in the unit named.
        moved: f64,
        /// Its accuracy, in the unit named.
        accuracy: f64,
        /// mm or deg.
        unit: &'static str,
    },
    /// No status within the allowed age.
    #[error("stage status lost: none for {age_s:.3} s (allowed {max_age_s:.3} s)")]
    LostStatus {
        /// Since the last status (or the arming), in s.
        age_s: f64,
        /// The allowed age, in s.
        max_age_s: f64,
    },
}

impl StageStop {
    /// Short name, as in reports.
    pub fn name(&self) -> &'static str {
        match self {
            StageStop::Alarm { .. } => "stage_alarm",
            StageStop::Limit { .. } => "stage_limit",
            StageStop::Motion { .. } => "stage_motion",
            StageStop::LostStatus { .. } => "stage_status_lost",
        }
    }
}

/// The stage watch.
#[derive(Clone, Debug)]
pub struct StageWatch {
    axes: [StageAxisModel; 5],
    max_age: f64,
    /// Where the stages were at the tare, and when the watch was armed.
    armed: Option<(StageJoints, f64)>,
    last_status_t: f64,
    tripped: Option<StageStop>,
}

impl StageWatch {
    /// A disarmed watch over `axes`, allowing `max_status_age` (s) between statuses: the
    /// status period and the link's latency, a few times over.
    pub fn new(axes: [StageAxisModel; 5], max_status_age: f64) -> Self {
        Self {
            axes,
            max_age: max_status_age,
            armed: None,
            last_status_t: 0.0,
            tripped: None,
        }
    }

    /// Arms the watch at the tare, at `now` (s), on the stages' position then.
    pub fn arm(&mut self, now: f64, at: &StageStatus) {
        self.armed = Some((at.position, now));
        self.last_status_t = now;
        self.tripped = None;
    }

    /// Disarms it (the needle is out).
    pub fn disarm(&mut self) {
        self.armed = None;
        self.tripped = None;
    }

    /// The stop it latched, if any.
    pub fn tripped(&self) -> Option<StageStop> {
        self.tripped
    }

    /// One cycle at `now` (s) with the newest status, if one came: the stop latched, if any
    /// (none while disarmed).
    pub fn check(&mut self, now: f64, status: Option<&StageStatus>) -> Option<StageStop> {
        let (reference, _) = self.armed?;
        if self.tripped.is_some() {
            return self.tripped;
        }
        self.tripped = match status {
            Some(s) => {
                self.last_status_t = now;
                self.judge(&reference, s)
            }
            None if !(now - self.last_status_t <= self.max_age) => Some(StageStop::LostStatus {
                age_s: now - self.last_status_t,
                max_age_s: self.max_age,
            }),
            None => None,
        };
        self.tripped
    }

    fn judge(&self, reference: &StageJoints, s: &StageStatus) -> Option<StageStop> {
        if let StageMotion::Alarm(code) = s.motion {
            return Some(StageStop::Alarm { code });
        }
        if let Some(axis) = s.limit_axis() {
            return Some(StageStop::Limit { axis });
        }
        for (i, a) in self.axes.iter().enumerate() {
            let moved = (s.position.axes[i] - reference.axes[i]).abs();
            // A NaN position is motion: it is not known to be still.
            if !(moved <= a.accuracy) {
                return Some(StageStop::Motion {
                    axis: STAGE_AXES[i],
                    moved: a.to_user(moved),
                    accuracy: a.to_user(a.accuracy),
                    unit: a.unit(),
                });
            }
        }
        None
    }
}
