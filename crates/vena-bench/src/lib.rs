//! What vena's stop-latency benchmarks share (vena-runtime's over the Net F/T and LAS drivers,
//! vena-ros2's over DDS), and vena-control's tests: plans at the workspace's centre (one whose
//! approach never ends by itself), the runner's configuration on the devices, the bench's
//! threads, and the measured event (an overload at a spread-out phase of a moving trial, timed
//! to the stop at the feed). Support code for benchmarks and tests, not vena's API: a
//! dev-dependency only (`publish = false`), never linked into a library or the binary.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vena_control::{
    Devices, Margins, MonotonicClock, Observers, Plan, PlanError, RobotLimits, RunnerConfig,
    StopSignal, Target, TrialSettings, run_trial,
};

/// A plan for a vein along x below the workspace's centre, `vein_depth` deep with
/// `vein_radius` (m), at `pitch` (rad), the needle `approach` (m) above the skin.
///
/// # Errors
/// [`PlanError`]: the default robot cannot make this insertion.
pub fn centre_plan(
    vein_depth: f64,
    vein_radius: f64,
    pitch: f64,
    approach: f64,
) -> Result<Plan, PlanError> {
    let limits = RobotLimits::default();
    let target = Target {
        site: [0.5 * limits.workspace[0], 0.5 * limits.workspace[1]],
        vein_depth,
        vein_radius,
        vein_direction: 0.0,
        pitch,
        yaw_to_vein: 0.0,
    };
    limits.plan(&target, approach)
}

/// A plan whose approach never ends by itself when the sensor sees no contact: a vein 2 mm deep
/// (radius 0.5 mm) below the workspace's centre, at 30° pitch, 5 mm above the skin.
///
/// # Errors
/// [`PlanError`]: the default robot cannot reach it (it can).
pub fn far_plan() -> Result<Plan, PlanError> {
    centre_plan(2e-3, 0.5e-3, 30f64.to_radians(), 5e-3)
}

/// The runner's configuration for the benches on the devices: [`far_plan`] at 10 mm/s with 5 mm
/// of approach, the sensor at `rate_hz`, the link's `margins`, no warm-up and no hold after a
/// stop (a trial that starts while the sensor's bias still holds the last overload stops on
/// the reversed force at once, and the next one begins).
///
/// # Errors
/// [`PlanError`]: from [`far_plan`].
pub fn device_config(rate_hz: f64, margins: &Margins) -> Result<RunnerConfig, PlanError> {
    let settings = TrialSettings {
        hold: 0.0,
        ..TrialSettings::default()
    };
    let controller = settings.controller_config(far_plan()?, 10e-3, 5e-3, rate_hz, margins);
    Ok(RunnerConfig {
        warm_up: None,
        ..RunnerConfig::devices(controller, settings.timeout)
    })
}

/// Runs trials on `devices` one after the other, each ended by the supervisor, `between` apart
/// (none when zero), until `stop` (the bench's drop: [`Workers::trial_stop`]) ends one.
pub fn run_trials(
    devices: &mut dyn Devices,
    config: &RunnerConfig,
    stop: &StopSignal,
    between: Duration,
) {
    while !stop.requested() {
        let mut clock = MonotonicClock::new();
        let _ = run_trial(devices, &mut clock, config, &mut Observers::new(), stop);
        if !between.is_zero() {
            std::thread::sleep(between);
        }
    }
}

/// A bench's threads: the robot's (its stream, its actuator) and the control loop's. On drop
/// the running trial is stopped and the control loop joined while the robot still answers
/// (the stop goes through the supervisor to the feed's rest), then the robot's threads are told
/// to quit and joined.
#[derive(Debug, Default)]
pub struct Workers {
    quit: Arc<AtomicBool>,
    stop: StopSignal,
    robot: Vec<JoinHandle<()>>,
    control: Option<JoinHandle<()>>,
}

impl Workers {
    /// No threads yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The flag the robot's threads poll: raised on drop, once the control loop has ended.
    pub fn quit(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.quit)
    }

    /// The running trial's stop, which ends the control loop ([`run_trials`]): requested on drop.
    pub fn trial_stop(&self) -> StopSignal {
        self.stop.clone()
    }

    /// Runs the robot's `work` on a thread of its own (it should poll [`Workers::quit`]).
    pub fn spawn(&mut self, work: impl FnOnce() + Send + 'static) {
        self.robot.push(std::thread::spawn(work));
    }

    /// Runs the control loop on a thread of its own (it should end on [`Workers::trial_stop`]).
    pub fn spawn_control(&mut self, work: impl FnOnce() + Send + 'static) {
        self.control = Some(std::thread::spawn(work));
    }

    /// Calls `send` every `period` (after each call, a sleep of `period`) until the drop.
    pub fn spawn_stream(&mut self, period: Duration, send: impl Fn() + Send + 'static) {
        let quit = self.quit();
        self.spawn(move || {
            while !quit.load(Ordering::Relaxed) {
                send();
                std::thread::sleep(period);
            }
        });
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.stop.request();
        if let Some(t) = self.control.take() {
            let _ = t.join();
        }
        self.quit.store(true, Ordering::Relaxed);
        for t in self.robot.drain(..) {
            let _ = t.join();
        }
    }
}

/// What the bench's robot saw its feed do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeedEvent {
    /// A trial started moving the feed.
    Moving,
    /// The stop arrived (velocity 0, or the LAS pause frame), when it was read.
    Stopped(Instant),
}

/// The measured event, over the robot's [`FeedEvent`]s.
#[derive(Debug)]
pub struct StopEvents {
    events: mpsc::Receiver<FeedEvent>,
    phase: f64,
    timeout: Duration,
}

impl StopEvents {
    /// The events as the robot reports them; a wait for one longer than `timeout` fails the event.
    pub fn new(events: mpsc::Receiver<FeedEvent>, timeout: Duration) -> Self {
        Self {
            events,
            phase: 0.0,
            timeout,
        }
    }

    /// One event: a trial starts and the feed moves, then, at a spread-out phase of the stream
    /// (a golden-ratio sequence over 0..1 ms), `overload` sends the overload and says when
    /// (taken before the send); the time from then to the stop. `clear` then takes the overload
    /// back, whether the stop came or not. A trial that stopped by itself during the phase's
    /// wait (one that started while the sensor's bias still held the last overload) is skipped
    /// for the next.
    ///
    /// # Errors
    /// [`mpsc::RecvTimeoutError`]: no event within the timeout (the bench's robot or loop died).
    pub fn measure(
        &mut self,
        overload: impl FnOnce() -> Instant,
        clear: impl FnOnce(),
    ) -> Result<Duration, mpsc::RecvTimeoutError> {
        self.phase = (self.phase + 0.618_034) % 1.0;
        loop {
            while self.events.recv_timeout(self.timeout)? != FeedEvent::Moving {}
            // Sleep, not spin: a spinning bench thread would take a core from the loop.
            std::thread::sleep(Duration::from_secs_f64(self.phase * 1e-3));
            if !self
                .events
                .try_iter()
                .any(|e| matches!(e, FeedEvent::Stopped(_)))
            {
                break;
            }
        }
        let t0 = overload();
        let stopped = loop {
            match self.events.recv_timeout(self.timeout) {
                Ok(FeedEvent::Stopped(t1)) if t1 >= t0 => break Ok(t1 - t0),
                Ok(_) => {}
                Err(e) => break Err(e),
            }
        };
        // Taken back after a timeout too: an overload left on would be in the next trials'
        // tare, and every event after it would time out as well.
        clear();
        stopped
    }
}

/// The median and the 99th percentile of `latencies` (sorted here); `None` when empty.
pub fn p50_p99(latencies: &mut [Duration]) -> Option<(Duration, Duration)> {
    let n = latencies.len();
    if n == 0 {
        return None;
    }
    latencies.sort();
    Some((latencies[n / 2], latencies[(n * 99).div_ceil(100) - 1]))
}
