//! The paper's in vivo campaign reproduced on the simulated rig (sections 3.3, 4.2), the
//! calibration of rabbit-ear to it, and the controller beyond the paper on the same cohort.

use vena_control::{Outcome, StopReason};
use vena_lab::cohort::{CohortConfig, run_cohort};
use vena_lab::in_vivo::{PAPER, fit_params, fit_with_progress, paper_protocol};
use vena_rig::ClosedLoopConfig;
use vena_sim::{InsertionOverrides, Profile};

fn rabbit() -> Profile {
    Profile::load("rabbit-ear").unwrap()
}

#[test]
fn the_paper_protocol_reproduces_the_in_vivo_campaign() {
    let (o, config) = paper_protocol(1000, 1);
    let (r, records) = run_cohort(&rabbit(), &o, &config, &|| {}).unwrap();
    assert!((0.85..=0.91).contains(&r.success_rate), "{r:#?}");
    // Rolling (a miss) is the main failure.
    let miss = r.outcomes["miss"];
    for (name, n) in &r.outcomes {
        if *name != "success" && *name != "miss" {
            assert!(*n < miss, "{name} {n} vs miss {miss}");
        }
    }
    let mean = r.peak_force_n.mean.unwrap();
    let sd = r.peak_force_n.sd.unwrap();
    assert!((mean / PAPER.peak_mean_n - 1.0).abs() <= 0.10, "{mean}");
    assert!((sd / PAPER.peak_sd_n - 1.0).abs() <= 0.30, "{sd}");
    assert!(
        (r.drop_pct.mean.unwrap() - PAPER.drop_pct).abs() <= 6.0,
        "{:?}",
        r.drop_pct
    );
    let after_peak = r.detection_after_peak_s.mean.unwrap();
    assert!(
        (after_peak - PAPER.detection_after_peak_s).abs() <= 0.03,
        "{after_peak}"
    );
    assert!((r.response_s.mean.unwrap() - 0.162).abs() < 0.002);
    // The misses are veins that rolled away, were not on the path, or were not reached.
    for s in records.iter().filter(|s| s.first() == Some(Outcome::Miss)) {
        let t = &s.attempts[0].truth;
        assert!(
            t.rolled_away.is_some() || !t.path_hits_lumen || t.vessel_rupture().is_none(),
            "{t:?}"
        );
    }
    // And as in the paper, 25 trials.
    let (o, config) = paper_protocol(25, 1);
    let (r, _) = run_cohort(&rabbit(), &o, &config, &|| {}).unwrap();
    assert_eq!(r.trials, 25);
    assert!(r.success_rate >= 0.76, "{r:#?}");
}

#[test]
fn the_calibrated_values_are_the_fits() {
    let shipped = rabbit();
    // The same fit, with its progress counted: one call per cohort.
    let cohorts = std::cell::Cell::new(0usize);
    let result = fit_with_progress(&shipped, &|| cohorts.set(cohorts.get() + 1)).unwrap();
    assert_eq!(cohorts.get(), result.evaluations);
    assert_eq!(result.values.len(), fit_params().len());
    let text = vena_sim::profile::BUILTIN
        .iter()
        .find(|(n, _)| *n == "rabbit-ear")
        .unwrap()
        .1;
    let toml: toml::Table = text.parse().unwrap();
    for (key, value) in &result.values {
        let mut item = toml::Value::Table(toml.clone());
        for part in key.split('.') {
            item = item.get(part).cloned().unwrap_or_else(|| panic!("{key}"));
        }
        let shipped_value = item.as_float().unwrap();
        assert!(
            (shipped_value - value).abs() <= 0.01 * value.abs().max(1e-3),
            "{key} is {shipped_value} in the profile but the fit gives {value}: run `vena calibrate rabbit-ear --write profiles/rabbit-ear.toml`"
        );
    }
}

fn fast_controller(retries: usize) -> (InsertionOverrides, CohortConfig) {
    let o = InsertionOverrides {
        rate_hz: Some(1000.0),
        ..InsertionOverrides::default()
    };
    let config = CohortConfig {
        trials: 1000,
        seed: 1,
        retries,
        trial: ClosedLoopConfig::default(),
    };
    (o, config)
}

#[test]
fn beyond_the_paper_the_fast_detector_stops_where_it_means_to() {
    let (o, config) = fast_controller(0);
    let (r, records) = run_cohort(&rabbit(), &o, &config, &|| {}).unwrap();
    assert!(r.overshoot_mm.p95.unwrap() <= 0.3, "{:?}", r.overshoot_mm);
    assert_eq!(r.outcomes["back_wall"], 0, "{r:#?}");
    // A vein that rolled away: the controller stops at the end of the expected window instead of
    // pushing on.
    let rolled: Vec<_> = records
        .iter()
        .map(|s| &s.attempts[0])
        .filter(|a| a.truth.rolled_away.is_some())
        .collect();
    assert!(!rolled.is_empty());
    for a in rolled {
        assert!(a.log.rest.is_some(), "stopped");
        assert!(
            matches!(
                a.stop_reason,
                Some(
                    StopReason::NoEntryInWindow { .. }
                        | StopReason::DepthLimit { .. }
                        | StopReason::VesselEntered
                )
            ),
            "{:?}",
            a.stop_reason
        );
        assert!(!a.truth.back_wall_punctured());
        assert_ne!(a.outcome, Outcome::Success);
    }
}

#[test]
fn beyond_the_paper_one_retry_brings_success_to_97_percent() {
    let (o, config) = fast_controller(1);
    let (r, _) = run_cohort(&rabbit(), &o, &config, &|| {}).unwrap();
    assert!(r.success_rate >= 0.97, "{r:#?}");
    assert!(r.first_attempt_success_rate < r.success_rate);
}
