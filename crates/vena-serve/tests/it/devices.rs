//! `vena serve --sensor --feed`: trials on the devices, here the simulated rig behind the real
//! protocols in this process (`vena rig-sim`'s `RigDevices`, on 127.0.0.1 and a pty).

use std::time::Duration;

use vena_rig::profile_rig;
use vena_rig_sim::{DeviceConfig, RigDevices};
use vena_serve::DeviceFlags;

use crate::harness::{Server, Sse, cpu_heavy, get, post, start};

fn rig_sim() -> RigDevices {
    let (rig, _) = profile_rig(
        "rabbit-ear",
        Some(1000.0),
        0,
        vena_control::AxisModel::default(),
    )
    .unwrap();
    let local = "127.0.0.1:0".parse().unwrap();
    RigDevices::start(
        rig,
        &DeviceConfig {
            netft: local,
            http: local,
            rate_hz: 1000.0,
            ..DeviceConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn trials_run_on_the_devices_and_stop_there() {
    let _cores = cpu_heavy();
    let devices = rig_sim();
    let flags = DeviceFlags {
        sensor: format!("netft://{}", devices.netft_addr()),
        feed: format!("las://{}", devices.feed_path()),
        netft_http: Some(devices.http_addr().to_string()),
        stages: None,
    };
    let server = Server::start_on(None, Some(flags.clone()));
    let options = get(&server.url("/api/options"), &[]).json();
    assert_eq!(options["devices"]["sensor"], flags.sensor.as_str());
    // The simulated rig's own options are refused.
    let seeded = post(&server.url("/api/runs"), r#"{"seed":3}"#, &[]);
    assert_eq!(seeded.status, 400, "{}", seeded.body);
    assert!(seeded.body.contains("simulated rig"), "{}", seeded.body);
    let imaged = post(
        &server.url("/api/runs"),
        r#"{"target_image":"arm.png"}"#,
        &[],
    );
    assert_eq!(imaged.status, 400, "{}", imaged.body);
    assert!(
        imaged
            .body
            .contains("target_image plans a pose for the stages"),
        "{}",
        imaged.body
    );
    let id = start(&server, r#"{"rate_hz":1000}"#);
    let (events, end) = Sse::open(&server.url(&format!("/api/runs/{id}/events")))
        .until_end(Duration::from_secs(40));
    assert_eq!(end["outcome"], "success", "{end}");
    assert_eq!(end["recorded"], true);
    assert!(events.iter().any(|(k, _)| k == "sample"));
    let t = get(&server.url(&format!("/api/trials/{id}")), &[]).json();
    assert_eq!(t["config"]["sensor"], flags.sensor.as_str());
    assert_eq!(t["config"]["realtime"], true);
    // The record keeps the wire's and the loop's counters, as `vena run --sensor` does.
    let m = &t["metrics"];
    let received = m["records_received"].as_u64().unwrap();
    let cycles = m["cycles"].as_u64().unwrap();
    assert!(received > 100 && cycles > 100, "{m}");
    for k in [
        "records_lost",
        "records_garbage",
        "records_duplicated",
        "records_reordered",
        "late_cycles",
    ] {
        assert!(m[k].is_u64(), "{k}: {m}");
    }
    assert_eq!(m["feed_fault"], serde_json::json!([]), "{m}");
    assert!(m["stream_rate_hz"].as_f64().unwrap() > 500.0, "{m}");
    assert!(m["watchdog_s"].as_f64().unwrap() > 0.0, "{m}");
    assert!(m["axis_no_reply_after_s"].as_f64().unwrap() > 0.0, "{m}");
    // The end event says the same.
    assert_eq!(end["records_received"], m["records_received"], "{end}");
    // Stop, on the devices: the supervisor's operator stop.
    let id = start(&server, r#"{"rate_hz":1000,"speed_mm_s":1}"#);
    let mut sse = Sse::open(&server.url(&format!("/api/runs/{id}/events")));
    while sse.next().is_some_and(|(k, _)| k != "sample") {}
    assert_eq!(
        post(&server.url(&format!("/api/runs/{id}/stop")), "", &[]).status,
        200
    );
    let (_, end) = sse.until_end(Duration::from_secs(20));
    assert_eq!(end["stop_reason"], "operator_stop", "{end}");
    assert_eq!(end["recorded"], true);
    drop(server);
    devices.shutdown();
}

#[test]
fn devices_that_are_not_there_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let config = vena_serve::ServeConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        db: dir.path().join("t.db"),
        profile: "rabbit-ear".into(),
        token: None,
        devices: Some(DeviceFlags {
            sensor: "ftp://x".into(),
            feed: "las:///dev/null".into(),
            netft_http: None,
            stages: None,
        }),
        rig: vena_control::RigConfig::paper_robot(),
    };
    let e = vena_serve::server::console(&config).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
    assert!(e.to_string().starts_with("--sensor"), "{e}");
}

/// Issue 22: the console on the devices with stages (a Grbl controller, rig-sim's simulated
/// one on a pty): a trial planned from a vein image moves them to the site before the tare,
/// shows their pose and state live, parks them after; a stop during the positioning holds
/// them (a feed hold), and the feed never moves.
#[test]
fn the_console_positions_the_stages_shows_them_and_stops_them() {
    let _cores = cpu_heavy();
    let devices = rig_sim();
    let rig = vena_control::RigConfig::paper_robot();
    let park = vena_control::StageJoints::new(0.0, 0.0, 0.02, 0.0, 0.0);
    let stages = vena_rig::SimStages::new(&rig, park, vena_rig::SimStagesConfig::default());
    let peer = vena_rig_sim::GrblPeer::start(stages, false).unwrap();
    let flags = DeviceFlags {
        sensor: format!("netft://{}", devices.netft_addr()),
        feed: format!("las://{}", devices.feed_path()),
        netft_http: Some(devices.http_addr().to_string()),
        // A loaded host can starve the simulated controller's thread for a while: the move's
        // own silence limit (0.25 s by default) is widened here, not the watch's.
        stages: Some((
            peer.path().to_owned(),
            vena_hw::driver::GrblStagesConfig {
                lost_status_after: Duration::from_secs(2),
                ..Default::default()
            },
        )),
    };
    let server = Server::start_on(None, Some(flags));
    let image = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../vena-vision/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png");
    let options = serde_json::json!({
        "rate_hz": 1000,
        "target_image": image,
        "mm_per_px": 0.4,
    });
    let id = start(&server, &options.to_string());
    let (events, end) = Sse::open(&server.url(&format!("/api/runs/{id}/events")))
        .until_end(Duration::from_secs(60));
    assert_eq!(end["outcome"], "success", "{end}");
    let stages: Vec<&serde_json::Value> = events
        .iter()
        .filter(|(k, d)| k == "event" && d["kind"] == "stages")
        .map(|(_, d)| d)
        .collect();
    let steps: Vec<&str> = stages.iter().filter_map(|d| d["step"].as_str()).collect();
    assert_eq!(steps[..2], ["positioning", "positioned"], "{steps:?}");
    assert!(steps.contains(&"watched"), "{steps:?}");
    assert_eq!(steps.last(), Some(&"parked"), "{steps:?}");
    let t = get(&server.url(&format!("/api/trials/{id}")), &[]).json();
    let site = &t["config"]["target_image"];
    let reached = &t["metrics"]["positioning"]["reached"];
    let x = reached["x_mm"].as_f64().unwrap();
    assert!(
        (x - site["stage_x_mm"].as_f64().unwrap()).abs() < 0.007,
        "{t}"
    );
    assert_eq!(t["config"]["stages"], format!("grbl://{}", peer.path()));
    // Stopped while the stages move back from the park to the site (a few seconds).
    let id = start(&server, &options.to_string());
    let mut sse = Sse::open(&server.url(&format!("/api/runs/{id}/events")));
    while sse
        .next()
        .is_some_and(|(k, d)| !(k == "event" && d["step"] == "positioning"))
    {}
    assert_eq!(
        post(&server.url(&format!("/api/runs/{id}/stop")), "", &[]).status,
        200
    );
    let (_, end) = sse.until_end(Duration::from_secs(20));
    assert_eq!(end["stop_reason"], "positioning_held", "{end}");
    assert_eq!(end["outcome"], "fault", "{end}");
    assert_eq!(end["samples"], 0, "{end}");
    drop(server);
    devices.shutdown();
}
