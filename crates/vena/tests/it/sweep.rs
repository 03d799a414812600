//! Tests of `vena sweep` and `vena calibrate`.

use crate::support::{json, stderr, stdout, vena};

#[test]
fn table2_json_has_the_twelve_rows() {
    let o = vena(&["sweep", "--table2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = json(&o)["rows"].as_array().unwrap().clone();
    assert_eq!(rows.len(), 12);
    let factors: Vec<&str> = rows.iter().map(|r| r["factor"].as_str().unwrap()).collect();
    assert_eq!(factors.iter().filter(|f| **f == "roll").count(), 5);
    assert_eq!(factors.iter().filter(|f| **f == "pitch").count(), 3);
    assert_eq!(factors.iter().filter(|f| **f == "speed").count(), 4);
    for r in &rows {
        for key in ["value", "peak_force_n", "drop_pct", "vessel_deformation_mm"] {
            assert!(r[key].is_number(), "{r}");
        }
        let paper = r["paper"]["peak_force_n"].as_f64().unwrap();
        assert!(
            (r["peak_force_n"].as_f64().unwrap() / paper - 1.0).abs() <= 0.10,
            "{r}"
        );
    }
}

#[test]
fn table2_pork_gives_the_in_vitro_rows_and_a_readable_table() {
    let o = vena(&["sweep", "--table2", "--profile", "pork-phantom", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["rows"].as_array().unwrap().len(), 7);
    let o = vena(&["sweep", "--table2", "--format", "table"]);
    let text = stdout(&o);
    assert!(
        text.contains("paper") && text.contains("vena") && text.contains("err"),
        "{text}"
    );
    assert_eq!(text.lines().filter(|l| l.starts_with("roll")).count(), 5);
}

#[test]
fn grid_sweep_gives_one_csv_row_per_point() {
    let o = vena(&[
        "sweep",
        "--profile",
        "paper-ansys",
        "--pitch",
        "10:30:5",
        "--speed",
        "5,10",
        "--format",
        "csv",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "pitch_deg,speed_mm_s,roll_deg,entered,peak_force_n,drop_pct,vessel_deformation_mm"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 10);
    assert!(rows.iter().all(|r| r.contains(",true,")), "{text}");
    let o = vena(&["sweep", "--pitch", "10:30:10", "--json"]);
    assert_eq!(json(&o)["points"].as_array().unwrap().len(), 3);
}

#[test]
fn bad_ranges_exit_2() {
    for bad in ["30:10:1", "1:2:0", "ten", "0:1e9:1"] {
        let o = vena(&["sweep", "--pitch", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--pitch"), "{}", stderr(&o));
    }
    for (args, expected) in [
        (
            ["--pitch", "95"],
            "--pitch 95 is out of range: must be 1..89 deg",
        ),
        (
            ["--pitch", "-5:5:5"],
            "--pitch -5 is out of range: must be 1..89 deg",
        ),
        (
            ["--speed", "-1,5"],
            "--speed -1 is out of range: must be 0.1..30 mm/s",
        ),
        (["--roll", "-90:0:45"], ""),
    ] {
        let mut a = vec!["sweep"];
        a.extend_from_slice(&args);
        let o = vena(&a);
        if expected.is_empty() {
            assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        } else {
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            assert!(stderr(&o).contains(expected), "{}", stderr(&o));
        }
    }
}

#[test]
fn calibrate_writes_the_fit_into_a_profile_file_keeping_comments() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ansys.toml");
    let text = vena_sim::profile::BUILTIN[0].1;
    // Start from other values: the fit must restore the shipped ones.
    std::fs::write(
        &path,
        text.replace("kinetic_coefficient = 0.", "kinetic_coefficient = 0.0"),
    )
    .unwrap();
    let o = vena(&[
        "calibrate",
        "paper-ansys",
        "--write",
        path.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let written = std::fs::read_to_string(&path).unwrap();
    assert_eq!(written, text, "the fit reproduces the shipped profile");
    let values = json(&o)["values"].as_object().unwrap().clone();
    assert!(values.contains_key("vessel.wall.rupture_force_n"));
}

#[test]
fn grid_sweep_as_a_table_is_a_table_not_csv() {
    let o = vena(&["sweep", "--pitch", "10:30:10", "--format", "table"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4, "a heading and three rows: {text}");
    assert!(!text.contains(','), "not CSV: {text}");
    assert!(
        lines[0].contains("pitch (deg)") && lines[0].contains("peak (N)"),
        "{text}"
    );
    for (line, pitch) in lines[1..].iter().zip(["10", "20", "30"]) {
        let cells: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(cells.len(), 7, "{line}");
        assert_eq!(cells[0], pitch, "{line}");
        assert_eq!(cells[3], "yes", "{line}");
    }
    // Off a terminal (a pipe, as here) the default is CSV, as --help says.
    let o = vena(&["sweep", "--pitch", "10:30:10"]);
    assert!(
        stdout(&o).starts_with("pitch_deg,speed_mm_s,"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn table2_of_a_profile_without_columns_is_refused_unless_columns_are_given() {
    let o = vena(&["sweep", "--table2", "--profile", "rabbit-ear"]);
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    let e = stderr(&o);
    for word in [
        "rabbit-ear",
        "paper-ansys",
        "pork-phantom",
        "simulation",
        "in vitro",
        "--columns",
    ] {
        assert!(e.contains(word), "{word}: {e}");
    }
    assert!(o.stdout.is_empty());
    let o = vena(&[
        "sweep",
        "--table2",
        "--profile",
        "rabbit-ear",
        "--columns",
        "simulation",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["profile"], "rabbit-ear");
    assert_eq!(json(&o)["columns"], "simulation");
    let o = vena(&[
        "calibrate",
        "rabbit-ear",
        "--in-vivo",
        "--columns",
        "simulation",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "--in-vivo conflicts with --columns"
    );
}

#[test]
fn calibrate_checks_its_write_target_before_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-such-dir").join("profile.toml");
    let foreign = dir.path().join("foreign.toml");
    std::fs::write(&foreign, "answer = 42\n").unwrap();
    for (path, says) in [(&missing, "cannot read"), (&foreign, "no place for")] {
        let p = path.to_str().unwrap();
        let started = std::time::Instant::now();
        let o = vena(&["calibrate", "pork-phantom", "--write", p]);
        assert_eq!(o.status.code(), Some(2), "{p}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(p) && stderr(&o).contains(says),
            "{}",
            stderr(&o)
        );
        assert!(o.stdout.is_empty(), "no fit ran: {}", stdout(&o));
        // The fit of pork-phantom takes 20 s in a release build; the check, no time.
        assert!(started.elapsed().as_secs() < 10, "{:?}", started.elapsed());
    }
    assert_eq!(std::fs::read_to_string(&foreign).unwrap(), "answer = 42\n");
}

#[test]
fn calibrate_shows_progress_on_a_terminal_only() {
    let vena_bin = env!("CARGO_BIN_EXE_vena");
    // `script` gives the command a pseudo-terminal (util-linux); without it, nothing to check.
    let tty = std::process::Command::new("script")
        .args([
            "-qec",
            &format!("{vena_bin} calibrate paper-ansys"),
            "/dev/null",
        ])
        .output();
    match tty {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            assert!(text.contains("/4 descents"), "a bar on a terminal: {text}");
            assert!(text.contains("fitted paper-ansys"), "{text}");
        }
        other => eprintln!("no `script` to run a pseudo-terminal: {other:?}"),
    }
    let o = vena(&["calibrate", "paper-ansys"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "no bar off a terminal: {}", stderr(&o));
}

#[test]
fn calibrate_checks_the_file_to_write_before_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let json_file = dir.path().join("x.json");
    std::fs::write(&json_file, "{\n").unwrap();
    let missing = dir.path().join("no/such.toml");
    for (path, expected) in [
        (missing.to_str().unwrap(), "cannot read it"),
        (json_file.to_str().unwrap(), "TOML parse error"),
    ] {
        let started = std::time::Instant::now();
        let o = vena(&["calibrate", "pork-phantom", "--write", path]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{path}: {err}");
        assert!(err.contains(&format!("--write {path}")), "{err}");
        assert!(err.contains(expected), "{err}");
        // pork-phantom's fit takes 20 s: refused before it.
        assert!(started.elapsed().as_secs() < 5, "{path}");
    }
}

#[test]
fn calibrate_leave_out_predicts_the_rows_it_did_not_fit_and_refuses_a_bad_list() {
    let o = vena(&[
        "calibrate",
        "paper-ansys",
        "--leave-out",
        "speed=10",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    // The reference insertion is one condition: one held-out row for its three.
    let held = j["held_out"].as_array().unwrap();
    assert_eq!(held.len(), 1, "{j}");
    assert_eq!(held[0]["vena"]["factor"], "roll");
    assert_eq!(held[0]["vena"]["value"], 0.0);
    assert_eq!(j["optimiser"], "nelder-mead");
    for (args, want) in [
        (
            vec!["calibrate", "paper-ansys", "--leave-out", "pitch=15"],
            "no row pitch=15",
        ),
        (
            vec!["calibrate", "paper-ansys", "--leave-out", "tilt=10"],
            "unknown factor",
        ),
        (
            vec!["calibrate", "rabbit-ear", "--cross-validate"],
            "in vivo campaign",
        ),
    ] {
        let o = vena(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    }
}

/// `calibrate rabbit-ear --leave-out pitch=10` said "give --columns", and giving it failed on
/// a missing `fat` layer: now it says exactly what to give, and a profile that cannot take
/// Table 2's fit is refused before any fit, naming the profiles that can.
#[test]
fn calibrate_says_exactly_what_to_give_for_a_profile_without_table2_rows() {
    let o = vena(&["calibrate", "rabbit-ear", "--leave-out", "pitch=10"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("in vivo campaign"), "{e}");
    assert!(
        e.contains("`vena calibrate paper-ansys --leave-out pitch=10`"),
        "{e}"
    );
    assert!(!e.contains("give --columns"), "{e}");
    let o = vena(&[
        "calibrate",
        "rabbit-ear",
        "--columns",
        "simulation",
        "--leave-out",
        "pitch=10",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("rabbit-ear cannot be fitted to Table 2's simulation columns"),
        "{e}"
    );
    assert!(
        e.contains("no layer named 'fat'") && e.contains("pork-phantom"),
        "{e}"
    );
}
