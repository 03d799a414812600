//! Detector evaluation on simulated cohorts (fixed seeds; a few hundred to a thousand trials to
//! stay fast in a debug build), including the targets of issue 3. The measured figures are in
//! docs/detection.md.

use vena_detect::DetectorKind;
use vena_lab::evaluation::{
    DetectorReport, Evaluation, EvaluationConfig, EvaluationError, Verdict, evaluate,
    trial_insertion,
};
use vena_sim::{InsertionOverrides, Profile};

const TRIALS: usize = 300;

fn run(profile: &str, overrides: InsertionOverrides, trials: usize, seed: u64) -> Evaluation {
    let profile = Profile::load(profile).unwrap_or_else(|e| panic!("{e}"));
    let config = EvaluationConfig {
        trials,
        seed,
        detectors: vec![DetectorKind::Paper, DetectorKind::SuddenDrop],
        ..EvaluationConfig::default()
    };
    evaluate(&profile, &overrides, &config).unwrap_or_else(|e| panic!("{e}"))
}

fn at_rate(rate_hz: f64) -> InsertionOverrides {
    InsertionOverrides {
        rate_hz: Some(rate_hz),
        ..InsertionOverrides::default()
    }
}

fn detector<'a>(ev: &'a Evaluation, name: &str) -> &'a DetectorReport {
    ev.detectors
        .iter()
        .find(|d| d.name == name)
        .unwrap_or_else(|| panic!("no report for {name}"))
}

#[test]
fn verdicts_add_up_and_rates_use_all_trials() {
    let ev = run("rabbit-ear", at_rate(20.0), TRIALS, 7);
    assert_eq!(ev.records.len(), TRIALS);
    assert!(ev.cohort.entered > TRIALS * 9 / 10, "{:?}", ev.cohort);
    for (k, d) in ev.detectors.iter().enumerate() {
        let c = d.counts;
        assert_eq!(d.trials, TRIALS);
        assert_eq!(
            c.detected + c.false_stop + c.missed + c.late + c.silent_no_entry + c.fired_no_entry,
            TRIALS
        );
        let entered_not_early = ev
            .records
            .iter()
            .filter(|t| t.wall_rupture_t_s.is_some())
            .filter(|t| t.detectors[k].verdict != Verdict::FalseStop)
            .count();
        assert_eq!(c.missed + c.late + c.detected, entered_not_early);
        assert!((d.false_stop_rate - c.false_stop as f64 / TRIALS as f64).abs() < 1e-12);
        assert!((d.fired_no_entry_rate - c.fired_no_entry as f64 / TRIALS as f64).abs() < 1e-12);
        // Firing with no entry happens only in trials that never entered.
        for t in &ev.records {
            if t.detectors[k].verdict == Verdict::FiredNoEntry {
                assert!(t.wall_rupture_t_s.is_none());
            }
        }
        assert!((d.miss_rate - (c.missed + c.late) as f64 / TRIALS as f64).abs() < 1e-12);
        assert_eq!(d.detection_delay_s.count, c.detected);
        // Detected means at or after the true rupture: every delay is >= 0.
        assert!(d.detection_delay_s.mean.is_none_or(|m| m >= 0.0));
        let (p50, p95, max) = (
            d.detection_delay_s.p50.unwrap(),
            d.detection_delay_s.p95.unwrap(),
            d.detection_delay_s.max.unwrap(),
        );
        assert!(
            0.0 <= p50 && p50 <= p95 && p95 <= max,
            "{:?}",
            d.detection_delay_s
        );
        let samples = d.detection_delay_samples.p95.unwrap();
        assert!((samples - p95 * 20.0).abs() < 1e-9);
    }
}

#[test]
fn same_seed_same_result_whatever_the_thread_count() {
    let a = run("rabbit-ear", at_rate(20.0), 120, 3);
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = single.install(|| run("rabbit-ear", at_rate(20.0), 120, 3));
    assert_eq!(a, b);
    let c = run("rabbit-ear", at_rate(20.0), 120, 4);
    assert_ne!(a.records, c.records);
}

#[test]
fn a_trial_replays_exactly() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let setup = profile.setup(&at_rate(20.0)).unwrap();
    let config = EvaluationConfig::default();
    let a = trial_insertion(&profile, &setup, &config, 17);
    let b = trial_insertion(&profile, &setup, &config, 17);
    assert_eq!(a.samples, b.samples);
    assert_eq!(a.insertion.truth, b.insertion.truth);
    assert!(a.samples.iter().all(|s| s.depth_m.is_some()));
}

#[test]
fn rejects_bad_configurations() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let o = InsertionOverrides::default();
    let bad = |config: EvaluationConfig| evaluate(&profile, &o, &config).unwrap_err();
    assert!(matches!(
        bad(EvaluationConfig {
            trials: 0,
            ..EvaluationConfig::default()
        }),
        EvaluationError::Trials(0)
    ));
    assert!(matches!(
        bad(EvaluationConfig {
            detectors: vec![],
            ..EvaluationConfig::default()
        }),
        EvaluationError::NoDetector
    ));
    let err = evaluate(&profile, &at_rate(9000.0), &EvaluationConfig::default()).unwrap_err();
    assert!(matches!(err, EvaluationError::Setup(_)), "{err}");
    assert!(err.to_string().contains("rate_hz"), "{err}");
}

/// The sudden-drop detector's own latency: once the force drops (at the lumen entry, where the
/// cutting force vanishes), it fires on the next sample: within one period at 20 Hz, and within
/// 3 ms at 1 kHz.
#[test]
fn default_detector_fires_within_a_sample_of_the_drop() {
    let ev = run("rabbit-ear", at_rate(20.0), TRIALS, 1);
    let d = detector(&ev, "sudden-drop");
    assert!(
        d.delay_after_lumen_entry_s.p95.unwrap() <= 0.050 + 1e-9,
        "{d:#?}"
    );
    let ev = run("rabbit-ear", at_rate(1000.0), TRIALS, 1);
    let d = detector(&ev, "sudden-drop");
    assert!(d.delay_after_lumen_entry_s.p95.unwrap() <= 0.003, "{d:#?}");
    assert!(
        d.detection_delay_s.p95.unwrap() <= 0.003,
        "from the wall's rupture: {d:#?}"
    );
    assert!(d.miss_rate <= 0.01, "{d:#?}");
}

/// The paper measured the delay from the force peak to the detection: 0.196 s on average at
/// 20 Hz (section 4.2). The reproduction fires 4 samples (0.2 s) after its peak on a clean drop.
#[test]
fn paper_detector_reproduces_the_papers_delay_after_the_peak() {
    let ev = run("rabbit-ear", at_rate(20.0), TRIALS, 1);
    let d = detector(&ev, "paper");
    let mean = d.delay_after_peak_s.mean.unwrap();
    assert!((0.18..=0.24).contains(&mean), "{d:#?}");
    assert!((mean - 0.196).abs() <= 0.03, "{d:#?}");
    assert!(d.false_stop_rate <= 0.01, "{d:#?}");
    assert!(d.miss_rate <= 0.01, "{d:#?}");
}

/// Cohort size of the target tests: 0.5% of it is 5 trials.
const TARGET_TRIALS: usize = 1000;

/// Issue 3's target at 20 Hz on the in vivo set-up: the default detector fires within one
/// sample period after the wall's true rupture, with at most 0.5% false stops and misses.
#[test]
fn target_default_detector_20_hz() {
    let ev = run("rabbit-ear", at_rate(20.0), TARGET_TRIALS, 1);
    let d = detector(&ev, "sudden-drop");
    assert!(d.detection_delay_s.max.unwrap() <= 0.050 + 1e-9, "{d:#?}");
    assert!(d.false_stop_rate <= 0.005, "{d:#?}");
    assert!(d.miss_rate <= 0.005, "{d:#?}");
}

/// Issue 3's target at 1 kHz: within 3 ms of the rupture, at most 0.5% false stops and misses.
#[test]
fn target_default_detector_1_khz() {
    let ev = run("rabbit-ear", at_rate(1000.0), TARGET_TRIALS, 1);
    let d = detector(&ev, "sudden-drop");
    assert!(d.detection_delay_s.max.unwrap() <= 0.003, "{d:#?}");
    assert!(d.false_stop_rate <= 0.005, "{d:#?}");
    assert!(d.miss_rate <= 0.005, "{d:#?}");
}

/// The skin-puncture trap (pitch 10 deg, 5 mm/s, where the skin's rupture drops the force):
/// the default detector never stops on it, on the in vivo set-up nor on the Ansys block.
#[test]
fn target_skin_puncture_trap() {
    for rate in [20.0, 1000.0] {
        let o = InsertionOverrides {
            pitch_deg: Some(10.0),
            speed_mm_s: Some(5.0),
            rate_hz: Some(rate),
            ..InsertionOverrides::default()
        };
        let ev = run("rabbit-ear", o, 500, 1);
        let d = detector(&ev, "sudden-drop");
        assert!(d.false_stop_rate <= 0.005, "{rate} Hz: {d:#?}");
        assert!(d.miss_rate <= 0.005, "{rate} Hz: {d:#?}");
        for profile_name in ["rabbit-ear", "paper-ansys"] {
            let profile = Profile::load(profile_name).unwrap();
            let setup = profile.setup(&o).unwrap();
            let config = EvaluationConfig {
                trials: 100,
                ..EvaluationConfig::default()
            };
            let ev = evaluate(&profile, &o, &config).unwrap();
            for t in &ev.records {
                let Some(event) = t.detectors[0].event else {
                    continue;
                };
                let truth = trial_insertion(&profile, &setup, &config, t.index)
                    .insertion
                    .truth;
                // The next rupture after the skin's: the fat's (Ansys) or the wall's (ear).
                let after_skin = truth.ruptures.get(1).map_or(f64::INFINITY, |r| r.t_s);
                assert!(
                    event.t_s >= after_skin,
                    "{profile_name} {rate} Hz trial {}: fired on the skin at {} s",
                    t.index,
                    event.t_s
                );
            }
        }
    }
}

/// With the planned depth off by 1 mm either way, the depth-gated default detector keeps its
/// targets (the gate opens 2 mm before the planned wall).
#[test]
fn default_detector_degrades_gracefully_with_the_depth_off_by_1_mm() {
    for bias in [-1e-3, 1e-3] {
        let profile = Profile::load("rabbit-ear").unwrap();
        let config = EvaluationConfig {
            trials: 500,
            depth_bias: bias,
            ..EvaluationConfig::default()
        };
        let ev = evaluate(&profile, &at_rate(20.0), &config).unwrap();
        let d = detector(&ev, "sudden-drop");
        assert!(d.false_stop_rate <= 0.005, "bias {bias}: {d:#?}");
        assert!(d.miss_rate <= 0.005, "bias {bias}: {d:#?}");
    }
    let profile = Profile::load("rabbit-ear").unwrap();
    let bad = EvaluationConfig {
        depth_bias: 0.5,
        ..EvaluationConfig::default()
    };
    assert!(matches!(
        evaluate(&profile, &at_rate(20.0), &bad),
        Err(EvaluationError::DepthBias(_))
    ));
}

/// The pork phantom is fitted on the 20 Hz sampled force, as the paper measured it, so its entry
/// shows at 20 Hz: at the profile's own pitch and speed the default detector finds it (it missed
/// 91% when the fit used the exact events) and never stops early.
#[test]
fn pork_phantom_entry_shows_at_20_hz() {
    let ev = run("pork-phantom", InsertionOverrides::default(), TRIALS, 1);
    let d = detector(&ev, "sudden-drop");
    assert!(d.miss_rate <= 0.05, "{d:#?}");
    assert_eq!(d.false_stop_rate, 0.0, "{d:#?}");
    let p = detector(&ev, "paper");
    assert!(p.miss_rate <= 0.15, "{p:#?}");
}
