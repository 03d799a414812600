//! The plant: forces are non-negative and continuous within a stage, insertions are
//! deterministic, the vessel rolls away under an off-centre load, the back wall can be punctured.

use proptest::prelude::*;
use vena_model::path::Surface;
use vena_sim::{
    FeedProfile, InsertionConfig, InsertionOverrides, Plant, Profile, SensorModel, SimOutcome,
    Stage, simulate,
};

fn setup(profile: &str, o: InsertionOverrides) -> vena_sim::Setup {
    Profile::load(profile).unwrap().setup(&o).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn force_is_nonnegative_and_continuous_within_a_stage(
        pitch in 8.0f64..60.0, roll in 0.0f64..180.0, speed in 1.0f64..30.0,
        offset_mm in -1.0f64..1.0, profile in prop::sample::select(vec!["paper-ansys", "pork-phantom", "rabbit-ear"]),
    ) {
        let mut s = setup(profile, InsertionOverrides {
            pitch_deg: Some(pitch), roll_deg: Some(roll), speed_mm_s: Some(speed), ..Default::default()
        });
        s.scenario.pose.entry[1] += offset_mm * 1e-3;
        let v = s.speed;
        let mut plant = Plant::new(&s.scenario);
        let end = s.scenario.vessel_centre_distance().min(s.scenario.needle.length - 1e-3);
        let n = 4000;
        let mut last: Option<(Stage, Option<vena_model::Medium>, f64, usize)> = None;
        for k in 0..=n {
            let d = end * k as f64 / n as f64;
            let out = plant.advance(d / v, d, v);
            prop_assert!(out.axial >= 0.0 && out.axial.is_finite(), "force {} at {d}", out.axial);
            let ruptures = plant.events.len();
            if let Some((stage, medium, f, events)) = last {
                // Within one stage, in one medium, with no event in between, a step of
                // end/n (at most 4.5 um) changes the force by little: 10 mN plus 2%.
                if stage == out.stage && medium == out.medium && events == ruptures {
                    prop_assert!((out.axial - f).abs() < 0.01 + 0.02 * f, "jump {} -> {} at {d} in {stage:?}", f, out.axial);
                }
            }
            last = Some((out.stage, out.medium, out.axial, ruptures));
        }
    }
}

#[test]
fn same_seed_same_trace_other_seed_other_noise() {
    let s = setup("paper-ansys", InsertionOverrides::default());
    let config = |seed| InsertionConfig {
        feed: FeedProfile::constant(-s.approach, s.scenario.vessel_centre_distance(), s.speed),
        sensor: SensorModel {
            rate_hz: 1000.0,
            ..s.sensor
        },
        seed,
    };
    let a = simulate(&s.scenario, &config(7));
    let b = simulate(&s.scenario, &config(7));
    let c = simulate(&s.scenario, &config(8));
    assert_eq!(a, b);
    assert_ne!(a.trace, c.trace);
    assert_eq!(
        a.truth, c.truth,
        "the truth does not depend on sensor noise"
    );
    assert_eq!(
        a.trace.len(),
        (a.trace.last().unwrap().t * 1000.0).round() as usize + 1
    );
}

#[test]
fn ends_in_the_lumen_and_the_back_wall_is_punctured_when_pushed_on() {
    let s = setup("paper-ansys", InsertionOverrides::default());
    let sc = &s.scenario;
    let run = |end: f64| {
        let config = InsertionConfig {
            feed: FeedProfile::constant(-s.approach, end, s.speed),
            sensor: SensorModel::ideal(1000.0),
            seed: 1,
        };
        simulate(sc, &config)
    };
    let centre = run(sc.vessel_centre_distance());
    assert_eq!(SimOutcome::of(&centre.truth), SimOutcome::Lumen);
    assert!(centre.trace.last().unwrap().stage == Stage::Lumen);
    let through = run(sc.needle.length - 0.5e-3);
    assert_eq!(SimOutcome::of(&through.truth), SimOutcome::BackWall);
    let names: Vec<&str> = through
        .truth
        .ruptures
        .iter()
        .map(|r| r.surface_name.as_str())
        .collect();
    assert_eq!(&names[..4], &["skin", "fat", "vessel", "back_wall"]);
    let surfaces: Vec<Surface> = through.truth.ruptures.iter().map(|r| r.surface).collect();
    assert_eq!(
        &surfaces[..4],
        &[
            Surface::Skin,
            Surface::LayerTop(1),
            Surface::VesselOuter,
            Surface::BackWall
        ]
    );
}

#[test]
fn an_off_centre_vessel_on_a_soft_tether_rolls_away() {
    let mut s = setup("rabbit-ear", InsertionOverrides::default());
    let r = s.scenario.vessel.outer_radius;
    s.scenario.vessel.tether_stiffness = 50.0; // 0.05 N/mm: barely held
    s.scenario.pose.entry[1] += 0.7 * r;
    let config = InsertionConfig {
        feed: FeedProfile::constant(
            -s.approach,
            s.scenario.vessel_centre_distance() + 2e-3,
            s.speed,
        ),
        sensor: SensorModel::ideal(1000.0),
        seed: 1,
    };
    let ins = simulate(&s.scenario, &config);
    assert_eq!(
        SimOutcome::of(&ins.truth),
        SimOutcome::RolledAway,
        "{:?}",
        ins.truth
    );
    assert!(ins.truth.vessel_shift.abs() > 0.3 * r);
    // Held firmly, the same off-centre needle enters.
    s.scenario.vessel.tether_stiffness = f64::INFINITY;
    let ins = simulate(&s.scenario, &config);
    assert!(ins.truth.vessel_rupture().is_some(), "{:?}", ins.truth);
}
