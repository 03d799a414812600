//! Tests of `vena fit`: a recorded trial of the store, a trace file, and unusable input.

use crate::support::{json, stderr, stdout, vena};

#[test]
fn a_recorded_trial_of_the_store_gives_back_its_profile_within_the_uncertainty() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let out = dir.path().join("run");
    // A closed-loop venipuncture of paper-ansys's nominal subject, the force at 500 Hz.
    let o = vena(&[
        "run",
        "--profile",
        "paper-ansys",
        "--rate",
        "500",
        "--out",
        out.to_str().unwrap(),
        "--db",
        db,
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let written = dir.path().join("mine.toml");
    let o = vena(&[
        "fit",
        "--trial",
        "1",
        "--db",
        db,
        "--profile",
        "paper-ansys",
        "--write",
        written.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    let estimates = j["estimates"].as_array().unwrap();
    assert_eq!(estimates.len(), 3);
    for e in estimates {
        let (value, start) = (e["value"].as_f64().unwrap(), e["start"].as_f64().unwrap());
        let sd = e["sd"].as_f64().unwrap_or_else(|| panic!("{e}"));
        // The trial's subject is the profile's nominal one: its values are the truth.
        assert!((value - start).abs() <= 3.0 * sd, "{e}");
        assert!(sd < 0.1 * start, "{e}");
    }
    let t = &j["traces"][0];
    assert_eq!(t["name"], "trial 1");
    assert!(t["relative"].as_f64().unwrap() < 0.03, "{t}");
    assert!(j["uncertainty"].as_str().unwrap().contains("bootstrap"));
    // The written profile loads, with the estimates in it, tagged.
    let text = std::fs::read_to_string(&written).unwrap();
    assert!(text.contains("# [fitted] vena fit"), "{text}");
    let o = vena(&["simulate", "--profile", written.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The same trial's trace.csv fits as a file, the same way.
    let o = vena(&[
        "fit",
        out.join("trace.csv").to_str().unwrap(),
        "--profile",
        "paper-ansys",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("vessel.wall.rupture_force_n = "), "{text}");
    assert!(text.contains("RMSE"), "{text}");
}

#[test]
fn an_unusable_trace_or_flag_is_bad_input_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let flat = dir.path().join("flat.csv");
    let mut csv = String::from("t_s,depth_mm,fz_n\n");
    for i in 0..100 {
        csv.push_str(&format!("{},{},0.001\n", i as f64 * 0.01, i as f64 * 0.05));
    }
    std::fs::write(&flat, csv).unwrap();
    let flat = flat.to_str().unwrap();
    for (args, want) in [
        (vec!["fit", flat], "no contact found"),
        (vec!["fit"], "at least one TRACE.csv or --trial"),
        (
            vec!["fit", flat, "--free", "vessel.wall.toughness"],
            "unknown fit parameter",
        ),
        (
            vec!["fit", flat, "--speed-mm-s", "-1"],
            "--speed-mm-s -1 is out of range",
        ),
        (vec!["fit", "/nonexistent.csv"], "cannot read trace"),
    ] {
        let o = vena(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
}
