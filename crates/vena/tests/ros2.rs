//! End to end over DDS, loopback only: `vena rig-sim --ros2` as the robot and `vena ros2 --once
//! --json` as the node, each test on its own DDS domain. Every wait is bounded; the children are
//! killed when dropped, also on a failed assertion.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Stdio};

mod common;
use common::{Killed, run_within};

const VENA: &str = env!("CARGO_BIN_EXE_vena");

/// One real-time trial at a time: parallel trials on 2 cores starve each other's watchdogs.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn robot(domain: &str, flags: &[&str]) -> Killed {
    let child = Command::new(VENA)
        .args(["rig-sim", "--ros2", "--domain", domain])
        .args(flags)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    Killed(child)
}

/// `vena ros2 --once --json` on `domain`, at most 60 s: its report and its stderr.
fn node(domain: &str, flags: &[&str]) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let (status, stdout, stderr) = run_within(
        Command::new(VENA)
            .args([
                "ros2",
                "--once",
                "--json",
                "--no-record",
                "--domain",
                domain,
            ])
            .args(flags)
            .current_dir(dir.path()),
        60,
        "vena ros2",
    );
    assert!(status.success(), "vena ros2 failed: {stderr}");
    let report = serde_json::from_str(&stdout).unwrap();
    let trace = std::fs::read_to_string(dir.path().join("out/run/trace.csv")).unwrap();
    assert!(trace.starts_with("t_s,depth_mm,fz_n"), "{trace}");
    (report, stderr)
}

#[test]
fn the_node_enters_the_vessel_of_the_robot_on_dds() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _robot = robot("41", &[]);
    let (report, stderr) = node("41", &[]);
    assert_eq!(report["outcome"], "success", "{report:#} {stderr}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["phase"], "done", "{report:#}");
    assert_eq!(report["sensor"], "ros2:/ft_sensor/wrench", "{report:#}");
    // The rabbit-ear vein's puncture as over the Net F/T (0.23 N in vivo, a drop over 20%).
    let peak = report["peak_force_n"].as_f64().unwrap();
    assert!((0.1..0.4).contains(&peak), "{report:#}");
    assert!(report["drop_pct"].as_f64().unwrap() > 20.0, "{report:#}");
    let rate = report["stream_rate_hz"].as_f64().unwrap();
    assert!(
        (10.0..40.0).contains(&rate),
        "{rate} Hz at 20 Hz: {report:#}"
    );
    assert_eq!(report["records_reordered"], 0, "{report:#}");
    assert_eq!(report["records_garbage"], 0, "{report:#}");
    assert_eq!(stderr, "", "{report:#}");
}

/// The robot's topics under other names: the node follows the remapping flags.
#[test]
fn remapped_topics_and_joint() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let remap = [
        "--wrench-topic",
        "/arm/ft/wrench",
        "--feed-state-topic",
        "/joint_states",
        "--feed-command-topic",
        "/needle_velocity_controller/commands",
        "--feed-joint",
        "needle_feed",
    ];
    let _robot = robot("42", &remap);
    let (report, _) = node("42", &remap);
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["sensor"], "ros2:/arm/ft/wrench", "{report:#}");
}

/// A robot with `fault` from 0.3 s after the first command: the trial stops with `reason`,
/// within 20 ms of the limit the report gives as `limit` after the last message (`gap`).
fn stops_in_time(domain: &str, fault: &str, reason: &str, gap: &str, limit: &str) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _robot = robot(domain, &[fault, "0.3"]);
    let (report, _) = node(domain, &[]);
    assert_eq!(report["stop_reason"], reason, "{report:#}");
    assert_eq!(report["phase"], "aborted", "{report:#}");
    let (gap, limit) = (
        report[gap].as_f64().unwrap(),
        report[limit].as_f64().unwrap(),
    );
    assert!(
        gap >= limit && gap <= limit + 0.02,
        "{gap} s after the last message, limit {limit} s: {report:#}"
    );
}

#[test]
fn a_silent_wrench_topic_stops_the_feed_within_the_watchdog() {
    stops_in_time(
        "43",
        "--stall-after-s",
        "sensor_timeout",
        "sensor_gap_at_stop_s",
        "watchdog_s",
    );
}

#[test]
fn a_feed_joint_that_stops_reporting_stops_the_trial() {
    stops_in_time(
        "44",
        "--feed-silent-after-s",
        "axis_fault",
        "axis_gap_at_stop_s",
        "axis_no_reply_after_s",
    );
}

#[test]
fn bad_names_are_bad_input() {
    for flags in [
        &["--wrench-topic", "ft_sensor/wrench"][..],
        &["--feed-command-topic", "/a//b"],
        &["--feed-joint", ""],
        &["--dds-interface", "no-such-interface0"],
        &["--axial", "x"],
    ] {
        let o = Command::new(VENA)
            .args(["ros2", "--once", "--no-record"])
            .args(flags)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {o:?}");
        assert!(!o.stderr.is_empty(), "{flags:?}");
    }
}
