//! The insertion state machine (paper Fig. 4): positioning -> tare -> approach until contact ->
//! insertion with the detector armed -> vessel entered (stop) -> hold -> withdraw -> done.
//!
//! The controller is a pure step: each cycle [`Controller::step`] takes what the devices read
//! and the supervisor's verdict ([`CycleInputs`]) and returns what it wants ([`Intent`]); it
//! touches no device. The runner's cycle ([`crate::cycle::ControlLoop`]) reads the devices,
//! asks the supervisor, tares the sensor when the controller asks, and writes the command the
//! supervisor passes ([`crate::safety::SafeCommand`]).

use vena_detect::{DetectorConfig, DetectorKind, EntryDetector, EntryEvent, ForceSample};

use crate::confirm::{ConfirmMode, ConfirmSettings, LoggedConfirmation, Rejection, Verdict};
use crate::feed_forward::{
    FeedForward, FeedForwardConfig, Redirect, RedirectStep, RedirectTrigger, Redirection,
};
use crate::robot::Plan;
use crate::safety::{SafetyLimits, StopReason};
use vena_hal::confirmation::ConfirmationReading;
use vena_hal::{AxisCommand, AxisState, SensorReading};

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
    /// Gated mode only: the advance stopped; at rest, the confirmation decides whether the
    /// entry's stop stands or the insertion resumes.
    Confirming,
    /// The detector fired (or the entry window ended): stopping.
    Stopping,
    /// With the feed-forward: the vessel pushed aside or its window passed; the needle is
    /// withdrawn under the skin, pivoted toward the vessel and inserted again
    /// ([`crate::feed_forward`]).
    Redirect,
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
            Phase::Confirming => "confirming",
            Phase::Stopping => "stopping",
            Phase::Redirect => "redirect",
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
    /// The confirmation channel, if the rig has one (default: none; the outcome is the force's).
    pub confirmation: Option<ConfirmSettings>,
    /// The predictor fed forward (`--predictive`; default: none, the insertion as without it).
    pub feed_forward: Option<FeedForwardConfig>,
}

impl ControllerConfig {
    /// The deepest axis position (m) the needle may reach from `start_position` before the skin
    /// is touched: the latest acceptable contact plus the plan and its margin. The supervisor
    /// starts from it; the controller tightens it at contact ([`Intent::depth_limit`]).
    pub fn depth_limit(&self, start_position: f64) -> f64 {
        start_position
            + self.approach
            + self.contact_margin
            + self.plan.centre_feed
            + self.depth_margin
    }
}

/// What the controller is given each cycle: the time, what the devices read, the supervisor's
/// verdict. It reads no device itself.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CycleInputs {
    /// The time on the controller's clock, in s.
    pub now: f64,
    /// The fresh sensor sample read this cycle, if any.
    pub reading: Option<SensorReading>,
    /// The feed axis's state, if it answered.
    pub axis: Option<AxisState>,
    /// Why the supervisor has tripped, if it has (it latches).
    pub tripped: Option<StopReason>,
    /// Whether the sensor was zeroed this cycle, as the controller asked
    /// ([`Controller::wants_tare`]).
    pub tared: bool,
    /// The confirmation reading taken since the last cycle, if any.
    pub confirmation: Option<ConfirmationReading>,
    /// Whether the confirmation device failed this cycle (its watchdog, its link).
    pub confirmation_failed: bool,
    /// The answer to the pivot asked last cycle ([`Intent::pivot`]): done (true), or refused
    /// by the supervisor or the stages, or the rig has none (false); none if none was asked.
    pub pivoted: Option<bool>,
}

/// What the controller wants this cycle. The supervisor decides what is sent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Intent {
    /// The command it wants for the feed axis.
    pub command: AxisCommand,
    /// A tighter depth limit for the supervisor, as an axis position in m (at skin contact:
    /// the contact plus the planned centre and the margin).
    pub depth_limit: Option<f64>,
    /// A pivot of the needle about its skin puncture it wants of the stages, in rad (a
    /// redirection, the feed at rest; the supervisor decides: [`crate::Supervisor::filter_pivot`]).
    pub pivot: Option<f64>,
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
    /// Whether the trial had a confirmation channel ([`ControllerConfig::confirmation`]).
    pub confirmation_channel: bool,
    /// Each confirmation reading, with its verdict (empty without a channel).
    pub confirmations: Vec<LoggedConfirmation>,
    /// The confirmation's verdict when the force detector fired (its latest reading then).
    pub verdict_at_detection: Option<Verdict>,
    /// Force events the confirmation rejected (gated mode).
    pub rejections: Vec<Rejection>,
    /// Cycles the confirmation device failed in.
    pub confirmation_failures: u64,
    /// When the needle was back at its start after a withdrawal, and where: the withdraw's
    /// end, or the withdrawal after a stage fault ([`StopReason::withdraws`]).
    pub withdrawn: Option<AxisMark>,
    /// Each redirection begun (with the feed-forward), in order.
    pub redirections: Vec<Redirection>,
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
        if let Some(w) = log.withdrawn.as_mut() {
            w.t -= origin;
        }
        for c in &mut log.confirmations {
            c.t -= origin;
        }
        for r in &mut log.rejections {
            r.t -= origin;
        }
        for r in &mut log.redirections {
            r.t -= origin;
        }
        log
    }

    /// The confirmation readings that changed its verdict: the first, then each change (as the
    /// runner publishes them, [`crate::TrialEvent::Verdict`]).
    pub fn verdict_changes(&self) -> impl Iterator<Item = LoggedConfirmation> + '_ {
        let mut last = None;
        self.confirmations.iter().copied().filter(move |c| {
            let changed = last != Some(c.verdict);
            last = Some(c.verdict);
            changed
        })
    }

    /// The confirmation's verdict on where the needle came to rest: its first reading at or
    /// after the rest, else its last one before (none without a rest or a reading).
    pub fn verdict_at_rest(&self) -> Option<Verdict> {
        let rest = self.rest?;
        self.confirmations
            .iter()
            .find(|c| c.t >= rest.t)
            .or_else(|| self.confirmations.last())
            .map(|c| c.verdict)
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
    detector: Box<dyn EntryDetector>,
    start_position: f64,
    hold_until: f64,
    /// Sine of the planned pitch: feed to vertical depth.
    sin_pitch: f64,
    /// The depth limit set this cycle, for the supervisor.
    depth_limit: Option<f64>,
    /// The latest confirmation reading.
    confirmation: Option<LoggedConfirmation>,
    /// Gated: when the planned advance's stop was commanded, in s.
    advance_stop_t: f64,
    /// Gated: when the axis came to rest after the advance (a reading after it decides).
    confirming_since: Option<f64>,
    /// Gated: a force event was rejected, so a reading of blood stops the feed too.
    seek_blood: bool,
    /// The predictor fed forward, if configured.
    feed_forward: Option<FeedForward>,
    /// The redirection under way.
    redirect: Option<Redirect>,
    /// The pivot to ask of the stages this cycle.
    pivot: Option<f64>,
    /// When the insertion last resumed after a redirection, in s: samples taken before it
    /// (withdrawing) are not the insertion's.
    insert_since: f64,
    log: ControllerLog,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("phase", &self.phase)
            .field("detector", &self.detector.name())
            .finish_non_exhaustive()
    }
}

/// How far before its target a redirection's withdrawal is told to stop, in m: the axis
/// decelerates the rest of the way (10 mm/s at 0.5 m/s^2: 0.1 mm, and the stop's latency).
const WITHDRAW_STOP_AHEAD: f64 = 0.12e-3;

/// How long a redirection waits at rest after its withdrawal's stop before the pivot, in s.
const PIVOT_SETTLE: f64 = 0.05;

/// Speeds below this count as at rest, in m/s (the simulated rig notes its ground truth at
/// rest by the same rule).
pub const AT_REST: f64 = 1e-6;

/// Gated, after a rejection: how far short of the supervisor's depth limit the resumed
/// insertion, seeking blood, stops, in m (its rest position; the limit is the planned centre
/// plus [`ControllerConfig::depth_margin`]). A rejected event says the tip is at the vessel's
/// wall, so the search for its lumen goes on past the entry window, which is meant for a
/// vessel not on the path, up to here.
pub const RESUMED_LIMIT_MARGIN: f64 = 0.5e-3;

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
        Ok(Self {
            config,
            phase: Phase::Tare,
            detector,
            start_position,
            hold_until: f64::INFINITY,
            sin_pitch: config.plan.pose.pitch.sin(),
            depth_limit: None,
            confirmation: None,
            advance_stop_t: now,
            confirming_since: None,
            seek_blood: false,
            feed_forward: config.feed_forward.map(FeedForward::new),
            redirect: None,
            pivot: None,
            insert_since: f64::NEG_INFINITY,
            log: ControllerLog {
                transitions: vec![Transition {
                    t: now,
                    phase: Phase::Tare,
                }],
                confirmation_channel: config.confirmation.is_some(),
                ..ControllerLog::default()
            },
        })
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The controller's settings.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// What happened so far.
    pub fn log(&self) -> &ControllerLog {
        &self.log
    }

    /// The log, the trial over.
    pub fn into_log(self) -> ControllerLog {
        self.log
    }

    /// Makes room in the log for `samples` samples, so that a trial of normal length does not
    /// allocate in its loop.
    pub fn reserve(&mut self, samples: usize) {
        self.log.samples.reserve(samples);
        self.log.transitions.reserve(16);
        self.log.redirections.reserve(4);
        if self.config.confirmation.is_some() {
            // A channel reads at most as often as the force.
            self.log.confirmations.reserve(samples);
            self.log.rejections.reserve(16);
        }
    }

    /// Whether it wants the sensor zeroed this cycle: the runner tares it, if the supervisor
    /// has not tripped and the axis answers, before the step, and says so in
    /// [`CycleInputs::tared`].
    pub fn wants_tare(&self) -> bool {
        matches!(self.phase, Phase::Positioning | Phase::Tare)
    }

    /// Whether the trial is over: done, or aborted and at rest (and, after a stage fault,
    /// withdrawn).
    pub fn finished(&self) -> bool {
        match self.phase {
            Phase::Done => true,
            Phase::Aborted if self.log.abort.is_some_and(|r| r.withdraws()) => {
                self.log.withdrawn.is_some()
            }
            Phase::Aborted => self.log.rest.is_some(),
            _ => false,
        }
    }

    /// One cycle's update: the supervisor's verdict first, then the state machine. Returns what
    /// the controller wants; end the cycle with [`Controller::end_cycle`] once the supervisor
    /// has filtered it.
    pub fn step(&mut self, inputs: &CycleInputs) -> Intent {
        let CycleInputs {
            now,
            reading,
            axis,
            tripped,
            tared,
            confirmation,
            confirmation_failed,
            pivoted,
        } = *inputs;
        self.log.confirmation_failures += u64::from(confirmation_failed);
        let fresh_confirmation = self.config.confirmation.zip(confirmation).map(|(c, r)| {
            let logged = LoggedConfirmation::of(&r, &c);
            self.log.confirmations.push(logged);
            self.confirmation = Some(logged);
            logged
        });
        let command = match tripped {
            Some(reason) if self.phase != Phase::Aborted => {
                self.abort(now, reason);
                AxisCommand::Stop
            }
            Some(reason) if reason.withdraws() => self.withdraw_after_abort(now, axis.as_ref()),
            Some(_) => AxisCommand::Stop,
            None => self.update(
                now,
                reading.as_ref(),
                axis.as_ref(),
                tared,
                fresh_confirmation,
                pivoted,
            ),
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
        Intent {
            command,
            depth_limit: self.depth_limit.take(),
            pivot: self.pivot.take(),
        }
    }

    /// Ends the cycle at `now`: `tripped` is the supervisor's verdict after it filtered the
    /// intent (a forward command it refused trips it: an abort, this cycle).
    pub fn end_cycle(&mut self, now: f64, tripped: Option<StopReason>) {
        if let Some(reason) = tripped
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
    }

    /// The supervisor tripped: a safe state, with its reason (kept even after an earlier stop).
    fn abort(&mut self, now: f64, reason: StopReason) {
        self.stop(now, reason);
        self.log.abort = Some(reason);
        self.phase = Phase::Aborted;
    }

    /// After a stage fault, once the feed is at rest: back to the start along the needle's own
    /// axis (the supervisor passes a withdrawal and nothing else), then still.
    fn withdraw_after_abort(&mut self, now: f64, axis: Option<&AxisState>) -> AxisCommand {
        match axis {
            Some(a) if self.log.rest.is_some() && self.log.withdrawn.is_none() => {
                if a.position <= self.start_position + 1e-6 {
                    self.log.withdrawn = Some(AxisMark {
                        t: now,
                        position: a.position,
                    });
                    AxisCommand::Stop
                } else {
                    AxisCommand::Velocity(-self.config.withdraw_speed)
                }
            }
            _ => AxisCommand::Stop,
        }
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
        tared: bool,
        confirmation: Option<LoggedConfirmation>,
        pivoted: Option<bool>,
    ) -> AxisCommand {
        let Some(axis) = axis else {
            return AxisCommand::Stop;
        };
        let c = self.config;
        match self.phase {
            Phase::Positioning | Phase::Tare => {
                if tared {
                    self.phase = Phase::Approach;
                }
                AxisCommand::Stop
            }
            Phase::Approach | Phase::Insertion
                if reading.is_some_and(|r| {
                    r.axial_n() <= -c.contact_force && r.t >= self.insert_since
                }) =>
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
                    self.depth_limit = Some(axis.position + c.plan.centre_feed + c.depth_margin);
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
                if self.seek_blood && confirmation.is_some_and(|c| c.verdict == Verdict::Blood) {
                    return self.advance_on_blood(now, axis);
                }
                if let Some(r) = reading
                    && let Some(event) = self.feed_detector(r, axis)
                {
                    self.log.detection = Some(event);
                    self.log.detection_position = Some(axis.position);
                    self.log.verdict_at_detection = self.confirmation.map(|c| c.verdict);
                    return self.begin_advance(now, axis);
                }
                if let Some(trigger) = self.feed_forward.as_ref().and_then(FeedForward::trigger)
                    && let Some(command) = self.begin_redirect(now, axis, trigger)
                {
                    return command;
                }
                let contact = self.log.contact.map_or(axis.position, |c| c.position);
                let feed = axis.position - contact;
                if self.seek_blood {
                    return self.seek(now, reading, axis, contact);
                }
                if feed >= c.plan.centre_feed + c.entry_window {
                    if self
                        .feed_forward
                        .as_ref()
                        .is_some_and(FeedForward::redirect_at_window_end)
                        && let Some(command) =
                            self.begin_redirect(now, axis, RedirectTrigger::WindowPassed)
                    {
                        return command;
                    }
                    self.stop(
                        now,
                        StopReason::NoEntryInWindow {
                            feed_mm: feed * 1e3,
                        },
                    );
                    self.phase = Phase::Stopping;
                    return AxisCommand::Stop;
                }
                AxisCommand::Velocity(
                    self.feed_forward
                        .as_ref()
                        .map_or(c.speed, |f| f.speed(c.speed)),
                )
            }
            Phase::Redirect => self.redirect_step(now, axis, pivoted),
            Phase::Confirming => self.confirm(now, axis),
            Phase::Advance => {
                // With the feed-forward: a surface pressed again on the way to the planned
                // centre is the wall of a vessel the path only grazes: redirect.
                if let (Some(ff), Some(r)) = (self.feed_forward.as_mut(), reading) {
                    let contact = self.log.contact.map_or(axis.position, |c| c.position);
                    let depth = (axis.position - contact) * self.sin_pitch;
                    ff.update(
                        r.t,
                        depth,
                        r.axial_n(),
                        [r.wrench.force[0], r.wrench.force[1]],
                    );
                    if ff.wall_after_entry()
                        && let Some(command) =
                            self.begin_redirect(now, axis, RedirectTrigger::WallAfterEntry)
                    {
                        return command;
                    }
                }
                if self.gated() && confirmation.is_some_and(|c| c.verdict == Verdict::Blood) {
                    self.blood_in_advance(axis);
                }
                self.advance(now, axis)
            }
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
                    self.log.withdrawn = Some(AxisMark {
                        t: now,
                        position: axis.position,
                    });
                    AxisCommand::Stop
                } else {
                    AxisCommand::Velocity(-c.withdraw_speed)
                }
            }
            Phase::Done | Phase::Aborted => AxisCommand::Stop,
        }
    }

    /// The entry is taken as seen: the intended rest is aimed at the planned vein centre
    /// (within the entry advance) and the advance begins.
    fn begin_advance(&mut self, now: f64, axis: &AxisState) -> AxisCommand {
        let c = self.config;
        let contact = self.log.contact.map_or(axis.position, |c| c.position);
        let to_centre = contact + c.plan.centre_feed - axis.position;
        let (least, most) = c.entry_advance;
        self.log.intended_rest = Some(axis.position + to_centre.clamp(least, most.max(least)));
        self.phase = Phase::Advance;
        self.advance(now, axis)
    }

    /// Gated, in the planned advance: a reading of blood says the tip is in the lumen now. The
    /// advance ends at the least entry advance past it if that comes before the planned
    /// centre: where the vessel lies shallower than planned, or the path crosses it off its
    /// axis, the planned centre can lie past a short lumen, in its far wall.
    fn blood_in_advance(&mut self, axis: &AxisState) {
        let least = axis.position + self.config.entry_advance.0;
        if self.log.intended_rest.is_none_or(|r| least < r) {
            self.log.intended_rest = Some(least);
        }
    }

    /// Gated, after a rejection: the insertion goes on, seeking blood, until its rest would
    /// come within [`RESUMED_LIMIT_MARGIN`] of the supervisor's depth limit, or the force
    /// rises past the peak the rejected event fell from (the tip presses on something stiffer
    /// than the vessel's wall: the far wall, the cartilage under a vein that is not on the
    /// path); a new force event starts the planned advance again.
    fn seek(
        &mut self,
        now: f64,
        reading: Option<&SensorReading>,
        axis: &AxisState,
        contact: f64,
    ) -> AxisCommand {
        let c = self.config;
        let limit = contact + c.plan.centre_feed + c.depth_margin - RESUMED_LIMIT_MARGIN;
        let past_peak = match (reading, self.log.detection) {
            (Some(r), Some(e)) => r.axial_n() > e.peak_force_n,
            _ => false,
        };
        if past_peak || c.safety.rest_position(axis, c.cycle) >= limit {
            self.stop(
                now,
                StopReason::NoEntryInWindow {
                    feed_mm: (axis.position - contact) * 1e3,
                },
            );
            self.phase = Phase::Stopping;
            return AxisCommand::Stop;
        }
        AxisCommand::Velocity(c.speed)
    }

    /// Gated, a rejected event after: a reading of blood says the tip is in the lumen; the
    /// least entry advance takes the bevel in (aiming at the planned centre from a point the
    /// plan did not foresee could reach the far wall).
    fn advance_on_blood(&mut self, now: f64, axis: &AxisState) -> AxisCommand {
        self.log.intended_rest = Some(axis.position + self.config.entry_advance.0);
        self.phase = Phase::Advance;
        self.advance(now, axis)
    }

    /// Gated: the planned advance ended; once at rest, the first reading measured after the
    /// rest decides. Blood: the entry's stop stands (commanded when the advance ended, at rest
    /// since then). Anything else: the event is rejected, the detector re-armed and the
    /// insertion resumes, now also stopping on a reading of blood.
    fn confirm(&mut self, now: f64, axis: &AxisState) -> AxisCommand {
        if axis.velocity.abs() >= AT_REST {
            return AxisCommand::Stop;
        }
        let since = *self.confirming_since.get_or_insert(now);
        match self.confirmation.filter(|c| c.t >= since) {
            Some(c) if c.verdict == Verdict::Blood => {
                self.stop(self.advance_stop_t, StopReason::VesselEntered);
                self.log.rest = Some(AxisMark {
                    t: since,
                    position: axis.position,
                });
                self.phase = Phase::Hold;
                self.hold_until = now + self.config.hold;
                AxisCommand::Stop
            }
            Some(c) => {
                self.log.rejections.push(Rejection {
                    t: c.t,
                    position: axis.position,
                });
                self.detector.reset();
                self.seek_blood = true;
                self.phase = Phase::Insertion;
                AxisCommand::Velocity(self.config.speed)
            }
            None => AxisCommand::Stop,
        }
    }

    /// After the entry: feed on, and stop when the axis, stopping now, comes to rest at the
    /// intended position (at once when the advance is 0). Gated, the stop is the entry's only
    /// once the confirmation says blood ([`Phase::Confirming`]).
    fn advance(&mut self, now: f64, axis: &AxisState) -> AxisCommand {
        let target = self.log.intended_rest.unwrap_or(axis.position);
        let rest = self.config.safety.rest_position(axis, self.config.cycle);
        if rest < target {
            return AxisCommand::Velocity(self.config.speed);
        }
        if self.gated() {
            self.advance_stop_t = now;
            self.confirming_since = None;
            self.phase = Phase::Confirming;
        } else {
            self.stop(now, StopReason::VesselEntered);
            self.phase = Phase::Stopping;
        }
        AxisCommand::Stop
    }

    /// Begins a redirection for `trigger`, if one is left: the feed stops.
    fn begin_redirect(
        &mut self,
        now: f64,
        axis: &AxisState,
        trigger: RedirectTrigger,
    ) -> Option<AxisCommand> {
        let ff = self.feed_forward.as_ref()?;
        let contact = self.log.contact?.position;
        let plan = self.config.plan;
        let lever = plan.centre_feed * plan.pose.pitch.cos();
        let redirection =
            ff.plan_redirection(trigger, now, axis.position, contact, self.sin_pitch, lever)?;
        self.log.redirections.push(redirection);
        self.redirect = Some(Redirect {
            redirection,
            step: RedirectStep::Stopping,
            since: now,
        });
        self.phase = Phase::Redirect;
        Some(AxisCommand::Stop)
    }

    /// One cycle of the redirection under way: stop, withdraw, pivot (asked of the stages at
    /// rest), insert again. A pivot refused (by the supervisor, the stages, or a rig without
    /// them) ends the insertion as the entry window's end does.
    fn redirect_step(&mut self, now: f64, axis: &AxisState, pivoted: Option<bool>) -> AxisCommand {
        let Some(mut redirect) = self.redirect else {
            return AxisCommand::Stop;
        };
        let at_rest = axis.velocity.abs() < AT_REST;
        let back = AxisCommand::Velocity(-self.config.withdraw_speed);
        let command = match redirect.step {
            RedirectStep::Stopping if at_rest => {
                redirect.step = RedirectStep::Withdrawing;
                AxisCommand::Stop
            }
            RedirectStep::Withdrawing
                if axis.position > redirect.redirection.withdraw_to + WITHDRAW_STOP_AHEAD =>
            {
                back
            }
            RedirectStep::Withdrawing => {
                redirect.step = RedirectStep::Pivoting;
                redirect.since = now;
                AxisCommand::Stop
            }
            // At rest, and for long enough that no command sent before the stop is still to
            // act (the axis's latencies are a few ms).
            RedirectStep::Pivoting if at_rest && now >= redirect.since + PIVOT_SETTLE => {
                self.pivot = Some(redirect.redirection.yaw_delta);
                redirect.step = RedirectStep::AwaitingPivot;
                AxisCommand::Stop
            }
            RedirectStep::AwaitingPivot => match pivoted {
                Some(true) => {
                    self.redirect = None;
                    self.detector.reset();
                    if let Some(ff) = self.feed_forward.as_mut() {
                        ff.redirected();
                    }
                    self.phase = Phase::Insertion;
                    self.insert_since = now;
                    return AxisCommand::Velocity(self.config.speed);
                }
                Some(false) => {
                    self.redirect = None;
                    let contact = self.log.contact.map_or(axis.position, |c| c.position);
                    self.stop(
                        now,
                        StopReason::NoEntryInWindow {
                            feed_mm: (axis.position - contact) * 1e3,
                        },
                    );
                    self.phase = Phase::Stopping;
                    return AxisCommand::Stop;
                }
                None => AxisCommand::Stop,
            },
            RedirectStep::Stopping | RedirectStep::Pivoting => AxisCommand::Stop,
        };
        self.redirect = Some(redirect);
        command
    }

    /// Whether the confirmation gates the stop.
    fn gated(&self) -> bool {
        self.config
            .confirmation
            .is_some_and(|s| s.mode == ConfirmMode::Gate)
    }

    /// Feeds a fresh sample to the detector, with the tip's vertical depth from contact; with
    /// the feed-forward, to the predictor first, and to the detector only inside its window.
    fn feed_detector(&mut self, r: &SensorReading, axis: &AxisState) -> Option<EntryEvent> {
        if r.t < self.insert_since {
            return None;
        }
        let contact = self.log.contact.map_or(axis.position, |c| c.position);
        let depth = (axis.position - contact) * self.sin_pitch;
        if let Some(ff) = self.feed_forward.as_mut() {
            let lateral = [r.wrench.force[0], r.wrench.force[1]];
            ff.update(r.t, depth, r.axial_n(), lateral);
            if !ff.gate(depth) {
                return None;
            }
        }
        self.detector
            .update(&ForceSample::with_depth(r.t, r.axial_n(), depth))
    }
}
