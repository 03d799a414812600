//! The positioning and the stage watch in the trial, on a scripted rig with scripted stages:
//! the runner moves the stages to the planned pose before the tare, and only then tares; a pose
//! not reached is an abort with its reason and the feed never moves; from the tare to the end
//! of the withdraw every stage fault (alarm, limit switch, motion beyond accuracy, lost status)
//! stops the feed within one status period (lost status: within its allowed age), with its own
//! reason, and the needle withdraws along its own axis; an operator stop holds the stages; the
//! stages park once the needle is out.

use proptest::prelude::*;
use vena_bench::far_plan;
use vena_control::{
    ManualClock, Message, Observers, Pace, Phase, PositioningConfig, RigConfig, RunResult,
    RunnerConfig, StageStep, Staged, StopReason, StopSignal, TrialEvent, TrialSettings, run_trial,
};
use vena_hal::{
    AxisCommand, AxisState, Devices, FeedAxis, ForceSensor, HwError, Positioner, SensorReading,
    SensorStatus, StageAxisModel, StageError, StageJoints, StageMotion, StageMove, StageStatus,
    Wrench,
};

const CYCLE: f64 = 1e-3;

/// A sensor that reads no force and an axis that integrates its command; every write logged.
#[derive(Default)]
struct Feed {
    position: f64,
    velocity: f64,
    last_t: f64,
    sequence: u64,
    tares: Vec<f64>,
    writes: Vec<(f64, AxisCommand)>,
    /// The operator's stop, raised from this time on (s).
    stop_at: Option<(f64, StopSignal)>,
}

impl ForceSensor for Feed {
    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError> {
        self.sequence += 1;
        if let Some((t, stop)) = &self.stop_at
            && now >= *t
        {
            stop.request();
        }
        Ok(Some(SensorReading {
            t: now,
            sequence: self.sequence,
            wrench: Wrench::default(),
            status: SensorStatus::default(),
            batch: Default::default(),
        }))
    }

    fn tare(&mut self, now: f64) -> Result<(), HwError> {
        self.tares.push(now);
        Ok(())
    }
}

impl FeedAxis for Feed {
    fn read(&mut self, now: f64) -> Result<AxisState, HwError> {
        self.position += self.velocity * (now - self.last_t).max(0.0);
        self.last_t = now;
        Ok(AxisState {
            position: self.position,
            velocity: self.velocity,
            fault: None,
        })
    }

    fn write(&mut self, now: f64, command: AxisCommand) -> Result<(), HwError> {
        self.velocity = command.velocity();
        self.writes.push((now, command));
        Ok(())
    }
}

impl Devices for Feed {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        self
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        self
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Fault {
    Alarm(u16),
    Limit(usize),
    /// An axis jumps by this many times its accuracy.
    Motion(usize, f64),
    Lost,
}

/// What a refused move returns.
type Refusal = fn() -> StageError;

/// Stages that settle exactly at their target and report every `period` s on the trial's
/// clock, with a fault from a time on.
struct Stages {
    axes: [StageAxisModel; 5],
    pose: StageJoints,
    period: f64,
    last: f64,
    fault: Option<(f64, Fault)>,
    /// What the next move does instead of settling.
    refuse: Option<Refusal>,
    moves: Vec<StageJoints>,
    holds: u32,
}

impl Stages {
    fn new(period: f64) -> Self {
        let rig = RigConfig::paper_robot();
        Self {
            axes: rig.stage_axes(),
            pose: rig.park(),
            period,
            last: f64::NEG_INFINITY,
            fault: None,
            refuse: None,
            moves: Vec::new(),
            holds: 0,
        }
    }
}

impl Positioner for Stages {
    fn move_to(&mut self, target: &StageJoints) -> Result<StageMove, StageError> {
        StageAxisModel::check_target(&self.axes, target)?;
        if let Some(refuse) = self.refuse {
            return Err(refuse());
        }
        self.moves.push(*target);
        self.pose = *target;
        Ok(StageMove {
            reached: *target,
            duration_s: 1.5,
        })
    }

    fn status(&mut self, now: f64) -> Result<Option<StageStatus>, HwError> {
        let fault = self.fault.filter(|&(t, _)| now >= t).map(|(_, f)| f);
        if fault == Some(Fault::Lost) || now - self.last < self.period {
            return Ok(None);
        }
        self.last = now;
        let mut s = StageStatus {
            t: now,
            position: self.pose,
            motion: StageMotion::Idle,
            limit_pins: 0,
        };
        match fault {
            Some(Fault::Alarm(code)) => s.motion = StageMotion::Alarm(code),
            Some(Fault::Limit(i)) => s.limit_pins = 1 << i,
            Some(Fault::Motion(i, k)) => s.position.axes[i] += k * self.axes[i].accuracy,
            Some(Fault::Lost) | None => {}
        }
        Ok(Some(s))
    }

    fn hold(&mut self) -> Result<(), HwError> {
        self.holds += 1;
        Ok(())
    }
}

/// 5 mm of approach at 10 mm/s to no contact (a stop at 7 mm), a 0.5 s hold, the withdraw:
/// about 1.9 s on a manual clock; the stages watched with `max_age` between statuses.
fn config(max_age: f64) -> RunnerConfig {
    let settings = TrialSettings::default();
    let margins = vena_control::Margins::simulated(&vena_control::AxisModel::default());
    let plan = far_plan().unwrap();
    let controller = settings.controller_config(plan, 10e-3, 5e-3, 1000.0, &margins);
    RunnerConfig {
        pace: Pace::Grid,
        positioning: Some(PositioningConfig::new(
            &RigConfig::paper_robot(),
            &plan.pose,
            max_age,
        )),
        ..RunnerConfig::simulated(controller, 5.0)
    }
}

fn run(
    feed: &mut Feed,
    stages: &mut Stages,
    config: &RunnerConfig,
    stop: &StopSignal,
) -> (RunResult, Vec<Message>) {
    let mut observers = Observers::new();
    let rx = observers.subscribe_unbounded();
    let mut staged = Staged {
        devices: feed,
        stages,
    };
    let result = run_trial(
        &mut staged,
        &mut ManualClock::new(),
        config,
        &mut observers,
        stop,
    )
    .unwrap();
    drop(observers);
    (result, rx.try_iter().collect())
}

#[test]
fn the_stages_reach_the_pose_before_the_tare_and_park_after_the_withdraw() {
    let (mut feed, mut stages) = (Feed::default(), Stages::new(0.005));
    let config = config(0.03);
    let (r, messages) = run(&mut feed, &mut stages, &config, &StopSignal::new());
    let p = config.positioning.unwrap();
    assert_eq!(r.phase, Phase::Done, "{:?}", r.log.abort);
    assert_eq!(r.log.transitions[0].phase, Phase::Positioning);
    assert_eq!(r.log.transitions[1].phase, Phase::Tare);
    // The planned pose first, the park last; the sensor tared once the pose was reached.
    assert_eq!(stages.moves, vec![p.target, p.park]);
    assert_eq!(stages.moves[0].axes[4], far_plan().unwrap().pose.pitch);
    assert!(!feed.tares.is_empty());
    let done = r.positioning.unwrap();
    assert_eq!(done.reached, Some(p.target));
    assert_eq!(done.duration_s, Some(1.5));
    assert_eq!(done.parked, Some(p.park));
    assert_eq!(done.errors(), Some([0.0; 5]));
    assert!(r.log.withdrawn.is_some());
    // The live stream: positioning, positioned, watched reports, parked, then the end.
    let steps: Vec<StageStep> = messages
        .iter()
        .filter_map(|m| match m {
            Message::Event(TrialEvent::Stages(s)) => Some(s.step),
            _ => None,
        })
        .collect();
    assert_eq!(steps[..2], [StageStep::Positioning, StageStep::Positioned]);
    assert_eq!(steps.last(), Some(&StageStep::Parked));
    let watched = steps.iter().filter(|&&s| s == StageStep::Watched).count();
    // At most one report per 0.1 s while nothing changes (about 1.9 s of trial).
    assert!((15..=25).contains(&watched), "{watched} reports");
    assert_eq!(stages.holds, 0);
}

#[test]
fn a_pose_not_reached_aborts_with_its_reason_and_the_feed_never_moves() {
    let cases: [(Refusal, &str); 4] = [
        (
            || StageError::Timeout {
                axis: "y",
                timeout_s: 10.0,
                error: 0.2,
                accuracy: 0.006,
                unit: "mm",
            },
            "positioning_timeout",
        ),
        (
            || StageError::Alarm {
                code: 1,
                detail: "hard limit".into(),
            },
            "stage_alarm",
        ),
        (|| StageError::Limit { axis: "x" }, "stage_limit"),
        (|| StageError::Held, "positioning_held"),
    ];
    for (refuse, name) in cases {
        let (mut feed, mut stages) = (Feed::default(), Stages::new(0.005));
        stages.refuse = Some(refuse);
        let (r, _) = run(&mut feed, &mut stages, &config(0.03), &StopSignal::new());
        assert_eq!(r.log.abort.map(|a| a.name()), Some(name));
        assert_eq!(r.phase, Phase::Aborted);
        assert_eq!(r.cycles, 0);
        assert!(feed.tares.is_empty(), "{name}: tared");
        assert_eq!(feed.writes.len(), 1, "{name}");
        assert_eq!(feed.writes[0].1, AxisCommand::Stop);
        let done = r.positioning.unwrap();
        assert_eq!(done.reached, None);
        assert!(done.error.is_some());
        assert_eq!(
            vena_control::abort_outcome(&r.log),
            Some(vena_control::Outcome::Fault)
        );
    }
    // A pose out of the travel: refused before anything moves, the axis named.
    let (mut feed, mut stages) = (Feed::default(), Stages::new(0.005));
    let mut config = config(0.03);
    if let Some(p) = config.positioning.as_mut() {
        p.target.axes[0] = 0.5;
    }
    let (r, _) = run(&mut feed, &mut stages, &config, &StopSignal::new());
    assert_eq!(
        r.log.abort,
        Some(StopReason::PoseUnreachable {
            axis: vena_control::StageAxis::X
        })
    );
    assert!(stages.moves.is_empty());
    let error = r.positioning.unwrap().error.unwrap();
    assert!(
        error.contains("stage x") && error.contains("0..70"),
        "{error}"
    );
}

#[test]
fn an_operator_stop_holds_the_stages_too() {
    // In the insertion: the supervisor stops the feed and the stages are held (once); the
    // needle stays where it stopped, and nothing parks.
    let stop = StopSignal::new();
    let mut feed = Feed {
        stop_at: Some((0.3, stop.clone())),
        ..Feed::default()
    };
    let mut stages = Stages::new(0.005);
    let (r, _) = run(&mut feed, &mut stages, &config(0.03), &stop);
    assert_eq!(r.log.abort, Some(StopReason::OperatorStop));
    assert_eq!(stages.holds, 1);
    assert_eq!(r.log.withdrawn, None);
    assert_eq!(r.positioning.unwrap().parked, None);
    assert_eq!(stages.moves.len(), 1);
    // During the positioning: the move is given up and held, the feed never moves.
    let (mut feed, mut stages) = (Feed::default(), Stages::new(0.005));
    let stop = StopSignal::new();
    stop.request();
    let (r, _) = run(&mut feed, &mut stages, &config(0.03), &stop);
    assert_eq!(r.log.abort, Some(StopReason::PositioningHeld));
    assert_eq!((stages.holds, stages.moves.len(), r.cycles), (1, 0, 0));
}

fn fault() -> impl Strategy<Value = Fault> {
    prop_oneof![
        (1..20_u16).prop_map(Fault::Alarm),
        (0..5_usize).prop_map(Fault::Limit),
        (0..5_usize, 1.5..50.0_f64, any::<bool>())
            .prop_map(|(i, k, neg)| Fault::Motion(i, if neg { -k } else { k })),
        Just(Fault::Lost),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Every stage fault from the tare to the end of the withdraw stops the feed within one
    /// status period (a lost status within its allowed age), with its own reason; the stages
    /// are held; the needle then withdraws along its own axis to its start; nothing parks.
    #[test]
    fn every_stage_fault_stops_the_feed_within_one_status_period(
        fault in fault(),
        at in 0.02..1.5_f64,
        period in 0.002..0.02_f64,
    ) {
        let max_age = 3.0 * period + CYCLE;
        let (mut feed, mut stages) = (Feed::default(), Stages::new(period));
        stages.fault = Some((at, fault));
        let (r, _) = run(&mut feed, &mut stages, &config(max_age), &StopSignal::new());
        let reason = r.log.abort.expect("an abort");
        let name = match fault {
            Fault::Alarm(_) => "stage_alarm",
            Fault::Limit(_) => "stage_limit",
            Fault::Motion(..) => "stage_motion",
            Fault::Lost => "stage_status_lost",
        };
        prop_assert_eq!(reason.name(), name);
        prop_assert!(reason.withdraws());
        if let (Fault::Alarm(code), StopReason::StageAlarm { code: c }) = (fault, reason) {
            prop_assert_eq!(code, c);
        }
        // The bound: the first status after the fault comes within a period (and a cycle);
        // a lost one is judged once its age is past.
        let bound = match fault {
            Fault::Lost => at + max_age + 2.0 * CYCLE,
            _ => at + period + 2.0 * CYCLE,
        };
        for &(t, c) in &feed.writes {
            prop_assert!(
                t <= bound || c.velocity() <= 0.0,
                "forward {:?} at {} s, the fault at {} s", c, t, at
            );
        }
        let stopped = r.log.stop_commanded_t.unwrap();
        prop_assert!(stopped <= bound, "stopped at {} s, bound {} s", stopped, bound);
        prop_assert_eq!(stages.holds, 1);
        // Out along its own axis, back to its start, and still.
        let withdrawn = r.log.withdrawn.expect("withdrawn");
        prop_assert!(withdrawn.position <= r.start_position + 1e-6 + 0.01 * CYCLE);
        prop_assert!(feed.writes.iter().any(|&(_, c)| c.velocity() < 0.0));
        prop_assert_eq!(feed.writes.last().map(|w| w.1), Some(AxisCommand::Stop));
        prop_assert_eq!(r.positioning.unwrap().parked, None);
        prop_assert_eq!(stages.moves.len(), 1);
    }
}
