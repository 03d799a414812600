//! Tests of `vena evaluate`.

use crate::support::{json, stderr, stdout, vena};

const SMALL: [&str; 7] = [
    "evaluate",
    "--trials",
    "40",
    "--detector",
    "paper",
    "--detector",
    "default",
];

#[test]
fn json_has_one_report_per_detector() {
    let mut args = SMALL.to_vec();
    args.push("--json");
    let o = vena(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["profile"], "rabbit-ear");
    assert_eq!(j["trials"], 40);
    assert_eq!(j["seed"], 1);
    assert_eq!(j["rate_hz"], 20.0);
    let detectors = j["detectors"].as_array().unwrap();
    let names: Vec<&str> = detectors
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["paper", "sudden-drop"]);
    for d in detectors {
        assert_eq!(d["trials"], 40);
        for key in ["detection_delay_s", "detection_delay_samples"] {
            for stat in ["mean", "p50", "p95", "max"] {
                assert!(
                    d[key][stat].is_f64() || d[key][stat].is_null(),
                    "{key}.{stat}: {d}"
                );
            }
        }
        for key in ["false_stop_rate", "fired_no_entry_rate", "miss_rate"] {
            let rate = d[key].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&rate), "{key}: {d}");
        }
        let c = &d["counts"];
        let total: u64 = [
            "detected",
            "false_stop",
            "missed",
            "late",
            "silent_no_entry",
            "fired_no_entry",
        ]
        .iter()
        .map(|k| c[k].as_u64().unwrap())
        .sum();
        assert_eq!(total, 40, "{c}");
    }
}

#[test]
fn same_seed_same_output() {
    let mut args = SMALL.to_vec();
    args.extend(["--json", "--seed", "9", "--rate", "100"]);
    let a = vena(&args);
    let b = vena(&args);
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout);
    assert_eq!(json(&a)["rate_hz"], 100.0);
    let seed = args.len() - 3;
    args[seed] = "10";
    let c = vena(&args);
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn human_output_is_a_table_side_by_side() {
    let o = vena(&SMALL);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let header = text.lines().find(|l| l.contains("paper")).unwrap();
    assert!(header.contains("sudden-drop"), "{text}");
    for row in [
        "detected",
        "false stops",
        "missed",
        "delay after wall rupture, ms: mean",
        "p95",
    ] {
        assert!(text.contains(row), "{row}: {text}");
    }
    assert!(
        o.stderr.is_empty(),
        "no progress bar off a terminal: {}",
        stderr(&o)
    );
}

#[test]
fn bad_flags_exit_2_with_the_allowed_range() {
    let cases: [(&[&str], &str); 6] = [
        (
            &["--detector", "magic"],
            "unknown detector `magic`; valid names: paper, sudden-drop, default, predictive",
        ),
        (
            &["--trials", "0"],
            "--trials 0 is out of range: must be 1..=1000000",
        ),
        (&["--trials", "1000001"], "must be 1..=1000000"),
        (
            &["--rate", "7001"],
            "--rate 7001 is out of range: must be 1..7000 Hz",
        ),
        (&["--rate", "0.5"], "must be 1..7000 Hz"),
        (&["--pitch", "95"], "--pitch 95 is out of range"),
    ];
    for (flags, expected) in cases {
        let mut args = vec!["evaluate"];
        if flags[0] != "--trials" {
            args.extend(["--trials", "5"]);
        }
        args.extend_from_slice(flags);
        let o = vena(&args);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{flags:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty());
    }
    let o = vena(&["evaluate", "--profile", "no-such-profile"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// `--write-traces` then `--traces` on what it wrote: the two paths of the benchmark tested
/// together.
#[test]
fn a_written_benchmark_set_is_read_back_and_scored() {
    let tmp = tempfile::tempdir().unwrap();
    let set = tmp.path().join("set");
    let figures = tmp.path().join("figures");
    let set_s = set.to_str().unwrap();
    let o = vena(&[
        "evaluate",
        "--write-traces",
        set_s,
        "--trials",
        "12",
        "--seed",
        "3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrote 12 traces"), "{}", stderr(&o));
    assert!(set.join("labels.csv").is_file() && set.join("trace_0011.json").is_file());
    let o = vena(&[
        "evaluate",
        "--traces",
        set_s,
        "--figures",
        figures.to_str().unwrap(),
        "--bootstrap",
        "200",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["traces"], 12);
    assert_eq!(j["tolerance_s"], 0.05);
    let names: Vec<&str> = j["detectors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "paper",
            "sudden-drop (default)",
            "derivative",
            "cusum",
            "bocpd",
            "predictive"
        ]
    );
    for d in j["detectors"].as_array().unwrap() {
        for key in ["precision_ci", "recall_ci", "f1_ci"] {
            assert!(d[key].is_object() || d[key].is_null(), "{key}: {d}");
        }
        assert!(d["latency_s"]["p95"].is_f64() || d["latency_s"]["p95"].is_null());
    }
    let svg = std::fs::read_to_string(figures.join("trace_0000.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("true entry") && svg.contains("bocpd"));
    // The table.
    let o = vena(&["evaluate", "--traces", set_s, "--bootstrap", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("| sudden-drop (default) |"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn bad_labelled_traces_exit_2_naming_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("a.csv"), "t_s,fz_n\n0,0\n0.05,0.1\n0.1,0.05\n").unwrap();
    std::fs::write(
        dir.join("labels.csv"),
        "trace,entry_t_s\na.csv,0.07\nb.csv,0.01\n",
    )
    .unwrap();
    let d = dir.to_str().unwrap();
    let o = vena(&["evaluate", "--traces", d]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("labels.csv: line 3") && e.contains("`b.csv` is not in"),
        "{e}"
    );
    let empty = tempfile::tempdir().unwrap();
    let o = vena(&["evaluate", "--traces", empty.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no trace"), "{}", stderr(&o));
    let o = vena(&["evaluate", "--traces", d, "--tolerance-ms", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--tolerance-ms -1 is out of range"),
        "{}",
        stderr(&o)
    );
    let o = vena(&[
        "evaluate",
        "--write-traces",
        "/nonexistent-27/x",
        "--trials",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // Into a folder that holds something: refused, nothing written.
    let o = vena(&["evaluate", "--write-traces", d, "--trials", "2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not empty"), "{}", stderr(&o));
    assert!(!dir.join("trace_0000.csv").exists());
}

/// `--detector predictive` reports the predictive detector after the others, on the same
/// subjects: its verdicts add up to the trials, and it stops short of the wall no more often than
/// the default's depth gate on this cohort (rabbit-ear, 20 Hz, seed 1).
#[test]
fn the_predictive_detector_is_reported_beside_the_paper_and_the_default() {
    let o = vena(&[
        "evaluate",
        "--trials",
        "200",
        "--detector",
        "paper",
        "--detector",
        "predictive",
        "--detector",
        "default",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    let d = j["detectors"].as_array().unwrap();
    let names: Vec<&str> = d.iter().map(|d| d["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["paper", "sudden-drop", "predictive"]);
    let count = |k: usize, key: &str| d[k]["counts"][key].as_u64().unwrap();
    let total: u64 = [
        "detected",
        "false_stop",
        "missed",
        "late",
        "silent_no_entry",
        "fired_no_entry",
    ]
    .iter()
    .map(|key| count(2, key))
    .sum();
    assert_eq!(total, 200);
    assert!(count(2, "detected") > 150, "{}", d[2]);
    assert!(
        count(2, "false_stop") <= count(1, "false_stop"),
        "{} vs {}",
        d[2],
        d[1]
    );
    let o = vena(&["evaluate", "--trials", "20", "--detector", "predictive"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("predictive"), "{}", stdout(&o));
}
