//! The benchmark on labelled traces: known answers on a synthetic set (an oracle, a detector
//! that never fires), the layout written by the simulator read back, and every bad input named
//! by file and line.

use std::path::Path;
use std::sync::Arc;

use vena_detect::{EntryDetector, EntryEvent, ForceSample};
use vena_lab::benchmark::{BenchDetector, BenchmarkConfig, benchmark};
use vena_lab::labelled::{LabelledError, LabelledTrace, read_labelled};
use vena_lab::simulated_set::{SimulatedSetError, layout_files, simulated_traces};
use vena_sim::{InsertionOverrides, Profile};

/// Fires on the first sample at or after each of its times.
struct Oracle {
    times: Vec<f64>,
    last_t_s: f64,
}

impl EntryDetector for Oracle {
    fn name(&self) -> &'static str {
        "oracle"
    }
    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        let before = std::mem::replace(&mut self.last_t_s, s.t_s);
        self.times
            .iter()
            .any(|&l| l <= s.t_s && l > before)
            .then_some(EntryEvent {
                t_s: s.t_s,
                force_n: s.force_n,
                peak_force_n: s.force_n,
                peak_t_s: s.t_s,
                drop_pct: 0.0,
            })
    }
    fn reset(&mut self) {
        // Keeps the last time: re-armed after an event, it must not fire again on it.
    }
}

struct Never;

impl EntryDetector for Never {
    fn name(&self) -> &'static str {
        "never"
    }
    fn update(&mut self, _: &ForceSample) -> Option<EntryEvent> {
        None
    }
    fn reset(&mut self) {}
}

fn oracle() -> BenchDetector {
    BenchDetector::Custom(
        "oracle".into(),
        Arc::new(|t: &LabelledTrace| {
            Ok(Box::new(Oracle {
                times: t.entries_s.clone(),
                last_t_s: f64::NEG_INFINITY,
            }) as Box<dyn EntryDetector>)
        }),
    )
}

fn never() -> BenchDetector {
    BenchDetector::Custom(
        "never".into(),
        Arc::new(|_: &LabelledTrace| Ok(Box::new(Never) as Box<dyn EntryDetector>)),
    )
}

fn write(dir: &Path, files: &[(String, String)]) {
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
}

fn rabbit_set(traces: usize, seed: u64, rate_hz: f64) -> Vec<LabelledTrace> {
    let profile = Profile::load("rabbit-ear").unwrap();
    let overrides = InsertionOverrides {
        rate_hz: Some(rate_hz),
        ..InsertionOverrides::default()
    };
    simulated_traces(&profile, &overrides, traces, seed).unwrap()
}

#[test]
fn oracle_scores_one_and_a_silent_detector_recall_zero_through_the_written_layout() {
    let dir = tempfile::tempdir().unwrap();
    let set = rabbit_set(40, 5, 20.0);
    write(dir.path(), &layout_files(&set));
    let read = read_labelled(dir.path()).unwrap();
    assert_eq!(read.len(), 40);
    // The layout keeps the labels and the metadata.
    for (a, b) in set.iter().zip(&read) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.entries_s, b.entries_s);
        // serde_json parses a float to within an ulp.
        let (da, db) = (a.meta.vein_depth_mm.unwrap(), b.meta.vein_depth_mm.unwrap());
        assert!((da - db).abs() < 1e-12);
        let mut bm = b.meta.clone();
        bm.vein_depth_mm = a.meta.vein_depth_mm;
        assert_eq!(a.meta, bm);
        assert_eq!(a.samples.len(), b.samples.len());
    }
    let with_entry = read.iter().filter(|t| !t.entries_s.is_empty()).count();
    assert!(with_entry >= 35, "{with_entry} of 40 entered");
    let mut detectors = vec![oracle(), never()];
    detectors.extend(BenchDetector::all());
    let b = benchmark(&read, &detectors, &BenchmarkConfig::default()).unwrap();
    assert_eq!(b.entries, with_entry);
    let o = &b.detectors[0];
    assert_eq!(
        (o.precision, o.recall, o.f1),
        (Some(1.0), Some(1.0), Some(1.0))
    );
    assert_eq!(o.false_detections + o.missed_entries + o.false_stops, 0);
    let ci = o.recall_ci.unwrap();
    assert_eq!((ci.low, ci.high), (1.0, 1.0));
    // The oracle fires on the first sample after the label: within one 50 ms period.
    assert!(o.latency_s.max.unwrap() <= 0.05 + 1e-9);
    let n = &b.detectors[1];
    assert_eq!((n.precision, n.recall, n.f1), (None, Some(0.0), Some(0.0)));
    assert_eq!(n.missed_entries, with_entry);
    assert_eq!(n.recall_ci.map(|c| c.high), Some(0.0));
    // vena's default fires within a sample of the rupture at 20 Hz: all but a few detected.
    let default = b
        .detectors
        .iter()
        .find(|d| d.name.contains("(default)"))
        .unwrap();
    assert!(default.recall.unwrap() > 0.9, "{default:?}");
    assert_eq!(default.false_stops, 0);
    // The paper's rule confirms for 0.2 s: outside a 50 ms tolerance, inside a 250 ms one.
    let paper = &b.detectors[2];
    assert_eq!(paper.name, "paper");
    assert!(paper.recall.unwrap() < 0.1, "{paper:?}");
    let wide = benchmark(
        &read,
        &[BenchDetector::Vena(vena_detect::DetectorKind::Paper)],
        &BenchmarkConfig {
            tolerance_s: 0.25,
            ..BenchmarkConfig::default()
        },
    )
    .unwrap();
    assert!(
        wide.detectors[0].recall.unwrap() > 0.9,
        "{:?}",
        wide.detectors[0]
    );
}

#[test]
fn bootstrap_intervals_bracket_the_estimate_and_repeat() {
    let set = rabbit_set(30, 6, 20.0);
    let all = BenchDetector::all();
    let a = benchmark(&set, &all, &BenchmarkConfig::default()).unwrap();
    let b = benchmark(&set, &all, &BenchmarkConfig::default()).unwrap();
    assert_eq!(a, b);
    for d in &a.detectors {
        if let (Some(f1), Some(ci)) = (d.f1, d.f1_ci) {
            assert!(ci.low <= f1 && f1 <= ci.high, "{d:?}");
        }
    }
}

#[test]
fn the_training_seed_is_refused() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let err = simulated_traces(
        &profile,
        &InsertionOverrides::default(),
        3,
        vena_detect::baseline::TRAINING_SEED,
    )
    .unwrap_err();
    assert!(matches!(err, SimulatedSetError::TrainingSeed));
}

/// A directory with two small traces, `a.csv` (0..1 s) and `b.csv`, and `labels`.
fn small_dir(labels: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let trace: String = std::iter::once("t_s,fz_n\n".to_owned())
        .chain((0..=20).map(|k| format!("{},{}\n", f64::from(k) * 0.05, 0.01 * f64::from(k))))
        .collect();
    std::fs::write(dir.path().join("a.csv"), &trace).unwrap();
    std::fs::write(dir.path().join("b.csv"), &trace).unwrap();
    std::fs::write(dir.path().join("labels.csv"), labels).unwrap();
    dir
}

fn error(dir: &Path) -> String {
    let e = read_labelled(dir).unwrap_err();
    assert!(e.is_bad_input());
    e.to_string()
}

#[test]
fn bad_labels_are_named_by_file_and_line() {
    let d = small_dir("trace,entry_t_s\na.csv,0.5\nmissing.csv,0.2\n");
    let e = error(d.path());
    assert!(
        e.contains("labels.csv: line 3") && e.contains("`missing.csv` is not in"),
        "{e}"
    );

    let d = small_dir("trace,entry_t_s\na,0.5\n");
    let e = error(d.path());
    assert!(
        e.contains("line 2") && e.contains("did you mean `a.csv`"),
        "{e}"
    );

    let d = small_dir("trace,entry_t_s\na.csv,0.5\nb.csv,1.5\n");
    let e = error(d.path());
    assert!(
        e.contains("labels.csv: line 3") && e.contains("outside trace `b.csv`"),
        "{e}"
    );
    assert!(e.contains("0..1 s"), "{e}");

    let d = small_dir("trace,entry_t_s\na.csv,0.5\nb.csv,0.5\na.csv,0.50\n");
    let e = error(d.path());
    assert!(
        e.contains("line 4") && e.contains("duplicate label") && e.contains("line 2"),
        "{e}"
    );

    let d = small_dir("trace,entry_t_s\na.csv,soon\n");
    let e = error(d.path());
    assert!(
        e.contains("line 2") && e.contains("`soon` is not a number"),
        "{e}"
    );

    let d = small_dir("trace,time\na.csv,0.5\n");
    let e = error(d.path());
    assert!(
        e.contains("line 1") && e.contains("missing column entry_t_s"),
        "{e}"
    );
}

#[test]
fn an_empty_directory_or_no_labels_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let e = read_labelled(dir.path()).unwrap_err();
    assert!(matches!(e, LabelledError::Empty(_)), "{e}");
    assert!(e.to_string().contains("no trace"), "{e}");
    std::fs::write(dir.path().join("labels.csv"), "trace,entry_t_s\n").unwrap();
    assert!(matches!(
        read_labelled(dir.path()),
        Err(LabelledError::Empty(_))
    ));
    std::fs::remove_file(dir.path().join("labels.csv")).unwrap();
    std::fs::write(dir.path().join("a.csv"), "t_s,fz_n\n0,0\n").unwrap();
    let e = error(dir.path());
    assert!(e.contains("labels.csv: missing"), "{e}");
}

#[test]
fn bad_traces_and_sidecars_are_named_by_file() {
    let d = small_dir("trace,entry_t_s\n");
    std::fs::write(d.path().join("b.csv"), "t_s,fz_n\n0,0\n0,1\n").unwrap();
    let e = error(d.path());
    assert!(e.contains("b.csv: line 3: duplicated timestamp"), "{e}");

    let d = small_dir("trace,entry_t_s\n");
    std::fs::write(
        d.path().join("a.json"),
        "{\n  \"rate_hz\": 20,\n  \"needle_gauge\": \"24\"\n}",
    )
    .unwrap();
    let e = error(d.path());
    assert!(e.contains("a.json: line 3"), "{e}");

    let d = small_dir("trace,entry_t_s\n");
    std::fs::write(d.path().join("a.json"), r#"{"rate_hz": 1000}"#).unwrap();
    let e = error(d.path());
    assert!(
        e.contains("a.json: rate_hz = 1000") && e.contains("20.0000 Hz"),
        "{e}"
    );

    let d = small_dir("trace,entry_t_s\n");
    std::fs::write(d.path().join("a.json"), r#"{"needle_gauge": 3}"#).unwrap();
    let e = error(d.path());
    assert!(
        e.contains("needle_gauge = 3") && e.contains("10..=34"),
        "{e}"
    );

    // A well-formed set with a sidecar and an entry-less trace reads.
    let d = small_dir("trace,entry_t_s\na.csv,0.5\na.csv,0.75\n");
    std::fs::write(
        d.path().join("a.json"),
        r#"{"needle_gauge": 24, "tip": "bevel", "tissue": "ex vivo pork", "rate_hz": 20, "speed_mm_s": 5, "lab": "ignored"}"#,
    )
    .unwrap();
    let set = read_labelled(d.path()).unwrap();
    assert_eq!(set[0].entries_s, [0.5, 0.75]);
    assert_eq!(set[0].meta.needle_gauge, Some(24));
    assert!(set[1].entries_s.is_empty());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// Whatever `labels.csv` and a sidecar hold, reading the directory answers, never panics;
    /// an error names the file.
    #[test]
    fn arbitrary_labels_and_sidecars_never_panic(
        labels in "(trace|entry_t_s|a\\.csv|b\\.csv|x|0\\.5|1e9|-0|NaN|inf|\"|,|\n|\r| ){0,60}",
        sidecar in "(\\{|\\}|\"rate_hz\"|\"needle_gauge\"|\"tip\"|:|,|20|-3|1e400|null|\"x\"| ){0,30}",
    ) {
        let d = small_dir(&labels);
        std::fs::write(d.path().join("a.json"), &sidecar).unwrap();
        match read_labelled(d.path()) {
            Ok(set) => {
                for t in &set {
                    for &l in &t.entries_s {
                        proptest::prop_assert!(l >= t.samples[0].t_s && l <= t.samples[t.samples.len() - 1].t_s);
                    }
                }
            }
            Err(e) => {
                let text = e.to_string();
                proptest::prop_assert!(text.contains("labels.csv") || text.contains("a.json"), "{}", text);
            }
        }
    }
}
