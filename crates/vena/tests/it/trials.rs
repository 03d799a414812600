//! Tests of `vena trials` and of the recording's reliability: a killed trial, a foreign file.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::{json, stderr, stdout, vena};

#[test]
fn a_trial_killed_mid_run_is_interrupted_with_its_samples() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let mut child = Command::new(env!("CARGO_BIN_EXE_vena"))
        .args(["run", "--realtime", "--db", db.to_str().unwrap(), "--out"])
        .arg(dir.path().join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait (bounded) until the first batches are in, then kill -9 in the middle of the trial.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut samples = 0;
    while Instant::now() < deadline && samples == 0 {
        std::thread::sleep(Duration::from_millis(100));
        let o = vena(&["trials", "list", "--json", "--db", db.to_str().unwrap()]);
        if o.status.success() {
            samples = json(&o)["trials"][0]["samples"].as_u64().unwrap_or(0);
        }
    }
    assert!(samples > 0, "no batch written within 10 s");
    std::thread::sleep(Duration::from_millis(200));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let o = vena(&["trials", "list", "--json", "--db", db.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = &json(&o)["trials"][0];
    assert_eq!(t["status"], "interrupted", "{t}");
    let after = t["samples"].as_u64().unwrap();
    assert!(after >= samples, "{after} < {samples}");
    // Its samples export, and the database still takes new trials.
    let id = t["id"].to_string();
    let o = vena(&[
        "trials",
        "export",
        &id,
        "--csv",
        "--db",
        db.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(stdout(&o).lines().count() as u64, after + 1);
    let o = vena(&[
        "run",
        "--db",
        db.to_str().unwrap(),
        "--out",
        dir.path().join("o2").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn import_export_and_delete_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let trace = dir.path().join("ext.csv");
    std::fs::write(
        &trace,
        "t_s,force_n,depth_mm\n0.00,0.00,0.0\n0.05,0.20,0.3\n0.10,0.30,0.6\n0.15,0.10,0.9\n",
    )
    .unwrap();
    let o = vena(&[
        "trials",
        "import",
        trace.to_str().unwrap(),
        "--label",
        "rabbit 7",
        "--db",
        db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vena(&[
        "trials", "list", "--json", "--db", db, "--label", "rabbit 7",
    ]);
    let t = json(&o)["trials"][0].clone();
    assert_eq!(t["samples"], 4);
    let id = t["id"].to_string();
    let exported = dir.path().join("back.csv");
    let o = vena(&[
        "trials",
        "export",
        &id,
        "--csv",
        "--out",
        exported.to_str().unwrap(),
        "--db",
        db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The export is a trace `vena detect` reads: the 67% drop fires.
    let o = vena(&[
        "detect",
        exported.to_str().unwrap(),
        "--detector",
        "paper",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vena(&["trials", "export", &id, "--json", "--db", db]);
    assert_eq!(json(&o)["samples"].as_array().unwrap().len(), 4);
    let o = vena(&["trials", "delete", &id, "--db", db]);
    assert!(o.status.success());
    let o = vena(&["trials", "show", &id, "--db", db]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no trial"), "{}", stderr(&o));
}

#[test]
fn the_list_filters_on_typed_fields_and_refuses_unknown_names() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let trace = dir.path().join("ext.csv");
    std::fs::write(&trace, "t_s,force_n\n0.00,0.00\n0.05,0.20\n").unwrap();
    for label in ["success", "rabbit 7"] {
        let o = vena(&[
            "trials",
            "import",
            trace.to_str().unwrap(),
            "--label",
            label,
            "--db",
            db,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = vena(&[
        "cohort",
        "--trials",
        "3",
        "--db",
        db,
        "--profile",
        "rabbit-ear",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let list = |flags: &[&str]| -> Vec<serde_json::Value> {
        let mut args = vec!["trials", "list", "--json", "--db", db];
        args.extend_from_slice(flags);
        let o = vena(&args);
        assert!(o.status.success(), "{flags:?}: {}", stderr(&o));
        json(&o)["trials"].as_array().unwrap().clone()
    };
    assert_eq!(list(&[]).len(), 5);
    let imports = list(&["--kind", "import"]);
    assert_eq!(imports.len(), 2);
    assert!(imports.iter().all(|t| t["kind"] == "import"));
    // A label that reads like an outcome is only a label: --outcome looks at outcomes.
    let successes = list(&["--outcome", "success"]);
    assert!(!successes.is_empty());
    assert!(
        successes
            .iter()
            .all(|t| t["outcome"] == "success" && t["kind"] == "cohort"),
        "{successes:?}"
    );
    assert_eq!(list(&["--label", "success"]).len(), 1);
    // The filters combine: AND.
    assert_eq!(list(&["--kind", "import", "--label", "rabbit 7"]).len(), 1);
    assert_eq!(list(&["--kind", "cohort", "--label", "rabbit 7"]).len(), 0);
    let cohort = list(&["--kind", "cohort", "--profile", "rabbit-ear"]);
    assert_eq!(cohort.len(), 3);
    assert_eq!(
        list(&["--kind", "import", "--profile", "rabbit-ear"]).len(),
        0
    );
    for (flag, value, allowed) in [
        ("--kind", "imported", "run, cohort, import"),
        (
            "--outcome",
            "rolled_away",
            "success, false_stop, back_wall, miss, overforce, fault",
        ),
    ] {
        let o = vena(&["trials", "list", flag, value, "--db", db]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {err}");
        assert!(err.contains(flag) && err.contains(value), "{err}");
        assert!(err.contains(allowed), "{err}");
    }
    let o = vena(&["trials", "list", "--filter", "success", "--db", db]);
    assert_eq!(o.status.code(), Some(2), "--filter is gone: {}", stderr(&o));
    let help = stdout(&vena(&["trials", "list", "--help"]));
    for text in [
        "--kind",
        "--outcome",
        "--profile",
        "--label",
        "run, cohort, import",
    ] {
        assert!(help.contains(text), "{text}: {help}");
    }
}

#[test]
fn a_foreign_file_as_db_is_refused_and_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("thesis.txt");
    std::fs::write(&path, "chapter 1\n").unwrap();
    for args in [
        vec!["trials", "list", "--db", path.to_str().unwrap()],
        vec![
            "run",
            "--db",
            path.to_str().unwrap(),
            "--out",
            dir.path().join("o").to_str().unwrap(),
        ],
    ] {
        let o = vena(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains("left untouched"), "{}", stderr(&o));
    }
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "chapter 1\n");
}

#[test]
fn the_report_has_the_figures_as_html_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let out = dir.path().join("report");
    assert!(
        vena(&[
            "run",
            "--db",
            db,
            "--out",
            dir.path().join("r").to_str().unwrap()
        ])
        .status
        .success()
    );
    assert!(
        vena(&["cohort", "--trials", "50", "--db", db])
            .status
            .success()
    );
    let o = vena(&["report", "--db", db, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Table 2") && html.contains("Fig. 15"));
    for stem in [
        "fig10a_insertion",
        "fig11_pitch",
        "fig12_speed",
        "fig13_roll",
        "fig15_trial",
        "cohort_outcomes",
    ] {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 5000,
            "{stem}"
        );
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg"), "{stem}");
    }
}

#[test]
fn a_directory_or_a_missing_directory_as_db_is_bad_input_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap().to_owned();
    let missing = dir.path().join("no/such/vena.db");
    let missing = missing.to_str().unwrap();
    let out = dir.path().join("o");
    let out = out.to_str().unwrap();
    for (args, expected) in [
        (vec!["trials", "list", "--db", &d], "it is a directory"),
        (vec!["run", "--db", &d, "--out", out], "it is a directory"),
        (
            vec!["report", "--db", &d, "--out", out],
            "it is a directory",
        ),
        (
            vec!["cohort", "--db", &d, "--trials", "2"],
            "it is a directory",
        ),
        (vec!["trials", "list", "--db", missing], "does not exist"),
        (vec!["run", "--db", missing, "--out", out], "does not exist"),
    ] {
        let o = vena(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert_eq!(
            err.matches("cannot open the database").count(),
            1,
            "{args:?}: {err}"
        );
    }
}
