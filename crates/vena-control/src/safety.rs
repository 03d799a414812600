//! The safety supervisor: separate from the detector and the state machine, it watches every
//! cycle and can only stop. Once tripped it stays tripped (latched) and every command it passes
//! is a stop; the reason is kept.
//!
//! Checks, in this order each cycle: emergency stop, operator stop, the stage watch's stop
//! ([`crate::stage_watch`], noted before the check), sensor status bits, sensor
//! saturation, force limit, sensor watchdog (no fresh sample within `watchdog`), the
//! confirmation channel's watchdog (when it gates the stop), axis fault, and
//! the depth limit: it stops when the axis, stopping now, would come to rest past the limit
//! (`p + v * stop_latency + v^2 / (2 * deceleration)`), so the needle never ends up past it.
//!
//! Once tripped it passes only stops, with one exception: after a stage fault
//! ([`StopReason::withdraws`]) it passes a withdrawal (a negative velocity), so that the needle
//! comes out along its own axis; never a forward command.
//!
//! The feed axis is commanded only through a [`SafeCommand`], which only the supervisor makes:
//! [`Supervisor::filter`] from what the controller wants, [`Supervisor::stop`] for the runner's
//! final stop. Nothing outside this module can build one:
//!
//! ```compile_fail
//! use vena_control::{AxisCommand, SafeCommand};
//! let forward = SafeCommand { axis: AxisCommand::Velocity(0.01) };
//! ```
//!
//! ```
//! use vena_control::{AxisCommand, AxisState, SafetyLimits, Supervisor};
//! let mut supervisor = Supervisor::new(SafetyLimits::for_rate(1000.0, 3.0), 10e-3, 0.0);
//! let axis = AxisState::default();
//! let passed = supervisor.filter(AxisCommand::Velocity(0.01), Some(&axis), 1e-3);
//! assert_eq!(passed.axis(), AxisCommand::Velocity(0.01));
//! assert_eq!(supervisor.stop().axis(), AxisCommand::Stop);
//! ```

use vena_hal::{AxisCommand, AxisFault, AxisState, SensorReading, StageError};

use crate::stage_watch::{StageAxis, StageStop};

/// The supervisor's limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyLimits {
    /// Largest axial force allowed, in N (default: 1.5; the paper's peaks are about 0.23 N in
    /// vivo and 0.8 N in the phantom).
    pub max_force: f64,
    /// Longest time without a fresh sensor sample, in s (default: set from the sensor's rate:
    /// 3 sample periods).
    pub watchdog: f64,
    /// Time from a stop command to the axis decelerating, in s (default: 0.002).
    pub stop_latency: f64,
    /// Deceleration of the axis when stopping, in m/s^2 (default: 0.5).
    pub deceleration: f64,
    /// Longest time without a confirmation reading, in s, when the confirmation gates the stop
    /// (default: `None`, no channel watched; gated: [`crate::ConfirmSettings::watchdog`]).
    pub confirmation_watchdog: Option<f64>,
}

impl SafetyLimits {
    /// Where the axis comes to rest, in m, if told to stop after `extra_latency` s more:
    /// `p + v (stop_latency + extra) + v^2 / (2 deceleration)`, forward motion only.
    pub fn rest_position(&self, axis: &AxisState, extra_latency: f64) -> f64 {
        let v = axis.velocity.max(0.0);
        axis.position + v * (self.stop_latency + extra_latency) + v * v / (2.0 * self.deceleration)
    }

    /// Limits for a sensor sampling at `rate_hz`, with a watchdog of `periods` sample periods.
    pub fn for_rate(rate_hz: f64, periods: f64) -> Self {
        Self {
            max_force: 1.5,
            watchdog: periods / rate_hz,
            stop_latency: 0.002,
            deceleration: 0.5,
            confirmation_watchdog: None,
        }
    }
}

/// Largest pivot of one redirection the supervisor passes, in rad (0.2: 11.5 deg; a
/// redirection moves the tip by a vessel's radius at a lever of mm, a few degrees).
pub const MAX_PIVOT: f64 = 0.2;

/// A pivot the supervisor passed ([`Supervisor::filter_pivot`]); nothing else makes one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafePivot {
    yaw_delta: f64,
}

impl SafePivot {
    /// The yaw about the skin puncture, in rad.
    pub fn yaw_delta(&self) -> f64 {
        self.yaw_delta
    }
}

/// Why the feed was stopped.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StopReason {
    /// The detector saw the vessel entry (not an abort).
    VesselEntered,
    /// No entry by the end of the expected depth window: the vessel is not on the path or rolled
    /// away (the controller's, not an abort of the supervisor's).
    NoEntryInWindow {
        /// Feed past contact when it stopped, in mm.
        feed_mm: f64,
    },
    /// No skin contact where it was expected.
    NoContact,
    /// Before the entry the axial force pulled instead of resisting (below minus the contact
    /// force): the sensor is mounted, or was tared, the wrong way round.
    ReversedForce {
        /// The force seen, in N.
        force_n: f64,
    },
    /// Emergency stop.
    EStop,
    /// The operator stopped the trial.
    OperatorStop,
    /// The sensor reported an error.
    SensorStatus {
        /// The status bits.
        bits: u32,
    },
    /// An axis of the sensor saturated.
    SensorSaturated,
    /// The axial force passed the limit.
    ForceLimit {
        /// The force seen, in N.
        force_n: f64,
    },
    /// No fresh sensor sample within the watchdog.
    SensorTimeout {
        /// Age of the last fresh sample, in s.
        age_s: f64,
    },
    /// The feed axis reported a fault.
    AxisFault {
        /// Whether it stopped answering (else a drive fault).
        no_reply: bool,
    },
    /// The confirmation channel that gates the stop fell silent past its watchdog, or failed.
    ConfirmationTimeout {
        /// Age of its last reading, in s.
        age_s: f64,
    },
    /// Stopping any later would put the needle past the depth limit.
    DepthLimit {
        /// Where the axis would have come to rest, in mm of axis position.
        predicted_mm: f64,
    },
    /// The planned pose is outside an axis's travel, or not a number: nothing moved.
    PoseUnreachable {
        /// The first axis out of its travel.
        axis: StageAxis,
    },
    /// The stages did not settle at the planned pose within their time.
    PositioningTimeout {
        /// The axis farthest from its target.
        axis: StageAxis,
    },
    /// The stages said they settled, but an axis is farther than its accuracy from the pose.
    PoseNotReached {
        /// The axis.
        axis: StageAxis,
        /// Its error, in mm (x, y, z) or deg (yaw, pitch).
        error: f64,
    },
    /// The positioning was held by the operator's stop before it reached the pose.
    PositioningHeld,
    /// The stage controller went into alarm (during the positioning, or from the tare on).
    StageAlarm {
        /// Its code (0: none given).
        code: u16,
    },
    /// A stage's limit switch closed (during the positioning, or from the tare on).
    StageLimit {
        /// The axis.
        axis: StageAxis,
    },
    /// A stage moved by more than its accuracy from where it was at the tare.
    StageMotion {
        /// The axis.
        axis: StageAxis,
        /// How far, in mm (x, y, z) or deg (yaw, pitch).
        moved: f64,
        /// Its accuracy, in the same unit.
        accuracy: f64,
    },
    /// No stage status within the allowed age, from the tare on.
    StageStatusLost {
        /// Since the last status, in s.
        age_s: f64,
    },
    /// The stage controller failed or refused a command (its link, its reply).
    StageDevice,
}

impl StopReason {
    /// Whether this stop is an abort (everything but the entry and the no-entry decision).
    pub fn is_abort(&self) -> bool {
        !matches!(
            self,
            StopReason::VesselEntered | StopReason::NoEntryInWindow { .. }
        )
    }

    /// Short name, as in reports.
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::VesselEntered => "vessel_entered",
            StopReason::NoEntryInWindow { .. } => "no_entry_in_window",
            StopReason::NoContact => "no_contact",
            StopReason::ReversedForce { .. } => "reversed_force",
            StopReason::EStop => "e_stop",
            StopReason::OperatorStop => "operator_stop",
            StopReason::SensorStatus { .. } => "sensor_status",
            StopReason::SensorSaturated => "sensor_saturated",
            StopReason::ForceLimit { .. } => "force_limit",
            StopReason::SensorTimeout { .. } => "sensor_timeout",
            StopReason::AxisFault { .. } => "axis_fault",
            StopReason::ConfirmationTimeout { .. } => "confirmation_timeout",
            StopReason::DepthLimit { .. } => "depth_limit",
            StopReason::PoseUnreachable { .. } => "pose_unreachable",
            StopReason::PositioningTimeout { .. } => "positioning_timeout",
            StopReason::PoseNotReached { .. } => "pose_not_reached",
            StopReason::PositioningHeld => "positioning_held",
            StopReason::StageAlarm { .. } => "stage_alarm",
            StopReason::StageLimit { .. } => "stage_limit",
            StopReason::StageMotion { .. } => "stage_motion",
            StopReason::StageStatusLost { .. } => "stage_status_lost",
            StopReason::StageDevice => "stage_device",
        }
    }

    /// Whether, once the feed is at rest, the needle withdraws along its own axis: after a
    /// stage fault from the tare on (the stages may no longer hold the needle where the
    /// insertion put it; the feed's own axis is still known). Every other stop holds the
    /// needle where it stopped.
    pub fn withdraws(&self) -> bool {
        matches!(
            self,
            StopReason::StageAlarm { .. }
                | StopReason::StageLimit { .. }
                | StopReason::StageMotion { .. }
                | StopReason::StageStatusLost { .. }
                | StopReason::StageDevice
        )
    }

    /// The reason of a positioning that did not end at its pose.
    pub fn of_stage_error(e: &StageError) -> StopReason {
        let axis = StageAxis::named;
        match e {
            StageError::OutOfTravel { axis: a, .. } | StageError::NotFinite { axis: a } => {
                StopReason::PoseUnreachable { axis: axis(a) }
            }
            StageError::Timeout { axis: a, .. } => StopReason::PositioningTimeout { axis: axis(a) },
            StageError::Alarm { code, .. } => StopReason::StageAlarm { code: *code },
            StageError::Limit { axis: a } => StopReason::StageLimit { axis: axis(a) },
            StageError::Held => StopReason::PositioningHeld,
            StageError::Hw(_) => StopReason::StageDevice,
        }
    }
}

impl From<StageStop> for StopReason {
    /// The stage watch's stop, as the supervisor trips on it.
    fn from(s: StageStop) -> StopReason {
        match s {
            StageStop::Alarm { code } => StopReason::StageAlarm { code },
            StageStop::Limit { axis } => StopReason::StageLimit {
                axis: StageAxis::named(axis),
            },
            StageStop::Motion {
                axis,
                moved,
                accuracy,
                ..
            } => StopReason::StageMotion {
                axis: StageAxis::named(axis),
                moved,
                accuracy,
            },
            StageStop::LostStatus { age_s, .. } => StopReason::StageStatusLost { age_s },
        }
    }
}

/// A command for the feed axis that the supervisor passed: the only command the runner writes
/// to the axis. Only the supervisor makes one (its field is private; see the module's doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafeCommand {
    axis: AxisCommand,
}

impl SafeCommand {
    /// The axis command it carries.
    pub fn axis(&self) -> AxisCommand {
        self.axis
    }
}

/// The operator's inputs this cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OperatorInputs {
    /// The operator asks to stop.
    pub stop: bool,
    /// The emergency stop is pressed.
    pub e_stop: bool,
}

/// The supervisor.
#[derive(Clone, Debug)]
pub struct Supervisor {
    limits: SafetyLimits,
    depth_limit: f64,
    last_fresh_t: f64,
    last_confirmation_t: f64,
    confirmation_failed: bool,
    stage_stop: Option<StageStop>,
    tripped: Option<StopReason>,
}

impl Supervisor {
    /// A supervisor started at `now` (the watchdog counts from then) that keeps the axis before
    /// position `depth_limit` (m).
    pub fn new(limits: SafetyLimits, depth_limit: f64, now: f64) -> Self {
        Self {
            limits,
            depth_limit,
            last_fresh_t: now,
            last_confirmation_t: now,
            confirmation_failed: false,
            stage_stop: None,
            tripped: None,
        }
    }

    /// This cycle's stage watch, read before [`Supervisor::check`]: the stop it latched, if
    /// any (none while it is disarmed or the rig has no stages).
    pub fn note_stages(&mut self, stop: Option<StageStop>) {
        if self.stage_stop.is_none() {
            self.stage_stop = stop;
        }
    }

    /// The limits.
    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    /// The axis position the needle may not pass, in m.
    pub fn depth_limit(&self) -> f64 {
        self.depth_limit
    }

    /// Tightens the depth limit (it can never be moved deeper).
    pub fn tighten_depth_limit(&mut self, limit: f64) {
        if limit < self.depth_limit {
            self.depth_limit = limit;
        }
    }

    /// Why it tripped, if it did.
    pub fn tripped(&self) -> Option<StopReason> {
        self.tripped
    }

    /// This cycle's confirmation channel, read before [`Supervisor::check`]: a reading measured
    /// at `Ok(Some(t))` (s), none (`Ok(None)`), or the device's failure (`Err(())`: its own
    /// watchdog, its link). Watched only when the limits have a
    /// [`SafetyLimits::confirmation_watchdog`].
    pub fn note_confirmation(&mut self, reading: Result<Option<f64>, ()>) {
        match reading {
            Ok(Some(t)) => self.last_confirmation_t = self.last_confirmation_t.max(t),
            Ok(None) => {}
            Err(()) => self.confirmation_failed = true,
        }
    }

    /// Checks this cycle's inputs; returns the reason if it trips now or has tripped before.
    pub fn check(
        &mut self,
        now: f64,
        reading: Option<&SensorReading>,
        axis: Option<&AxisState>,
        inputs: OperatorInputs,
    ) -> Option<StopReason> {
        if self.tripped.is_none() {
            self.tripped = self.first_violation(now, reading, axis, inputs);
        }
        self.tripped
    }

    fn first_violation(
        &mut self,
        now: f64,
        reading: Option<&SensorReading>,
        axis: Option<&AxisState>,
        inputs: OperatorInputs,
    ) -> Option<StopReason> {
        if inputs.e_stop {
            return Some(StopReason::EStop);
        }
        if inputs.stop {
            return Some(StopReason::OperatorStop);
        }
        if let Some(stop) = self.stage_stop {
            return Some(stop.into());
        }
        // Every record since the last cycle: the reading's own and those its batch stands for.
        if let Some(r) = reading {
            if r.any_status_bits() != 0 {
                return Some(StopReason::SensorStatus {
                    bits: r.any_status_bits(),
                });
            }
            if r.any_saturated() {
                return Some(StopReason::SensorSaturated);
            }
            let f = r.peak_axial_n();
            if !f.is_finite() || f.abs() >= self.limits.max_force {
                return Some(StopReason::ForceLimit { force_n: f });
            }
            self.last_fresh_t = self.last_fresh_t.max(r.t);
        }
        let age = now - self.last_fresh_t;
        if age > self.limits.watchdog {
            return Some(StopReason::SensorTimeout { age_s: age });
        }
        if let Some(watchdog) = self.limits.confirmation_watchdog {
            let age = now - self.last_confirmation_t;
            if self.confirmation_failed || age > watchdog || age.is_nan() {
                return Some(StopReason::ConfirmationTimeout { age_s: age });
            }
        }
        let Some(axis) = axis else {
            return Some(StopReason::AxisFault { no_reply: true });
        };
        if let Some(fault) = axis.fault {
            return Some(StopReason::AxisFault {
                no_reply: fault == AxisFault::NoReply,
            });
        }
        let predicted = self.limits.rest_position(axis, 0.0);
        if predicted >= self.depth_limit {
            return Some(StopReason::DepthLimit {
                predicted_mm: predicted * 1e3,
            });
        }
        None
    }

    /// A stop, whatever happened: the runner's last command of a trial.
    pub fn stop(&self) -> SafeCommand {
        SafeCommand {
            axis: AxisCommand::Stop,
        }
    }

    /// The command to send: a stop once tripped (or the controller's withdrawal, after a stage
    /// fault: [`StopReason::withdraws`]), the controller's `wanted` otherwise. A forward
    /// command that would bring the needle to rest past the depth limit if it ran for one more
    /// cycle of `cycle` s trips the supervisor and is a stop.
    pub fn filter(
        &mut self,
        wanted: AxisCommand,
        axis: Option<&AxisState>,
        cycle: f64,
    ) -> SafeCommand {
        SafeCommand {
            axis: self.pass(wanted, axis, cycle),
        }
    }

    /// The pivot of the needle about its skin puncture to send the stages (a redirection's,
    /// [`crate::feed_forward`]), if it may go: not once tripped, only with the feed axis
    /// answering and at rest, and only a finite yaw within [`MAX_PIVOT`]. A refused pivot does
    /// not trip the supervisor: the controller stops the insertion instead.
    pub fn filter_pivot(&self, yaw_delta: f64, axis: Option<&AxisState>) -> Option<SafePivot> {
        let at_rest = axis.is_some_and(|a| a.velocity.abs() < crate::controller::AT_REST);
        (self.tripped.is_none() && at_rest && yaw_delta.is_finite() && yaw_delta.abs() <= MAX_PIVOT)
            .then_some(SafePivot { yaw_delta })
    }

    fn pass(&mut self, command: AxisCommand, axis: Option<&AxisState>, cycle: f64) -> AxisCommand {
        if let Some(reason) = self.tripped {
            return match command {
                AxisCommand::Velocity(v) if v < 0.0 && reason.withdraws() => command,
                _ => AxisCommand::Stop,
            };
        }
        if let (AxisCommand::Velocity(v), Some(axis)) = (command, axis)
            && v > 0.0
        {
            let ahead = AxisState {
                position: axis.position + axis.velocity.max(v) * cycle,
                velocity: axis.velocity.max(v),
                fault: None,
            };
            let predicted = self.limits.rest_position(&ahead, 0.0);
            if predicted >= self.depth_limit {
                self.tripped = Some(StopReason::DepthLimit {
                    predicted_mm: predicted * 1e3,
                });
                return AxisCommand::Stop;
            }
        }
        command
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vena_hal::{SensorStatus, Wrench};

    fn reading(t: f64, f: f64) -> SensorReading {
        SensorReading {
            t,
            sequence: 1,
            wrench: Wrench {
                force: [0.0, 0.0, f],
                torque: [0.0; 3],
                saturated: false,
            },
            status: SensorStatus::default(),
            batch: Default::default(),
        }
    }

    #[test]
    fn a_record_hidden_in_the_batch_trips_the_supervisor() {
        let new = || Supervisor::new(SafetyLimits::for_rate(7000.0, 3.0), 10e-3, 0.0);
        let axis = AxisState::default();
        let check = |s: &mut Supervisor, r: &SensorReading| {
            s.check(0.001, Some(r), Some(&axis), OperatorInputs::default())
        };
        // The newest record reads 0.1 N; one before it, in the same cycle, 2 N (the limit 1.5).
        let mut r = reading(0.001, 0.1);
        r.batch.add(0.1, false, 0);
        assert_eq!(check(&mut new(), &r), None);
        r.batch.add(2.0, false, 0);
        r.batch.add(0.1, false, 0);
        assert_eq!(
            check(&mut new(), &r),
            Some(StopReason::ForceLimit { force_n: 2.0 })
        );
        // A pull as large, a NaN, a saturated record, a status error anywhere in it: each trips.
        let mut pull = reading(0.001, 0.1);
        pull.batch.add(-1.6, false, 0);
        assert_eq!(
            check(&mut new(), &pull),
            Some(StopReason::ForceLimit { force_n: -1.6 })
        );
        let mut nan = reading(0.001, 0.1);
        nan.batch.add(f64::NAN, false, 0);
        nan.batch.add(0.2, false, 0);
        assert!(matches!(
            check(&mut new(), &nan),
            Some(StopReason::ForceLimit { force_n }) if force_n.is_nan()
        ));
        let mut saturated = reading(0.001, 0.1);
        saturated.batch.add(0.1, true, 0);
        assert_eq!(
            check(&mut new(), &saturated),
            Some(StopReason::SensorSaturated)
        );
        let mut error = reading(0.001, 0.1);
        error.batch.add(0.1, false, 0x8000_0000);
        assert_eq!(
            check(&mut new(), &error),
            Some(StopReason::SensorStatus { bits: 0x8000_0000 })
        );
    }

    fn axis(position: f64, velocity: f64) -> AxisState {
        AxisState {
            position,
            velocity,
            fault: None,
        }
    }

    fn supervisor() -> Supervisor {
        Supervisor::new(SafetyLimits::for_rate(1000.0, 3.0), 10e-3, 0.0)
    }

    #[test]
    fn each_check_trips_with_its_reason_and_latches() {
        let ok = OperatorInputs::default();
        let a = axis(1e-3, 0.01);
        let mut s = supervisor();
        assert_eq!(
            s.check(0.001, Some(&reading(0.001, 0.2)), Some(&a), ok),
            None
        );
        assert_eq!(
            s.filter(AxisCommand::Velocity(0.01), Some(&a), 1e-3).axis(),
            AxisCommand::Velocity(0.01)
        );
        let e_stop = OperatorInputs { e_stop: true, ..ok };
        assert_eq!(
            s.check(0.002, None, Some(&a), e_stop),
            Some(StopReason::EStop)
        );
        // Latched: healthy inputs later change nothing.
        assert_eq!(
            s.check(0.003, Some(&reading(0.003, 0.1)), Some(&a), ok),
            Some(StopReason::EStop)
        );
        assert_eq!(
            s.filter(AxisCommand::Velocity(-0.01), Some(&a), 1e-3)
                .axis(),
            AxisCommand::Stop
        );

        let stop = OperatorInputs { stop: true, ..ok };
        assert_eq!(
            supervisor().check(0.001, None, Some(&a), stop),
            Some(StopReason::OperatorStop)
        );
        let over = supervisor().check(0.001, Some(&reading(0.001, 1.6)), Some(&a), ok);
        assert!(
            matches!(over, Some(StopReason::ForceLimit { .. })),
            "{over:?}"
        );
        let mut bad = reading(0.001, 0.1);
        bad.status.bits = 0x8000_0000;
        assert!(matches!(
            supervisor().check(0.001, Some(&bad), Some(&a), ok),
            Some(StopReason::SensorStatus { bits: 0x8000_0000 })
        ));
        bad.status = SensorStatus {
            bits: 0,
            saturated: true,
        };
        assert_eq!(
            supervisor().check(0.001, Some(&bad), Some(&a), ok),
            Some(StopReason::SensorSaturated)
        );
        // Watchdog: 3 periods at 1 kHz.
        let mut w = supervisor();
        assert_eq!(
            w.check(0.001, Some(&reading(0.001, 0.1)), Some(&a), ok),
            None
        );
        assert_eq!(w.check(0.0039, None, Some(&a), ok), None);
        assert!(matches!(
            w.check(0.0041, None, Some(&a), ok),
            Some(StopReason::SensorTimeout { .. })
        ));
        let faulty = AxisState {
            fault: Some(AxisFault::Drive),
            ..a
        };
        assert_eq!(
            supervisor().check(0.001, Some(&reading(0.001, 0.1)), Some(&faulty), ok),
            Some(StopReason::AxisFault { no_reply: false })
        );
        assert_eq!(
            supervisor().check(0.001, Some(&reading(0.001, 0.1)), None, ok),
            Some(StopReason::AxisFault { no_reply: true })
        );
    }

    #[test]
    fn the_depth_limit_counts_the_stopping_distance() {
        let ok = OperatorInputs::default();
        let limits = SafetyLimits::for_rate(1000.0, 3.0);
        // At 10 mm/s: 2 ms latency (0.02 mm) + v^2 / 2a (0.1 mm) = 0.12 mm to rest.
        let mut s = Supervisor::new(limits, 10e-3, 0.0);
        assert_eq!(
            s.check(
                0.001,
                Some(&reading(0.001, 0.1)),
                Some(&axis(9.87e-3, 0.01)),
                ok
            ),
            None
        );
        assert!(matches!(
            s.check(
                0.002,
                Some(&reading(0.002, 0.1)),
                Some(&axis(9.89e-3, 0.01)),
                ok
            ),
            Some(StopReason::DepthLimit { .. })
        ));
        // The limit only tightens.
        let mut s = Supervisor::new(limits, 10e-3, 0.0);
        s.tighten_depth_limit(12e-3);
        assert_eq!(s.depth_limit(), 10e-3);
        s.tighten_depth_limit(8e-3);
        assert_eq!(s.depth_limit(), 8e-3);
        // A forward command that would end past it trips the supervisor.
        assert_eq!(
            s.filter(AxisCommand::Velocity(0.01), Some(&axis(7.9e-3, 0.01)), 1e-3)
                .axis(),
            AxisCommand::Stop
        );
        assert!(matches!(s.tripped(), Some(StopReason::DepthLimit { .. })));
    }
}
