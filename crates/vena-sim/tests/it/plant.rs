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

/// A redirection: withdrawn above an off-axis vessel that slid away, pivoted about the skin
/// puncture toward it, the needle cuts on from where it was and enters it. Refused with the tip
/// in the lumen or out of the skin.
#[test]
fn a_redirection_pivots_about_the_puncture_and_enters_the_vessel_it_missed() {
    let mut s = setup("rabbit-ear", InsertionOverrides::default());
    let r = s.scenario.vessel.outer_radius;
    s.scenario.vessel.tether_stiffness = 50.0;
    s.scenario.pose.entry[1] += 0.7 * r;
    let v = s.speed;
    let centre = s.scenario.vessel_centre_distance();
    let mut plant = Plant::new(&s.scenario);
    let mut t = 0.0;
    let mut walk = |plant: &mut Plant<&vena_sim::Scenario>, from: f64, to: f64| {
        let n = 2000;
        let mut out = None;
        for k in 1..=n {
            let d = from + (to - from) * k as f64 / n as f64;
            t += (to - from).abs() / v / n as f64;
            out = Some(plant.advance(t, d, v * (to - from).signum()));
        }
        out.unwrap()
    };
    let deep = centre + 0.5e-3;
    walk(&mut plant, 0.0, deep);
    assert!(
        plant.rolled_away(),
        "the vessel slid away from the off-axis needle"
    );
    assert!(!plant.redirect(0.0, 0.01), "out of the skin");
    // Back to 1 mm (along the needle) above the vessel's top, under the skin.
    let above = centre - r / s.scenario.pose.pitch.sin() - 1e-3;
    let back = walk(&mut plant, deep, above);
    assert!(back.axial < 0.0, "withdrawing: friction against the motion");
    let lever = centre * s.scenario.pose.pitch.cos();
    let yaw = -0.7 * r / lever;
    assert!(plant.redirect(above, yaw));
    assert!((plant.pose().yaw - s.scenario.pose.yaw - yaw).abs() < 1e-15);
    assert_eq!(
        plant.pose().entry,
        s.scenario.pose.entry,
        "the puncture stays"
    );
    assert_eq!(
        plant.vessel_shift(),
        0.0,
        "the vessel is back on its tether's rest"
    );
    assert!(!plant.rolled_away());
    // Inserted again: the wall ruptures on the new line and the tip reaches the lumen.
    let before = plant.events.len();
    let out = walk(&mut plant, above, centre);
    assert!(
        plant.events[before..]
            .iter()
            .any(|e| matches!(e, vena_sim::plant::PlantEvent::LumenEntry { .. })),
        "{:?}",
        &plant.events[before..]
    );
    assert_eq!(out.medium, Some(vena_model::Medium::Lumen));
    assert!(!plant.redirect(centre, 0.01), "not from the lumen");
}

/// The vessel's lateral reaction on a tip pressing it off its axis points away from the vessel
/// (sensor x, the horizontal normal to the needle), and is zero on the axis.
#[test]
fn the_vessel_pushes_an_off_axis_tip_away_from_itself() {
    for (offset, sign) in [(0.5, 1.0), (-0.5, -1.0), (0.0, 0.0)] {
        let mut s = setup("rabbit-ear", InsertionOverrides::default());
        s.scenario.vessel.tether_stiffness = f64::INFINITY;
        s.scenario.pose.entry[1] += offset * s.scenario.vessel.outer_radius;
        let v = s.speed;
        let mut plant = Plant::new(&s.scenario);
        let end = s.scenario.vessel_centre_distance();
        let mut largest: f64 = 0.0;
        for k in 0..=4000 {
            let d = end * k as f64 / 4000.0;
            let out = plant.advance(d / v, d, v);
            if out.stage == Stage::Elastic && out.lateral[0].abs() > largest.abs() {
                largest = out.lateral[0];
            }
        }
        if sign == 0.0 {
            assert!(largest.abs() < 1e-9, "{largest}");
        } else {
            assert!(largest * sign > 0.01, "offset {offset}: {largest}");
        }
    }
}
