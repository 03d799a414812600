//! The predictor's and the predictive detector's cycles allocate nothing. Its own test binary:
//! `allocation_counter` replaces the global allocator (it counts on the measuring thread).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use allocation_counter::measure;
use vena_detect::{EntryDetector, ForceSample, SuddenDropConfig};
use vena_predict::{Plan, PredictiveDetector, Predictor, PredictorConfig, Sample};
use vena_sim::{InsertionOverrides, Profile, SensorModel, simulate};

#[test]
fn cycles_allocate_nothing() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let setup = profile.setup(&InsertionOverrides::default()).unwrap();
    let mut config = setup.open_loop(&setup.scenario, 1e-3, 1);
    config.sensor = SensorModel {
        rate_hz: 1000.0,
        ..setup.sensor
    };
    let trace = simulate(&setup.scenario, &config).trace;
    let plan = Plan::from_scenario(&setup.scenario, setup.speed).unwrap();
    let mut predictor = Predictor::new(plan, PredictorConfig::default());
    let mut detector = PredictiveDetector::new(
        plan,
        PredictorConfig::default(),
        SuddenDropConfig::default(),
    )
    .unwrap();
    let mut events = 0;
    let info = measure(|| {
        for t in &trace {
            let s = Sample {
                t_s: t.t,
                depth_m: t.depth,
                force_n: t.wrench.force[2],
                lateral_n: Some(t.wrench.force[0].hypot(t.wrench.force[1])),
            };
            std::hint::black_box(predictor.update(&s));
            let f = ForceSample::with_depth(t.t, t.wrench.force[2], t.depth);
            events += usize::from(detector.update(&f).is_some());
        }
        detector.reset();
        predictor.reset();
    });
    assert_eq!(events, 1, "the wall's rupture, once");
    assert!(trace.len() > 800);
    assert_eq!(
        info.count_total,
        0,
        "{} allocations in {} cycles",
        info.count_total,
        trace.len()
    );
}
