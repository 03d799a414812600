//! The one trial runner: devices, a clock, a configuration and observers in, a trial's result
//! out. The simulated rig, the devices, cohorts, benchmarks and every front-end run trials
//! through [`run_trial`], so the warm-up, the cycle, the pacing and the end of a trial are
//! written once.
//!
//! A trial: on a rig with stages, the positioning to the planned pose
//! ([`crate::positioning`]: a pose not reached is an abort, and the feed never moves); an
//! optional warm-up (the sensor streaming, the axis answering, the stream's rate measured),
//! then cycles of the [`ControlLoop`] (read -> supervise -> step -> filter -> write) until the
//! controller is finished, the timeout passes, or a silent axis has had time to stop; the
//! stages watched from the tare to the end of the withdraw. Each cycle is published to the
//! observers ([`crate::telemetry`]) without waiting. The runner always ends by commanding the
//! feed to stop, then parks the stages if the needle was withdrawn without an abort. Nothing
//! in the loop but the devices' own reads and writes does I/O: a simulated rig's ground truth
//! is the caller's to fetch after the trial.

use vena_hal::{Clock, Devices, HwError, StageJoints, StageMotion, StageStatus};

use crate::controller::{AxisMark, ControllerConfig, ControllerLog, Phase, Transition};
use crate::cycle::ControlLoop;
use crate::positioning::{Positioned, PositioningConfig, park, position};
use crate::safety::{OperatorInputs, StopReason, Supervisor};
use crate::stage_watch::StageWatch;
use crate::telemetry::{
    CycleFrame, FrameSample, Message, Observers, STAGE_REPORT_PERIOD_S, StageReport, StageStep,
    StopSignal, TrialEvent,
};

/// How the runner paces its cycles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// Cycle k at the trial's start plus k cycle times: the simulated rig (on a manual clock
    /// every run of a seed is the same).
    Grid,
    /// A cycle as soon as the devices have a fresh sample, or one cycle time after the last
    /// one: the devices (the wait for a tick is out of the path from a force drop to the stop).
    OnData,
}

/// The wait for the devices before the trial: the stream running and the axis answering, so
/// the watchdog starts on live devices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WarmUp {
    /// Longest wait, in s (default: 2).
    pub max_wait: f64,
    /// Fresh sensor samples needed (default: 3).
    pub min_records: u32,
    /// Shortest wait, in s (default: 0.2: the sensor's bias settles).
    pub min_time: f64,
}

impl Default for WarmUp {
    fn default() -> Self {
        Self {
            max_wait: 2.0,
            min_records: 3,
            min_time: 0.2,
        }
    }
}

/// The runner's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunnerConfig {
    /// The controller's configuration (from [`crate::TrialSettings::controller_config`]).
    pub controller: ControllerConfig,
    /// Longest trial from the controller's start, in s (default: 30).
    pub timeout: f64,
    /// How cycles are paced.
    pub pace: Pace,
    /// The wait for the devices; `None`: the axis's position is read once and the trial starts.
    pub warm_up: Option<WarmUp>,
    /// After the stop of an axis that stopped answering, how long to wait for it to report
    /// rest before giving up, in s (default: 0.5).
    pub silent_axis_grace: f64,
    /// The positioning before the tare and the park after, on devices with stages
    /// ([`vena_hal::Devices::stages`]; default: none, the stages are not driven).
    pub positioning: Option<PositioningConfig>,
}

impl RunnerConfig {
    /// The simulated rig's runner: cycles on a grid, no warm-up.
    pub fn simulated(controller: ControllerConfig, timeout: f64) -> Self {
        Self {
            controller,
            timeout,
            pace: Pace::Grid,
            warm_up: None,
            silent_axis_grace: 0.5,
            positioning: None,
        }
    }

    /// The devices' runner: cycles on the sensor's records, after a warm-up.
    pub fn devices(controller: ControllerConfig, timeout: f64) -> Self {
        Self {
            controller,
            timeout,
            pace: Pace::OnData,
            warm_up: Some(WarmUp::default()),
            silent_axis_grace: 0.5,
            positioning: None,
        }
    }
}

/// Why a trial could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The stop was raised during the warm-up.
    #[error("interrupted before the trial started; the feed did not move")]
    Interrupted,
    /// The sensor sent too few samples in the warm-up.
    #[error("no records from the force sensor within {0} s")]
    NoRecords(f64),
    /// The axis did not report its state in the warm-up.
    #[error("no status from the feed axis within {0} s")]
    NoAxisStatus(f64),
    /// A device failed before the trial.
    #[error(transparent)]
    Device(#[from] HwError),
    /// The detector rejected its configuration.
    #[error(transparent)]
    Detector(#[from] vena_detect::ConfigError),
}

impl RunError {
    /// Whether the user's input is at fault (a setting), rather than the devices.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, RunError::Detector(_))
    }
}

/// A trial's result. Times are in s from the controller's start.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The controller's log.
    pub log: ControllerLog,
    /// The phase it ended in.
    pub phase: Phase,
    /// The axis's position at the start, in m.
    pub start_position: f64,
    /// The controller's start on the clock, in s.
    pub started_at: f64,
    /// The sensor's rate measured in the warm-up, in Hz.
    pub stream_rate_hz: Option<f64>,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that started more than two cycle times after the one before (the host did not
    /// run the loop in time).
    pub late_cycles: u64,
    /// The longest time from one cycle's start to the next's, in s (0 for one cycle).
    pub max_cycle_gap: f64,
    /// Telemetry messages the observers could not take.
    pub telemetry_dropped: u64,
    /// From the last fresh sensor sample to the stop command, in s.
    pub sensor_gap_at_stop: Option<f64>,
    /// From the axis's last status reply to the stop command, in s (devices that tell).
    pub axis_gap_at_stop: Option<f64>,
    /// The final stop, which the runner sends the feed whatever ended the loop, failed: the
    /// feed may not have been told to stop (a report and a record say so).
    pub final_stop_error: Option<String>,
    /// The positioning and the park, on devices with stages and a positioning configured.
    pub positioning: Option<Positioned>,
}

/// Runs one trial on `devices`, timed by `clock`, publishing to `observers`; `stop` is the
/// operator's stop (and a lossless observer's).
pub fn run_trial(
    devices: &mut dyn Devices,
    clock: &mut dyn Clock,
    config: &RunnerConfig,
    observers: &mut Observers,
    stop: &StopSignal,
) -> Result<RunResult, RunError> {
    // The positioning: move, check, and only then warm up and tare.
    let positioned = match (config.positioning, devices.stages()) {
        (Some(p), Some(stages)) => {
            publish_stages(observers, 0.0, StageStep::Positioning, p.target);
            Some(position(stages, &p, &|| stop.requested()))
        }
        _ => None,
    };
    if let Some(done) = positioned.as_ref()
        && let Some(reason) = done.stop
    {
        return not_positioned(devices, clock, config, observers, done.clone(), reason);
    }
    if let Some(done) = positioned.as_ref() {
        let at = done.reached.unwrap_or(done.target);
        publish_stages(observers, 0.0, StageStep::Positioned, at);
    }
    let (start_position, stream_rate_hz) = match config.warm_up {
        Some(w) => warm_up(devices, clock, &w, stop)?,
        None => (devices.feed().read(clock.now())?.position, None),
    };
    let cycle = config.controller.cycle;
    let t0 = clock.now();
    let mut control = ControlLoop::new(config.controller, start_position, t0)?;
    if let (Some(p), Some(done)) = (config.positioning, positioned.as_ref()) {
        let watch = StageWatch::new(p.axes, p.max_status_age);
        control.watch_stages(watch, t0, done.reached.unwrap_or(done.target));
    }
    // The log grows without allocating in the loop for a trial of normal length.
    let expected = (config.timeout / cycle).clamp(0.0, 1e6) as usize;
    control.controller_mut().reserve(expected);
    let sin_pitch = config.controller.plan.pose.pitch.sin();
    let max_cycles = match config.pace {
        Pace::Grid => (config.timeout / cycle).ceil() as u64,
        Pace::OnData => u64::MAX,
    };
    let mut inputs = OperatorInputs::default();
    let mut seen = Seen::default();
    let mut k: u64 = 0;
    let mut late = 0;
    let mut max_gap: f64 = 0.0;
    let mut last_start = t0;
    let mut axis_status_at_stop = None;
    let mut t = t0;
    while k < max_cycles {
        t = clock.now();
        if config.pace == Pace::OnData && t - t0 >= config.timeout {
            break;
        }
        if t - last_start > 2.0 * cycle {
            late += 1;
        }
        max_gap = max_gap.max(t - last_start);
        last_start = t;
        inputs.stop |= stop.requested();
        control.cycle(t, devices, inputs);
        let log = control.controller().log();
        if log.stop_commanded_t.is_some() && axis_status_at_stop.is_none() {
            axis_status_at_stop = Some(devices.feed().last_status_t());
        }
        if !publish(&mut seen, &control, t, t0, sin_pitch, observers) {
            // A lossless observer (the recorder) fell behind or failed: stop the feed.
            stop.request();
            inputs.stop = true;
        }
        k += 1;
        let controller = control.controller();
        if controller.finished() {
            break;
        }
        // A silent axis cannot report its rest: give up waiting for it after the grace.
        if let (Some(StopReason::AxisFault { no_reply: true }), Some(stopped)) =
            (controller.log().abort, controller.log().stop_commanded_t)
            && t - stopped > config.silent_axis_grace
        {
            break;
        }
        let deadline = match config.pace {
            Pace::Grid => t0 + k as f64 * cycle,
            Pace::OnData => t + cycle,
        };
        devices.wait(clock, deadline);
    }
    // Whatever ended the loop, the feed is told to stop; a failure is the result's, not dropped.
    let final_stop_error = control
        .final_stop(devices, clock.now())
        .err()
        .map(|e| crate::error_chain(&e));
    let phase = control.controller().phase();
    let mut positioned = positioned;
    let aborted = control.controller().log().abort.is_some();
    if let (Some(p), Some(done), Some(stages)) =
        (config.positioning, positioned.as_mut(), devices.stages())
        && phase == Phase::Done
        && !aborted
    {
        // The needle is out and nothing failed: the stages go back to their park.
        park(stages, &p, done);
        if let Some(at) = done.parked {
            publish_stages(observers, t - t0, StageStep::Parked, at);
        }
    }
    observers.publish(Message::End { t: t - t0, phase });
    let mut log = control.into_controller().into_log().from_origin(t0);
    if positioned.is_some() {
        log.transitions.insert(
            0,
            Transition {
                t: 0.0,
                phase: Phase::Positioning,
            },
        );
    }
    let sensor_gap_at_stop = log.stop_commanded_t.and_then(|stop| {
        let last = log.samples.iter().rev().find(|s| s.t <= stop)?;
        Some(stop - last.t)
    });
    let axis_gap_at_stop = log
        .stop_commanded_t
        .zip(axis_status_at_stop.flatten())
        .map(|(stop, reply)| stop - (reply - t0));
    Ok(RunResult {
        log,
        phase,
        start_position,
        started_at: t0,
        stream_rate_hz,
        cycles: k,
        late_cycles: late,
        max_cycle_gap: max_gap,
        telemetry_dropped: observers.dropped(),
        sensor_gap_at_stop,
        axis_gap_at_stop,
        final_stop_error,
        positioning: positioned,
    })
}

/// Tells the observers where the stages are in `step`, at `t` (s).
fn publish_stages(observers: &mut Observers, t: f64, step: StageStep, position: StageJoints) {
    let motion = match step {
        StageStep::Positioning => StageMotion::Moving,
        _ => StageMotion::Idle,
    };
    observers.publish(Message::Event(TrialEvent::Stages(StageReport {
        t,
        step,
        position,
        motion,
    })));
}

/// The trial of a positioning that did not reach its pose: an abort for `reason` before the
/// tare, the feed stopped where it was (it never moved).
fn not_positioned(
    devices: &mut dyn Devices,
    clock: &mut dyn Clock,
    config: &RunnerConfig,
    observers: &mut Observers,
    done: Positioned,
    reason: StopReason,
) -> Result<RunResult, RunError> {
    let t0 = clock.now();
    publish_stages(observers, 0.0, StageStep::Failed, done.target);
    let start_position = devices.feed().read(t0)?.position;
    let supervisor = Supervisor::new(config.controller.safety, start_position, t0);
    let final_stop_error = devices
        .feed()
        .write(t0, supervisor.stop().axis())
        .err()
        .map(|e| crate::error_chain(&e));
    let at = |phase| Transition { t: 0.0, phase };
    let log = ControllerLog {
        stop_reason: Some(reason),
        stop_commanded_t: Some(0.0),
        rest: Some(AxisMark {
            t: 0.0,
            position: start_position,
        }),
        abort: Some(reason),
        transitions: vec![at(Phase::Positioning), at(Phase::Aborted)],
        ..ControllerLog::default()
    };
    for e in [
        TrialEvent::Phase {
            t: 0.0,
            phase: Phase::Positioning,
        },
        TrialEvent::Stop { t: 0.0, reason },
        TrialEvent::Abort { t: 0.0, reason },
        TrialEvent::Phase {
            t: 0.0,
            phase: Phase::Aborted,
        },
    ] {
        observers.publish(Message::Event(e));
    }
    observers.publish(Message::End {
        t: 0.0,
        phase: Phase::Aborted,
    });
    Ok(RunResult {
        log,
        phase: Phase::Aborted,
        start_position,
        started_at: t0,
        stream_rate_hz: None,
        cycles: 0,
        late_cycles: 0,
        max_cycle_gap: 0.0,
        telemetry_dropped: observers.dropped(),
        sensor_gap_at_stop: None,
        axis_gap_at_stop: None,
        final_stop_error,
        positioning: Some(done),
    })
}

/// Which of the log's once-only records were published already.
#[derive(Debug, Default)]
struct Seen {
    samples: usize,
    transitions: usize,
    contact: bool,
    detection: bool,
    stop: bool,
    rest: bool,
    abort: bool,
    confirmations: usize,
    rejections: usize,
    redirections: usize,
    verdict: Option<crate::Verdict>,
    /// The stages' last report: when, and their state then.
    stages: Option<(f64, StageMotion)>,
}

/// Publishes the cycle's new events, then its frame; false when a lossless observer missed one.
fn publish(
    seen: &mut Seen,
    control: &ControlLoop,
    t: f64,
    t0: f64,
    sin_pitch: f64,
    observers: &mut Observers,
) -> bool {
    let controller = control.controller();
    let log = controller.log();
    let mut ok = true;
    let mut send = |e: TrialEvent| ok &= observers.publish(Message::Event(e));
    for tr in &log.transitions[seen.transitions..] {
        send(TrialEvent::Phase {
            t: tr.t - t0,
            phase: tr.phase,
        });
    }
    seen.transitions = log.transitions.len();
    if let Some(c) = log.contact
        && !seen.contact
    {
        seen.contact = true;
        send(TrialEvent::Contact(crate::AxisMark {
            t: c.t - t0,
            position: c.position,
        }));
    }
    if let (Some(mut event), Some(position)) = (log.detection, log.detection_position)
        && !seen.detection
    {
        seen.detection = true;
        event.t_s -= t0;
        event.peak_t_s -= t0;
        send(TrialEvent::Detection { event, position });
    }
    if let (Some(t), Some(reason)) = (log.stop_commanded_t, log.stop_reason)
        && !seen.stop
    {
        seen.stop = true;
        send(TrialEvent::Stop { t: t - t0, reason });
    }
    if let Some(r) = log.rest
        && !seen.rest
    {
        seen.rest = true;
        send(TrialEvent::Rest(crate::AxisMark {
            t: r.t - t0,
            position: r.position,
        }));
    }
    for c in &log.confirmations[seen.confirmations..] {
        if seen.verdict != Some(c.verdict) {
            seen.verdict = Some(c.verdict);
            let mut c = *c;
            c.t -= t0;
            send(TrialEvent::Verdict(c));
        }
    }
    let fresh_confirmation = (log.confirmations.len() > seen.confirmations)
        .then(|| log.confirmations.last())
        .flatten()
        .map(|c| crate::LoggedConfirmation { t: c.t - t0, ..*c });
    seen.confirmations = log.confirmations.len();
    for r in &log.rejections[seen.rejections..] {
        send(TrialEvent::Rejection(crate::Rejection {
            t: r.t - t0,
            position: r.position,
        }));
    }
    seen.rejections = log.rejections.len();
    for r in &log.redirections[seen.redirections..] {
        send(TrialEvent::Redirection(crate::Redirection {
            t: r.t - t0,
            ..*r
        }));
    }
    seen.redirections = log.redirections.len();
    if let Some(reason) = log.abort
        && !seen.abort
    {
        seen.abort = true;
        let t = log.transitions.last().map_or(t0, |x| x.t);
        send(TrialEvent::Abort { t: t - t0, reason });
    }
    let last = control.last_cycle();
    if let Some(s) = last.stages
        && control.stage_watch().is_some()
        && due(seen.stages, t, &s)
    {
        seen.stages = Some((t, s.motion));
        send(TrialEvent::Stages(StageReport {
            t: t - t0,
            step: StageStep::Watched,
            position: s.position,
            motion: s.motion,
        }));
    }
    let new_sample = (log.samples.len() > seen.samples)
        .then(|| log.samples.last())
        .flatten();
    seen.samples = log.samples.len();
    let feed = log
        .contact
        .zip(last.axis)
        .map(|(c, a)| a.position - c.position);
    let frame = CycleFrame {
        t: t - t0,
        sample: new_sample.map(|s| FrameSample {
            t: s.t - t0,
            wrench: last.reading.map_or_else(Default::default, |r| r.wrench),
            phase: s.phase,
        }),
        position: last.axis.map(|a| a.position),
        velocity: last.axis.map(|a| a.velocity),
        feed,
        depth: feed.map(|f| f * sin_pitch),
        command: last.command,
        phase: controller.phase(),
        confirmation: fresh_confirmation,
    };
    ok & observers.publish(Message::Cycle(frame))
}

/// Whether the stages' status `s` at `t` (s) is reported: its state changed since the last
/// report, or the last is [`STAGE_REPORT_PERIOD_S`] old.
fn due(last: Option<(f64, StageMotion)>, t: f64, s: &StageStatus) -> bool {
    last.is_none_or(|(at, motion)| motion != s.motion || t - at >= STAGE_REPORT_PERIOD_S)
}

/// Waits for the stream and the axis; the axis's position to start from and the stream's rate
/// as measured, in Hz.
fn warm_up(
    devices: &mut dyn Devices,
    clock: &mut dyn Clock,
    w: &WarmUp,
    stop: &StopSignal,
) -> Result<(f64, Option<f64>), RunError> {
    let start = clock.now();
    let elapsed = |clock: &dyn Clock| clock.now() - start;
    let mut fresh = 0;
    let mut start_position = None;
    let mut first: Option<(f64, u64)> = None;
    while elapsed(clock) < w.max_wait
        && (fresh < w.min_records || elapsed(clock) < w.min_time || start_position.is_none())
    {
        if stop.requested() {
            return Err(RunError::Interrupted);
        }
        let now = clock.now();
        if devices.sensor().read(now)?.is_some() {
            fresh += 1;
            let count = devices.sensor().records_sent().unwrap_or(u64::from(fresh));
            first.get_or_insert((now, count));
        }
        // Read the axis every time: its reply timer must be fresh when the controller starts.
        let feed = devices.feed();
        start_position = match feed.read(now) {
            Ok(s) if s.fault.is_none() && feed.has_status() => Some(s.position),
            _ => None,
        };
        clock.sleep_until(now + 1e-3);
    }
    if fresh < w.min_records {
        return Err(RunError::NoRecords(w.max_wait));
    }
    let now = clock.now();
    let count = devices.sensor().records_sent().unwrap_or(u64::from(fresh));
    let rate = first.and_then(|(t, n)| {
        let (dt, dn) = (now - t, count.saturating_sub(n));
        (dt > 0.05 && dn >= 2).then(|| dn as f64 / dt)
    });
    let start_position = start_position.ok_or(RunError::NoAxisStatus(w.max_wait))?;
    Ok((start_position, rate))
}
