//! The simulated stages: moves within the rig's limits settle within accuracy in the profile's
//! time; out-of-travel targets, timeouts, alarms, limit switches, lost status and drift each
//! show with their reason.

use proptest::prelude::*;
use vena_control::RigConfig;
use vena_hal::{Positioner, StageError, StageJoints, StageMotion};
use vena_rig::{SimStages, SimStagesConfig, StageFaults};

fn park() -> StageJoints {
    StageJoints::new(0.0, 0.0, 0.02, 0.0, 0.0)
}

fn stages() -> SimStages {
    SimStages::new(
        &RigConfig::paper_robot(),
        park(),
        SimStagesConfig::default(),
    )
}

#[test]
fn a_move_settles_within_accuracy_in_the_profiles_time() {
    let mut s = stages();
    let target = StageJoints::new(0.035, 0.04, 0.02, 10f64.to_radians(), 20f64.to_radians());
    let m = s.move_to(&target).unwrap();
    let axes = s.axes();
    for (i, e) in m.errors(&target).iter().enumerate() {
        assert!(e.abs() <= axes[i].accuracy, "axis {i}: {e}");
    }
    // y is the longest: 40 mm at 20 mm/s, 200 mm/s² -> 2.1 s, then 50 ms of settling.
    assert!((m.duration_s - 2.15).abs() < 1e-9, "{}", m.duration_s);
    // Still and idle afterwards.
    let st = s.status(m.duration_s + 1.0).unwrap().unwrap();
    assert_eq!(st.motion, StageMotion::Idle);
    assert_eq!(st.position, m.reached);
}

#[test]
fn while_moving_the_stages_lag_and_report_moving() {
    let mut s = stages();
    let target = StageJoints::new(0.03, 0.0, 0.02, 0.0, 0.0);
    let m = s.move_to(&target).unwrap();
    // Replay the move: at mid-move the axis runs at full speed, lagging by its following error.
    let (mid, moving) = s.position_at(0.8);
    assert!(moving);
    let a = s.axes()[0];
    let (cmd, v) = a.profile(0.03, 0.8);
    assert!((v - a.max_speed).abs() < 1e-12);
    assert!(((cmd - mid.axes[0]) - a.following_error).abs() < 1e-12);
    assert!(m.duration_s > 1.6);
}

#[test]
fn a_target_outside_the_travel_is_refused_before_any_motion() {
    let mut s = stages();
    let e = s
        .move_to(&StageJoints::new(0.075, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(
        matches!(e, StageError::OutOfTravel { axis: "x", .. }),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "stage x: the target 75 is outside its travel 0..70 (mm)"
    );
    let e = s
        .move_to(&StageJoints::new(0.0, 0.0, 0.02, 0.0, 35f64.to_radians()))
        .unwrap_err();
    assert!(
        e.to_string().starts_with("stage pitch: the target 35"),
        "{e}"
    );
    let e = s
        .move_to(&StageJoints::new(f64::NAN, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(matches!(e, StageError::NotFinite { axis: "x" }));
    assert_eq!(s.now(), 0.0);
    assert_eq!(s.position_at(0.0).0, park());
}

#[test]
fn a_move_longer_than_the_timeout_times_out() {
    let config = SimStagesConfig {
        move_timeout_s: 1.0,
        ..SimStagesConfig::default()
    };
    let mut s = SimStages::new(&RigConfig::paper_robot(), park(), config);
    let e = s
        .move_to(&StageJoints::new(0.06, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err();
    let StageError::Timeout { axis, error, .. } = e else {
        panic!("{e}")
    };
    assert_eq!(axis, "x");
    assert!(error > 30.0, "{error} mm left");
}

#[test]
fn a_drifting_axis_never_settles() {
    let mut s = stages().with_faults(StageFaults {
        drift: Some((0.0, 1, 1e-4)),
        ..StageFaults::default()
    });
    let e = s
        .move_to(&StageJoints::new(0.0, 0.01, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(matches!(e, StageError::Timeout { axis: "y", .. }), "{e}");
}

#[test]
fn alarm_limit_and_lost_status_show_in_the_status() {
    let mut s = stages().with_faults(StageFaults {
        alarm: Some((5.0, 1)),
        limit: Some((4.0, 2)),
        lost_status: Some(6.0),
        ..StageFaults::default()
    });
    let st = s.status(3.0).unwrap().unwrap();
    assert_eq!((st.motion, st.limit_pins), (StageMotion::Idle, 0));
    let st = s.status(4.5).unwrap().unwrap();
    assert_eq!(st.limit_axis(), Some("z"));
    // One report per status period.
    assert_eq!(s.status(4.501).unwrap(), None);
    let st = s.status(5.5).unwrap().unwrap();
    assert_eq!(st.motion, StageMotion::Alarm(1));
    assert_eq!(s.status(7.0).unwrap(), None);
    let e = s.move_to(&park()).unwrap_err();
    assert!(matches!(e, StageError::Alarm { code: 1, .. }), "{e}");
}

#[test]
fn a_limit_switch_during_the_move_stops_it_there() {
    let mut s = stages().with_faults(StageFaults {
        limit: Some((0.5, 0)),
        ..StageFaults::default()
    });
    let e = s
        .move_to(&StageJoints::new(0.06, 0.0, 0.02, 0.0, 0.0))
        .unwrap_err();
    assert!(matches!(e, StageError::Limit { axis: "x" }), "{e}");
    assert_eq!(s.now(), 0.5);
    let st = s.status(0.5).unwrap().unwrap();
    assert_eq!(st.motion, StageMotion::Hold);
    assert!(st.position.axes[0] > 0.0 && st.position.axes[0] < 0.06);
}

#[test]
fn a_hold_freezes_the_stages() {
    let mut s = stages();
    s.move_to(&StageJoints::new(0.01, 0.01, 0.02, 0.0, 0.0))
        .unwrap();
    s.hold().unwrap();
    let a = s.status(10.0).unwrap().unwrap();
    let b = s.status(20.0).unwrap().unwrap();
    assert_eq!(a.motion, StageMotion::Hold);
    assert_eq!(a.position, b.position);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Any target within the travel is reached within accuracy, in no less time than the
    /// slowest axis's profile needs.
    #[test]
    fn any_reachable_target_settles_within_accuracy(
        x in 0.0..0.07, y in 0.0..0.08, z in 0.0..0.04,
        yaw in -45.0f64..45.0, pitch in 0.0f64..30.0, seed in any::<u64>(),
    ) {
        let config = SimStagesConfig { seed, ..SimStagesConfig::default() };
        let mut s = SimStages::new(&RigConfig::paper_robot(), park(), config);
        let target = StageJoints::new(x, y, z, yaw.to_radians(), pitch.to_radians());
        let m = s.move_to(&target).unwrap();
        let axes = *s.axes();
        for (i, e) in m.errors(&target).iter().enumerate() {
            prop_assert!(e.abs() <= axes[i].accuracy);
        }
        let slowest = (0..5)
            .map(|i| axes[i].move_time(target.axes[i] - park().axes[i]))
            .fold(0.0, f64::max);
        prop_assert!(m.duration_s >= slowest);
    }
}

/// The nominal rabbit-ear trial of `seed`, with `stages` (and their faults) or without.
fn trial(seed: u64, stages: Option<StageFaults>) -> vena_rig::TrialResult {
    let profile = vena_sim::Profile::load("rabbit-ear").unwrap();
    let setup = profile.setup(&Default::default()).unwrap();
    let trial =
        vena_rig::SimTrial::nominal(&setup, &vena_control::RobotLimits::default(), seed).unwrap();
    let config = vena_rig::ClosedLoopConfig {
        stages: stages.map(|_| SimStagesConfig::default()),
        stage_faults: stages.unwrap_or_default(),
        ..vena_rig::ClosedLoopConfig::default()
    };
    vena_rig::run_trial(&trial, &config).unwrap()
}

/// On the in-process rig the positioning takes none of the trial's time: with the stages the
/// insertion is the one without them, number for number; the record gains the pose reached
/// (within accuracy of the plan), the positioning's time, and the park.
#[test]
fn the_positioning_moves_no_number_of_the_insertion() {
    for seed in [1, 7] {
        let plain = trial(seed, None);
        let staged = trial(seed, Some(StageFaults::default()));
        assert_eq!(staged.outcome, plain.outcome);
        assert_eq!(staged.log.samples, plain.log.samples);
        assert_eq!(
            staged.log.transitions[0].phase,
            vena_control::Phase::Positioning
        );
        assert_eq!(staged.log.transitions[1..], plain.log.transitions[..]);
        assert_eq!(staged.response, plain.response);
        assert_eq!(staged.overshoot, plain.overshoot);
        assert_eq!(plain.positioning, None);
        let p = staged.positioning.unwrap();
        let axes = RigConfig::paper_robot().stage_axes();
        for (i, e) in p.errors().unwrap().iter().enumerate() {
            assert!(e.abs() <= axes[i].accuracy, "axis {i}: {e}");
        }
        // From the park (the workspace's centre, yaw 0, pitch 0) to the plan's pitch.
        assert!(p.duration_s.unwrap() > 0.3, "{:?}", p.duration_s);
        assert!(p.parked.is_some(), "{:?}", p.error);
    }
}

/// Each stage fault in the insertion (on the stages' own clock: the positioning takes about
/// 1 s of it) stops the trial with its own reason, and the needle withdraws to its start.
#[test]
fn each_stage_fault_on_the_in_process_rig_stops_and_withdraws() {
    let positioned = trial(1, Some(StageFaults::default()))
        .positioning
        .unwrap()
        .duration_s
        .unwrap();
    let at = positioned + 0.3;
    for (faults, name) in [
        (
            StageFaults {
                alarm: Some((at, 2)),
                ..StageFaults::default()
            },
            "stage_alarm",
        ),
        (
            StageFaults {
                limit: Some((at, 1)),
                ..StageFaults::default()
            },
            "stage_limit",
        ),
        (
            StageFaults {
                lost_status: Some(at),
                ..StageFaults::default()
            },
            "stage_status_lost",
        ),
        (
            StageFaults {
                drift: Some((at, 2, 1e-3)),
                ..StageFaults::default()
            },
            "stage_motion",
        ),
    ] {
        let r = trial(1, Some(faults));
        assert_eq!(r.log.abort.map(|a| a.name()), Some(name));
        assert_eq!(r.outcome, vena_control::Outcome::Fault, "{name}");
        // Stopped about 0.3 s into the trial, within a few status periods of the fault.
        let stop = r.log.stop_commanded_t.unwrap();
        assert!((0.3..0.33).contains(&stop), "{name}: stopped at {stop} s");
        let withdrawn = r.log.withdrawn.expect("withdrawn");
        let start = r.log.samples[0].position;
        assert!(withdrawn.position <= start + 1e-6, "{name}: {withdrawn:?}");
        assert_eq!(r.positioning.unwrap().parked, None, "{name}: parked");
    }
}
