//! vena-ros2's stage Positioner against rig-sim's ROS 2 stage controller, over DDS on
//! loopback only, each test on its own domain: a move settles within accuracy (and a hold
//! holds); each fault (lost status, drift beyond accuracy, a joint missing from the joint
//! states) is its own error; nobody on the topics is refused in bounded time.

use std::time::{Duration, Instant};

use vena_control::RigConfig;
use vena_hal::{Positioner, StageError, StageJoints, StageMotion};
use vena_rig::{SimStages, SimStagesConfig, StageFaults};
use vena_rig_sim::{StagePeer, StagePeerConfig};
use vena_ros2::msg::{JointTrajectory, JointTrajectoryPoint};
use vena_ros2::{DdsNetwork, Ros2Error, Ros2Stages, StagesConfig, participant};

/// One DDS test at a time: discovery of parallel participants on 2 cores is slow.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn park() -> StageJoints {
    StageJoints::new(0.0, 0.0, 0.02, 0.0, 0.0)
}

fn peer(domain: u16, faults: StageFaults, missing_joint: Option<usize>) -> StagePeer {
    let rig = RigConfig::paper_robot();
    let stages = SimStages::new(&rig, park(), SimStagesConfig::default()).with_faults(faults);
    let config = StagePeerConfig {
        domain,
        missing_joint,
        ..StagePeerConfig::default()
    };
    StagePeer::start(stages, &config).unwrap()
}

fn config() -> StagesConfig {
    StagesConfig {
        move_timeout_s: 5.0,
        ..StagesConfig::new(RigConfig::paper_robot().stage_axes())
    }
}

fn open(domain: u16, config: StagesConfig) -> Result<Ros2Stages, Ros2Error> {
    vena_ros2::stages::open(&participant(domain, &DdsNetwork::Loopback).unwrap(), config)
}

#[test]
fn the_positioner_moves_rig_sims_ros2_stages_to_the_pose() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let peer = peer(160, StageFaults::default(), None);
    let mut stages = open(160, config()).unwrap();
    assert_eq!(stages.position(), Some(park()));
    let target = StageJoints::new(0.004, 0.003, 0.021, 2f64.to_radians(), 10f64.to_radians());
    let m = stages.move_to(&target).unwrap();
    let axes = RigConfig::paper_robot().stage_axes();
    for (i, e) in m.errors(&target).iter().enumerate() {
        assert!(e.abs() <= axes[i].accuracy, "axis {i}: {e}");
    }
    // pitch: 10 deg at 30 deg/s and 300 deg/s² take 0.43 s, and 50 ms to settle.
    assert!(
        m.duration_s > 0.43 && m.duration_s < 2.0,
        "{}",
        m.duration_s
    );
    assert_eq!(peer.trajectories(), 1);
    // The status: the pose, idle; none again until a new joint state.
    let status = poll_status(&mut stages);
    assert_eq!(status.motion, StageMotion::Idle);
    assert!((status.position.axes[4] - target.axes[4]).abs() <= axes[4].accuracy);
    // Out of travel: refused before anything is sent.
    let sent = peer.trajectories();
    let e = stages
        .move_to(&StageJoints::new(0.0, 0.09, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(
        matches!(e, StageError::OutOfTravel { axis: "y", .. }),
        "{e}"
    );
    assert_eq!(peer.trajectories(), sent);
    assert_eq!(peer.refused(), 0);
}

/// The newest status, waiting at most 1 s for one.
fn poll_status(stages: &mut Ros2Stages) -> vena_hal::StageStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = stages.status(start.elapsed().as_secs_f64()).unwrap() {
            return s;
        }
        assert!(start.elapsed() < Duration::from_secs(1), "no status in 1 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_hold_stops_the_stages_where_they_are() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _peer = peer(161, StageFaults::default(), None);
    let p = participant(161, &DdsNetwork::Loopback).unwrap();
    let mut stages = vena_ros2::stages::open(&p, config()).unwrap();
    // A 30 mm move along x (1.6 s) sent as a controller's client would, then held 0.5 s in.
    let other = vena_ros2::writer::<JointTrajectory>(
        &p,
        "/stage_controller/joint_trajectory",
        &vena_ros2::command_qos(),
    )
    .unwrap();
    let start = Instant::now();
    let point = JointTrajectoryPoint {
        positions: vec![0.03, 0.0, 0.02, 0.0, 0.0],
        time_from_start: vena_ros2::msg::Duration::from_secs_f64(1.6),
        ..JointTrajectoryPoint::default()
    };
    let trajectory = JointTrajectory {
        joint_names: vena_ros2::stages::STAGE_JOINTS.map(str::to_owned).to_vec(),
        points: vec![point],
        ..JointTrajectory::default()
    };
    // The stages' own writer is matched (open waited for it); this one may not be yet.
    while poll_status(&mut stages).position.axes[0] == 0.0 {
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "the move never started"
        );
        other.write(trajectory.clone(), None).unwrap();
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    stages.hold().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let held = poll_status(&mut stages);
    assert_eq!(held.motion, StageMotion::Hold);
    std::thread::sleep(Duration::from_millis(200));
    let later = poll_status(&mut stages);
    assert_eq!(later.position, held.position);
    let x = held.position.axes[0];
    assert!(x > 0.005 && x < 0.025, "held at x = {x} m");
}

/// The error of a 30 mm move along x (1.6 s) on a controller with `faults`.
fn faulty_move(domain: u16, faults: StageFaults, config: StagesConfig) -> StageError {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _peer = peer(domain, faults, None);
    let mut stages = open(domain, config).unwrap();
    stages
        .move_to(&StageJoints::new(0.03, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err()
}

#[test]
fn lost_joint_states_fail_the_move() {
    // Silent from 0.5 s after the move's trajectory.
    let start = Instant::now();
    let e = faulty_move(
        162,
        StageFaults {
            lost_status: Some(0.5),
            ..StageFaults::default()
        },
        config(),
    );
    let text = e.to_string();
    assert!(
        text.contains("no JointState on /joint_states for") && text.contains("during a move"),
        "{text}"
    );
    assert!(start.elapsed() < Duration::from_secs(20));
}

#[test]
fn a_drifting_axis_times_out_with_its_error() {
    let e = faulty_move(
        163,
        StageFaults {
            drift: Some((0.0, 2, 1e-4)),
            ..StageFaults::default()
        },
        StagesConfig {
            move_timeout_s: 2.5,
            ..config()
        },
    );
    assert!(matches!(e, StageError::Timeout { axis: "z", .. }), "{e}");
}

#[test]
fn a_joint_missing_from_the_joint_states_is_refused_naming_it() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _peer = peer(164, StageFaults::default(), Some(4));
    let e = open(164, config()).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("has no joint \"stage_pitch\"") && text.contains("--stage-joints"),
        "{text}"
    );
}

#[test]
fn no_controller_is_refused_in_bounded_time() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let start = Instant::now();
    let e = open(
        165,
        StagesConfig {
            connect_timeout_s: 0.5,
            ..config()
        },
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("no sensor_msgs/msg/JointState with the stage joints on /joint_states"),
        "{e}"
    );
    assert!(start.elapsed() < Duration::from_secs(3));
}
