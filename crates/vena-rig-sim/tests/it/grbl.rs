//! The Grbl stage driver of vena-hw against the simulated controller on a pty: a move settles
//! within accuracy; each fault (alarm, limit switch, lost status, drift, garbage) is its own
//! error; a device that is not a Grbl controller is refused.

use std::time::Duration;

use vena_control::RigConfig;
use vena_hal::{Positioner, StageError, StageJoints, StageMotion};
use vena_hw::driver::{GrblStages, GrblStagesConfig};
use vena_rig::{SimStages, SimStagesConfig, StageFaults};
use vena_rig_sim::GrblPeer;

fn park() -> StageJoints {
    StageJoints::new(0.0, 0.0, 0.02, 0.0, 0.0)
}

fn peer(faults: StageFaults, garbage: bool) -> (GrblPeer, RigConfig) {
    let rig = RigConfig::paper_robot();
    let stages = SimStages::new(&rig, park(), SimStagesConfig::default()).with_faults(faults);
    (GrblPeer::start(stages, garbage).unwrap(), rig)
}

fn config() -> GrblStagesConfig {
    GrblStagesConfig {
        connect_timeout: Duration::from_millis(500),
        move_timeout: Duration::from_secs(5),
        ..GrblStagesConfig::default()
    }
}

fn open(peer: &GrblPeer, rig: &RigConfig) -> GrblStages {
    GrblStages::open(peer.path(), rig.stage_axes(), config()).unwrap()
}

/// The error of a 30 mm move along x on a controller with `faults`.
fn faulty_move(faults: StageFaults) -> StageError {
    let (p, rig) = peer(faults, false);
    open(&p, &rig)
        .move_to(&StageJoints::new(0.03, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err()
}

#[test]
fn a_move_over_gcode_settles_within_accuracy() {
    let (p, rig) = peer(StageFaults::default(), false);
    let mut stages = open(&p, &rig);
    assert_eq!(stages.banner(), "Grbl 1.1h ['$' for help]");
    let target = StageJoints::new(0.004, 0.003, 0.02, 2f64.to_radians(), 1f64.to_radians());
    let m = stages.move_to(&target).unwrap();
    let axes = rig.stage_axes();
    for (i, e) in m.errors(&target).iter().enumerate() {
        assert!(e.abs() <= axes[i].accuracy, "axis {i}: {e}");
    }
    // x: 4 mm at 20 mm/s and 200 mm/s² take 0.3 s, and 50 ms to settle.
    assert!(m.duration_s > 0.3 && m.duration_s < 2.0, "{}", m.duration_s);
    // Still after the move: the status says idle there.
    std::thread::sleep(Duration::from_millis(20));
    let mut status = None;
    for _ in 0..100 {
        status = stages.status(0.0).unwrap().or(status);
        if status.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = status.expect("a status within 0.5 s");
    assert_eq!(status.motion, StageMotion::Idle);
    // Out of travel: refused before anything is sent.
    let e = stages
        .move_to(&StageJoints::new(0.0, 0.09, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(
        matches!(e, StageError::OutOfTravel { axis: "y", .. }),
        "{e}"
    );
}

#[test]
fn an_alarm_during_the_move_is_an_alarm() {
    let e = faulty_move(StageFaults {
        alarm: Some((0.4, 1)),
        ..StageFaults::default()
    });
    let StageError::Alarm { code, detail } = e else {
        panic!("{e}")
    };
    assert_eq!(code, 1);
    assert!(detail.starts_with("hard limit"), "{detail}");
}

#[test]
fn a_limit_switch_is_a_limit() {
    let e = faulty_move(StageFaults {
        limit: Some((0.3, 3)),
        ..StageFaults::default()
    });
    assert!(matches!(e, StageError::Limit { axis: "yaw" }), "{e}");
}

#[test]
fn lost_status_fails_the_move() {
    let e = faulty_move(StageFaults {
        lost_status: Some(0.5),
        ..StageFaults::default()
    });
    assert!(e.to_string().contains("no status report for"), "{e}");
}

#[test]
fn a_drifting_axis_times_out_with_its_error() {
    let (p, rig) = peer(
        StageFaults {
            drift: Some((0.0, 2, 1e-4)),
            ..StageFaults::default()
        },
        false,
    );
    let mut stages = GrblStages::open(
        p.path(),
        rig.stage_axes(),
        GrblStagesConfig {
            move_timeout: Duration::from_millis(800),
            ..config()
        },
    )
    .unwrap();
    let e = stages
        .move_to(&StageJoints::new(0.002, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(matches!(e, StageError::Timeout { axis: "z", .. }), "{e}");
}

#[test]
fn a_device_that_answers_garbage_is_refused() {
    let (p, rig) = peer(StageFaults::default(), true);
    let e = GrblStages::open(p.path(), rig.stage_axes(), config()).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("not a Grbl controller") && e.contains("not printable ASCII"),
        "{e}"
    );
}

#[test]
fn a_silent_device_is_refused_in_bounded_time() {
    // A pty with nobody answering.
    let (_master, path, _slave) = vena_hw::serial::open_pty().unwrap();
    let start = std::time::Instant::now();
    let e = GrblStages::open(&path, RigConfig::paper_robot().stage_axes(), config()).unwrap_err();
    assert!(
        e.to_string().contains("no Grbl banner within 0.500 s"),
        "{e}"
    );
    assert!(start.elapsed() < Duration::from_secs(2));
}
