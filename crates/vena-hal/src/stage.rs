//! The positioning stages: five axes (x, y, z along the workspace, then the end effector's yaw
//! and pitch) that put the needle at its pose before the feed moves, and must then stay still
//! until the needle is out (issue 22). Each lab's drives implement [`Positioner`]: the
//! simulated stages of vena-rig, a Grbl / grblHAL motion controller on a serial line
//! (vena-hw), a ros2_control arm (vena-ros2).
//!
//! Units: SI, the linear axes in m and the rotary ones in rad, in the order of [`STAGE_AXES`].

use crate::{HwError, StagePose};

/// The axes' names, in the order of [`StageJoints::axes`].
pub const STAGE_AXES: [&str; 5] = ["x", "y", "z", "yaw", "pitch"];

/// A position of the five axes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageJoints {
    /// x, y, z in m (from the workspace's origin), yaw and pitch in rad.
    pub axes: [f64; 5],
}

impl StageJoints {
    /// The axes x, y, z (m), yaw, pitch (rad).
    pub fn new(x: f64, y: f64, z: f64, yaw: f64, pitch: f64) -> Self {
        Self {
            axes: [x, y, z, yaw, pitch],
        }
    }

    /// The joints of a planned pose, the needle's hub at height `z` (m).
    pub fn from_pose(pose: &StagePose, z: f64) -> Self {
        Self::new(pose.site[0], pose.site[1], z, pose.yaw, pose.pitch)
    }
}

/// What a stage controller says it is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageMotion {
    /// At rest, ready.
    Idle,
    /// Moving.
    Moving,
    /// Held (a feed hold): decelerated and stopped, the move suspended.
    Hold,
    /// In alarm: the controller stopped and refuses moves until unlocked (the code is the
    /// controller's own, 0 when it gives none).
    Alarm(u16),
    /// Homing.
    Homing,
}

/// One status report of the stages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageStatus {
    /// When it was reported, on the controller's clock, in s.
    pub t: f64,
    /// Where the axes are.
    pub position: StageJoints,
    /// What the controller is doing.
    pub motion: StageMotion,
    /// The limit switches pressed, one bit per axis in the order of [`STAGE_AXES`] (0: none).
    pub limit_pins: u8,
}

impl StageStatus {
    /// The first axis whose limit switch is pressed, if any.
    pub fn limit_axis(&self) -> Option<&'static str> {
        (0..5)
            .find(|i| self.limit_pins & (1 << i) != 0)
            .map(|i| STAGE_AXES[i])
    }
}

/// A finished move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageMove {
    /// Where the axes settled.
    pub reached: StageJoints,
    /// From the command to settled, in s.
    pub duration_s: f64,
}

impl StageMove {
    /// The error of each axis from `target` (m, rad).
    pub fn errors(&self, target: &StageJoints) -> [f64; 5] {
        std::array::from_fn(|i| self.reached.axes[i] - target.axes[i])
    }
}

/// Why a move did not end at its target: each a reason of its own.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The target is outside an axis's travel (nothing moved).
    #[error("stage {axis}: the target {target} is outside its travel {min}..{max} ({unit})")]
    OutOfTravel {
        /// Which axis.
        axis: &'static str,
        /// The target, in the unit named.
        target: f64,
        /// The lowest reachable.
        min: f64,
        /// The highest reachable.
        max: f64,
        /// mm or deg.
        unit: &'static str,
    },
    /// The target is not a number.
    #[error("stage {axis}: the target is not a finite number")]
    NotFinite {
        /// Which axis.
        axis: &'static str,
    },
    /// The move did not settle within its time.
    #[error(
        "stage {axis}: not settled within {timeout_s:.3} s ({error:.4} {unit} from the target, \
         accuracy {accuracy:.4})"
    )]
    Timeout {
        /// The axis farthest from its target.
        axis: &'static str,
        /// The time allowed, in s.
        timeout_s: f64,
        /// Its error, in the unit named.
        error: f64,
        /// Its accuracy, in the unit named.
        accuracy: f64,
        /// mm or deg.
        unit: &'static str,
    },
    /// The controller went into alarm during the move.
    #[error("stage controller in alarm {code}: {detail}")]
    Alarm {
        /// The controller's code.
        code: u16,
        /// What it means.
        detail: String,
    },
    /// A limit switch was hit during the move.
    #[error("stage {axis}: limit switch hit")]
    Limit {
        /// Which axis.
        axis: &'static str,
    },
    /// The move was given up and the stages held (a feed hold), on a stop raised while it ran
    /// (the operator's).
    #[error("stage move held by a stop before it reached the target")]
    Held,
    /// The controller refused the command or failed.
    #[error(transparent)]
    Hw(#[from] HwError),
}

/// A stage axis: its travel, a trapezoidal velocity profile's limits, and how closely it
/// follows and settles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageAxisModel {
    /// Reachable positions, lowest first, in m (linear) or rad (rotary).
    pub range: [f64; 2],
    /// Fastest speed, in m/s or rad/s.
    pub max_speed: f64,
    /// Acceleration, in m/s² or rad/s².
    pub acceleration: f64,
    /// Deceleration, in m/s² or rad/s².
    pub deceleration: f64,
    /// Positioning accuracy, in m or rad: a settled axis is within it of its target, and a
    /// still one does not move by more.
    pub accuracy: f64,
    /// Largest lag behind the command at full speed, in m or rad.
    pub following_error: f64,
    /// From the end of the commanded motion to within accuracy, in s.
    pub settle: f64,
    /// Whether it turns (rad, shown in deg) rather than slides (m, shown in mm).
    pub rotary: bool,
}

impl StageAxisModel {
    /// Checks `target` against the travel of each of `axes`, before anything moves.
    ///
    /// # Errors
    /// [`StageError::NotFinite`] or [`StageError::OutOfTravel`], naming the first axis.
    pub fn check_target(
        axes: &[StageAxisModel; 5],
        target: &StageJoints,
    ) -> Result<(), StageError> {
        for (i, a) in axes.iter().enumerate() {
            let v = target.axes[i];
            if !v.is_finite() {
                return Err(StageError::NotFinite {
                    axis: STAGE_AXES[i],
                });
            }
            if v < a.range[0] || v > a.range[1] {
                return Err(StageError::OutOfTravel {
                    axis: STAGE_AXES[i],
                    target: a.to_user(v),
                    min: a.to_user(a.range[0]),
                    max: a.to_user(a.range[1]),
                    unit: a.unit(),
                });
            }
        }
        Ok(())
    }

    /// The unit a user reads this axis in: `mm` or `deg`.
    pub fn unit(&self) -> &'static str {
        if self.rotary { "deg" } else { "mm" }
    }

    /// `v` (m or rad) in the user's unit (mm or deg).
    pub fn to_user(&self, v: f64) -> f64 {
        if self.rotary { v.to_degrees() } else { v * 1e3 }
    }

    /// The time of a trapezoidal (or triangular) move of `distance` (m or rad) from rest to
    /// rest, in s, before settling.
    pub fn move_time(&self, distance: f64) -> f64 {
        let d = distance.abs();
        let (v, a, b) = (self.max_speed, self.acceleration, self.deceleration);
        // Distance to reach full speed and to stop from it.
        let ramps = v * v / (2.0 * a) + v * v / (2.0 * b);
        if d >= ramps {
            v / a + v / b + (d - ramps) / v
        } else {
            // Triangular: the peak speed w with w²/2a + w²/2b = d.
            let w = (2.0 * d * a * b / (a + b)).sqrt();
            w / a + w / b
        }
    }

    /// Where a move of `distance` from rest is after `t` s of its profile (0 at the start,
    /// `distance` from [`StageAxisModel::move_time`] on), and its speed there: the command.
    pub fn profile(&self, distance: f64, t: f64) -> (f64, f64) {
        let sign = distance.signum();
        let d = distance.abs();
        let (a, b) = (self.acceleration, self.deceleration);
        let total = self.move_time(d);
        if t <= 0.0 {
            return (0.0, 0.0);
        }
        if t >= total {
            return (distance, 0.0);
        }
        let peak = self.max_speed.min((2.0 * d * a * b / (a + b)).sqrt());
        let t_acc = peak / a;
        let t_dec = peak / b;
        let cruise = total - t_acc - t_dec;
        let (s, v) = if t < t_acc {
            (0.5 * a * t * t, a * t)
        } else if t < t_acc + cruise {
            (0.5 * a * t_acc * t_acc + peak * (t - t_acc), peak)
        } else {
            let left = total - t;
            (d - 0.5 * b * left * left, b * left)
        };
        (sign * s, sign * v)
    }
}

/// The Cartesian and angular positioning stages (each lab's own drives).
pub trait Positioner {
    /// Moves to `target` and returns when settled there within each axis's accuracy (or with
    /// the reason it did not).
    fn move_to(&mut self, target: &StageJoints) -> Result<StageMove, StageError>;
    /// [`Positioner::move_to`], given up with a feed hold ([`StageError::Held`]) when `stop`
    /// turns true while it runs (an operator's stop during the positioning). Default: `stop`
    /// is asked once, before the move, which then runs as `move_to` runs it (a positioner
    /// whose move is not polled).
    fn move_to_unless(
        &mut self,
        target: &StageJoints,
        stop: &dyn Fn() -> bool,
    ) -> Result<StageMove, StageError> {
        if stop() {
            let _ = self.hold();
            return Err(StageError::Held);
        }
        self.move_to(target)
    }
    /// The newest status since the last call, if one arrived (never blocks): what the stage
    /// watch checks each cycle, from tare to the end of the withdraw.
    fn status(&mut self, now: f64) -> Result<Option<StageStatus>, HwError>;
    /// Holds the stages where they are (a feed hold): an operator stop, a fault.
    fn hold(&mut self) -> Result<(), HwError>;
}
