//! The runner on a scripted rig (no simulator): its pacing, its telemetry and the stop.

use std::time::{Duration, Instant};

use vena_bench::far_plan;
use vena_control::{
    ManualClock, Message, MonotonicClock, Observers, Pace, Phase, RunnerConfig, StopReason,
    StopSignal, TrialEvent, TrialSettings, run_trial,
};
use vena_hal::{
    AxisCommand, AxisState, Devices, FeedAxis, ForceSensor, HwError, SensorReading, SensorStatus,
    Wrench,
};

/// A sensor streaming a force that rises with the feed past `skin` (m) and an axis that
/// integrates its velocity command; every sensor read is timed on the wall clock.
struct Scripted {
    skin: f64,
    position: f64,
    velocity: f64,
    last_t: f64,
    sequence: u64,
    reads: Vec<Instant>,
    /// Every stop command fails (a serial line gone).
    stop_fails: bool,
}

impl Scripted {
    fn new(skin: f64) -> Self {
        Self {
            skin,
            position: 0.0,
            velocity: 0.0,
            last_t: 0.0,
            sequence: 0,
            reads: Vec::with_capacity(100_000),
            stop_fails: false,
        }
    }

    /// The largest wall-clock gap between two cycles.
    fn largest_gap(&self) -> Duration {
        self.reads
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or_default()
    }
}

impl ForceSensor for Scripted {
    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError> {
        self.reads.push(Instant::now());
        self.sequence += 1;
        let fz = 200.0 * (self.position - self.skin).max(0.0);
        Ok(Some(SensorReading {
            t: now,
            sequence: self.sequence,
            wrench: Wrench {
                force: [0.0, 0.0, fz],
                ..Wrench::default()
            },
            status: SensorStatus::default(),
            batch: Default::default(),
        }))
    }

    fn tare(&mut self, _now: f64) -> Result<(), HwError> {
        Ok(())
    }
}

impl FeedAxis for Scripted {
    fn read(&mut self, now: f64) -> Result<AxisState, HwError> {
        self.position += self.velocity * (now - self.last_t).max(0.0);
        self.last_t = now;
        Ok(AxisState {
            position: self.position,
            velocity: self.velocity,
            fault: None,
        })
    }

    fn write(&mut self, _now: f64, command: AxisCommand) -> Result<(), HwError> {
        if self.stop_fails && command == AxisCommand::Stop {
            return Err(HwError::Device {
                device: "feed",
                detail: "the line is gone".into(),
            });
        }
        self.velocity = command.velocity();
        Ok(())
    }
}

impl Devices for Scripted {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        self
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        self
    }
}

/// 0.3 s of approach on the wall clock, the skin out of reach.
fn config(timeout: f64) -> RunnerConfig {
    let settings = TrialSettings::default();
    let margins = vena_control::Margins::simulated(&vena_control::AxisModel::default());
    let controller = settings.controller_config(far_plan().unwrap(), 1e-3, 0.1, 1000.0, &margins);
    RunnerConfig {
        pace: Pace::Grid,
        ..RunnerConfig::simulated(controller, timeout)
    }
}

#[test]
fn a_sleeping_observer_never_delays_a_cycle_and_what_it_misses_is_counted() {
    let config = config(0.3);
    // Without observers.
    let mut alone = Scripted::new(1.0);
    let quiet = run_trial(
        &mut alone,
        &mut MonotonicClock::new(),
        &config,
        &mut Observers::new(),
        &StopSignal::new(),
    )
    .unwrap();
    // With one that takes 20 ms per message.
    let mut observers = Observers::new();
    let rx = observers.subscribe(8);
    let sleeper = std::thread::spawn(move || {
        let mut n = 0;
        while rx.recv_timeout(Duration::from_secs(2)).is_ok() {
            n += 1;
            std::thread::sleep(Duration::from_millis(20));
        }
        n
    });
    let mut watched = Scripted::new(1.0);
    let run = run_trial(
        &mut watched,
        &mut MonotonicClock::new(),
        &config,
        &mut observers,
        &StopSignal::new(),
    )
    .unwrap();
    drop(observers);
    let received = sleeper.join().unwrap();
    assert_eq!(run.cycles, quiet.cycles, "the same cycles on the same grid");
    assert_eq!(run.cycles, 300);
    // A blocking send would hold each cycle for the observer's 20 ms.
    let gap = watched.largest_gap();
    assert!(gap < Duration::from_millis(15), "a cycle waited {gap:?}");
    assert!(
        run.telemetry_dropped > 250,
        "dropped {}",
        run.telemetry_dropped
    );
    assert!(received >= 8, "received {received}");
    assert!(received < 40, "received {received}");
}

#[test]
fn observers_see_every_cycle_and_the_events_before_its_frame() {
    // The skin 0.5 mm past the start: contact, then the approach goes on into the tissue until
    // the entry window ends (the scripted force never drops).
    let mut rig = Scripted::new(0.5e-3);
    let mut observers = Observers::new();
    let rx = observers.subscribe(1_000_000);
    let mut config = config(30.0);
    config.controller.approach = 0.5e-3;
    config.controller.speed = 10e-3;
    let run = run_trial(
        &mut rig,
        &mut ManualClock::new(),
        &config,
        &mut observers,
        &StopSignal::new(),
    )
    .unwrap();
    let messages: Vec<Message> = rx.try_iter().collect();
    let frames = messages
        .iter()
        .filter(|m| matches!(m, Message::Cycle(_)))
        .count() as u64;
    assert_eq!(frames, run.cycles);
    assert_eq!(run.telemetry_dropped, 0);
    assert!(matches!(messages.last(), Some(Message::End { .. })));
    let contact = messages
        .iter()
        .position(|m| matches!(m, Message::Event(TrialEvent::Contact(_))))
        .expect("a contact event");
    // The contact's frame follows it and already has the feed from contact: 0.
    match messages[contact + 1..]
        .iter()
        .find(|m| matches!(m, Message::Cycle(_)))
    {
        Some(Message::Cycle(f)) => assert_eq!(f.feed, Some(0.0)),
        other => panic!("no frame after the contact: {other:?}"),
    }
    let stop = messages.iter().find_map(|m| match m {
        Message::Event(TrialEvent::Stop { reason, .. }) => Some(*reason),
        _ => None,
    });
    assert!(
        matches!(stop, Some(StopReason::NoEntryInWindow { .. })),
        "{stop:?}"
    );
    assert_eq!(stop, run.log.stop_reason);
    assert_eq!(run.phase, Phase::Done);
}

#[test]
fn a_raised_stop_goes_through_the_supervisor() {
    let mut rig = Scripted::new(1.0);
    let stop = StopSignal::new();
    stop.request();
    let run = run_trial(
        &mut rig,
        &mut ManualClock::new(),
        &config(0.3),
        &mut Observers::new(),
        &stop,
    )
    .unwrap();
    assert_eq!(run.log.stop_reason, Some(StopReason::OperatorStop));
    assert_eq!(run.log.abort, Some(StopReason::OperatorStop));
    assert_eq!(run.phase, Phase::Aborted);
    assert_eq!(rig.velocity, 0.0, "the feed was left stopped");
}

/// The runner's final stop is sent whatever ended the loop; when it fails, the result says so
/// (a report and a record carry it), it is not dropped.
#[test]
fn a_failed_final_stop_is_in_the_result() {
    let config = config(0.05);
    let mut fine = Scripted::new(1.0);
    let run = run_trial(
        &mut fine,
        &mut ManualClock::new(),
        &config,
        &mut Observers::new(),
        &StopSignal::new(),
    )
    .unwrap();
    assert_eq!(run.final_stop_error, None);
    assert_eq!(fine.velocity, 0.0, "the final stop stopped the feed");
    let mut broken = Scripted::new(1.0);
    broken.stop_fails = true;
    let run = run_trial(
        &mut broken,
        &mut ManualClock::new(),
        &config,
        &mut Observers::new(),
        &StopSignal::new(),
    )
    .unwrap();
    let e = run.final_stop_error.expect("the failed stop is reported");
    assert!(e.contains("feed") && e.contains("the line is gone"), "{e}");
}
