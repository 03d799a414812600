//! One control cycle on the devices: read -> supervise -> step -> filter -> write. The only
//! code of a trial that touches the devices: it reads the sensor, the axis, the confirmation
//! channel and the stages' status (if the rig has them; the stage watch judges it from the
//! tare to the end of the withdraw and its stop goes to the supervisor), asks the
//! supervisor ([`Supervisor::check`]), tares the sensor when the controller asks, gives the
//! controller its inputs ([`Controller::step`]), has the supervisor filter what the controller
//! wants ([`Supervisor::filter`], a [`SafeCommand`]) and writes that to the feed axis, and a
//! redirection's pivot, if the supervisor passes it ([`Supervisor::filter_pivot`]), to the
//! stages. The
//! controller holds no device and no supervisor; the supervisor holds no device.

use vena_hal::confirmation::ConfirmationError;
use vena_hal::{
    AxisCommand, AxisState, Devices, FeedAxis, HwError, SensorReading, StageJoints, StageMotion,
    StageStatus,
};

use crate::controller::{Controller, ControllerConfig, CycleInputs, Phase};
use crate::safety::{OperatorInputs, SafeCommand, Supervisor};
use crate::stage_watch::StageWatch;

/// What the last cycle read and wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LastCycle {
    /// The fresh sensor sample it read, if any.
    pub reading: Option<SensorReading>,
    /// The feed axis's state, if it answered.
    pub axis: Option<AxisState>,
    /// The command it sent.
    pub command: AxisCommand,
    /// The stages' status it read, if one came.
    pub stages: Option<StageStatus>,
}

/// The controller and its supervisor, driven one cycle at a time (by [`crate::run_trial`], and
/// by tests that check the safety invariants cycle by cycle).
#[derive(Debug)]
pub struct ControlLoop {
    controller: Controller,
    supervisor: Supervisor,
    /// The stage watch, armed on the positioned pose (none without stages).
    watch: Option<StageWatch>,
    /// Whether the stages were held after the supervisor tripped.
    stages_held: bool,
    last: LastCycle,
    /// The stages' answer to the pivot asked in the last cycle, for this one's inputs.
    pivoted: Option<bool>,
}

impl ControlLoop {
    /// A loop starting at `now` with the axis at `start_position` (m); the supervisor's depth
    /// limit from [`ControllerConfig::depth_limit`], its watchdog counting from `now`.
    pub fn new(
        config: ControllerConfig,
        start_position: f64,
        now: f64,
    ) -> Result<Self, vena_detect::ConfigError> {
        Ok(Self {
            controller: Controller::new(config, start_position, now)?,
            supervisor: Supervisor::new(config.safety, config.depth_limit(start_position), now),
            watch: None,
            stages_held: false,
            last: LastCycle::default(),
            pivoted: None,
        })
    }

    /// Watches the stages from `now` (the tare) on, still at `at` (the pose the positioning
    /// reached), with `watch`'s axes and status age.
    pub fn watch_stages(&mut self, mut watch: StageWatch, now: f64, at: StageJoints) {
        watch.arm(
            now,
            &StageStatus {
                t: now,
                position: at,
                motion: StageMotion::Idle,
                limit_pins: 0,
            },
        );
        self.watch = Some(watch);
    }

    /// The stage watch, if the stages are watched.
    pub fn stage_watch(&self) -> Option<&StageWatch> {
        self.watch.as_ref()
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The controller, to make room in its log before the trial ([`Controller::reserve`]).
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// The supervisor.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// What the last cycle read and wrote.
    pub fn last_cycle(&self) -> &LastCycle {
        &self.last
    }

    /// The controller, the trial over.
    pub fn into_controller(self) -> Controller {
        self.controller
    }

    /// One cycle at time `now` on `devices`; returns the command sent.
    pub fn cycle(
        &mut self,
        now: f64,
        devices: &mut dyn Devices,
        operator: OperatorInputs,
    ) -> AxisCommand {
        // Read. A sensor that errs gives no sample: the watchdog judges it.
        let reading = devices.sensor().read(now).unwrap_or_default();
        let axis = devices.feed().read(now).ok();
        // The confirmation channel: a refused reading is none (the watchdog judges a silence),
        // a dropout or a failed link is the device's failure.
        let (confirmation, confirmation_failed) = match devices.confirmation().map(|c| c.read(now))
        {
            None | Some(Ok(None)) | Some(Err(ConfirmationError::Refused { .. })) => (None, false),
            Some(Ok(Some(r))) => (Some(r), false),
            Some(Err(_)) => (None, true),
        };
        self.supervisor.note_confirmation(if confirmation_failed {
            Err(())
        } else {
            Ok(confirmation.map(|r| r.t))
        });
        // The stages: a status that errs is none (the watch judges a silence).
        let stages = devices.stages().and_then(|s| s.status(now).ok().flatten());
        if let Some(watch) = self.watch.as_mut() {
            if self.controller.phase() == Phase::Done {
                // The needle is out: the stages may move again.
                watch.disarm();
            }
            self.supervisor
                .note_stages(watch.check(now, stages.as_ref()));
        }
        let tripped = self
            .supervisor
            .check(now, reading.as_ref(), axis.as_ref(), operator);
        // The sensor is zeroed on the controller's asking, never once the supervisor tripped.
        let tared = tripped.is_none()
            && axis.is_some()
            && self.controller.wants_tare()
            && devices.sensor().tare(now).is_ok();
        let intent = self.controller.step(&CycleInputs {
            now,
            reading,
            axis,
            tripped,
            tared,
            confirmation,
            confirmation_failed,
            pivoted: self.pivoted.take(),
        });
        if let Some(limit) = intent.depth_limit {
            self.supervisor.tighten_depth_limit(limit);
        }
        let command = self.supervisor.filter(
            intent.command,
            axis.as_ref(),
            self.controller.config().cycle,
        );
        self.controller.end_cycle(now, self.supervisor.tripped());
        // A trip holds the stages too (a feed hold), once.
        if self.supervisor.tripped().is_some()
            && !self.stages_held
            && let Some(s) = devices.stages()
        {
            self.stages_held = true;
            let _ = s.hold();
        }
        self.last = LastCycle {
            reading,
            axis,
            command: command.axis(),
            stages,
        };
        // A failed write is the axis's fault; the supervisor sees it on the next read.
        let _ = send(devices.feed(), now, command);
        // A redirection's pivot, at rest, through the supervisor; a refusal or a failure is a
        // "no" the controller reads next cycle.
        if let Some(yaw) = intent.pivot {
            let passed = self.supervisor.filter_pivot(yaw, axis.as_ref());
            self.pivoted =
                Some(passed.is_some_and(|p| devices.pivot(now, p.yaw_delta()).unwrap_or(false)));
        }
        command.axis()
    }

    /// The last command of a trial, whatever ended it: a stop, through the supervisor.
    pub fn final_stop(&self, devices: &mut dyn Devices, now: f64) -> Result<(), HwError> {
        send(devices.feed(), now, self.supervisor.stop())
    }
}

/// Writes a command the supervisor passed: the one write to the feed axis in a trial.
fn send(feed: &mut dyn FeedAxis, now: f64, command: SafeCommand) -> Result<(), HwError> {
    feed.write(now, command.axis())
}
