//! `vena fit`'s library: parameters identified from force traces.

use vena_detect::ForceSample;
use vena_fit::calibrate::{get_param, set_param};
use vena_lab::trace_fit::{FitOptions, Trace, TraceFitError, Unusable, fit_traces};
use vena_sim::{InsertionOverrides, Profile, simulate};

/// The open-loop trace of `profile` at `speed_mm_s`, sampled at 500 Hz with the profile's
/// sensor noise, quantisation and drift (seeded), as force against vertical depth.
fn simulated(profile: &Profile, speed_mm_s: f64, seed: u64) -> Trace {
    let overrides = InsertionOverrides {
        speed_mm_s: Some(speed_mm_s),
        rate_hz: Some(500.0),
        ..InsertionOverrides::default()
    };
    let setup = profile.setup(&overrides).unwrap();
    let config = setup.open_loop(&setup.scenario, 0.5e-3, seed);
    let run = simulate(&setup.scenario, &config);
    Trace {
        name: format!("{speed_mm_s} mm/s"),
        samples: run
            .trace
            .iter()
            .map(|s| ForceSample {
                t_s: s.t,
                force_n: s.wrench.force[2],
                depth_m: Some(s.depth),
            })
            .collect(),
    }
}

/// paper-ansys with the wall 25% stronger, 20% softer and the friction 15% lower.
fn truth() -> (Profile, Vec<(&'static str, f64)>) {
    let mut p = Profile::load("paper-ansys").unwrap();
    let mut values = Vec::new();
    for (key, factor) in [
        ("vessel.wall.rupture_force_n", 1.25),
        ("vessel.wall.modulus_factor", 0.8),
        ("friction.kinetic_coefficient", 0.85),
    ] {
        let v = get_param(&p, key).unwrap() * factor;
        set_param(&mut p, key, v).unwrap();
        values.push((key, v));
    }
    (p, values)
}

#[test]
fn parameters_of_simulated_noisy_traces_are_recovered_within_their_uncertainty() {
    let (truth, values) = truth();
    let traces = vec![simulated(&truth, 5.0, 1), simulated(&truth, 20.0, 2)];
    let base = Profile::load("paper-ansys").unwrap();
    let fit = fit_traces(&base, &traces, &FitOptions::default()).unwrap();
    for (e, (key, want)) in fit.estimates.iter().zip(&values) {
        assert_eq!(e.key, *key);
        let sd =
            e.sd.unwrap_or_else(|| panic!("{key}: no uncertainty: {:?}", fit.estimates));
        assert!(sd > 0.0 && sd < 0.1 * want, "{key}: sd {sd}");
        assert!(
            (e.value - want).abs() <= 3.0 * sd,
            "{key}: {} +- {sd}, truth {want}",
            e.value
        );
        assert!(
            (e.start - want).abs() > 3.0 * sd,
            "{key}: the start was the truth"
        );
    }
    // The residual is the sensor's noise and quantisation (1/80 N), a few % of the peak.
    for t in &fit.traces {
        assert!(t.samples > 100 && t.relative < 0.05, "{t:?}");
    }
    assert!(fit.rmse_n < 0.02, "{}", fit.rmse_n);
    assert!(fit.confounded.is_empty(), "{:?}", fit.confounded);
    // Deterministic.
    let again = fit_traces(&base, &traces, &FitOptions::default()).unwrap();
    assert_eq!(again.estimates, fit.estimates);
}

#[test]
fn friction_s_two_speed_parameters_cannot_be_told_apart_at_one_speed() {
    let (truth, _) = truth();
    let base = Profile::load("paper-ansys").unwrap();
    let options = FitOptions {
        free: vec![
            "friction.kinetic_coefficient".into(),
            "friction.stribeck_speed_mm_s".into(),
        ],
        ..FitOptions::default()
    };
    // At one speed only the Stribeck curve's value there, k1(V), enters the force: mu_k and V_s
    // are one number.
    let fit = fit_traces(&base, &[simulated(&truth, 10.0, 3)], &options).unwrap();
    assert_eq!(fit.confounded.len(), 1, "{:?}", fit.confounded);
    let c = &fit.confounded[0];
    assert_eq!(
        (c.a.as_str(), c.b.as_str()),
        (
            "friction.kinetic_coefficient",
            "friction.stribeck_speed_mm_s"
        )
    );
    assert!(
        fit.estimates.iter().all(|e| e.sd.is_none()),
        "{:?}",
        fit.estimates
    );
    // At two speeds the curve's shape shows.
    let two = [simulated(&truth, 5.0, 3), simulated(&truth, 20.0, 4)];
    let fit = fit_traces(&base, &two, &options).unwrap();
    assert!(fit.confounded.is_empty(), "{:?}", fit.confounded);
    assert!(
        fit.estimates.iter().all(|e| e.sd.is_some()),
        "{:?}",
        fit.estimates
    );
}

#[test]
fn an_unusable_trace_is_refused_with_the_reason() {
    let base = Profile::load("paper-ansys").unwrap();
    let (truth, _) = truth();
    let good = simulated(&truth, 10.0, 4);
    let fit = |samples: Vec<ForceSample>, speed: Option<f64>| {
        let trace = Trace {
            name: "lab.csv".into(),
            samples,
        };
        let options = FitOptions {
            speed_mm_s: speed,
            ..FitOptions::default()
        };
        match fit_traces(&base, &[trace], &options) {
            Err(TraceFitError::Unusable { trace, reason }) => {
                assert_eq!(trace, "lab.csv");
                reason
            }
            other => panic!("{other:?}"),
        }
    };
    let short = good.samples[..10].to_vec();
    assert!(matches!(
        fit(short, None),
        Unusable::TooShort { samples: 10 }
    ));
    let flat: Vec<ForceSample> = good
        .samples
        .iter()
        .map(|s| ForceSample {
            force_n: 0.001,
            ..*s
        })
        .collect();
    assert!(matches!(fit(flat, None), Unusable::NoContact { .. }));
    // Up to the peak only: a rise without a drop.
    let peak = good
        .samples
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.force_n.total_cmp(&b.1.force_n))
        .unwrap()
        .0;
    let rising = good.samples[..peak].to_vec();
    assert!(matches!(fit(rising, None), Unusable::NoRupture { .. }));
    let no_depth: Vec<ForceSample> = good
        .samples
        .iter()
        .map(|s| ForceSample {
            depth_m: None,
            ..*s
        })
        .collect();
    assert_eq!(fit(no_depth.clone(), None), Unusable::NoFeed);
    // With the speed, the same trace is force against time, and fits.
    let trace = Trace {
        name: "by time".into(),
        samples: no_depth,
    };
    let options = FitOptions {
        speed_mm_s: Some(10.0),
        ..FitOptions::default()
    };
    let by_time = fit_traces(&base, &[trace], &options).unwrap();
    assert!(by_time.traces[0].relative < 0.05, "{:?}", by_time.traces);
    let e = fit_traces(&base, &[], &FitOptions::default()).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
}

/// Long traces (5 kHz: 7 500 samples at 5 mm/s, some 2 000 at 20 mm/s) are decimated to at
/// most MAX_FIT_SAMPLES each: the fit costs what short ones do, and still recovers the values
/// (as the 500 Hz traces of the test above do).
#[test]
fn long_traces_are_decimated_and_still_recover_the_values() {
    use vena_lab::trace_fit::MAX_FIT_SAMPLES;
    let (truth, values) = truth();
    let long = |speed_mm_s: f64, seed: u64| {
        let overrides = InsertionOverrides {
            speed_mm_s: Some(speed_mm_s),
            rate_hz: Some(5000.0),
            ..InsertionOverrides::default()
        };
        let setup = truth.setup(&overrides).unwrap();
        let config = setup.open_loop(&setup.scenario, 0.5e-3, seed);
        let run = simulate(&setup.scenario, &config);
        Trace {
            name: format!("{speed_mm_s} mm/s at 5 kHz"),
            samples: run
                .trace
                .iter()
                .map(|s| ForceSample {
                    t_s: s.t,
                    force_n: s.wrench.force[2],
                    depth_m: Some(s.depth),
                })
                .collect(),
        }
    };
    let mut traces = vec![long(5.0, 1), long(20.0, 2)];
    // A slow one with its depth rounded to 1 um: it repeats between samples (as a fast
    // trace.csv, written to 0.1 um, does),
    // which ended the advancing part after 2 samples ("too short").
    let mut slow = long(1.0, 3);
    for x in &mut slow.samples {
        x.depth_m = x.depth_m.map(|d| (d * 1e6).round() / 1e6);
    }
    assert!(
        slow.samples
            .windows(2)
            .any(|w| w[0].depth_m == w[1].depth_m && w[0].depth_m > Some(0.0))
    );
    traces.push(slow);
    assert!(
        traces[0].samples.len() > 5_000,
        "{}",
        traces[0].samples.len()
    );
    let base = Profile::load("paper-ansys").unwrap();
    let steps = std::sync::atomic::AtomicU64::new(0);
    let fit = vena_lab::trace_fit::fit_traces_with_progress(
        &base,
        &traces,
        &FitOptions::default(),
        &|| {
            steps.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        },
    )
    .unwrap();
    let t = &fit.traces[0];
    assert!(t.stride > 1 && t.samples <= MAX_FIT_SAMPLES, "{t:?}");
    let steps = steps.into_inner();
    assert!(steps > 3 && steps <= vena_lab::trace_fit::STAGES, "{steps}");
    for (e, (key, want)) in fit.estimates.iter().zip(&values) {
        assert!(
            (e.value - want).abs() < 0.1 * want,
            "{key}: {} vs {want} ({:?})",
            e.value,
            fit.estimates
        );
    }
}
