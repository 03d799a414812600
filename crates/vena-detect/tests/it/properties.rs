//! Properties over arbitrary sample streams.

use proptest::prelude::*;
use vena_detect::{DetectorConfig, DetectorKind, ForceSample, run_detector};

fn all_detectors(planned_depth_m: Option<f64>) -> Vec<Box<dyn vena_detect::EntryDetector>> {
    DetectorKind::ALL
        .iter()
        .map(|k| {
            k.build(&DetectorConfig { planned_depth_m })
                .expect("valid config")
        })
        .collect()
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1.0e3..1.0e3f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(0.0),
    ]
}

proptest! {
    /// The one definition of the drop lies in 0..100 whatever the forces (a negative force
    /// after the peak, a bias, noise above the peak, non-finite values).
    #[test]
    fn the_drop_lies_in_0_to_100(peak in any_f64(), force in any_f64()) {
        let d = vena_detect::drop_pct(peak, force);
        prop_assert!((0.0..=100.0).contains(&d), "{peak} {force}: {d}");
    }

    #[test]
    fn arbitrary_streams_never_panic(
        stream in prop::collection::vec((any_f64(), any_f64(), prop::option::of(any_f64())), 0..300),
        planned in prop::option::of(-1.0..1.0f64),
    ) {
        let samples: Vec<ForceSample> = stream
            .iter()
            .map(|&(t_s, force_n, depth_m)| ForceSample { t_s, force_n, depth_m })
            .collect();
        for mut det in all_detectors(planned) {
            let events = run_detector(&mut det, &samples);
            prop_assert!(events.len() <= 1);
            for ev in events {
                prop_assert!(ev.t_s.is_finite() && ev.force_n.is_finite());
                prop_assert!(ev.drop_pct > 20.0 && ev.drop_pct <= 100.0);
                prop_assert!(ev.peak_t_s <= ev.t_s);
            }
        }
    }

    #[test]
    fn a_non_decreasing_force_never_fires(
        steps in prop::collection::vec((1e-5..0.2f64, 0.0..0.5f64), 1..400),
        start in -0.1..1.0f64,
    ) {
        let mut t = 0.0;
        let mut f = start;
        let samples: Vec<ForceSample> = steps
            .iter()
            .map(|&(dt, df)| {
                t += dt;
                f += df;
                ForceSample::with_depth(t, f, t * 0.01)
            })
            .collect();
        for mut det in all_detectors(None).into_iter().chain(all_detectors(Some(0.0))) {
            prop_assert_eq!(run_detector(&mut det, &samples), []);
        }
    }
}

fn baselines() -> Vec<Box<dyn vena_detect::EntryDetector>> {
    vena_detect::Baseline::ALL
        .iter()
        .map(|b| b.build().expect("valid defaults"))
        .collect()
}

proptest! {
    #[test]
    fn baselines_never_panic_and_latch(
        stream in prop::collection::vec((any_f64(), any_f64(), prop::option::of(any_f64())), 0..300),
    ) {
        let samples: Vec<ForceSample> = stream
            .iter()
            .map(|&(t_s, force_n, depth_m)| ForceSample { t_s, force_n, depth_m })
            .collect();
        for mut det in baselines() {
            let events = run_detector(&mut det, &samples);
            prop_assert!(events.len() <= 1);
            for ev in events {
                prop_assert!(ev.t_s.is_finite() && ev.force_n.is_finite());
                prop_assert!(ev.peak_t_s <= ev.t_s);
                // Every baseline fires on a fall: below the peak since contact.
                prop_assert!(ev.force_n < ev.peak_force_n);
            }
        }
    }

    #[test]
    fn a_non_decreasing_force_never_fires_a_baseline(
        steps in prop::collection::vec((1e-5..0.2f64, 0.0..0.5f64), 1..400),
        start in -0.1..1.0f64,
    ) {
        let mut t = 0.0;
        let mut f = start;
        let samples: Vec<ForceSample> = steps
            .iter()
            .map(|&(dt, df)| {
                t += dt;
                f += df;
                ForceSample::new(t, f)
            })
            .collect();
        for mut det in baselines() {
            prop_assert_eq!(run_detector(&mut det, &samples), []);
        }
    }
}

proptest! {
    #[test]
    fn the_blood_decision_is_a_threshold_on_the_reading(a in any_f64(), b in any_f64()) {
        let c = vena_detect::confirmation::BloodConfirmation::new(
            909.0,
            vena_detect::confirmation::DEFAULT_THRESHOLD_S_M,
        )
        .expect("valid");
        // Never panics; a lower positive reading is blood whenever a higher one is.
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        if lo > 0.0 && c.is_blood(hi) {
            prop_assert!(c.is_blood(lo));
        }
    }
}
