//! Tests of `vena detect`.

use std::path::{Path, PathBuf};

use crate::support::{json, stderr, stdout, vena};

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    path
}

/// 20 Hz: the force rises at 0.15 N/s from contact, then drops to 0.08 N at 2.0 s.
fn drop_trace() -> String {
    let mut text = String::from("t_s,depth_mm,fz_n\n");
    for k in 0..60 {
        let t = f64::from(k) * 0.05;
        let f = if t < 2.0 { 0.15 * t } else { 0.08 };
        text.push_str(&format!("{t:.2},{:.3},{f:.4}\n", t * 1.5));
    }
    text
}

#[test]
fn finds_the_drop_in_a_crafted_trace() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "drop.csv", &drop_trace());
    let o = vena(&["detect", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    let events = j["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{j}");
    let e = &events[0];
    assert!((e["t_s"].as_f64().unwrap() - 2.0).abs() < 1e-9, "{e}");
    assert!((e["force_n"].as_f64().unwrap() - 0.08).abs() < 1e-9, "{e}");
    assert!(
        (e["peak_force_n"].as_f64().unwrap() - 0.2925).abs() < 1e-9,
        "{e}"
    );
    assert!(e["drop_pct"].as_f64().unwrap() > 70.0, "{e}");
    assert_eq!(j["detector"], "sudden-drop");

    // The paper's rule fires 0.2 s after the peak; the human output names the time.
    let o = vena(&["detect", path.to_str().unwrap(), "--detector", "paper"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("entry at 2.1500 s"), "{}", stdout(&o));
}

#[test]
fn the_depth_gate_ignores_a_shallow_drop() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "drop.csv", &drop_trace());
    // The drop is at 3 mm of depth; a vein planned at 10 mm opens the gate at 8 mm.
    let o = vena(&[
        "detect",
        path.to_str().unwrap(),
        "--vein-depth-mm",
        "10",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["events"].as_array().unwrap().len(), 0);
    let o = vena(&["detect", path.to_str().unwrap(), "--vein-depth-mm", "4"]);
    assert!(stdout(&o).contains("entry at 2.0000 s"), "{}", stdout(&o));
}

#[test]
fn bad_traces_exit_2_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "unsorted.csv",
            "t_s,fz_n\n0.0,0.1\n0.2,0.2\n0.1,0.3\n",
            "line 4",
        ),
        (
            "duplicated.csv",
            "t_s,fz_n\n0.0,0.1\n0.1,0.2\n0.1,0.3\n",
            "line 4",
        ),
        ("nan.csv", "t_s,fz_n\n0.0,0.1\n0.1,NaN\n", "line 3"),
        ("text.csv", "t_s,fz_n\n0.0,0.1\n0.1,abc\n", "line 3"),
        (
            "no_force.csv",
            "t_s,depth_mm\n0.0,0.1\n",
            "missing column fz_n or force_n",
        ),
        ("no_time.csv", "time,fz_n\n0.0,0.1\n", "missing column t_s"),
        ("empty.csv", "", "no samples"),
    ];
    for (name, text, expected) in cases {
        let path = write(dir.path(), name, text);
        let o = vena(&["detect", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(expected), "{name}: {err}");
        assert!(err.contains(name), "{name}: the file is named: {err}");
        assert!(o.stdout.is_empty(), "{name}");
    }
}

#[test]
fn a_missing_file_or_detector_exits_2() {
    let o = vena(&["detect", "/nonexistent/trace.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("cannot read trace /nonexistent/trace.csv"),
        "{}",
        stderr(&o)
    );

    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "drop.csv", &drop_trace());
    let o = vena(&["detect", path.to_str().unwrap(), "--detector", "magic"]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("unknown detector `magic`") && err.contains("paper, sudden-drop, default"),
        "{err}"
    );
}

#[test]
fn reads_the_trace_vena_simulate_writes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = vena(&[
        "simulate",
        "--profile",
        "rabbit-ear",
        "--rate",
        "1000",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = json(&o);
    let entry = summary["entry_time_s"].as_f64().unwrap();
    let rupture = summary["ruptures"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["surface"] == "vessel")
        .unwrap()["t_s"]
        .as_f64()
        .unwrap();
    let trace = out.join("trace.csv");
    let o = vena(&[
        "detect",
        trace.to_str().unwrap(),
        "--vein-depth-mm",
        "0.3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    let events = j["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "{j}");
    // At 1 kHz the drop at the wall's rupture (the end of its elastic stage) already exceeds
    // 20% in the nominal subject: the event is between the rupture and the lumen entry.
    let t = events[0]["t_s"].as_f64().unwrap();
    assert!(
        t >= rupture && t <= entry + 0.003,
        "rupture {rupture}, entry {entry}, event {t}"
    );
    assert!(j["samples"].as_u64().unwrap() > 500);
}

#[test]
fn an_endless_or_ambiguous_trace_exits_2_fast_and_says_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let both = write(dir.path(), "both.csv", "t_s,fz_n,force_n\n0,1,2\n");
    let twice = write(dir.path(), "twice.csv", "t_s,t_s,fz_n\n0,1,2\n");
    let ragged = write(dir.path(), "ragged.csv", "t_s,fz_n\n0,1\n1,2,3\n");
    let huge = write(dir.path(), "huge.csv", "t_s,fz_n\n0,1e308\n");
    for (path, expected) in [
        ("/dev/zero", "line 1 is longer than 4096 bytes"),
        (both.to_str().unwrap(), "both fz_n and force_n"),
        (twice.to_str().unwrap(), "column t_s appears more than once"),
        (
            ragged.to_str().unwrap(),
            "line 3: malformed CSV: 3 cells, but the header has 2 columns",
        ),
        (
            huge.to_str().unwrap(),
            "`1e308` is out of range (allowed: -1000..1000 N)",
        ),
    ] {
        let db = dir.path().join("t.db");
        for args in [
            vec!["detect", path],
            vec![
                "trials",
                "import",
                path,
                "--label",
                "x",
                "--db",
                db.to_str().unwrap(),
            ],
        ] {
            let started = std::time::Instant::now();
            let o = vena(&args);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(expected), "{args:?}: {err}");
            assert_eq!(err.lines().count(), 1, "one line: {err}");
            assert!(started.elapsed().as_secs() < 10, "{args:?}");
        }
    }
}

/// `--predictive` on the trace `vena simulate` writes: one stop, at the wall's rupture, planned
/// on the profile at its pitch; a trace without depths and a flag out of range exit 2.
#[test]
fn the_predictive_detector_stops_at_the_wall_of_a_simulated_trace() {
    let dir = tempfile::tempdir().unwrap();
    for rate in ["20", "1000"] {
        let out = dir.path().join(format!("sim{rate}"));
        let o = vena(&[
            "simulate",
            "--profile",
            "rabbit-ear",
            "--rate",
            rate,
            "--json",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let summary = json(&o);
        let rupture = summary["ruptures"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["surface"] == "vessel")
            .unwrap()["t_s"]
            .as_f64()
            .unwrap();
        let trace = out.join("trace.csv");
        let o = vena(&[
            "detect",
            trace.to_str().unwrap(),
            "--predictive",
            "--profile",
            "rabbit-ear",
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let j = json(&o);
        assert_eq!(j["detector"], "predictive");
        let events = j["events"].as_array().unwrap();
        assert_eq!(events.len(), 1, "{rate} Hz: {j}");
        let t = events[0]["t_s"].as_f64().unwrap();
        let period = 1.0 / rate.parse::<f64>().unwrap();
        assert!(
            t >= rupture && t <= rupture + 1.5 * period,
            "{rate} Hz: rupture {rupture}, event {t}"
        );
        let o = vena(&[
            "detect",
            trace.to_str().unwrap(),
            "--predictive",
            "--pitch",
            "95",
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("--pitch 95 is out of range"),
            "{}",
            stderr(&o)
        );
    }
    let flat = write(
        dir.path(),
        "flat.csv",
        "t_s,fz_n\n0,0.1\n0.05,0.2\n0.1,0.05\n",
    );
    let o = vena(&["detect", flat.to_str().unwrap(), "--predictive"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no depth_mm values"), "{}", stderr(&o));
}
