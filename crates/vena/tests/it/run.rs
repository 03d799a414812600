//! Tests of `vena run` and `vena cohort`.

use crate::support::{json, stderr, stdout, vena};

#[test]
fn run_json_summarises_one_venipuncture_and_writes_trace_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let db = dir.path().join("vena.db");
    let o = vena(&[
        "run",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    for key in [
        "outcome",
        "stop_reason",
        "detection_delay_s",
        "response_s",
        "overshoot_mm",
        "peak_force_n",
        "drop_pct",
    ] {
        assert!(j.get(key).is_some(), "missing {key}: {j}");
    }
    assert_eq!(j["outcome"], "success");
    assert_eq!(j["stop_reason"], "vessel_entered");
    let delay = j["detection_delay_s"].as_f64().unwrap();
    assert!((0.0..=0.05).contains(&delay), "{delay}");
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert!(csv.starts_with("t_s,depth_mm,fz_n,feed_mm,axis_mm,phase\n"));
    assert!(csv.contains(",hold\n") && csv.contains(",withdraw\n"));
    let svg = std::fs::read_to_string(out.join("force.svg")).unwrap();
    assert!(svg.contains("A peak") && svg.contains("B detected") && svg.contains("C stopped"));
    // The trace reads back into `vena detect`.
    let o = vena(&["detect", out.join("trace.csv").to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // And the trial was recorded, complete, with its samples and events.
    let o = vena(&["trials", "list", "--json", "--db", db.to_str().unwrap()]);
    let trials = json(&o)["trials"].as_array().unwrap().clone();
    assert_eq!(trials.len(), 1);
    let t = &trials[0];
    assert_eq!(t["status"], "complete");
    assert_eq!(t["outcome"], "success");
    assert_eq!(t["profile"], "rabbit-ear");
    assert!(t["samples"].as_u64().unwrap() > 10);
    for key in ["id", "started_at"] {
        assert!(t.get(key).is_some());
    }
    let id = t["id"].to_string();
    let o = vena(&[
        "trials",
        "show",
        &id,
        "--json",
        "--db",
        db.to_str().unwrap(),
    ]);
    let kinds: Vec<String> = json(&o)["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap().to_string())
        .collect();
    for k in ["contact", "detection", "stop", "rest"] {
        assert!(kinds.iter().any(|x| x == k), "{kinds:?}");
    }
}

#[test]
fn run_with_the_papers_protocol_and_in_real_time() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let start = std::time::Instant::now();
    let o = vena(&[
        "run",
        "--detector",
        "paper",
        "--response-s",
        "0.162",
        "--advance-mm",
        "0",
        "--realtime",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    let response = j["response_s"].as_f64().unwrap();
    assert!((response - 0.162).abs() < 0.002, "{response}");
    // Paced by the wall clock: the trial (about 2 s of simulated time) takes about that long.
    let rest = j["rest_t_s"].as_f64().unwrap();
    assert!(
        start.elapsed().as_secs_f64() >= rest,
        "{:?} < {rest}",
        start.elapsed()
    );
}

#[test]
fn cohort_json_has_the_reported_figures() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("c.db");
    let db = db.to_str().unwrap();
    let o = vena(&[
        "cohort", "--trials", "200", "--seed", "3", "--json", "--db", db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["trials"], 200);
    for key in ["success_rate", "first_attempt_success_rate"] {
        assert!((0.0..=1.0).contains(&j[key].as_f64().unwrap()), "{key}");
    }
    let outcomes = &j["outcomes"];
    let total: u64 = [
        "success",
        "false_stop",
        "back_wall",
        "miss",
        "overforce",
        "fault",
    ]
    .iter()
    .map(|k| outcomes[k].as_u64().unwrap())
    .sum();
    // Every subject has an outcome, or was not planned (counted apart, not as a fault).
    assert_eq!(total + j["unplanned"].as_u64().unwrap(), 200);
    for (group, keys) in [
        ("detection_delay_s", &["mean", "p50", "p95", "max"][..]),
        ("overshoot_mm", &["mean", "p50", "p95", "max"][..]),
        ("response_s", &["mean"][..]),
        ("peak_force_n", &["mean", "sd"][..]),
        ("drop_pct", &["mean", "sd"][..]),
    ] {
        for k in keys {
            assert!(j[group][k].is_number(), "{group}.{k}: {j}");
        }
    }
    // Same seed, same report.
    let again = vena(&[
        "cohort",
        "--trials",
        "200",
        "--seed",
        "3",
        "--json",
        "--no-record",
    ]);
    assert_eq!(stdout(&o), stdout(&again));
    // Each attempt was recorded.
    let l = vena(&["trials", "list", "--json", "--db", db, "--kind", "cohort"]);
    let n = json(&l)["trials"].as_array().unwrap().len();
    let attempts = outcomes
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum::<u64>();
    assert_eq!(n as u64, attempts);
}

#[test]
fn closed_loop_flags_are_checked() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", "--pitch", "35"],
            "--pitch 35 is out of range: must be 1..30 deg",
        ),
        (
            &["run", "--pitch", "-5"],
            "--pitch -5 is out of range: must be 1..30 deg",
        ),
        (
            &["run", "--pitch", "0.0001"],
            "--pitch 0.0001 is out of range: must be 1..30 deg",
        ),
        (
            &["cohort", "--pitch", "-5"],
            "--pitch -5 is out of range: must be 1..30 deg",
        ),
        // One range for the speed, whichever end is passed.
        (
            &["run", "--speed", "50"],
            "--speed 50 is out of range: must be 0.1..30 mm/s",
        ),
        (
            &["run", "--speed", "0.0001"],
            "--speed 0.0001 is out of range: must be 0.1..30 mm/s",
        ),
        (
            &["run", "--speed", "-10"],
            "--speed -10 is out of range: must be 0.1..30 mm/s",
        ),
        (
            &["run", "--rate", "-20"],
            "--rate -20 is out of range: must be 1..7000 Hz",
        ),
        (
            &["run", "--detector", "nope"],
            "paper, sudden-drop, default",
        ),
        (&["run", "--response-s", "5"], "--response-s"),
        (&["cohort", "--trials", "0"], "--trials"),
        (&["cohort", "--retries", "9"], "--retries"),
        (&["cohort", "--advance-mm", "-1"], "--advance-mm"),
    ];
    for (args, needle) in cases {
        let o = vena(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert_eq!(stderr(&o).lines().count(), 1, "{args:?}: {}", stderr(&o));
    }
}

/// The trial's id is given on every path: the JSON's `trial_id` (null with --no-record) and
/// "recorded as trial N in DB" in the text.
#[test]
fn run_gives_the_trials_id() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let out = dir.path().join("run");
    let out = out.to_str().unwrap();
    let o = vena(&["run", "--json", "--db", db, "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = json(&o)["trial_id"].as_i64().expect("trial_id");
    let o = vena(&["run", "--db", db, "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains(&format!("recorded as trial {} in {db}", first + 1)),
        "{text}"
    );
    let l = vena(&["trials", "list", "--json", "--db", db]);
    let ids: Vec<i64> = json(&l)["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["id"].as_i64().unwrap())
        .collect();
    assert!(
        ids.contains(&first) && ids.contains(&(first + 1)),
        "{ids:?}"
    );
    let o = vena(&["run", "--json", "--no-record", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(json(&o)["trial_id"].is_null(), "{}", stdout(&o));
}

/// The abort is printed whenever there is one, in the text as in the JSON (null without).
#[test]
fn run_reports_the_abort() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let out = out.to_str().unwrap();
    let o = vena(&["run", "--json", "--no-record", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    assert!(
        j.get("abort").is_some_and(serde_json::Value::is_null),
        "{j}"
    );
    // A force limit below the vein's puncture force: the supervisor aborts the insertion.
    let o = vena(&["run", "--no-record", "--max-force-n", "0.1", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains(
            "outcome: overforce (stop: force_limit, abort: force_limit, which decides the outcome)"
        ),
        "{text}"
    );
}

#[test]
fn a_rate_too_low_to_stop_on_the_entry_is_refused_with_the_rule() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let out = out.to_str().unwrap();
    for args in [
        vec!["run", "--rate", "1", "--no-record", "--out", out],
        vec!["run", "--rate", "2", "--no-record", "--out", out],
        vec!["cohort", "--rate", "2", "--trials", "2", "--no-record"],
    ] {
        let o = vena(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--rate: a sensor rate of"), "{err}");
        assert!(
            err.contains("speed / rate, must be at most a quarter"),
            "{err}"
        );
        assert!(err.contains("at least 8.4 Hz"), "{err}");
    }
    assert!(!dir.path().join("o").exists(), "nothing written");
    let help = stdout(&vena(&["run", "--help"]));
    let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        help.contains("at least 4 x speed / the entry window"),
        "{help}"
    );
    // A feed that cannot reach the vein within the trial's time (it used to end as a miss
    // with no stop reason).
    let o = vena(&["run", "--speed", "0.1", "--no-record", "--out", out]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--speed: a feed speed of 0.1 mm/s is too slow"),
        "{err}"
    );
    assert!(err.contains("at least 0.57 mm/s"), "{err}");
    // The limit reads apart from the value refused, and the help's minimum is accepted.
    let o = vena(&["run", "--rate", "8.3", "--no-record", "--out", out]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("at least 8.31 Hz"), "{}", stderr(&o));
    assert!(
        help.contains("rabbit-ear at its defaults: 8.31 Hz"),
        "{help}"
    );
    let o = vena(&[
        "run",
        "--rate",
        "8.31",
        "--no-record",
        "--out",
        out,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The runs whose force went below zero after the entry: their drop was 103.2% and
/// 100.6%. Every output's drop is the one definition, in 0..100 (vena_detect::drop_pct).
#[test]
fn the_drop_lies_in_0_to_100_in_every_output() {
    let dir = tempfile::tempdir().unwrap();
    for (profile, speed) in [("rabbit-ear", "0.6"), ("pork-phantom", "10")] {
        let out = dir.path().join(profile);
        let o = vena(&[
            "run",
            "--profile",
            profile,
            "--speed",
            speed,
            "--rate",
            "1000",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let j = json(&o);
        let drop = j["drop_pct"].as_f64().unwrap_or_else(|| panic!("{j}"));
        assert!((0.0..=100.0).contains(&drop), "{profile}: {drop}");
    }
}

/// `--response-s` inside 0..2 that cannot work is refused up front, with the reason: at 1.5 s
/// the trial made no contact and at 1.0 s no detection (the supervisor stopped the needle
/// first). The paper's 0.162 s runs.
#[test]
fn a_response_that_cannot_work_is_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let out = out.to_str().unwrap();
    for r in ["1.5", "1.0"] {
        for args in [
            vec!["run", "--response-s", r, "--no-record", "--out", out],
            vec!["cohort", "--response-s", r, "--trials", "2", "--no-record"],
        ] {
            let o = vena(&args);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            let err = stderr(&o);
            assert!(err.contains("--response-s: a response of"), "{err}");
            assert!(err.contains("the response must be at most 0.5"), "{err}");
        }
    }
    assert!(!dir.path().join("o").exists(), "nothing written");
    let o = vena(&[
        "run",
        "--response-s",
        "0.162",
        "--no-record",
        "--out",
        out,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["outcome"], "success");
}

/// The rig of `--rig FILE`: the built-in paper robot with `from` replaced by `to`.
fn rig_file(dir: &std::path::Path, from: &str, to: &str) -> std::path::PathBuf {
    let text = vena_control::rig_config::PAPER_ROBOT_TOML;
    assert!(text.contains(from), "{from}");
    let path = dir.join("rig.toml");
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path
}

#[test]
fn the_rig_is_recorded_with_the_trial_and_its_limits_hold() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let out = dir.path().join("run");
    let (db_s, out_s) = (db.to_str().unwrap(), out.to_str().unwrap());
    // The built-in rig, recorded with the trial and shown by `trials show`.
    let o = vena(&["run", "--json", "--out", out_s, "--db", db_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let id = json(&o)["trial_id"].to_string();
    let o = vena(&["trials", "show", &id, "--db", db_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = stdout(&o);
    assert!(
        shown.contains("rig:") && shown.contains("paper-robot"),
        "{shown}"
    );
    // Issue 26 item 24: text without --json (it printed JSON either way), its events one per
    // line with their fields.
    assert!(!shown.trim_start().starts_with('{'), "{shown}");
    assert!(
        shown
            .lines()
            .any(|l| l.contains(" contact ") && l.contains("axis_mm")),
        "{shown}"
    );
    let o = vena(&["trials", "show", &id, "--json", "--db", db_s]);
    let rig = &json(&o)["config"]["rig"];
    assert_eq!(rig["feed"]["stroke_mm"], 16.0);
    assert_eq!(
        rig["stages"]["pitch"]["range_deg"],
        serde_json::json!([0.0, 30.0])
    );
    // A rig whose end effector pitches at most 5 deg cannot make the profile's 10 deg.
    let steep = rig_file(dir.path(), "range_deg = [0, 30]", "range_deg = [0, 5]");
    let o = vena(&[
        "run",
        "--no-record",
        "--out",
        out_s,
        "--rig",
        steep.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("(0, 5] deg"), "{}", stderr(&o));
    // A shorter feed stroke is the plan's too, in a cohort as well.
    let short = rig_file(dir.path(), "stroke_mm = 16", "stroke_mm = 2");
    let o = vena(&[
        "cohort",
        "--trials",
        "3",
        "--no-record",
        "--rig",
        short.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("feed stroke of 2.0 mm"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_bad_rig_file_is_refused_with_its_key_named() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, key) in [
        ("[feed]", "[feed]\nspeed = 3", "speed"),
        (
            "deceleration_mm_s2 = 500",
            "deceleration_mm_s2 = -1",
            "feed.deceleration_mm_s2",
        ),
    ] {
        let rig = rig_file(dir.path(), from, to);
        for command in ["run", "cohort"] {
            let o = vena(&[command, "--no-record", "--rig", rig.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
            let e = stderr(&o);
            assert!(
                e.contains("--rig") && e.contains("rig.toml") && e.contains(key),
                "{e}"
            );
        }
    }
    let o = vena(&["run", "--no-record", "--rig", "/no/such/rig.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/no/such/rig.toml"), "{}", stderr(&o));
}

/// Issue 26 item 13: on paper-ansys at its defaults the window's end stops the feed with the
/// tip in the lumen, and at 1 kHz the detector fires on the fat's rupture, before the wall's:
/// both are successes of the planned advance, and the text says so (not "detection - after").
#[test]
fn a_success_of_the_planned_advance_says_so() {
    let dir = tempfile::tempdir().unwrap();
    for (rate, stop, detection) in [
        (None, "no_entry_in_window", "no detection; at rest"),
        (
            Some("1000"),
            "vessel_entered",
            "before the wall's rupture (early: an earlier layer's)",
        ),
    ] {
        let out = dir.path().join(rate.unwrap_or("default"));
        let mut args = vec![
            "run",
            "--profile",
            "paper-ansys",
            "--no-record",
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(r) = rate {
            args.extend(["--rate", r]);
        }
        let o = vena(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = stdout(&o);
        assert!(
            text.contains(&format!(
                "outcome: success, from the planned advance, not from a detection (stop: {stop})"
            )),
            "{text}"
        );
        assert!(text.contains(detection), "{text}");
        assert!(!text.contains("detection - after"), "{text}");
    }
    // A success the detector stopped on says nothing of the kind.
    let out = dir.path().join("rabbit");
    let o = vena(&["run", "--no-record", "--out", out.to_str().unwrap()]);
    let text = stdout(&o);
    assert!(
        text.contains("outcome: success (stop: vessel_entered)")
            && text.contains("after the wall's rupture"),
        "{text}"
    );
}

/// Issue 26 item 11: above 1 kHz the simulated loop cycles on every sample, so the record
/// keeps every sample the sensor made (docs/record.md), one every 1/R s, not one per 1 ms
/// cycle (before: `--rate 7000` gave 1745 samples over 1.744 s).
#[test]
fn the_record_keeps_every_sample_above_1_khz() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let out = dir.path().join("run");
    let o = vena(&[
        "run",
        "--rate",
        "7000",
        "--json",
        "--db",
        db,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["outcome"], "success", "{j}");
    let id = j["trial_id"].as_i64().unwrap().to_string();
    let e = vena(&["trials", "export", &id, "--db", db]);
    assert!(e.status.success(), "{}", stderr(&e));
    let csv = stdout(&e);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "t_s").unwrap();
    let t: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let period = 1.0 / 7000.0;
    // Every sample from the first to the last, none skipped, none twice.
    for w in t.windows(2) {
        assert!(
            (w[1] - w[0] - period).abs() < 1e-9,
            "a gap of {} s between samples at {} s and {} s",
            w[1] - w[0],
            w[0],
            w[1]
        );
    }
    let span = t[t.len() - 1] - t[0];
    assert_eq!(t.len() as f64, (span / period).round() + 1.0, "{span} s");
    assert!(span > 1.0, "a whole trial: {span} s");
    assert_eq!(j["samples"].as_u64(), Some(t.len() as u64), "{j}");
}

/// Issue 26 item 13: `cohort` counts the successes of the planned advance apart from those by
/// detection (table, `--json`, each attempt's record), and on paper-ansys at 1 kHz it agrees
/// with `evaluate` on the same subjects: the detector's false stops there (it fires on the
/// fat's rupture) are the cohort's successes after an early detection, not successes by
/// detection. The default detector is not called this profile's detector.
#[test]
fn cohort_counts_the_planned_advance_apart_and_agrees_with_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let common = [
        "--profile",
        "paper-ansys",
        "--rate",
        "1000",
        "--trials",
        "40",
        "--seed",
        "3",
    ];
    let cohort = |extra: &[&str]| {
        let mut args = vec!["cohort"];
        args.extend(common);
        args.extend(extra);
        let o = vena(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        o
    };
    let j = json(&cohort(&["--json", "--no-record"]));
    let by = &j["success_by"];
    let (detection, planned) = (
        by["detection"].as_u64().unwrap(),
        by["planned_advance"].as_u64().unwrap(),
    );
    assert_eq!(
        detection + planned,
        j["outcomes"]["success"].as_u64().unwrap(),
        "{j}"
    );
    let early = j["success_after_early_detection"].as_u64().unwrap();
    assert!(planned >= early && early > 0, "{j}");
    let e = vena(&[
        "evaluate",
        "--profile",
        "paper-ansys",
        "--rate",
        "1000",
        "--trials",
        "40",
        "--seed",
        "3",
        "--detector",
        "default",
        "--json",
    ]);
    assert!(e.status.success(), "{}", stderr(&e));
    let ev = json(&e);
    let false_stops = ev["detectors"][0]["counts"]["false_stop"].as_u64().unwrap();
    assert_eq!(
        false_stops, early,
        "evaluate's false stops are cohort's successes after an early detection: {ev} {j}"
    );
    // The table and the record say the same.
    let o = cohort(&["--db", db]);
    let text = stdout(&o);
    assert!(
        text.contains(&format!(
            "successes: {detection} by detection, {planned} from the planned advance, not from a \
             detection ({early} after a detection before the wall's rupture, an earlier layer's; \
             {} without one)",
            planned - early
        )),
        "{text}"
    );
    assert!(
        text.contains("detector sudden-drop")
            && text.contains("note: the detector is vena's default, sudden-drop")
            && text.contains("not this profile's detector"),
        "{text}"
    );
    let l = vena(&["trials", "list", "--json", "--db", db]);
    let ids: Vec<i64> = json(&l)["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["id"].as_i64().unwrap())
        .collect();
    let mut recorded = std::collections::BTreeMap::<String, u64>::new();
    for id in ids {
        let s = vena(&["trials", "show", &id.to_string(), "--json", "--db", db]);
        let s = json(&s);
        if let Some(b) = s["metrics"]["success_by"].as_str() {
            *recorded.entry(b.to_owned()).or_default() += 1;
        }
    }
    assert_eq!(recorded.get("detection").copied().unwrap_or(0), detection);
    assert_eq!(
        recorded.get("planned_advance").copied().unwrap_or(0),
        planned
    );
    // `vena run` on the profile says the same of its own trial.
    let out = dir.path().join("run");
    let o = vena(&[
        "run",
        "--profile",
        "paper-ansys",
        "--rate",
        "1000",
        "--no-record",
        "--out",
        out.to_str().unwrap(),
    ]);
    let text = stdout(&o);
    assert!(
        text.contains("from the planned advance, not from a detection")
            && text.contains("not this profile's detector"),
        "{text}"
    );
    let o = vena(&[
        "run",
        "--profile",
        "paper-ansys",
        "--rate",
        "1000",
        "--json",
        "--no-record",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(json(&o)["success_by"], "planned_advance");
}
