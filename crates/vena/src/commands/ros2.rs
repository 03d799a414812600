//! `vena ros2`: the controller as a ROS 2 node on DDS, the same device trial as `vena run
//! --sensor` (hw_run's steps) over the robot's topics; and `vena rig-sim --ros2`, the simulated
//! rig as that robot.

use std::time::Duration;

use vena_control::{MonotonicClock, StopSignal};
use vena_hal::confirmation::ConfirmationSensor;
use vena_hw::driver::Mounting;
use vena_ros2::confirmation::{DdsBloodLevel, DdsTipImpedance};
use vena_ros2::{
    DdsNetwork, FeedConfig, NodeConfig, NodeTopics, Ros2Devices, RosClock, Stamps, Topics,
};
use vena_runtime::{OpenDevices, Source, TrialDevices, WireCounts};

use crate::cli::{RigSimArgs, Ros2Args, Ros2Confirmation, Ros2Wiring};
use crate::error::bad;

use super::closed_loop::stop_on_ctrl_c;
use super::hw_run::{DeviceTrial, finish, prepare, run_session};

/// A ROS 2 error: bad input (exit 2) when a name or an interface is at fault.
pub fn ros2_error(e: vena_ros2::Ros2Error) -> anyhow::Error {
    if e.is_bad_input() {
        bad(e.to_string())
    } else {
        anyhow::Error::new(e)
    }
}

/// The topics and the network of the flags, checked.
fn wiring(w: &Ros2Wiring, node: &str) -> anyhow::Result<(Topics, DdsNetwork)> {
    let topics = Topics {
        wrench: w.wrench_topic.clone(),
        feed_state: w.feed_state_topic.clone(),
        feed_command: w.feed_command_topic.clone(),
        feed_joint: w.feed_joint.clone(),
        node: node.to_owned(),
    };
    topics.validate().map_err(ros2_error)?;
    if w.domain > 232 {
        return Err(bad(format!(
            "--domain {} is out of range: must be 0..232",
            w.domain
        )));
    }
    let network = match &w.dds_interface {
        Some(name) => DdsNetwork::Interface(name.clone()),
        None => DdsNetwork::Loopback,
    };
    network.address().map_err(ros2_error)?;
    Ok((topics, network))
}

/// Runs `vena ros2`.
pub fn run(args: &Ros2Args) -> anyhow::Result<()> {
    if args.control.predictive {
        return Err(crate::error::bad(
            "--predictive runs on the simulated rig only (its redirections pivot the simulated stages): drop --predictive",
        ));
    }
    let (topics, network) = wiring(&args.dds, &args.node_topics)?;
    let mounting = Mounting::from_axis(&args.axial)
        .ok_or_else(|| bad(format!("--axial {}: must be z, +z or -z", args.axial)))?;
    let sensor = format!("ros2:{}", topics.wrench);
    let feed = format!("ros2:{}", topics.feed_command);
    let t = DeviceTrial {
        insertion: &args.insertion,
        control: &args.control,
        out: &args.out,
        record: &args.record,
        json: args.json,
        sensor: &sensor,
        feed: &feed,
        rt_priority: args.rt.priority()?,
        confirmation: args.confirmation.map(Ros2Confirmation::topic),
    };
    if args.control.response_s.is_some() {
        return Err(bad(
            "--response-s slows the simulated axis; over ROS 2 the response is the robot's own \
             (leave it out)",
        ));
    }
    let p = prepare(&t, vena_control::RigConfig::ros2_margins)?;
    let config = NodeConfig {
        domain: args.dds.domain,
        network,
        topics,
        mounting,
        // A message older than the watchdog cannot be a fresh sample.
        max_age: p.run.config.controller.safety.watchdog,
        stamps: Stamps {
            use_sim_time: args.use_sim_time,
            relative: args.relative_stamps,
        },
        feed: FeedConfig::default(),
    };
    let participant = vena_ros2::participant(config.domain, &config.network).map_err(ros2_error)?;
    vena_ros2::check_sockets(&config.network).map_err(ros2_error)?;
    let mut node = Some(NodeTopics::open(&participant, &config.topics).map_err(ros2_error)?);
    // The robot on /robot_description and /tf: the stages at the plan's pose until their joint
    // states say otherwise, the feed at its joint's.
    let stage_topics = super::stages::stage_topics(&args.stage)?;
    let pose = planned_joints(&p.run);
    let _view = vena_ros2::tf::RobotView::start(
        &participant,
        vena_ros2::tf::ViewConfig {
            urdf: vena_control::urdf::PAPER_ROBOT_URDF.into(),
            stages: stage_topics.clone(),
            feed_state: config.topics.feed_state.clone(),
            feed_joint: config.topics.feed_joint.clone(),
            pose,
        },
    )
    .map_err(ros2_error)?;
    let mut stages = match args.stages {
        true => Some(
            vena_ros2::stages::open(
                &participant,
                vena_ros2::StagesConfig {
                    topics: stage_topics,
                    ..vena_ros2::StagesConfig::new(p.run.rig.stage_axes())
                },
            )
            .map_err(ros2_error)?,
        ),
        false => None,
    };
    // The node's clock: /clock under --use-sim-time (it must tick before any trial is
    // recorded), else the host's, made for each trial.
    let mut sim_clock = match args.use_sim_time {
        true => {
            let c = RosClock::subscribe(&participant).map_err(ros2_error)?;
            c.wait_for_clock(Duration::from_secs(5))
                .map_err(ros2_error)?;
            Some(c)
        }
        false => None,
    };
    // Ctrl-C (or SIGTERM): the operator's stop in a trial, the node's end between trials.
    let ctrl_c = StopSignal::new();
    let interrupted = stop_on_ctrl_c(&ctrl_c)?;
    loop {
        if !args.once {
            // Wait for a start request (bounded by Ctrl-C).
            loop {
                if ctrl_c.requested() {
                    return Ok(());
                }
                if node.as_mut().is_some_and(NodeTopics::take_start) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        if let Some(stages) = stages.as_mut() {
            let m = super::stages::move_to(stages, &pose)?;
            let worst = m
                .errors(&pose)
                .iter()
                .zip(p.run.rig.stage_axes())
                .map(|(e, a)| e.abs() / a.accuracy)
                .fold(0.0, f64::max);
            eprintln!(
                "vena: stages at the planned pose in {:.3} s (the farthest axis at {:.0}% of its \
                 accuracy)",
                m.duration_s,
                worst * 100.0
            );
        }
        let stop = StopSignal::new();
        let mut devices =
            Ros2Devices::open(&participant, &config, stop.clone()).map_err(ros2_error)?;
        // The confirmation channel's topic, subscribed for the trial, with its watchdog.
        let watchdog = p.run.settings.confirmation.map_or(
            vena_hal::confirmation::DEFAULT_CONFIRMATION_WATCHDOG_S,
            |c| c.watchdog,
        );
        let confirmation: Option<Box<dyn ConfirmationSensor + Send>> = match args.confirmation {
            None => None,
            Some(c @ Ros2Confirmation::Impedance) => Some(Box::new(
                DdsTipImpedance::open(&participant, c.topic(), watchdog).map_err(ros2_error)?,
            )),
            Some(c @ Ros2Confirmation::Flashback) => Some(Box::new(
                DdsBloodLevel::open(&participant, c.topic(), watchdog).map_err(ros2_error)?,
            )),
        };
        // Ctrl-C in the trial is the operator's stop.
        let forward = {
            let (ctrl_c, stop) = (ctrl_c.clone(), stop.clone());
            let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let flag = std::sync::Arc::clone(&done);
            let h = std::thread::spawn(move || {
                while !flag.load(std::sync::atomic::Ordering::Relaxed) {
                    if ctrl_c.requested() {
                        stop.request();
                    }
                    std::thread::sleep(Duration::from_millis(2));
                }
            });
            (done, h)
        };
        let stalls_before = sim_clock.as_ref().map_or(0, RosClock::stalled);
        let clock: Box<dyn vena_hal::Clock + Send + '_> = match sim_clock.as_mut() {
            Some(c) => Box::new(BorrowedClock(c)),
            None => Box::new(MonotonicClock::new()),
        };
        let source = Source::Devices(OpenDevices {
            run: p.run.clone(),
            devices: Box::new(RosLink {
                devices: &mut devices,
                no_reply_after_s: config.feed.no_reply_after,
                confirmation,
            }),
            clock,
            sensor: sensor.clone(),
            feed: feed.clone(),
            rt_priority: t.rt_priority,
            stages: None,
        });
        let mut telemetry = None;
        let report = run_session(&t, source, &stop, |observers| {
            // The node's publishers: the trial's events and state on its topics.
            telemetry = node
                .take()
                .map(|n| vena_ros2::publish_trial(n, observers.subscribe(4096)));
        })
        // Messages came but none was taken: say how many, why, and the flag that fixes it.
        .map_err(|e| match devices.sensor.rejections(&config.topics.wrench) {
            Some(why) => e.context(why),
            None => e,
        });
        forward.0.store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = forward.1.join();
        // The session closed the observers' channels: the telemetry thread ends with the trial.
        if let Some(h) = telemetry {
            node = h?.join().ok();
        }
        let stalls = sim_clock.as_ref().map_or(0, RosClock::stalled) - stalls_before;
        if stalls > 0 {
            eprintln!(
                "vena: /clock stood still {stalls} time(s) for over {} s in the trial: the \
                 node's clock ran on at this host's rate meanwhile",
                RosClock::STALL
            );
        }
        finish(&t, &p, report?, &interrupted)?;
        if args.once || ctrl_c.requested() {
            return Ok(());
        }
    }
}

/// The stages' joints for the trial's plan: its site and angles, the needle's hub at half the
/// z travel (where `vena rig-sim` parks it).
fn planned_joints(run: &vena_runtime::HwRun) -> vena_hal::StageJoints {
    vena_hal::StageJoints::from_pose(&run.plan.pose, run.rig.stages.z.travel_mm * 0.5e-3)
}

/// The node's devices as a session drives them: what their topics counted.
struct RosLink<'a> {
    devices: &'a mut Ros2Devices,
    /// The feed's no-reply limit, in s.
    no_reply_after_s: f64,
    /// The confirmation channel's topic, if the trial has one.
    confirmation: Option<Box<dyn ConfirmationSensor + Send>>,
}

impl vena_control::Devices for RosLink<'_> {
    fn sensor(&mut self) -> &mut dyn vena_control::ForceSensor {
        self.devices.sensor()
    }

    fn feed(&mut self) -> &mut dyn vena_control::FeedAxis {
        self.devices.feed()
    }

    fn wait(&mut self, clock: &mut dyn vena_hal::Clock, deadline: f64) {
        self.devices.wait(clock, deadline);
    }

    fn confirmation(&mut self) -> Option<&mut dyn ConfirmationSensor> {
        self.confirmation
            .as_mut()
            .map(|c| c.as_mut() as &mut dyn ConfirmationSensor)
    }
}

impl TrialDevices for RosLink<'_> {
    fn wire_counts(&self) -> WireCounts {
        let (s, f) = (self.devices.sensor.counters(), self.devices.feed.counters());
        WireCounts {
            received: s.received,
            lost: s.superseded,
            garbage: s.stale + s.non_finite + f.without_joint + f.non_finite,
            duplicated: 0,
            reordered: s.out_of_order,
            feed_fault: Vec::new(),
            axis_no_reply_after_s: self.no_reply_after_s,
        }
    }
}

/// The node's `/clock`, lent to a trial.
struct BorrowedClock<'a>(&'a mut RosClock);

impl vena_hal::Clock for BorrowedClock<'_> {
    fn now(&self) -> f64 {
        self.0.now()
    }

    fn sleep_until(&mut self, t: f64) {
        self.0.sleep_until(t);
    }
}

/// Runs `vena rig-sim --ros2`.
pub fn rig_sim(args: &RigSimArgs) -> anyhow::Result<()> {
    super::check_rate(args.rate)?;
    // The wire faults are the Net F/T's and the LAS's: over DDS only the silences apply.
    let wire_faults = [
        ("--loss", args.loss > 0.0),
        ("--reorder", args.reorder > 0.0),
        ("--duplicate", args.duplicate > 0.0),
        (
            "--status-error-after-s",
            args.status_error_after_s.is_some(),
        ),
        ("--saturate-after-s", args.saturate_after_s.is_some()),
        ("--feed-fault-after-s", args.feed_fault_after_s.is_some()),
        ("--stage-alarm-after-s", args.stage_alarm_after_s.is_some()),
        ("--stage-limit-after-s", args.stage_limit_after_s.is_some()),
        ("--stage-garbage", args.stage_garbage),
    ];
    if let Some((flag, _)) = wire_faults.iter().find(|(_, given)| *given) {
        return Err(bad(format!(
            "{flag} is a fault of the Net F/T, LAS or Grbl protocol; with --ros2 only \
             --stall-after-s, --feed-silent-after-s, --stage-silent-after-s, \
             --stage-drift-after-s and --stage-missing-joint apply"
        )));
    }
    let (topics, network) = wiring(&args.dds, "/vena")?;
    let rig_config = super::closed_loop::load_rig(args.rig.as_deref())?;
    let (rig, setup) =
        vena_rig::profile_rig(&args.profile, args.rate, args.seed, rig_config.axis())?;
    let mounting = Mounting::from_axis(&args.axial)
        .ok_or_else(|| bad(format!("--axial {}: must be +z or -z", args.axial)))?;
    let faults = vena_rig_sim::DeviceFaults {
        stall_after_s: args.stall_after_s,
        feed_silent_after_s: args.feed_silent_after_s,
        ..Default::default()
    };
    let config = vena_rig_sim::ros2::RobotConfig {
        domain: args.dds.domain,
        network,
        topics,
        rate_hz: setup.sensor.rate_hz,
        mounting,
        faults,
        rt_priority: args.rt.priority()?,
    };
    let (tx, rx) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = tx.send(());
    })?;
    let stages = stage_controller(args, &rig_config, &config.network)?;
    let robot = vena_rig_sim::ros2::Ros2Robot::start(rig, &config).map_err(ros2_error)?;
    vena_ros2::check_sockets(&config.network).map_err(ros2_error)?;
    if let Some(line) = robot.realtime().and_then(|rt| rt.note("the robot's loop")) {
        eprintln!("{line}");
    }
    outln!(
        "ros2: domain {} wrench {} joint state {} command {}",
        config.domain,
        config.topics.wrench,
        config.topics.feed_state,
        config.topics.feed_command
    )?;
    outln!(
        "stages: ros2 trajectory {} joint state {} joints {}",
        args.stage.stage_trajectory_topic,
        args.stage.stage_state_topic,
        args.stage.stage_joints
    )?;
    std::io::Write::flush(&mut std::io::stdout())?;
    let _ = rx.recv();
    robot.shutdown();
    stages.shutdown();
    Ok(())
}

/// The simulated stage controller on ROS 2, parked as the Grbl one (`vena rig-sim`), with the
/// `--stage-*` faults JointState can show.
fn stage_controller(
    args: &RigSimArgs,
    rig: &vena_control::RigConfig,
    network: &DdsNetwork,
) -> anyhow::Result<vena_rig_sim::StagePeer> {
    let missing_joint = args
        .stage_missing_joint
        .as_deref()
        .map(|axis| {
            vena_hal::STAGE_AXES
                .iter()
                .position(|a| *a == axis)
                .ok_or_else(|| {
                    bad(format!(
                        "--stage-missing-joint {axis}: must be one of x, y, z, yaw, pitch"
                    ))
                })
        })
        .transpose()?;
    let faults = vena_rig_sim::ros2_stages::faults(
        super::rig_sim::after("--stage-silent-after-s", args.stage_silent_after_s)?,
        super::rig_sim::after("--stage-drift-after-s", args.stage_drift_after_s)?,
    );
    let stages = super::rig_sim::sim_stages(args, rig).with_faults(faults);
    let config = vena_rig_sim::StagePeerConfig {
        domain: args.dds.domain,
        network: network.clone(),
        topics: super::stages::stage_topics(&args.stage)?,
        missing_joint,
        ..vena_rig_sim::StagePeerConfig::default()
    };
    vena_rig_sim::StagePeer::start(stages, &config).map_err(ros2_error)
}
