//! The insertion state machine (paper Fig. 4): positioning -> tare -> approach until contact ->
//! insertion with the detector armed -> vessel entered (stop) -> hold -> withdraw -> done, under
//! the safety supervisor, which can only stop. One [`Controller::cycle`] is one read -> update ->
//! write pass.

use vena_detect::{DetectorConfig, DetectorKind, EntryDetector, EntryEvent, ForceSample};

use crate::robot::Plan;
use crate::safety::{OperatorInputs, SafetyLimits, StopReason, Supervisor};
use vena_hal::{AxisCommand, AxisState, Devices, SensorReading};

/// Where the state machine is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The stages move to the planned pose (done before the first cycle on the simulated rig).
    Positioning,
    /// Zeroing the sensor, needle in the air.
    Tare,
    /// Feeding until the skin is touched.
    Approach,
    /// Feeding with the detector armed.
    Insertion,
    /// Entry seen: advancing the planned distance that takes the tip through the wall.
    Advance,
    /// The detector fired (or the entry window ended): stopping.
    Stopping,
    /// At rest, needle in place.
    Hold,
    /// Withdrawing to the start.
    Withdraw,
    /// Finished.
    Done,
    /// Stopped by the supervisor: a safe state, with its reason.
    Aborted,
}

impl Phase {
    /// Name as written in traces.
    pub fn as_str(&self) -> &'static str {
        match self {
            Phase::Positioning => "positioning",
            Phase::Tare => "tare",
            Phase::Approach => "approach",
            Phase::Insertion => "insertion",
            Phase::Advance => "advance",
            Phase::Stopping => "stopping",
            Phase::Hold => "hold",
            Phase::Withdraw => "withdraw",
            Phase::Done => "done",
            Phase::Aborted => "aborted",
        }
    }
}

/// The controller's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// The planned insertion.
    pub plan: Plan,
    /// Insertion speed, in m/s (default from the profile: the paper's 10 mm/s).
    pub speed: f64,
    /// Planned axis travel to skin contact, in m.
    pub approach: f64,
    /// Extra travel allowed past the planned contact before giving up, in m (default: 2 mm).
    pub contact_margin: f64,
    /// Axial force that marks skin contact, in N (default: 0.04, three sensor counts).
    pub contact_force: f64,
    /// Feed after the detection before stopping, in m, as (least, most) (default: 0.3 and 3 mm).
    /// Between the two the needle is aimed at the planned vein centre, the point farthest from
    /// both walls: the rupture leaves the tip within the wall's thickness, and the bevel must be
    /// in the lumen. (0, 0) stops on the detection, as the paper's robot did.
    pub entry_advance: (f64, f64),
    /// Feed past the planned vein centre where the controller stops if no entry was seen, in m
    /// (default: 0.5 mm): the vessel is not where planned or rolled away.
    pub entry_window: f64,
    /// Feed past the planned vein centre that the supervisor never lets the needle pass, in m
    /// (default: 2 mm).
    pub depth_margin: f64,
    /// How long to hold the needle in place after entry, in s (default: 0.5, the trial
    /// settings').
    pub hold: f64,
    /// Withdrawal speed, in m/s (default: 10 mm/s).
    pub withdraw_speed: f64,
    /// Whether to withdraw after the hold (default: true).
    pub withdraw: bool,
    /// The entry detector.
    pub detector: DetectorKind,
    /// The supervisor's limits.
    pub safety: SafetyLimits,
    /// Control cycle, in s (default: 1 ms).
    pub cycle: f64,
}

/// One fresh sensor sample as the controller logged it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedSample {
    /// When it was sampled, in s.
    pub t: f64,
    /// The feed axis's position then, in m.
    pub position: f64,
    /// The axial force, in N (positive: resistance).
    pub axial: f64,
    /// The controller's phase.
    pub phase: Phase,
}

/// A moment of the trial and where the feed axis was: skin contact, rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisMark {
    /// When, in s.
    pub t: f64,
    /// The feed axis's position, in m.
    pub position: f64,
}

/// The peak of the axial force a trial is measured from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// The force, in N.
    pub force: f64,
    /// When, in s.
    pub t: f64,
}

/// A phase entered, and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// When, in s.
    pub t: f64,
    /// The phase entered.
    pub phase: Phase,
}

/// What happened in a trial, as the controller saw it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControllerLog {
    /// Each fresh sample.
    pub samples: Vec<LoggedSample>,
    /// Skin contact.
    pub contact: Option<AxisMark>,
    /// The detector's event.
    pub detection: Option<EntryEvent>,
    /// Axis position at the detection, in m.
    pub detection_position: Option<f64>,
    /// Axis position the controller meant the needle to rest at, in m.
    pub intended_rest: Option<f64>,
    /// When the stop was commanded (detection, window end or abort), in s.
    pub stop_commanded_t: Option<f64>,
    /// When the axis came to rest after the stop, and where.
    pub rest: Option<AxisMark>,
    /// Why the feed stopped.
    pub stop_reason: Option<StopReason>,
    /// Each phase entered.
    pub transitions: Vec<Transition>,
    /// Why the supervisor tripped, if it did (also after an entry's stop, in the hold).
    pub abort: Option<StopReason>,
}

impl ControllerLog {
    /// The log with every time measured from `origin` (s) instead: for a real-time run whose
    /// clock started before the trial.
    pub fn from_origin(&self, origin: f64) -> ControllerLog {
        let mut log = self.clone();
        for s in &mut log.samples {
            s.t -= origin;
        }
        for t in &mut log.transitions {
            t.t -= origin;
        }
        if let Some(c) = log.contact.as_mut() {
            c.t -= origin;
        }
        if let Some(e) = log.detection.as_mut() {
            e.t_s -= origin;
            e.peak_t_s -= origin;
        }
        if let Some(t) = log.stop_commanded_t.as_mut() {
            *t -= origin;
        }
        if let Some(r) = log.rest.as_mut() {
            r.t -= origin;
        }
        log
    }

    /// The peak the detector saw when it fired; without a detection, the largest axial force
    /// up to the stop.
    pub fn peak(&self) -> Option<Peak> {
        let stop_t = self.stop_commanded_t.unwrap_or(f64::INFINITY);
        let detected = self.detection.map(|e| Peak {
            force: e.peak_force_n,
            t: e.peak_t_s,
        });
        detected.or_else(|| {
            self.samples
                .iter()
                .filter(|s| s.t <= stop_t)
                .map(|s| Peak {
                    force: s.axial,
                    t: s.t,
                })
                .fold(None, |best: Option<Peak>, x| match best {
                    Some(b) if b.force >= x.force => Some(b),
                    _ => Some(x),
                })
        })
    }

    /// With a detection: the drop from [`ControllerLog::peak`] to the lowest force before rest,
    /// in percent ([`vena_detect::drop_pct`]: 0..100).
    pub fn drop_pct(&self) -> Option<f64> {
        let rest_t = self.rest.map_or(f64::INFINITY, |r| r.t);
        match (self.peak(), self.detection) {
            (Some(Peak { force: p, t: tp }), Some(_)) if p > 0.0 => {
                let low = self
                    .samples
                    .iter()
                    .filter(|s| s.t > tp && s.t <= rest_t)
                    .map(|s| s.axial)
                    .fold(f64::INFINITY, f64::min);
                low.is_finite().then(|| vena_detect::drop_pct(p, low))
            }
            _ => None,
        }
    }
}

/// The insertion controller.
pub struct Controller {
    config: ControllerConfig,
    phase: Phase,
    supervisor: Supervisor,
    detector: Box<dyn EntryDetector>,
    start_position: f64,
    hold_until: f64,
    /// Sine of the planned pitch: feed to vertical depth.
    sin_pitch: f64,
    last: LastCycle,
    /// What happened.
    pub log: ControllerLog,
}

/// What the last cycle read and wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LastCycle {
    /// The fresh sensor sample it read, if any.
    pub reading: Option<SensorReading>,
    /// The feed axis's state, if it answered.
    pub axis: Option<AxisState>,
    /// The command it sent.
    pub command: AxisCommand,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("phase", &self.phase)
            .field("detector", &self.detector.name())
            .finish_non_exhaustive()
    }
}

/// Speeds below this count as at rest, in m/s.
const AT_REST: f64 = 1e-6;

impl Controller {
    /// A controller starting at `now` with the axis at `start_position` (m).
    pub fn new(
        config: ControllerConfig,
        start_position: f64,
        now: f64,
    ) -> Result<Self, vena_detect::ConfigError> {
        let detector = config.detector.build(&DetectorConfig {
            planned_depth_m: Some(config.plan.wall_depth),
        })?;
        // The deepest the needle may ever go: the latest acceptable contact plus the plan and its
        // margin; tightened to the actual contact's once the skin is touched.
        let supervisor = Supervisor::new(
            config.safety,
            start_position
                + config.approach
                + config.contact_margin
                + config.plan.centre_feed
                + config.depth_margin,
            now,
        );
        Ok(Self {
            config,
            phase: Phase::Tare,
            supervisor,
            detector,
            start_position,
            hold_until: f64::INFINITY,
            sin_pitch: config.plan.pose.pitch.sin(),
            last: LastCycle::default(),
            log: ControllerLog {
                transitions: vec![Transition {
                    t: now,
                    phase: Phase::Tare,
                }],
                ..ControllerLog::default()
            },
        })
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// What the last cycle read and wrote.
    pub fn last_cycle(&self) -> &LastCycle {
        &self.last
    }

    /// The controller's settings.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The supervisor.
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// Whether the trial is over: done, or aborted and at rest.
    pub fn finished(&self) -> bool {
        match self.phase {
            Phase::Done => true,
            Phase::Aborted => self.log.rest.is_some(),
            _ => false,
        }
    }

    /// One read -> update -> write cycle at time `now`; returns the command sent.
    pub fn cycle(
        &mut self,
        now: f64,
        devices: &mut dyn Devices,
        inputs: OperatorInputs,
    ) -> AxisCommand {
        // Read. A sensor that errs gives no sample: the watchdog judges it.
        let reading = devices.sensor().read(now).unwrap_or_default();
        let axis = devices.feed().read(now).ok();
        // Update: the supervisor first, then the state machine.
        let tripped = self
            .supervisor
            .check(now, reading.as_ref(), axis.as_ref(), inputs);
        let wanted = match tripped {
            Some(reason) if self.phase != Phase::Aborted => {
                self.abort(now, reason);
                AxisCommand::Stop
            }
            Some(_) => AxisCommand::Stop,
            None => self.update(now, reading.as_ref(), axis.as_ref(), devices),
        };
        if let (Some(r), Some(a)) = (reading.as_ref(), axis.as_ref()) {
            self.log.samples.push(LoggedSample {
                t: r.t,
                position: a.position,
                axial: r.axial_n(),
                phase: self.phase,
            });
        }
        if let Some(a) = axis.as_ref()
            && self.log.stop_commanded_t.is_some()
            && self.log.rest.is_none()
            && a.velocity.abs() < AT_REST
        {
            self.log.rest = Some(AxisMark {
                t: now,
                position: a.position,
            });
        }
        // Write, through the supervisor.
        let command = self
            .supervisor
            .filter(wanted, axis.as_ref(), self.config.cycle);
        if command == AxisCommand::Stop
            && let Some(reason) = self.supervisor.tripped()
            && self.phase != Phase::Aborted
        {
            self.abort(now, reason);
        }
        if self.log.transitions.last().map(|t| t.phase) != Some(self.phase) {
            self.log.transitions.push(Transition {
                t: now,
                phase: self.phase,
            });
        }
        self.last = LastCycle {
            reading,
            axis,
            command,
        };
        // A failed write is the axis's fault; the supervisor sees it on the next read.
        let _ = devices.feed().write(now, command);
        command
    }

    /// The supervisor tripped: a safe state, with its reason (kept even after an earlier stop).
    fn abort(&mut self, now: f64, reason: StopReason) {
        self.stop(now, reason);
        self.log.abort = Some(reason);
        self.phase = Phase::Aborted;
    }

    fn stop(&mut self, now: f64, reason: StopReason) {
        if self.log.stop_reason.is_none() {
            self.log.stop_reason = Some(reason);
            self.log.stop_commanded_t = Some(now);
        }
    }

    fn update(
        &mut self,
        now: f64,
        reading: Option<&SensorReading>,
        axis: Option<&AxisState>,
        devices: &mut dyn Devices,
    ) -> AxisCommand {
        let Some(axis) = axis else {
            return AxisCommand::Stop;
        };
        let c = self.config;
        match self.phase {
            Phase::Positioning | Phase::Tare => {
                if devices.sensor().tare(now).is_ok() {
                    self.phase = Phase::Approach;
                }
                AxisCommand::Stop
            }
            Phase::Approach | Phase::Insertion
                if reading.is_some_and(|r| r.axial_n() <= -c.contact_force) =>
            {
                let force_n = reading.map_or(0.0, |r| r.axial_n());
                self.stop(now, StopReason::ReversedForce { force_n });
                self.phase = Phase::Stopping;
                AxisCommand::Stop
            }
            Phase::Approach => {
                if let Some(r) = reading
                    && r.axial_n() < c.contact_force
                {
                    // Unloaded samples teach the detector the sensor's noise.
                    let planned_contact = self.start_position + c.approach;
                    let depth = (axis.position - planned_contact) * self.sin_pitch;
                    self.detector
                        .update(&ForceSample::with_depth(r.t, r.axial_n(), depth));
                }
                if let Some(r) = reading
                    && r.axial_n() >= c.contact_force
                {
                    self.log.contact = Some(AxisMark {
                        t: r.t,
                        position: axis.position,
                    });
                    // From contact on the needle may go to the planned centre plus the margin.
                    let limit = axis.position + c.plan.centre_feed + c.depth_margin;
                    self.supervisor.tighten_depth_limit(limit);
                    self.phase = Phase::Insertion;
                    self.feed_detector(r, axis);
                } else if axis.position >= self.start_position + c.approach + c.contact_margin {
                    self.stop(now, StopReason::NoContact);
                    self.phase = Phase::Stopping;
                    return AxisCommand::Stop;
                }
                AxisCommand::Velocity(c.speed)
            }
            Phase::Insertion => {
                if let Some(r) = reading
                    && let Some(event) = self.feed_detector(r, axis)
                {
                    self.log.detection = Some(event);
                    self.log.detection_position = Some(axis.position);
                    let contact = self.log.contact.map_or(axis.position, |c| c.position);
                    let to_centre = contact + c.plan.centre_feed - axis.position;
                    let (least, most) = c.entry_advance;
                    self.log.intended_rest =
                        Some(axis.position + to_centre.clamp(least, most.max(least)));
                    self.phase = Phase::Advance;
                    return self.advance(now, axis);
                }
                let contact = self.log.contact.map_or(axis.position, |c| c.position);
                let feed = axis.position - contact;
                if feed >= c.plan.centre_feed + c.entry_window {
                    self.stop(
                        now,
                        StopReason::NoEntryInWindow {
                            feed_mm: feed * 1e3,
                        },
                    );
                    self.phase = Phase::Stopping;
                    return AxisCommand::Stop;
                }
                AxisCommand::Velocity(c.speed)
            }
            Phase::Advance => self.advance(now, axis),
            Phase::Stopping => {
                if axis.velocity.abs() < AT_REST {
                    self.phase = Phase::Hold;
                    self.hold_until = now + c.hold;
                }
                AxisCommand::Stop
            }
            Phase::Hold => {
                if now >= self.hold_until {
                    self.phase = if c.withdraw {
                        Phase::Withdraw
                    } else {
                        Phase::Done
                    };
                }
                AxisCommand::Stop
            }
            Phase::Withdraw => {
                if axis.position <= self.start_position + 1e-6 {
                    self.phase = Phase::Done;
                    AxisCommand::Stop
                } else {
                    AxisCommand::Velocity(-c.withdraw_speed)
                }
            }
            Phase::Done | Phase::Aborted => AxisCommand::Stop,
        }
    }

    /// After the entry: feed on, and stop when the axis, stopping now, comes to rest at the
    /// intended position (at once when the advance is 0).
    fn advance(&mut self, now: f64, axis: &AxisState) -> AxisCommand {
        let target = self.log.intended_rest.unwrap_or(axis.position);
        let rest = self.config.safety.rest_position(axis, self.config.cycle);
        if rest >= target {
            self.stop(now, StopReason::VesselEntered);
            self.phase = Phase::Stopping;
            AxisCommand::Stop
        } else {
            AxisCommand::Velocity(self.config.speed)
        }
    }

    /// Feeds a fresh sample to the detector, with the tip's vertical depth from contact.
    fn feed_detector(&mut self, r: &SensorReading, axis: &AxisState) -> Option<EntryEvent> {
        let contact = self.log.contact.map_or(axis.position, |c| c.position);
        let depth = (axis.position - contact) * self.sin_pitch;
        self.detector
            .update(&ForceSample::with_depth(r.t, r.axial_n(), depth))
    }
}
