//! Tests of `vena simulate` and of the CLI's bad-input handling.

use crate::support::{json, stderr, stdout, vena, vena_in};

#[test]
fn simulate_json_has_the_summary_and_writes_trace_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = vena(&[
        "simulate",
        "--profile",
        "paper-ansys",
        "--rate",
        "1000",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    for key in [
        "peak_force_n",
        "drop_pct",
        "vessel_deformation_mm",
        "entry_time_s",
        "entry_depth_mm",
        "outcome",
        "ruptures",
    ] {
        assert!(j.get(key).is_some(), "missing {key}: {j}");
    }
    assert_eq!(j["outcome"], "lumen");
    let peak = j["peak_force_n"].as_f64().unwrap();
    assert!((peak - 0.49).abs() < 0.049, "{peak}");
    let surfaces: Vec<&str> = j["ruptures"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["surface"].as_str().unwrap())
        .collect();
    assert_eq!(surfaces, ["skin", "fat", "vessel"]);
    for r in j["ruptures"].as_array().unwrap() {
        for key in ["surface", "t_s", "depth_mm", "force_n"] {
            assert!(r.get(key).is_some(), "{r}");
        }
    }
    let csv = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .unwrap()
            .starts_with("t_s,depth_mm,fx_n,fy_n,fz_n,tx_nmm,ty_nmm,tz_nmm,stage,layer")
    );
    assert_eq!(lines.count(), j["samples"].as_u64().unwrap() as usize);
    let svg = std::fs::read_to_string(out.join("force.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("time (s)") && svg.contains("vessel"));
}

#[test]
fn simulate_is_deterministic_from_its_seed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |seed: &str, sub: &str| {
        let out = dir.path().join(sub);
        let o = vena(&[
            "simulate",
            "--seed",
            seed,
            "--rate",
            "500",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("trace.csv")).unwrap()
    };
    assert_eq!(run("5", "a"), run("5", "b"));
    assert_ne!(run("5", "a"), run("6", "c"));
}

#[test]
fn simulate_human_output_names_the_entry() {
    let dir = tempfile::tempdir().unwrap();
    let o = vena_in(Some(dir.path()), &["simulate", "--profile", "rabbit-ear"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("lumen entry at") && text.contains("outcome: lumen"),
        "{text}"
    );
    assert!(dir.path().join("out/simulate/trace.csv").exists());
}

#[test]
fn bad_flags_and_profiles_exit_2_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let out = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["simulate", "--profile", "nope", "--out", out],
            "paper-ansys, pork-phantom, rabbit-ear",
        ),
        (
            &["simulate", "--pitch", "95", "--out", out],
            "--pitch 95 is out of range: must be 1..89 deg",
        ),
        (
            &["simulate", "--pitch", "-5", "--out", out],
            "--pitch -5 is out of range: must be 1..89 deg",
        ),
        (
            &["simulate", "--pitch", "0.0001", "--out", out],
            "--pitch 0.0001 is out of range: must be 1..89 deg",
        ),
        (
            &["simulate", "--yaw", "-100", "--out", out],
            "--yaw -100 is out of range: must be -89..89 deg",
        ),
        (
            &["simulate", "--roll", "-400", "--out", out],
            "--roll -400 is out of range: must be -360..360 deg",
        ),
        (
            &["simulate", "--speed", "0.0001", "--out", out],
            "--speed 0.0001 is out of range: must be 0.1..30 mm/s",
        ),
        (
            &["simulate", "--rate", "9000", "--out", out],
            "--rate 9000 is out of range: must be 1..7000 Hz",
        ),
        (
            &["simulate", "--speed", "abc", "--out", out],
            "invalid value",
        ),
    ];
    for (args, needle) in cases {
        let o = vena(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    }
    assert!(
        !dir.path().join("x").exists(),
        "nothing written on bad input"
    );
}

#[test]
fn a_profile_file_with_an_error_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    let text =
        vena_sim::profile::BUILTIN[0]
            .1
            .replacen("thickness_mm = 1.0 ", "thickness_mm = -2 ", 1);
    std::fs::write(&path, text).unwrap();
    let o = vena(&[
        "simulate",
        "--profile",
        path.to_str().unwrap(),
        "--out",
        dir.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("mine.toml") && err.contains("layers.skin.thickness_mm"),
        "{err}"
    );
    std::fs::write(&path, "name = \"x\"\n[needle\n").unwrap();
    let o = vena(&["simulate", "--profile", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("line 2"), "{}", stderr(&o));
}

#[test]
fn an_output_path_that_cannot_be_a_file_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let file = dir.path().join("f");
    std::fs::write(&file, "x").unwrap();
    let under_file = file.join("out");
    for (args, expected) in [
        (
            vec!["simulate", "--out", under_file.to_str().unwrap()],
            "is not a directory",
        ),
        (vec!["sweep", "--out", d], "it is a directory"),
        (
            vec!["sweep", "--out", "/dev/null/x.csv"],
            "/dev/null is not a directory",
        ),
    ] {
        let o = vena(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}
