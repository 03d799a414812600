//! The JSON API: start, events, end, the record, export, conflicts and bad input.

use std::time::Duration;

use crate::harness::{Server, Sse, get, post, start};

#[test]
fn a_trial_runs_streams_ends_and_is_recorded() {
    let server = Server::start(None);
    assert_eq!(
        get(&server.url("/api/trials"), &[]).json()["trials"],
        serde_json::json!([])
    );
    // Paced by the wall clock (about 2 s), so that the stream opens while the trial runs: a
    // client that comes after the end gets the end only (`events` in src/api.rs), and an
    // unpaced trial may end before the stream opens.
    let id = start(
        &server,
        r#"{"profile":"rabbit-ear","seed":0,"realtime":true}"#,
    );
    let mut sse = Sse::open(&server.url(&format!("/api/runs/{id}/events")));
    let (events, end) = sse.until_end(Duration::from_secs(30));
    assert_eq!(end["id"], id);
    assert_eq!(end["outcome"], "success");
    assert_eq!(end["recorded"], true);
    let kinds: Vec<&str> = events
        .iter()
        .filter(|(k, _)| k == "event")
        .filter_map(|(_, d)| d["kind"].as_str())
        .filter(|k| *k != "phase" && *k != "stages")
        .collect();
    assert_eq!(kinds, ["contact", "detection", "stop", "rest"]);
    // The simulated stages, live (issue 22): positioned before the tare, watched, parked.
    let stages: Vec<&serde_json::Value> = events
        .iter()
        .filter(|(k, d)| k == "event" && d["kind"] == "stages")
        .map(|(_, d)| d)
        .collect();
    let steps: Vec<&str> = stages.iter().filter_map(|d| d["step"].as_str()).collect();
    assert_eq!(steps[..2], ["positioning", "positioned"], "{steps:?}");
    assert_eq!(steps.last(), Some(&"parked"), "{steps:?}");
    assert!(steps.contains(&"watched"), "{steps:?}");
    assert_eq!(stages[1]["state"], "idle");
    assert!(
        stages[1]["pose"]["pitch_deg"].as_f64().unwrap() > 0.0,
        "{}",
        stages[1]
    );
    // The record: config in vena run's names, outcome, metrics, events.
    let t = get(&server.url(&format!("/api/trials/{id}")), &[]).json();
    assert_eq!(t["id"], id);
    assert_eq!(t["outcome"], "success");
    assert_eq!(t["status"], "complete");
    assert_eq!(t["config"]["profile"], "rabbit-ear");
    assert_eq!(t["config"]["detector"], "sudden-drop");
    assert_eq!(t["metrics"]["abort"], serde_json::Value::Null);
    assert_eq!(t["metrics"]["stop_reason"], "vessel_entered");
    assert_eq!(t["events"].as_array().unwrap().len(), 4);
    let p = &t["metrics"]["positioning"];
    assert_eq!(p["reached"], stages[1]["pose"], "{p}");
    assert!(p["positioning_s"].as_f64().unwrap() > 0.0, "{p}");
    assert!(p["parked"].is_object(), "{p}");
    let list = get(&server.url("/api/trials?outcome=success"), &[]).json();
    assert_eq!(list["trials"][0]["id"], id);
    let none = get(&server.url("/api/trials?outcome=miss"), &[]).json();
    assert_eq!(none["trials"], serde_json::json!([]));
    // The record keeps every sample; the samples and the exports read them back.
    let n = t["samples"].as_u64().unwrap();
    let samples = get(&server.url(&format!("/api/trials/{id}/samples")), &[]).json();
    assert_eq!(samples["fz_n"].as_array().unwrap().len() as u64, n);
    let csv = get(&server.url(&format!("/api/trials/{id}/export.csv")), &[]);
    assert!(csv.body.starts_with("t_s,depth_mm,fz_n,phase\n"));
    assert_eq!(csv.body.lines().count() as u64, n + 1);
    let json = get(&server.url(&format!("/api/trials/{id}/export.json")), &[]).json();
    assert_eq!(json["samples"].as_array().unwrap().len() as u64, n);
    // The report's figure of the trial: the peak, the detection and the stop marked.
    let figure = get(&server.url(&format!("/api/trials/{id}/figure.svg")), &[]);
    assert_eq!(figure.status, 200);
    assert!(figure.body.contains("<svg"), "{}", figure.body);
    for mark in ["A peak", "B detected", "C stopped"] {
        assert!(figure.body.contains(mark), "{mark} not in the figure");
    }
    let missing = get(&server.url("/api/trials/999999/figure.svg"), &[]);
    assert_eq!(missing.status, 404);
    // A finished trial's events: its end alone, also for the one this console ran last
    // (issue 26 item 8: the README's word); its samples and events are the record's.
    let (before_end, again) =
        Sse::open(&server.url(&format!("/api/runs/{id}/events"))).until_end(Duration::from_secs(5));
    assert_eq!(again["outcome"], "success");
    assert!(before_end.is_empty(), "{before_end:?}");
}

/// Issue 26 item 5: `GET /api/trials` pages (`limit`, `before`, `next`); the samples stream
/// at the display's density for the page to fill in what it missed (item 8); numbers are the
/// record's (item 16).
#[test]
fn the_list_pages_and_the_samples_come_at_a_period() {
    let server = Server::start(None);
    let ids: Vec<i64> = (0..3)
        .map(|_| {
            let id = start(&server, r#"{"realtime":false,"rate_hz":1000}"#);
            Sse::open(&server.url(&format!("/api/runs/{id}/events")))
                .until_end(Duration::from_secs(30));
            id
        })
        .collect();
    let page = get(&server.url("/api/trials?limit=2"), &[]).json();
    let rows: Vec<i64> = page["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_i64().unwrap())
        .collect();
    assert_eq!(rows, [ids[2], ids[1]]);
    assert_eq!(page["next"], ids[1]);
    let rest = get(
        &server.url(&format!("/api/trials?limit=2&before={}", ids[1])),
        &[],
    )
    .json();
    assert_eq!(rest["trials"][0]["id"], ids[0]);
    assert_eq!(rest["next"], serde_json::Value::Null);
    for bad in ["limit=0", "limit=1001", "limit=x", "before=x"] {
        let r = get(&server.url(&format!("/api/trials?{bad}")), &[]);
        assert_eq!(r.status, 400, "{bad}: {}", r.body);
        assert!(r.json()["error"].is_string(), "{bad}");
    }
    let id = ids[0];
    let all = get(&server.url(&format!("/api/trials/{id}/samples")), &[]).json();
    let every = all["t_s"].as_array().unwrap().len();
    let some = get(
        &server.url(&format!("/api/trials/{id}/samples?period_s=0.01")),
        &[],
    )
    .json();
    let t: Vec<f64> = some["t_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!(t.len() * 5 < every, "{} of {every}", t.len());
    assert!(t.windows(2).all(|w| w[1] - w[0] >= 0.01 - 1e-9), "{t:?}");
    for column in ["fz_n", "fx_n", "fy_n", "axis_mm", "depth_mm", "phase"] {
        assert_eq!(some[column].as_array().unwrap().len(), t.len(), "{column}");
    }
    assert_eq!(
        get(
            &server.url(&format!("/api/trials/{id}/samples?period_s=-1")),
            &[]
        )
        .status,
        400
    );
    // No number of the record is written with more than 12 significant digits.
    let export = get(&server.url(&format!("/api/trials/{id}/export.json")), &[]);
    let long = export
        .body
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .find(|n| {
            n.trim_start_matches(['0', '.'])
                .chars()
                .filter(char::is_ascii_digit)
                .count()
                > 12
        });
    assert_eq!(long, None);
}

#[test]
fn a_second_start_is_refused_and_stop_is_an_operator_stop() {
    let server = Server::start(None);
    let id = start(&server, r#"{"rate_hz":1000,"speed_mm_s":1}"#);
    let busy = post(&server.url("/api/runs"), "{}", &[]);
    assert_eq!(busy.status, 409, "{}", busy.body);
    let mut sse = Sse::open(&server.url(&format!("/api/runs/{id}/events")));
    // Samples arrive while it runs, decimated: at most 100 per s of trial time.
    let mut samples = Vec::new();
    while samples.len() < 20 {
        let (k, d) = sse.next().unwrap();
        if k == "sample" {
            samples.push(d);
        }
    }
    let dt = samples[19]["t_s"].as_f64().unwrap() - samples[0]["t_s"].as_f64().unwrap();
    assert!(dt >= 19.0 * 0.01 - 1e-9, "{dt}");
    for key in ["t_s", "fz_n", "fx_n", "fy_n", "phase"] {
        assert!(samples[0].get(key).is_some(), "{key}");
    }
    let stopped = post(&server.url(&format!("/api/runs/{id}/stop")), "", &[]);
    assert_eq!(stopped.status, 200, "{}", stopped.body);
    let (_, end) = sse.until_end(Duration::from_secs(20));
    assert_eq!(end["stop_reason"], "operator_stop");
    assert_eq!(end["recorded"], true);
    let t = get(&server.url(&format!("/api/trials/{id}")), &[]).json();
    assert_eq!(t["metrics"]["stop_reason"], "operator_stop");
    assert_eq!(t["status"], "complete");
    // Once over, it is no longer running: stopping it again is a conflict, and a new trial
    // may start.
    let again = post(&server.url(&format!("/api/runs/{id}/stop")), "", &[]);
    assert_eq!(again.status, 409);
    assert_eq!(post(&server.url("/api/runs/999/stop"), "", &[]).status, 404);
    start(&server, r#"{"realtime":false}"#);
}

#[test]
fn shutting_down_stops_the_running_trial_and_records_it() {
    let mut server = Server::start(None);
    let id = start(&server, r#"{"speed_mm_s":1}"#);
    std::thread::sleep(Duration::from_millis(300));
    server.shut_down();
    let store = vena_store::Store::open_read_only(&server.dir.path().join("trials.db")).unwrap();
    let t = store.show(id).unwrap();
    assert_eq!(t.row.status, vena_store::TrialStatus::Complete);
    assert_eq!(
        t.metrics.unwrap().stop_reason.as_deref(),
        Some("operator_stop")
    );
}

#[test]
fn bad_run_options_are_refused_with_a_reason() {
    let server = Server::start(None);
    let url = server.url("/api/runs");
    for (body, status, says) in [
        // The console's ranges are vena run's, the rig's (the paper robot's pitch: 1..30).
        (
            r#"{"pitch_deg":45}"#,
            400,
            "pitch_deg 45 is out of range: must be 1..30 deg (the robot's range)",
        ),
        (r#"{"max_force_n":30}"#, 400, "max_force_n 30"),
        (r#"{"advance_mm":9}"#, 400, "advance_mm 9"),
        (r#"{"speed_mm_s":-1}"#, 400, "speed_mm_s"),
        (r#"{"rate_hz":2}"#, 400, "rate"),
        (r#"{"detector":"psychic"}"#, 400, "detector"),
        (r#"{"profile":"/etc/passwd"}"#, 400, "not offered"),
        (r#"{"speed":1}"#, 422, "unknown field"),
        (r#"{"seed":-1}"#, 422, "seed"),
        ("{", 400, ""),
    ] {
        let r = post(&url, body, &[]);
        assert_eq!(r.status, status, "{body}: {}", r.body);
        assert!(r.body.contains(says), "{body}: {}", r.body);
    }
    let huge = format!(r#"{{"profile":"{}"}}"#, "x".repeat(64 * 1024));
    assert_eq!(post(&url, &huge, &[]).status, 413);
    assert_eq!(
        get(&server.url("/api/trials?outcome=great"), &[]).status,
        400
    );
    assert_eq!(get(&server.url("/api/trials/42"), &[]).status, 404);
    assert_eq!(
        get(&server.url("/api/trials"), &[]).json()["trials"],
        serde_json::json!([])
    );
}

#[test]
fn the_page_and_its_assets_are_served_from_the_binary() {
    let server = Server::start(None);
    let page = get(&server.url("/"), &[]);
    assert_eq!(page.status, 200);
    assert!(
        page.header("content-type")
            .unwrap()
            .starts_with("text/html")
    );
    for (name, _, body) in vena_serve::assets::ASSETS {
        assert!(
            page.body.contains(&format!("/assets/{name}")) || name.ends_with(".txt"),
            "{name}"
        );
        let r = get(&server.url(&format!("/assets/{name}")), &[]);
        assert_eq!(r.status, 200, "{name}");
        assert_eq!(r.body, body);
    }
    assert_eq!(get(&server.url("/assets/nope.js"), &[]).status, 404);
    let options = get(&server.url("/api/options"), &[]).json();
    assert_eq!(options["default_profile"], "rabbit-ear");
}

#[test]
fn table2_paper_and_vena_side_by_side() {
    let server = Server::start(None);
    let t = get(&server.url("/api/report/table2"), &[]).json();
    let rows = t["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 12);
    for r in rows {
        assert_eq!(r["paper"]["factor"], r["vena"]["factor"]);
        assert!(r["vena"]["peak_force_n"].as_f64().unwrap() > 0.0);
    }
    let vitro = get(&server.url("/api/report/table2?profile=pork-phantom"), &[]).json();
    assert_eq!(vitro["rows"].as_array().unwrap().len(), 7);
    let refused = get(&server.url("/api/report/table2?profile=rabbit-ear"), &[]);
    assert_eq!(refused.status, 400);
    assert!(
        refused.body.contains("no Table 2 columns"),
        "{}",
        refused.body
    );
}
