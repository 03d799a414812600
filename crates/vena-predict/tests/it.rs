//! The predictor on simulated insertions: the nominal subject, a deeper and stiffer vein than
//! planned, and an off-centre vessel that rolls away on a soft tether (or enters, held).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

use vena_detect::{EntryDetector, ForceSample, SuddenDropConfig};
use vena_predict::{Plan, Prediction, PredictiveDetector, Predictor, PredictorConfig, Sample};
use vena_sim::{
    FeedProfile, Insertion, InsertionConfig, InsertionOverrides, Profile, Scenario, SensorModel,
    Setup, simulate,
};

fn setup(profile: &str) -> Setup {
    Profile::load(profile)
        .unwrap()
        .setup(&InsertionOverrides::default())
        .unwrap()
}

fn insert(s: &Setup, subject: &Scenario, sensor: SensorModel, seed: u64) -> Insertion {
    let config = InsertionConfig {
        feed: FeedProfile::constant(
            -s.approach,
            subject.vessel_centre_distance() + 2e-3,
            s.speed,
        ),
        sensor,
        seed,
    };
    simulate(subject, &config)
}

/// The predictions, one per sample, and the samples.
fn predict(plan: Plan, ins: &Insertion) -> Vec<(Sample, Prediction)> {
    let mut p = Predictor::new(plan, PredictorConfig::default());
    ins.trace
        .iter()
        .map(|t| {
            let lat = t.wrench.force[0].hypot(t.wrench.force[1]);
            let s = Sample {
                t_s: t.t,
                depth_m: t.depth,
                force_n: t.wrench.force[2],
                lateral_n: Some(lat),
            };
            (s, p.update(&s))
        })
        .collect()
}

/// The prediction on the last sample before the wall's rupture.
fn before_rupture(ps: &[(Sample, Prediction)], ins: &Insertion) -> Prediction {
    let r = ins.truth.vessel_rupture().expect("the wall ruptures");
    ps.iter().rev().find(|(s, _)| s.t_s < r.t_s).unwrap().1
}

#[test]
fn predicts_the_nominal_wall_at_1khz() {
    let s = setup("rabbit-ear");
    let plan = Plan::from_scenario(&s.scenario, s.speed).unwrap();
    for sensor in [
        SensorModel::ideal(1000.0),
        SensorModel {
            rate_hz: 1000.0,
            ..s.sensor
        },
    ] {
        let ins = insert(&s, &s.scenario, sensor, 7);
        let ps = predict(plan, &ins);
        let r = ins.truth.vessel_rupture().unwrap();
        let p = before_rupture(&ps, &ins);
        let depth = r.depth_mm * 1e-3;
        assert!(p.in_window(depth), "{p:?} vs rupture at {depth}");
        assert!(
            (p.rupture_depth_m - depth).abs() < 0.05e-3,
            "{p:?} vs {depth}"
        );
        let f = p.rupture_force_n.unwrap();
        assert!(
            (f - r.force_n).abs() < 0.1 * r.force_n,
            "{f} vs {}",
            r.force_n
        );
        let ratio = p.ramp_ratio.unwrap();
        assert!((0.8..1.25).contains(&ratio), "{ratio}");
        assert!(
            ps.iter().all(|(_, p)| !p.pushed_aside),
            "pushed aside on a nominal wall"
        );
    }
}

#[test]
fn follows_a_deeper_stiffer_wall_than_planned() {
    let s = setup("rabbit-ear");
    let plan = Plan::from_scenario(&s.scenario, s.speed).unwrap();
    let mut subject = s.scenario.clone();
    subject.vessel.centre_depth += 0.3e-3;
    subject.vessel.wall.rupture.modulus_factor *= 1.5;
    let ins = insert(&s, &subject, SensorModel::ideal(1000.0), 1);
    let ps = predict(plan, &ins);
    let p = before_rupture(&ps, &ins);
    let depth = ins.truth.vessel_rupture().unwrap().depth_mm * 1e-3;
    // The plan alone is off by the 0.3 mm; the fit follows the subject.
    assert!((plan.wall_depth_m - (depth - 0.3e-3)).abs() < 0.3e-3);
    assert!(
        (p.rupture_depth_m - depth).abs() < 0.05e-3,
        "{p:?} vs {depth}"
    );
    let ratio = p.ramp_ratio.unwrap();
    assert!((1.2..1.9).contains(&ratio), "{ratio}");
}

#[test]
fn flags_a_vessel_pushed_aside_as_it_rolls_away() {
    let s = setup("rabbit-ear");
    let plan = Plan::from_scenario(&s.scenario, s.speed).unwrap();
    let mut subject = s.scenario.clone();
    let r = subject.vessel.outer_radius;
    subject.vessel.tether_stiffness = 50.0;
    subject.pose.entry[1] += 0.7 * r;
    let ins = insert(&s, &subject, SensorModel::ideal(1000.0), 1);
    let rolled = ins.truth.rolled_away.expect("rolls away");
    let ps = predict(plan, &ins);
    let first = ps
        .iter()
        .find(|(_, p)| p.pushed_aside || p.window_passed)
        .map(|(s, _)| s.t_s);
    // At 1 kHz the soft ramp shows within a few ms of the slide (3 ms on this subject).
    assert!(
        first.is_some_and(|t| t <= rolled.t + 0.01),
        "{first:?} vs roll at {}",
        rolled.t
    );
    // Held firmly, the same off-centre needle enters, and no push is seen before it does.
    subject.vessel.tether_stiffness = f64::INFINITY;
    let ins = insert(&s, &subject, SensorModel::ideal(1000.0), 1);
    let ps = predict(plan, &ins);
    let t_r = ins.truth.vessel_rupture().unwrap().t_s;
    assert!(ps.iter().all(|(s, p)| s.t_s >= t_r || !p.pushed_aside));
}

#[test]
fn the_predictive_detector_stops_at_the_rupture_and_not_at_the_skin() {
    let s = setup("rabbit-ear");
    let plan = Plan::from_scenario(&s.scenario, s.speed).unwrap();
    for rate in [20.0, 1000.0] {
        let ins = insert(
            &s,
            &s.scenario,
            SensorModel {
                rate_hz: rate,
                ..s.sensor
            },
            3,
        );
        let mut d = PredictiveDetector::new(
            plan,
            PredictorConfig::default(),
            SuddenDropConfig::default(),
        )
        .unwrap();
        let samples: Vec<ForceSample> = ins
            .trace
            .iter()
            .map(|t| ForceSample::with_depth(t.t, t.wrench.force[2], t.depth))
            .collect();
        let events = vena_detect::run_detector(&mut d, &samples);
        let r = ins.truth.vessel_rupture().unwrap();
        assert_eq!(events.len(), 1, "{rate} Hz: {events:?}");
        let delay = events[0].t_s - r.t_s;
        assert!(
            (0.0..=1.5 / rate).contains(&delay),
            "{rate} Hz: {delay} s after the rupture"
        );
        d.reset();
        assert_eq!(d.name(), "predictive");
    }
}

#[test]
fn a_path_that_misses_is_an_error() {
    let s = setup("rabbit-ear");
    let mut sc = s.scenario.clone();
    sc.pose.entry[1] += 10.0 * sc.vessel.outer_radius;
    let e = Plan::from_scenario(&sc, s.speed).unwrap_err();
    assert!(e.to_string().contains("misses the vessel"), "{e}");
    assert!(Plan::from_scenario(&s.scenario, 0.5).is_err());
}
