//! Tests of `vena trials` and of the recording's reliability: a killed trial, a foreign file.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::{json, stderr, stdout, vena};

#[test]
fn a_trial_killed_mid_run_is_interrupted_with_its_samples_and_events() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db_s = db.to_str().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_vena"))
        .args(["run", "--realtime", "--db", db_s, "--out"])
        .arg(dir.path().join("out"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait (bounded) until the batches hold samples past the detection (the controller's
    // phase after it), then kill -9 in the middle of the trial, before its end.
    let past_detection = |csv: &str| {
        csv.lines()
            .any(|l| l.ends_with(",advance") || l.ends_with(",stopping") || l.ends_with(",hold"))
    };
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut samples = 0;
    while Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
        let o = vena(&["trials", "export", "1", "--csv", "--db", db_s]);
        if o.status.success() && past_detection(&stdout(&o)) {
            samples = stdout(&o).lines().count() as u64 - 1;
            break;
        }
    }
    assert!(samples > 0, "no batch past the detection within 10 s");
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let o = vena(&["trials", "list", "--json", "--db", db_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = &json(&o)["trials"][0];
    assert_eq!(t["status"], "interrupted", "{t}");
    let after = t["samples"].as_u64().unwrap();
    assert!(after >= samples, "{after} < {samples}");
    // Its events up to the last batch are kept: the contact and the detection came before.
    let id = t["id"].to_string();
    let o = vena(&["trials", "show", &id, "--json", "--db", db_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let kinds: Vec<String> = json(&o)["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap().to_string())
        .collect();
    assert!(
        kinds.iter().any(|k| k == "contact") && kinds.iter().any(|k| k == "detection"),
        "{kinds:?}"
    );
    // Its samples export, and the database still takes new trials.
    let o = vena(&["trials", "export", &id, "--csv", "--db", db_s]);
    assert!(o.status.success());
    assert_eq!(stdout(&o).lines().count() as u64, after + 1);
    let o = vena(&[
        "run",
        "--db",
        db_s,
        "--out",
        dir.path().join("o2").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// Ctrl-C on a simulated `vena run --realtime` is the operator's stop, as on the devices: the
/// supervisor stops the feed, the command says so and ends normally, and the trial is recorded
/// (complete, `fault`, its id in the report), not left `interrupted`.
#[test]
fn ctrl_c_on_a_simulated_run_is_a_recorded_operator_stop() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let mut child = Command::new(env!("CARGO_BIN_EXE_vena"))
        .args([
            "run",
            "--realtime",
            "--json",
            "--db",
            db.to_str().unwrap(),
            "--out",
        ])
        .arg(dir.path().join("out"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait (bounded) until the trial is under way, then send SIGINT, as Ctrl-C does.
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
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let deadline = Instant::now() + Duration::from_secs(10);
    let exit = loop {
        if let Some(exit) = child.try_wait().unwrap() {
            break exit;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("vena run ignored Ctrl-C");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(exit.success(), "{exit:?}: {err}");
    assert!(err.contains("operator stop"), "{err}");
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["stop_reason"], "operator_stop", "{report:#}");
    assert_eq!(report["abort"], "operator_stop", "{report:#}");
    assert_eq!(report["outcome"], "fault", "{report:#}");
    let o = vena(&["trials", "list", "--json", "--db", db.to_str().unwrap()]);
    let t = &json(&o)["trials"][0];
    assert_eq!(t["status"], "complete", "{t}");
    assert_eq!(t["outcome"], "fault", "{t}");
    assert_eq!(t["id"], report["trial_id"], "{t} {report:#}");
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

/// The names in `dir`, sorted.
fn listing(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn read_commands_refuse_a_missing_database_and_do_not_create_it() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("typo.db");
    let db_s = db.to_str().unwrap();
    let report = dir.path().join("report");
    for args in [
        vec!["trials", "list", "--db", db_s],
        vec!["trials", "show", "1", "--db", db_s],
        vec!["trials", "export", "1", "--csv", "--db", db_s],
        vec!["report", "--db", db_s, "--out", report.to_str().unwrap()],
    ] {
        let o = vena(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(db_s), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("no such database"), "{}", stderr(&o));
        assert!(
            listing(dir.path()).is_empty(),
            "{args:?} created {:?}",
            listing(dir.path())
        );
    }
}

#[test]
fn read_commands_read_a_read_only_database_in_a_read_only_folder_creating_nothing() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("ro");
    std::fs::create_dir(&folder).unwrap();
    let db = folder.join("vena.db");
    let db_s = db.to_str().unwrap();
    let trace = dir.path().join("ext.csv");
    std::fs::write(&trace, "t_s,force_n\n0.00,0.00\n0.05,0.20\n").unwrap();
    let o = vena(&[
        "trials",
        "import",
        trace.to_str().unwrap(),
        "--label",
        "x",
        "--db",
        db_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(listing(&folder), ["vena.db"]);
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o555)).unwrap();
    let outputs: Vec<_> = [
        vec!["trials", "list", "--json", "--db", db_s],
        vec!["trials", "show", "1", "--db", db_s],
        vec!["trials", "export", "1", "--csv", "--db", db_s],
    ]
    .iter()
    .map(|args| (args.clone(), vena(args), listing(&folder)))
    .collect();
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o755)).unwrap();
    for (args, o, files) in outputs {
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("damaged"), "{}", stderr(&o));
        // Even as root, who could write there: no -wal, no -shm.
        assert_eq!(files, ["vena.db"], "{args:?}");
    }
}

#[test]
fn a_recorded_run_exports_and_imports_back_every_column() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let out = dir.path().join("run");
    let o = vena(&["run", "--db", db, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let samples = |id: &str| -> Vec<serde_json::Value> {
        let o = vena(&["trials", "export", id, "--json", "--db", db]);
        assert!(o.status.success(), "{}", stderr(&o));
        json(&o)["samples"].as_array().unwrap().clone()
    };
    let recorded = samples("1");
    // Every recorded sample has the depth of the run's trace.csv (above the skin: negative).
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let trace_depths: Vec<f64> = trace
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(recorded.len(), trace_depths.len());
    for (s, d) in recorded.iter().zip(&trace_depths) {
        let depth = s["depth_mm"]
            .as_f64()
            .unwrap_or_else(|| panic!("no depth: {s}"));
        assert!((depth - d).abs() < 1e-4, "{depth} vs trace.csv {d}");
        assert!(s["phase"].is_string(), "{s}");
    }
    assert!(trace_depths[0] < 0.0, "the approach starts above the skin");
    // CSV out, CSV in: the same samples, column by column.
    let csv = dir.path().join("trial1.csv");
    let o = vena(&[
        "trials",
        "export",
        "1",
        "--csv",
        "--out",
        csv.to_str().unwrap(),
        "--db",
        db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vena(&[
        "trials",
        "import",
        csv.to_str().unwrap(),
        "--label",
        "back",
        "--db",
        db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let back = samples("2");
    assert_eq!(back.len(), recorded.len());
    // The CSV is the trace schema `vena detect` reads: its columns come back exactly. The
    // rest of a live run's samples (the wrench's other axes, the axis, the command) are in
    // the JSON and the MCAP export only.
    let csv_columns = ["t_s", "depth_mm", "fz_n", "phase"];
    for (a, b) in recorded.iter().zip(&back) {
        for key in csv_columns {
            assert_eq!(a[key], b[key], "{key}: {a} vs {b}");
        }
        for key in [
            "fx_n",
            "fy_n",
            "tx_nmm",
            "ty_nmm",
            "tz_nmm",
            "axis_mm",
            "command_mm_s",
        ] {
            assert!(a[key].is_f64(), "a live run records {key}: {a}");
            assert!(b.get(key).is_none(), "an import has no {key}: {b}");
        }
    }
}

#[test]
fn no_command_creates_a_missing_tree_for_its_output() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let trace = dir.path().join("ext.csv");
    std::fs::write(&trace, "t_s,force_n\n0.00,0.00\n0.05,0.20\n").unwrap();
    let o = vena(&[
        "trials",
        "import",
        trace.to_str().unwrap(),
        "--label",
        "x",
        "--db",
        db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let missing = dir.path().join("no/such");
    let file = missing.join("x.csv");
    let file = file.to_str().unwrap();
    let folder = missing.join("out");
    let folder = folder.to_str().unwrap();
    for args in [
        vec!["trials", "export", "1", "--csv", "--out", file, "--db", db],
        vec!["sweep", "--pitch", "30", "--out", file],
        vec!["run", "--no-record", "--out", folder],
        vec!["simulate", "--out", folder],
        vec!["report", "--db", db, "--out", folder],
    ] {
        let o = vena(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(&missing.display().to_string()),
            "{args:?}: {err}"
        );
        assert!(err.contains("does not exist"), "{args:?}: {err}");
        assert!(!dir.path().join("no").exists(), "{args:?} made folders");
    }
    // The output folder itself is made, one level.
    let one = dir.path().join("fresh");
    let o = vena(&["simulate", "--out", one.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(one.join("trace.csv").is_file());
}

#[test]
fn a_label_with_control_characters_is_shown_escaped_and_the_report_is_whole() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let trace = dir.path().join("ext.csv");
    std::fs::write(
        &trace,
        "t_s,force_n\n0.00,0.00\n0.05,0.20\n0.10,0.30\n0.15,0.10\n",
    )
    .unwrap();
    let label = "rabbit\u{1b}[31m 7\u{7} <b>&";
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
    let o = vena(&["trials", "list", "--db", db]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(!text.contains(['\u{1b}', '\u{7}']), "{text:?}");
    assert!(text.contains(r"rabbit\u{1b}[31m 7\u{7} <b>&"), "{text}");
    // The list's JSON keeps the label as it is (JSON escapes it).
    let o = vena(&["trials", "list", "--json", "--db", db]);
    assert_eq!(json(&o)["trials"][0]["label"], label);
    let out = dir.path().join("report");
    let o = vena(&["report", "--db", db, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!html.contains(['\u{1b}', '\u{7}']));
    assert!(
        html.contains(r"rabbit\u{1b}[31m 7\u{7} &lt;b&gt;&amp;"),
        "escaped in the page"
    );
    let svg = std::fs::read_to_string(out.join("imported_1.svg")).unwrap();
    assert!(!svg.contains(['\u{1b}', '\u{7}']) && !svg.contains("<b>"));
    // Nothing but the report's files, no temporary left.
    let names = listing(&out);
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    assert_eq!(listing(dir.path()), ["ext.csv", "report", "vena.db"]);
}

#[test]
fn a_long_trace_is_decimated_for_display_and_kept_whole_in_the_store() {
    use std::fmt::Write as _;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let n = 300_000;
    let mut csv = String::from("t_s,force_n\n");
    for i in 0..n {
        let t = f64::from(i) * 1e-4;
        let _ = writeln!(csv, "{t},{}", 0.3 * t.sin() + 0.001 * f64::from(i % 7));
    }
    let trace = dir.path().join("long.csv");
    std::fs::write(&trace, csv).unwrap();
    let o = vena(&[
        "trials",
        "import",
        trace.to_str().unwrap(),
        "--label",
        "long",
        "--db",
        db,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = vena(&["trials", "list", "--json", "--db", db]);
    assert_eq!(json(&o)["trials"][0]["samples"], n);
    let out = dir.path().join("report");
    let o = vena(&["report", "--db", db, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Drawn at most two points per pixel column: the size does not grow with the trace (a
    // 2-million-sample import draws a 23 kB figure and a 150 kB page).
    let svg = std::fs::metadata(out.join("imported_1.svg")).unwrap().len();
    let html = std::fs::metadata(out.join("report.html")).unwrap().len();
    assert!(svg < 100_000, "imported_1.svg is {svg} bytes");
    assert!(html < 500_000, "report.html is {html} bytes");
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
        (vec!["trials", "list", "--db", missing], "no such database"),
        (vec!["run", "--db", missing, "--out", out], "does not exist"),
    ] {
        let o = vena(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        // Said once: a refused database is named once, not repeated by its causes.
        assert!(
            err.matches("cannot open the database").count() <= 1,
            "{args:?}: {err}"
        );
    }
}
