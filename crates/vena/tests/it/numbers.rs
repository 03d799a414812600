//! Numbers as a person reads them, in every command's output: no `-0.00`, no
//! `29.999999999999996`, no 309-digit echo of a huge input.

use crate::support::{json, stderr, stdout, vena};

#[test]
fn simulate_prints_the_pitch_that_was_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = vena(&["simulate", "--pitch", "88.9", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = stdout(&o).lines().next().unwrap_or_default().to_string();
    assert!(first.contains("pitch 88.9 deg"), "{first}");
    // The JSON echoes the user's (here the profile's) 30 deg, not 29.999999999999996.
    let o = vena(&["simulate", "--out", out, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("\"pitch_deg\": 30.0,"),
        "{}",
        stdout(&o)
    );
    assert_eq!(json(&o)["pitch_deg"].as_f64(), Some(30.0));
}

#[test]
fn a_huge_input_is_echoed_compactly() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for args in [
        &["simulate", "--pitch", "1e308", "--out", out][..],
        &["sweep", "--pitch", "1e308"],
        &["run", "--pitch", "1e308", "--no-record", "--out", out],
        &["simulate", "--rate", "1e300", "--out", out],
    ] {
        let o = vena(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("1e30"), "{args:?}: {e}");
        assert!(!e.contains("00000000"), "{args:?}: {e}");
    }
}

#[test]
fn no_negative_zero_in_summaries_traces_or_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    // Seed 0: the nominal subject stops exactly at the intended rest (an overshoot of -1e-13 mm).
    let o = vena(&["run", "--seed", "0", "--no-record", "--out", out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        !text.contains("-0.0 ") && !text.contains("-0.00 "),
        "{text}"
    );
    let csv = std::fs::read_to_string(dir.path().join("trace.csv")).unwrap();
    for line in csv.lines().skip(1) {
        for cell in line.split(',') {
            assert!(
                !(cell.starts_with("-0") && cell.bytes().all(|b| b"-0.".contains(&b))),
                "{line}"
            );
        }
    }
    let svg = std::fs::read_to_string(dir.path().join("force.svg")).unwrap();
    let labels: Vec<&str> = svg
        .lines()
        .map(str::trim)
        .filter(|l| !l.starts_with('<'))
        .collect();
    assert!(labels.contains(&"0"), "a tick at zero: {labels:?}");
    assert!(
        !labels
            .iter()
            .any(|l| l.starts_with("-0") && l.bytes().all(|b| b"-0.".contains(&b))),
        "{labels:?}"
    );
}

#[test]
fn a_swept_range_holds_the_values_typed() {
    let o = vena(&["sweep", "--pitch", "10.1:10.3:0.1", "--format", "csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pitches: Vec<String> = stdout(&o)
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap_or_default().to_string())
        .collect();
    assert_eq!(pitches, ["10.1", "10.2", "10.3"]);
    // CSV is data: a value typed in full stays in full (the table rounds it for reading).
    let o = vena(&["sweep", "--pitch", "10.123456789", "--format", "csv"]);
    assert!(stdout(&o).contains("\n10.123456789,"), "{}", stdout(&o));
    let o = vena(&["sweep", "--roll", "0:0.3:0.1", "--json"]);
    let rolls: Vec<f64> = json(&o)["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["roll_deg"].as_f64().unwrap())
        .collect();
    assert_eq!(rolls, [0.0, 0.1, 0.2, 0.3]);
}

#[test]
fn no_negative_zero_in_a_cohort_summary_or_an_exported_trial() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    // The controller rests within 1e-13 mm of the intended rest: "-0.000" before.
    let o = vena(&["cohort", "--trials", "20", "--no-record"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stdout(&o).contains("-0.000"), "{}", stdout(&o));
    let out = dir.path().join("run");
    let o = vena(&[
        "run",
        "--seed",
        "0",
        "--db",
        db,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vena(&["trials", "export", "1", "--csv", "--db", db]);
    assert!(o.status.success(), "{}", stderr(&o));
    for line in stdout(&o).lines().skip(1) {
        for cell in line.split(',') {
            assert!(
                !(cell.starts_with("-0") && cell.bytes().all(|b| b"-0.".contains(&b))),
                "{line}"
            );
        }
    }
}
