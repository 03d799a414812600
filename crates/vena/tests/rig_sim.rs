//! End to end over the real protocols: `vena rig-sim` as a child process on free loopback ports
//! and a pty, `vena run --sensor netft://… --feed las://…` against it. Every wait is bounded.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const VENA: &str = env!("CARGO_BIN_EXE_vena");

mod common;
use common::{Killed, run_within};

struct RigSim {
    child: Killed,
    netft: String,
    http: String,
    feed: String,
}

/// Starts `vena rig-sim` on free loopback ports with `flags`; the first `lines` it prints.
fn spawn_rig_sim(flags: &[&str], lines: usize) -> (Killed, Vec<String>) {
    let mut child = Command::new(VENA)
        .args(["rig-sim", "--netft", "127.0.0.1:0", "--http", "127.0.0.1:0"])
        .args(flags)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let child = Killed(child);
    let (tx, rx) = mpsc::channel();
    // Reads on to the end (rig-sim's end, when it is killed): its stdout must stay open while
    // it runs, or its next line (`stages: ...`, after the ones a test waits for) would find the
    // pipe closed and end it.
    std::thread::spawn(move || {
        for (i, line) in BufReader::new(stdout).lines().enumerate() {
            if i < lines {
                let _ = tx.send(line);
            } else if line.is_err() {
                break;
            }
        }
    });
    let printed = (0..lines)
        .map(|_| {
            rx.recv_timeout(Duration::from_secs(20))
                .expect("rig-sim printed its addresses")
                .unwrap()
        })
        .collect();
    (child, printed)
}

fn rig_sim(flags: &[&str]) -> RigSim {
    let (child, printed) = spawn_rig_sim(flags, 3);
    let line = |i: usize, prefix: &str| {
        let l = &printed[i];
        l.strip_prefix(prefix)
            .unwrap_or_else(|| panic!("{l:?} does not start with {prefix:?}"))
            .to_string()
    };
    let netft = line(0, "netft: udp://");
    let http = line(1, "http: http://");
    let feed = line(2, "feed: ");
    assert!(feed.starts_with("/dev/"), "{feed}");
    RigSim {
        child,
        netft,
        http,
        feed,
    }
}

/// One real-time trial at a time: on a loaded machine, parallel trials would starve each
/// other's device threads (and trip the watchdogs they test).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `vena run` against the rig in a fresh directory, at most 60 s; its JSON report, after
/// checking that it wrote the trace and the figure.
fn run(rig: &RigSim, flags: &[&str]) -> serde_json::Value {
    let sensor = format!("netft://{}", rig.netft);
    let mut all = vec!["--netft-http", &rig.http];
    all.extend_from_slice(flags);
    run_with(rig, &sensor, &all)
}

/// Runs `vena run --sensor SENSOR` against the rig (see [`run`]).
fn run_with(rig: &RigSim, sensor: &str, flags: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let feed = format!("las://{}", rig.feed);
    // Not recorded unless the test names a database.
    let record: &[&str] = if flags.contains(&"--db") {
        &[]
    } else {
        &["--no-record"]
    };
    let (status, stdout, stderr) = run_within(
        Command::new(VENA)
            .args(["run", "--json", "--sensor", sensor, "--feed", &feed])
            .args(record)
            .args(flags)
            .current_dir(dir.path()),
        60,
        "vena run",
    );
    assert!(status.success(), "vena run failed: {stderr}");
    let mut report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    // The test's own field: what vena run said on stderr.
    report["test_stderr"] = serde_json::Value::String(stderr);
    let trace = std::fs::read_to_string(dir.path().join("out/run/trace.csv")).unwrap();
    assert!(trace.starts_with("t_s,depth_mm,fz_n"), "{trace}");
    assert_eq!(
        trace.lines().count() as u64,
        report["samples"].as_u64().unwrap() + 1,
        "one line per sample"
    );
    // Times run from the controller's start, as in the JSON report.
    let first_t: f64 = trace
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((0.0..0.5).contains(&first_t), "first sample at {first_t} s");
    if let Some(contact) = report["contact_t_s"].as_f64() {
        assert!(
            trace.contains(&format!("{contact:.6},")),
            "contact at {contact} s is a sample"
        );
    }
    let svg = std::fs::read_to_string(dir.path().join("out/run/force.svg")).unwrap();
    assert!(svg.contains("<svg"), "force.svg is an SVG");
    report
}

#[test]
fn run_over_the_protocols_enters_the_vessel() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let report = run(&rig, &["--db", db.to_str().unwrap()]);
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["outcome_from"], "devices", "{report:#}");
    assert_eq!(report["medium_at_rest"], "lumen", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["phase"], "done", "{report:#}");
    let rate = report["stream_rate_hz"].as_f64().unwrap();
    assert!(
        (10.0..40.0).contains(&rate),
        "measured {rate} Hz at 20 Hz: {report:#}"
    );
    assert_eq!(report["test_stderr"], "", "{report:#}");
    // The rabbit-ear vein's puncture, as the paper's in vivo figures give it (0.23 N, >20%).
    let peak = report["peak_force_n"].as_f64().unwrap();
    let peak_t = report["peak_t_s"].as_f64().unwrap();
    assert!(
        peak_t < report["detection_t_s"].as_f64().unwrap(),
        "{report:#}"
    );
    assert!((0.1..0.4).contains(&peak), "{report:#}");
    assert!(report["drop_pct"].as_f64().unwrap() > 20.0, "{report:#}");
    // Recorded, as on the simulated rig.
    let o = Command::new(VENA)
        .args(["trials", "list", "--json", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    let list: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let t = &list["trials"][0];
    assert_eq!(t["id"], report["trial_id"], "{list} {report:#}");
    assert_eq!(t["status"], "complete", "{list}");
    assert_eq!(t["outcome"], "success", "{list}");
    assert!(t["samples"].as_u64().unwrap() > 10, "{list}");
}

/// Each `vena run` is a new stream, and so a fresh subject with the needle withdrawn: a second
/// run against the same `rig-sim` enters the vessel as the first did (not `no_contact` in the
/// hole the first one left).
#[test]
fn each_run_against_one_rig_sim_is_a_fresh_subject() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let first = run(&rig, &[]);
    let second = run(&rig, &[]);
    for report in [&first, &second] {
        assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
        assert_eq!(report["outcome"], "success", "{report:#}");
    }
    let contact = |r: &serde_json::Value| r["rest_axis_mm"].as_f64().unwrap();
    assert!(
        (contact(&first) - contact(&second)).abs() < 0.2,
        "{first:#} {second:#}"
    );
}

/// A sensor declared mounted the other way round (`axial=-z`) reads the skin's push as a pull:
/// the controller stops on it at once (`reversed_force`), the needle just into the skin, instead
/// of feeding on blind to the end of its contact window.
#[test]
fn a_wrongly_declared_mounting_fails_safe() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let sensor = format!("netft://{}?axial=-z", rig.netft);
    let report = run_with(&rig, &sensor, &["--netft-http", &rig.http]);
    assert_eq!(report["stop_reason"], "reversed_force", "{report:#}");
    assert_eq!(report["outcome"], "fault", "{report:#}");
    assert_ne!(report["medium_at_rest"], "lumen", "{report:#}");
    assert!(
        report["stop_detail"]["force_n"].as_f64().unwrap() < -0.04,
        "{report:#}"
    );
}

/// A sensor mounted the other way round, declared so: the trial runs as with the usual mounting.
#[test]
fn a_turned_sensor_declared_so_works() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&["--axial", "-z"]);
    let sensor = format!("netft://{}?axial=-z", rig.netft);
    let report = run_with(&rig, &sensor, &["--netft-http", &rig.http]);
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
}

/// A sensor streaming at another rate than the controller expects is reported (and the trial
/// still runs).
#[test]
fn a_rate_mismatch_is_reported() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&["--rate", "1000"]);
    let report = run(&rig, &[]);
    let rate = report["stream_rate_hz"].as_f64().unwrap();
    assert!((500.0..1500.0).contains(&rate), "{report:#}");
    let stderr = report["test_stderr"].as_str().unwrap();
    assert!(
        stderr.contains("but the controller is set for 20 Hz: give --rate"),
        "{stderr}"
    );
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
}

/// A real sensor's web server may be out of reach: the calibration goes in the URL, and the
/// outcome is the controller's own view.
#[test]
fn run_with_the_calibration_in_the_url() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let sensor = format!(
        "netft://{}?counts_per_force=1000000&counts_per_torque=1000&torque_unit=N-mm",
        rig.netft
    );
    // rig-sim sends 1e6 counts per N and per N·m: 1000 per N·mm.
    let report = run_with(&rig, &sensor, &[]);
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["outcome_from"], "controller", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
}

#[test]
fn run_survives_loss_reordering_and_duplicates() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[
        "--rate",
        "1000",
        "--loss",
        "5",
        "--reorder",
        "5",
        "--duplicate",
        "5",
    ]);
    let report = run(&rig, &["--rate", "1000"]);
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert!(report["records_lost"].as_u64().unwrap() > 0, "{report:#}");
    // Lost, reordered and duplicated records are the stream's, not garbage.
    assert_eq!(report["records_garbage"], 0, "{report:#}");
    assert!(
        report["records_duplicated"].as_u64().unwrap() > 0,
        "{report:#}"
    );
    assert!(
        report["records_reordered"].as_u64().unwrap() > 0,
        "{report:#}"
    );
}

fn stops_with(flag: &str, reason: &str) -> serde_json::Value {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[flag, "0.4"]);
    let report = run(&rig, &[]);
    assert_eq!(report["stop_reason"], reason, "{flag}: {report:#}");
    assert_eq!(report["outcome"], "fault", "{flag}: {report:#}");
    assert_eq!(report["phase"], "aborted", "{flag}: {report:#}");
    report
}

#[test]
fn stalled_sensor_stops_on_the_watchdog() {
    let report = stops_with("--stall-after-s", "sensor_timeout");
    assert_eq!(report["feed_fault"], serde_json::json!([]), "{report:#}");
    // Stopped when the watchdog ran out (checked every 1 ms cycle; 20 ms for a loaded host).
    let gap = report["sensor_gap_at_stop_s"].as_f64().unwrap();
    let watchdog = report["watchdog_s"].as_f64().unwrap();
    assert!(
        gap >= watchdog && gap <= watchdog + 0.02,
        "{gap} s after the last record, watchdog {watchdog} s: {report:#}"
    );
}

#[test]
fn status_error_stops() {
    let report = stops_with("--status-error-after-s", "sensor_status");
    // On a flagged record as it arrives, not on a timeout.
    let gap = report["sensor_gap_at_stop_s"].as_f64().unwrap();
    assert!(gap < 0.002, "{report:#}");
}

#[test]
fn saturation_stops() {
    let report = stops_with("--saturate-after-s", "sensor_saturated");
    // On a flagged record as it arrives, not on a timeout.
    let gap = report["sensor_gap_at_stop_s"].as_f64().unwrap();
    assert!(gap < 0.002, "{report:#}");
}

#[test]
fn silent_feed_stops() {
    let report = stops_with("--feed-silent-after-s", "axis_fault");
    // Stopped once the axis had been silent for its limit, not later.
    let gap = report["axis_gap_at_stop_s"].as_f64().unwrap();
    let limit = report["axis_no_reply_after_s"].as_f64().unwrap();
    assert!(
        gap >= limit && gap <= limit + 0.02,
        "{gap} s after the last reply, limit {limit} s: {report:#}"
    );
}

#[test]
fn feed_fault_stops() {
    let report = stops_with("--feed-fault-after-s", "axis_fault");
    assert_eq!(
        report["feed_fault"],
        serde_json::json!(["stall"]),
        "{report:#}"
    );
}

/// A Net F/T client written in Python from ATI's description (not vena's codec) uses `rig-sim`
/// as the sensor: calibration page, a counted stream, a buffered batch, bias and stop.
#[test]
fn a_standard_netft_client_reads_rig_sim() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&["--rate", "1000"]);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/clients/netft_rdt.py");
    let mut child = Command::new("python3")
        .args([script, &rig.netft, &rig.http, "200"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python3 runs");
    let deadline = Instant::now() + Duration::from_secs(30);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the Python client did not finish in 30 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the Python client failed: {stderr}");
    let seen: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(seen["counts_per_force"], 1_000_000.0, "{seen}");
    assert_eq!(seen["records"], 200, "{seen}");
    assert_eq!(seen["increasing"], true, "{seen}");
    assert_eq!(seen["status_ok"], true, "{seen}");
    // The needle is off the skin: no load beyond the sensor's noise.
    assert!(seen["mean_fz_n"].as_f64().unwrap().abs() < 0.05, "{seen}");
    assert!(seen["max_abs_torque_nm"].as_f64().unwrap() < 0.05, "{seen}");
    // A buffered datagram holds whole 36-byte records.
    let buffered = seen["buffered_bytes"].as_u64().unwrap();
    assert!(buffered >= 36 && buffered.is_multiple_of(36), "{seen}");
}

/// The simulator's feed past the skin now, in mm (`GET /vena/truth`).
fn feed_mm(rig: &RigSim) -> f64 {
    use std::io::{Read, Write};
    let mut conn = std::net::TcpStream::connect(&rig.http).unwrap();
    conn.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    conn.write_all(b"GET /vena/truth HTTP/1.1\r\nConnection: close\r\n\r\n")
        .unwrap();
    let mut text = String::new();
    conn.read_to_string(&mut text).unwrap();
    text.lines()
        .find_map(|l| l.strip_prefix("feed_mm="))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no feed_mm in {text:?}"))
}

/// Starts `vena run` on the rig and returns it once the feed has moved 0.3 mm (at most 10 s).
fn run_until_moving(rig: &RigSim) -> Killed {
    let child = Command::new(VENA)
        .args(["run", "--json", "--no-record", "--netft-http", &rig.http])
        .args(["--sensor", &format!("netft://{}", rig.netft)])
        .args(["--feed", &format!("las://{}", rig.feed)])
        .current_dir(std::env::temp_dir())
        .args(["--out", "vena-interrupt-test"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let child = Killed(child);
    let start = feed_mm(rig);
    let deadline = Instant::now() + Duration::from_secs(10);
    while feed_mm(rig) < start + 0.3 {
        assert!(Instant::now() < deadline, "the feed did not move");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

/// The feed's travel over the next 0.4 s, in mm.
fn travel_after(rig: &RigSim) -> f64 {
    let at = feed_mm(rig);
    std::thread::sleep(Duration::from_millis(400));
    feed_mm(rig) - at
}

/// Ctrl-C is the operator's stop: the feed stops, and the trial ends with its report.
#[test]
fn ctrl_c_stops_the_feed_as_an_operator_stop() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let mut run = run_until_moving(&rig);
    let status = Command::new("kill")
        .args(["-INT", &run.0.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(10);
    let exit = loop {
        if let Some(exit) = run.0.try_wait().unwrap() {
            break exit;
        }
        assert!(Instant::now() < deadline, "vena run ignored Ctrl-C");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut run.0.stdout.take().unwrap(), &mut stdout).unwrap();
    assert!(exit.success(), "{exit:?}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(report["stop_reason"], "operator_stop", "{report:#}");
    assert_eq!(report["phase"], "aborted", "{report:#}");
    assert!(travel_after(&rig).abs() < 1e-3, "the feed still moves");
}

/// Two clients of one rig-sim: the second is refused at once as busy (exit 1, "in use",
/// naming the serial device) without touching the devices, and the first runs to its end.
#[test]
fn a_second_client_is_told_the_actuator_is_in_use() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let mut first = run_until_moving(&rig);
    let dir = tempfile::tempdir().unwrap();
    let second = Command::new(VENA)
        .args(["run", "--json", "--no-record", "--netft-http", &rig.http])
        .args(["--sensor", &format!("netft://{}", rig.netft)])
        .args(["--feed", &format!("las://{}", rig.feed)])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("in use") && stderr.contains(&rig.feed),
        "{stderr}"
    );
    let deadline = Instant::now() + Duration::from_secs(30);
    let exit = loop {
        if let Some(exit) = first.0.try_wait().unwrap() {
            break exit;
        }
        assert!(Instant::now() < deadline, "the first run did not end");
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stdout = String::new();
    std::io::Read::read_to_string(&mut first.0.stdout.take().unwrap(), &mut stdout).unwrap();
    assert!(exit.success(), "{exit:?}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
}

/// A host that dies mid-move (kill -9: no handler runs) leaves the needle at most one move
/// horizon (100 ms of travel: 1 mm at the rabbit-ear's 10 mm/s) further on, not at the end of
/// the stroke (4 mm further in these 0.4 s, before the horizon).
#[test]
fn a_killed_host_leaves_the_feed_within_the_move_horizon() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let mut run = run_until_moving(&rig);
    run.0.kill().unwrap();
    let _ = run.0.wait();
    let travel = travel_after(&rig);
    assert!(
        travel < 1.05,
        "the feed went on {travel} mm after the host died"
    );
    assert!(travel_after(&rig).abs() < 1e-3, "the feed still moves");
}

#[test]
fn rig_sim_exits_cleanly_on_sigterm() {
    let mut rig = rig_sim(&[]);
    let child = &mut rig.child;
    let status = Command::new("kill")
        .args(["-TERM", &child.0.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let deadline = Instant::now() + Duration::from_secs(10);
    let exit = loop {
        if let Some(exit) = child.0.try_wait().unwrap() {
            break exit;
        }
        assert!(Instant::now() < deadline, "rig-sim ignored SIGTERM");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(exit.success(), "{exit:?}");
}

#[test]
fn rig_sim_serves_the_tip_impedance_when_asked() {
    use vena_hal::confirmation::{ConfirmationSensor, ConfirmationValue};
    let (_child, lines) = spawn_rig_sim(&["--impedance", "127.0.0.1:0"], 4);
    let addr = lines[3]
        .strip_prefix("impedance: tcp://")
        .unwrap_or_else(|| panic!("{lines:?}"));
    let mut meter =
        vena_hw::driver::LcrMeter::connect(addr.parse().unwrap(), Default::default()).unwrap();
    // The needle is above the skin: the open circuit (bounded: 2 s).
    let clock = Instant::now();
    let value = loop {
        assert!(clock.elapsed() < Duration::from_secs(2), "no reading");
        if let Some(r) = meter.read(clock.elapsed().as_secs_f64()).unwrap() {
            break r.value;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    assert_eq!(value, ConfirmationValue::OverRange);
}

#[test]
fn the_impedance_meter_is_refused_beside_ros2() {
    let (status, _, err) = run_within(
        Command::new(VENA).args(["rig-sim", "--ros2", "--impedance"]),
        20,
        "rig-sim --ros2 --impedance",
    );
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("--impedance"), "{err}");
}

/// Issue 21: the same trial on the devices from the CLI (`vena run --sensor --feed`) and from
/// the console (`vena serve --sensor --feed`, `POST /api/runs`) is recorded alike: the same
/// config, the same summary's keys and verdict, the same events in the same shape. Ids, times
/// and what the wall clock decides (samples, the wire's counters, positions) differ run to run.
#[test]
fn the_cli_and_the_console_record_the_same_trial_alike() {
    use std::io::{Read, Write};
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let db_s = db.to_str().unwrap();
    let cli = run(&rig, &["--db", db_s]);
    assert_eq!(cli["outcome"], "success", "{cli:#}");
    let (sensor, feed) = (
        format!("netft://{}", rig.netft),
        format!("las://{}", rig.feed),
    );
    let mut serve = Command::new(VENA)
        .args(["serve", "--addr", "127.0.0.1:0", "--db", db_s])
        .args([
            "--sensor",
            &sensor,
            "--feed",
            &feed,
            "--netft-http",
            &rig.http,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(serve.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let serve = Killed(serve);
    let addr = line
        .trim()
        .strip_prefix("serve: http://")
        .unwrap_or_else(|| panic!("{line:?}"))
        .to_owned();
    let mut s = std::net::TcpStream::connect(&addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "POST /api/runs HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         Content-Length: 2\r\nConnection: close\r\n\r\n{{}}"
    )
    .unwrap();
    let mut reply = String::new();
    s.read_to_string(&mut reply).unwrap();
    assert!(reply.starts_with("HTTP/1.1 201"), "{reply}");
    let show = |id: &str| {
        let (status, stdout, stderr) = run_within(
            Command::new(VENA).args(["trials", "show", id, "--json", "--db", db_s]),
            20,
            "vena trials show",
        );
        assert!(status.success(), "{stderr}");
        serde_json::from_str::<serde_json::Value>(&stdout).unwrap()
    };
    let deadline = Instant::now() + Duration::from_secs(60);
    let console = loop {
        let t = show("2");
        if t["status"] == "complete" {
            break t;
        }
        assert!(
            Instant::now() < deadline,
            "the console's trial did not end: {t}"
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    drop(serve);
    let cli = show("1");
    assert_eq!(cli["config"], console["config"]);
    assert_eq!(cli["kind"], console["kind"]);
    assert_eq!(cli["label"], console["label"]);
    assert_eq!(cli["outcome"], console["outcome"]);
    let keys = |v: &serde_json::Value| {
        v.as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect::<Vec<String>>()
    };
    let (a, b) = (&cli["metrics"], &console["metrics"]);
    assert_eq!(keys(a), keys(b), "{a:#}\n{b:#}");
    for k in [
        "outcome",
        "outcome_from",
        "medium_at_rest",
        "stop_reason",
        "abort",
        "phase",
    ] {
        assert_eq!(a[k], b[k], "{k}");
    }
    let shape = |t: &serde_json::Value| {
        t["events"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| (e["kind"].clone(), keys(e), e.get("reason").cloned()))
            .collect::<Vec<_>>()
    };
    assert_eq!(shape(&cli), shape(&console));
    assert!(shape(&cli).len() >= 4, "{cli:#}");
}

/// Issue 26 item 17: an abort after the needle came to rest (the axis falls silent in the
/// hold) is printed beside the outcome with which of the two decides, in the text `vena run`
/// prints, not only in the docs. The silence is timed from a first trial's rest; on a loaded
/// host it may land before the rest, and then the abort decides: either way the line says so.
#[test]
fn the_text_says_whether_an_abort_decides_the_outcome() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let rig = rig_sim(&[]);
    let report = run(&rig, &[]);
    assert_eq!(report["outcome"], "success", "{report:#}");
    let rest = report["rest_t_s"].as_f64().unwrap();
    drop(rig);
    // The rig's fault clock starts with its stream, before the controller's warm-up (0.2 s):
    // rest + 0.45 s on it falls in the 0.5 s hold.
    let after = format!("{:.3}", rest + 0.45);
    let rig = rig_sim(&["--feed-silent-after-s", &after]);
    let dir = tempfile::tempdir().unwrap();
    let (status, stdout, stderr) = run_within(
        Command::new(VENA)
            .args(["run", "--no-record", "--netft-http", &rig.http])
            .args(["--sensor", &format!("netft://{}", rig.netft)])
            .args(["--feed", &format!("las://{}", rig.feed)])
            .current_dir(dir.path()),
        60,
        "vena run",
    );
    assert!(status.success(), "vena run failed: {stderr}");
    let line = stdout
        .lines()
        .find(|l| l.contains("abort: axis_fault"))
        .unwrap_or_else(|| panic!("no abort beside the outcome:\n{stdout}"));
    assert!(
        line.ends_with(
            ": success (stop: vessel_entered, abort: axis_fault, which does not decide the \
             outcome: where the needle rests does)"
        ) || line
            .ends_with(": fault (stop: axis_fault, abort: axis_fault, which decides the outcome)"),
        "{line}"
    );
}

#[test]
fn rig_sim_serves_the_stage_controller_on_its_own_pty() {
    use vena_hal::{Positioner, StageJoints};
    let (_child, lines) = spawn_rig_sim(&[], 4);
    let path = lines[3]
        .strip_prefix("stages: ")
        .unwrap_or_else(|| panic!("{lines:?}"));
    assert!(path.starts_with("/dev/"), "{path}");
    let rig = vena_control::RigConfig::paper_robot();
    let mut stages =
        vena_hw::driver::GrblStages::open(path, rig.stage_axes(), Default::default()).unwrap();
    assert!(
        stages.banner().starts_with("Grbl 1.1"),
        "{}",
        stages.banner()
    );
    let target = StageJoints::new(0.002, 0.001, 0.02, 0.0, 0.0);
    let m = stages.move_to(&target).unwrap();
    assert!(
        (m.reached.axes[0] - 0.002).abs() <= 0.006e-3,
        "{:?}",
        m.reached
    );
}

/// `vena rig-sim --impedance 127.0.0.1:0` with `flags`, and its meter's address.
fn rig_sim_with_meter(flags: &[&str]) -> (RigSim, String) {
    let mut all = vec!["--impedance", "127.0.0.1:0"];
    all.extend_from_slice(flags);
    let (child, printed) = spawn_rig_sim(&all, 4);
    let line = |i: usize, prefix: &str| {
        printed[i]
            .strip_prefix(prefix)
            .unwrap_or_else(|| panic!("{printed:?}: line {i} does not start with {prefix:?}"))
            .to_string()
    };
    let rig = RigSim {
        netft: line(0, "netft: udp://"),
        http: line(1, "http: http://"),
        feed: line(2, "feed: "),
        child,
    };
    let meter = line(3, "impedance: tcp://");
    (rig, meter)
}

/// The events of trial `id` in `db`, as `vena trials show --json` prints them.
fn recorded_events(db: &std::path::Path, id: &serde_json::Value) -> Vec<serde_json::Value> {
    let o = Command::new(VENA)
        .args(["trials", "show", &id.to_string(), "--json", "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let shown: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    shown["events"].as_array().unwrap().clone()
}

/// Issue 27: `vena run --impedance` reads rig-sim's LCR meter as the confirmation channel, and
/// without the devices' ground truth (no --netft-http: the outcome is the controller's) the
/// outcome follows the issue: a success only when the force and the impedance agree (blood at
/// rest), `false_stop` when the impedance reads tissue at rest (the needle stopped on the
/// detection, `--advance-mm 0`, rests in the wall), `unconfirmed` when it reads nothing (the
/// meter silent before the skin). Gated, the stop in the wall is rejected and the insertion
/// resumes to blood: a success. `trials list --outcome unconfirmed` finds the unconfirmed one.
#[test]
fn the_impedance_meter_confirms_the_entry_on_the_devices() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db_flag = db.to_str().unwrap();
    let sensor = |rig: &RigSim| format!("netft://{}", rig.netft);
    let events = |report: &serde_json::Value, kind: &str| {
        recorded_events(&db, &report["trial_id"])
            .into_iter()
            .filter(|e| e["kind"] == kind)
            .collect::<Vec<_>>()
    };
    // Both agree: blood at rest.
    let (rig, meter) = rig_sim_with_meter(&[]);
    let report = run_with(
        &rig,
        &sensor(&rig),
        &["--impedance", &meter, "--db", db_flag],
    );
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["outcome_from"], "controller", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    let verdicts: Vec<_> = events(&report, "confirmation")
        .iter()
        .map(|e| e["verdict"].as_str().unwrap().to_owned())
        .collect();
    // Over range in the air, tissue, blood; over range again once withdrawn.
    assert_eq!(
        verdicts[..3],
        ["unknown", "tissue", "blood"],
        "{verdicts:?}"
    );
    assert_eq!(report["verdict_at_rest"], "blood", "{report:#}");
    assert_eq!(report["verdict_at_detection"], "tissue", "{report:#}");
    assert_eq!(report["rejections"], 0, "{report:#}");
    drop(rig);
    // Stopped on the detection, in the wall: the impedance says tissue.
    let (rig, meter) = rig_sim_with_meter(&[]);
    let report = run_with(
        &rig,
        &sensor(&rig),
        &["--impedance", &meter, "--advance-mm", "0", "--db", db_flag],
    );
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["outcome"], "false_stop", "{report:#}");
    drop(rig);
    // The same stop, gated: rejected at rest, resumed to the first reading of blood.
    let (rig, meter) = rig_sim_with_meter(&[]);
    let report = run_with(
        &rig,
        &sensor(&rig),
        &[
            "--impedance",
            &meter,
            "--confirm",
            "gate",
            "--advance-mm",
            "0",
            "--db",
            db_flag,
        ],
    );
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert!(!events(&report, "rejection").is_empty(), "{report:#}");
    assert_eq!(report["verdict_at_rest"], "blood", "{report:#}");
    drop(rig);
    // The meter silent from 0.15 s on, before the controller's warm-up (0.2 s) ends: no
    // verdict at rest.
    let (rig, meter) = rig_sim_with_meter(&["--impedance-silent-after-s", "0.15"]);
    let report = run_with(
        &rig,
        &sensor(&rig),
        &["--impedance", &meter, "--db", db_flag],
    );
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["outcome"], "unconfirmed", "{report:#}");
    let o = Command::new(VENA)
        .args([
            "trials",
            "list",
            "--outcome",
            "unconfirmed",
            "--json",
            "--db",
            db_flag,
        ])
        .output()
        .unwrap();
    let list: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let ids: Vec<_> = list["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["id"].clone())
        .collect();
    assert_eq!(ids, [report["trial_id"].clone()], "{list:#}");
}

/// `--confirm` on the devices without their channel is refused before anything opens.
#[test]
fn confirm_on_the_devices_needs_the_impedance_meter() {
    let (status, _, err) = run_within(
        Command::new(VENA).args([
            "run",
            "--no-record",
            "--sensor",
            "netft://127.0.0.1:1",
            "--feed",
            "las:///dev/null",
            "--confirm",
            "gate",
        ]),
        20,
        "vena run --confirm gate --sensor",
    );
    assert_eq!(status.code(), Some(2), "{err}");
    assert!(err.contains("--impedance HOST:PORT"), "{err}");
}

/// `vena rig-sim` with `flags` (no --impedance), and its stage controller's pty.
fn rig_sim_with_stages(flags: &[&str]) -> (RigSim, String) {
    let (child, printed) = spawn_rig_sim(flags, 4);
    let field = |i: usize, prefix: &str| {
        printed[i]
            .strip_prefix(prefix)
            .unwrap_or_else(|| panic!("{printed:?}: no {prefix:?}"))
            .to_string()
    };
    let rig = RigSim {
        child,
        netft: field(0, "netft: udp://"),
        http: field(1, "http: http://"),
        feed: field(2, "feed: "),
    };
    let stages = field(3, "stages: ");
    assert!(stages.starts_with("/dev/"), "{stages}");
    (rig, stages)
}

fn vein_image() -> String {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../vena-vision/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png")
        .display()
        .to_string()
}

/// Issue 22: on the devices, from a vein image to a stopped needle over G-code: image -> site
/// -> pose -> the stages move (rig-sim's Grbl controller) -> tare -> insertion -> stop -> hold
/// -> withdraw -> park. The record keeps the pose reached, the positioning's time and the
/// stage errors (none).
#[test]
fn a_vein_image_to_a_stopped_needle_over_grbl() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let (rig, stages) = rig_sim_with_stages(&[]);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let image = vein_image();
    let report = run(
        &rig,
        &[
            "--stages",
            &stages,
            "--target-image",
            &image,
            "--mm-per-px",
            "0.4",
            "--db",
            db.to_str().unwrap(),
        ],
    );
    assert_eq!(report["outcome"], "success", "{report:#}");
    assert_eq!(report["stop_reason"], "vessel_entered", "{report:#}");
    assert_eq!(report["phase"], "done", "{report:#}");
    assert!(report["withdrawn_t_s"].is_number(), "{report:#}");
    let site = &report["target_image"];
    let p = &report["positioning"];
    let reached = &p["reached"];
    let near = |a: &serde_json::Value, b: &serde_json::Value, tol: f64| {
        (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() <= tol
    };
    // Within the axes' accuracy (0.006 mm, 0.06 deg), and Grbl's 3 decimals.
    assert!(
        near(&reached["x_mm"], &site["stage_x_mm"], 0.007),
        "{report:#}"
    );
    assert!(
        near(&reached["y_mm"], &site["stage_y_mm"], 0.007),
        "{report:#}"
    );
    assert!(
        near(&reached["yaw_deg"], &site["stage_yaw_deg"], 0.061),
        "{report:#}"
    );
    assert!(
        near(&reached["x_mm"], &p["target"]["x_mm"], 0.007),
        "{report:#}"
    );
    let positioning_s = p["positioning_s"].as_f64().unwrap();
    assert!((0.3..20.0).contains(&positioning_s), "{report:#}");
    assert!(p["stage_error"].is_null(), "{report:#}");
    // Parked at the rig's park: over the workspace's centre.
    assert!(
        near(&p["parked"]["x_mm"], &serde_json::json!(35.0), 0.007),
        "{report:#}"
    );
    assert!(
        near(&p["parked"]["y_mm"], &serde_json::json!(40.0), 0.007),
        "{report:#}"
    );
    // Recorded: the stages' device in the configuration, the positioning in the metrics.
    let o = Command::new(VENA)
        .args([
            "trials",
            "--db",
            db.to_str().unwrap(),
            "show",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    let shown: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        shown["config"]["stages"],
        format!("grbl://{stages}"),
        "{shown:#}"
    );
    assert_eq!(shown["metrics"]["positioning"], *p, "{shown:#}");
    assert_eq!(shown["config"]["target_image"], *site, "{shown:#}");
}

/// A stage fault in the insertion (rig-sim's `--stage-*`, counted from the positioning's end)
/// stops the trial with its own reason, and the needle withdraws along its own axis; the
/// stages are held, not parked.
fn stage_fault_stops(flag: &str, reason: &str) {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let (rig, stages) = rig_sim_with_stages(&[flag, "0.5"]);
    let report = run(&rig, &["--stages", &stages]);
    assert_eq!(report["stop_reason"], reason, "{flag}: {report:#}");
    assert_eq!(report["abort"], reason, "{flag}: {report:#}");
    assert_eq!(report["outcome"], "fault", "{flag}: {report:#}");
    assert_eq!(report["phase"], "aborted", "{flag}: {report:#}");
    let withdrawn = report["withdrawn_t_s"].as_f64();
    let stopped = report["stop_t_s"].as_f64().unwrap();
    assert!(
        withdrawn.is_some_and(|w| w >= stopped),
        "{flag}: {report:#}"
    );
    assert!(report["positioning"]["reached"].is_object(), "{report:#}");
    assert!(report["positioning"]["parked"].is_null(), "{report:#}");
}

#[test]
fn a_stage_alarm_stops_and_withdraws() {
    stage_fault_stops("--stage-alarm-after-s", "stage_alarm");
}

#[test]
fn a_stage_limit_switch_stops_and_withdraws() {
    stage_fault_stops("--stage-limit-after-s", "stage_limit");
}

#[test]
fn lost_stage_status_stops_and_withdraws() {
    stage_fault_stops("--stage-silent-after-s", "stage_status_lost");
}

#[test]
fn a_drifting_stage_stops_and_withdraws() {
    stage_fault_stops("--stage-drift-after-s", "stage_motion");
}

/// A stage controller that answers garbage is refused before anything moves (exit 1, the
/// device named), and nothing is recorded.
#[test]
fn a_stage_controller_answering_garbage_is_refused() {
    let _serial = SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let (rig, stages) = rig_sim_with_stages(&["--stage-garbage"]);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let (status, _, stderr) = run_within(
        Command::new(VENA)
            .args(["run", "--json", "--netft-http", &rig.http])
            .args(["--sensor", &format!("netft://{}", rig.netft)])
            .args(["--feed", &format!("las://{}", rig.feed)])
            .args(["--stages", &stages, "--db", db.to_str().unwrap()])
            .current_dir(dir.path()),
        60,
        "vena run",
    );
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("not a Grbl controller"), "{stderr}");
    let o = Command::new(VENA)
        .args(["trials", "list", "--json", "--db", db.to_str().unwrap()])
        .output()
        .unwrap();
    let list = String::from_utf8_lossy(&o.stdout);
    assert!(!list.contains("\"id\""), "{list}");
}
