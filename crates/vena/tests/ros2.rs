//! End to end over DDS, loopback only: `vena rig-sim --ros2` as the robot and `vena ros2 --once
//! --json` as the node, each test on its own DDS domain. Every wait is bounded; the children are
//! killed when dropped, also on a failed assertion.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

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

/// The robot's topics under other names: the node follows the remapping flags, and
/// --dds-interface names the interface.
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
    // Opened to a named interface: here loopback's own (the only network a test may use).
    let mut flags = remap.to_vec();
    flags.extend(["--dds-interface", "lo"]);
    let (report, _) = node("42", &flags);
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

/// Every UDP socket of the robot and of the node is on the address DDS was given: 127.0.0.1
/// by default and for `--dds-interface lo`; none on 0.0.0.0 (any network's datagrams), none
/// on IPv6.
#[test]
fn every_udp_socket_of_the_node_and_the_robot_is_on_the_chosen_address() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for (domain, flags) in [("49", &[][..]), ("50", &["--dds-interface", "lo"][..])] {
        let robot = robot(domain, flags);
        let node = Killed(
            Command::new(VENA)
                .args(["ros2", "--no-record", "--domain", domain])
                .args(flags)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        for (who, pid) in [("rig-sim", robot.0.id()), ("vena ros2", node.0.id())] {
            // Wait for the participant: its two listeners and its sender (at most 20 s).
            let start = Instant::now();
            let sockets = loop {
                let s = vena_ros2::sockets::udp_sockets(Some(pid)).unwrap();
                if s.len() >= 3 {
                    break s;
                }
                assert!(
                    start.elapsed() < Duration::from_secs(20),
                    "{who}: {s:?} after 20 s"
                );
                std::thread::sleep(Duration::from_millis(50));
            };
            // Discovery has run a while: a socket opened late must show too.
            std::thread::sleep(Duration::from_millis(300));
            let elsewhere =
                vena_ros2::sockets::unexpected_sockets(Some(pid), [127, 0, 0, 1].into()).unwrap();
            assert!(
                elsewhere.is_empty(),
                "{who} {flags:?}: {elsewhere:?} not on 127.0.0.1 (all: {sockets:?})"
            );
        }
    }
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
    // The Net F/T's wire faults do not apply on DDS.
    let o = Command::new(VENA)
        .args(["rig-sim", "--ros2", "--loss", "5"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--loss"),
        "{o:?}"
    );
}

/// Without --once the node waits for `/vena/start`; `/vena/stop` is the operator's stop; the
/// trial's events come on `/vena/events`. A participant of the test plays the operator.
#[test]
fn start_and_stop_over_the_node_topics() {
    use vena_ros2::msg::{Empty, StringMsg};
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let domain = 46;
    let _robot = robot("46", &[]);
    let dir = tempfile::tempdir().unwrap();
    let _node = Killed(
        Command::new(VENA)
            .args(["ros2", "--json", "--no-record", "--domain", "46"])
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let me = vena_ros2::participant(domain, &vena_ros2::DdsNetwork::Loopback).unwrap();
    let qos = vena_ros2::command_qos();
    let start = vena_ros2::writer::<Empty>(&me, "/vena/start", &qos).unwrap();
    let stop = vena_ros2::writer::<Empty>(&me, "/vena/stop", &qos).unwrap();
    let mut events = vena_ros2::reader::<StringMsg>(&me, "/vena/events", &qos).unwrap();
    let mut seen: Vec<serde_json::Value> = Vec::new();
    let has = |seen: &[serde_json::Value], event: &str| seen.iter().any(|e| e["kind"] == event);
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut stopped = false;
    while !has(&seen, "end") {
        assert!(
            Instant::now() < deadline,
            "no end of trial in 30 s: {seen:?}"
        );
        // Discovery takes a moment: ask again until the trial has begun.
        if seen.is_empty() {
            start.write(Empty::default(), None).unwrap();
        }
        if has(&seen, "contact") && !stopped {
            stop.write(Empty::default(), None).unwrap();
            stopped = true;
        }
        std::thread::sleep(Duration::from_millis(20));
        while let Ok(Some(s)) = events.take_next_sample() {
            seen.push(serde_json::from_str(&s.value().data).unwrap());
        }
    }
    let stop_event = seen.iter().find(|e| e["kind"] == "stop").unwrap();
    assert_eq!(stop_event["reason"]["kind"], "operator_stop", "{seen:?}");
    assert!(
        !has(&seen, "detection"),
        "stopped before the entry: {seen:?}"
    );
    let end = seen.iter().find(|e| e["kind"] == "end").unwrap();
    assert_eq!(end["phase"], "aborted", "{seen:?}");
}

/// `vena ros2 --stages` moves rig-sim's ROS 2 stages (its joint_trajectory_controller) to the
/// plan's pose, then runs the trial into the vessel; `vena stages` moves them by hand.
#[test]
fn the_node_positions_rig_sims_ros2_stages_before_the_trial() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _robot = robot("62", &[]);
    let (report, stderr) = node("62", &["--stages"]);
    assert_eq!(
        report["stop_reason"], "vessel_entered",
        "{report:#} {stderr}"
    );
    assert!(
        stderr.contains("vena: stages at the planned pose in "),
        "{stderr}"
    );
    let (status, stdout, stderr) = run_within(
        Command::new(VENA).args([
            "stages",
            "--to",
            "10,20,25,5,12",
            "--json",
            "--domain",
            "62",
        ]),
        60,
        "vena stages",
    );
    assert!(status.success(), "{stderr}");
    let r: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    for (key, want, accuracy) in [
        ("x_mm", 10.0, 0.006),
        ("y_mm", 20.0, 0.006),
        ("z_mm", 25.0, 0.006),
        ("yaw_deg", 5.0, 0.06),
        ("pitch_deg", 12.0, 0.06),
    ] {
        let got = r["reached"][key].as_f64().unwrap();
        assert!((got - want).abs() <= accuracy, "{key}: {r}");
    }
}

/// A joint the robot's joint states lack, a pose out of travel, a Grbl fault over ROS 2: bad
/// input, exit 2, each named.
#[test]
fn bad_stage_input_is_refused() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _robot = robot("63", &["--stage-missing-joint", "yaw"]);
    let (status, _, stderr) = run_within(
        Command::new(VENA).args(["stages", "--to", "10,20,25,5,12", "--domain", "63"]),
        60,
        "vena stages",
    );
    assert_eq!(status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("has no joint \"stage_yaw\""), "{stderr}");
    for (args, named) in [
        (&["stages", "--to", "10,90,25,5,12"][..], "stage y"),
        (&["stages", "--to", "10,20"], "five numbers"),
        (
            &["stages", "--to", "1,2,3,4,5", "--stage-joints", "a,b"],
            "five names",
        ),
        (&["rig-sim", "--ros2", "--stage-garbage"], "--stage-garbage"),
        (
            &["rig-sim", "--ros2", "--stage-missing-joint", "roll"],
            "roll",
        ),
    ] {
        let o = Command::new(VENA).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(named), "{args:?}: {stderr}");
    }
}
