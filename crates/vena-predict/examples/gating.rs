//! What gating the default detector with the predicted window does, offline, on open-loop
//! rabbit-ear insertions of a sampled cohort (issue 23, item 4; docs/prediction.md):
//!
//! `cargo run --release -p vena-predict --example gating -- TRIALS SEED [RATE_HZ]`
//!
//! Per detector: entries (a stop between the wall's rupture and the next rupture), false stops
//! (before the wall's rupture, or with none), late stops (after the next rupture) and misses.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vena_detect::{EntryDetector, ForceSample, SuddenDropConfig, SuddenDropDetector, run_detector};
use vena_model::NeedlePose;
use vena_predict::{Plan, PredictiveDetector, PredictorConfig};
use vena_sim::{InsertionOverrides, Profile, Stage, simulate};

#[derive(Default, Debug)]
struct Tally {
    entry: usize,
    false_stop: usize,
    late: usize,
    miss: usize,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let trials: usize = args.next().map_or(Ok(1000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(1), |s| s.parse())?;
    let rate: Option<f64> = args.next().map(|s| s.parse()).transpose()?;
    let profile = Profile::load("rabbit-ear")?;
    let setup = profile.setup(&InsertionOverrides {
        rate_hz: rate,
        ..Default::default()
    })?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut default, mut predictive) = (Tally::default(), Tally::default());
    let mut no_plan = 0usize;
    for _ in 0..trials {
        let subject = profile.variability.sample(&setup.scenario, &mut rng);
        let sc = &subject.scenario;
        let ins = simulate(sc, &setup.open_loop(sc, 2e-3, rng.random()));
        let samples: Vec<ForceSample> = ins
            .trace
            .iter()
            .filter(|s| s.stage != Stage::Rest)
            .map(|s| ForceSample::with_depth(s.t, s.wrench.force[2], s.depth))
            .collect();
        // Both plan with the subject's planned depth on the nominal subject.
        let mut planned = setup.scenario.clone();
        planned.vessel.centre_depth = subject.planned_depth;
        let pose = planned.pose;
        planned.pose = NeedlePose::aimed_at(
            pose.pitch,
            pose.yaw,
            pose.roll,
            [0.0, planned.vessel.lateral_position],
            planned.vessel.centre_depth,
        );
        let wall = subject.planned_depth - planned.vessel.outer_radius;
        let mut d = SuddenDropDetector::new(SuddenDropConfig {
            planned_depth_m: Some(wall),
            ..SuddenDropConfig::default()
        })?;
        let Ok(plan) = Plan::from_scenario(&planned, setup.speed) else {
            no_plan += 1;
            continue;
        };
        let mut p = PredictiveDetector::new(
            plan,
            PredictorConfig::default(),
            SuddenDropConfig::default(),
        )?;
        let t_r = ins.truth.vessel_rupture().map(|r| r.t_s);
        let next = t_r.and_then(|t| ins.truth.ruptures.iter().map(|r| r.t_s).find(|&x| x > t));
        for (det, tally) in [
            (&mut d as &mut dyn EntryDetector, &mut default),
            (&mut p as &mut dyn EntryDetector, &mut predictive),
        ] {
            let event = run_detector(det, &samples).into_iter().next();
            match (event, t_r) {
                (None, Some(_)) => tally.miss += 1,
                (None, None) => {}
                (Some(_), None) => tally.false_stop += 1,
                (Some(e), Some(t)) if e.t_s < t => tally.false_stop += 1,
                (Some(e), Some(_)) if next.is_some_and(|n| e.t_s >= n) => tally.late += 1,
                (Some(_), Some(_)) => tally.entry += 1,
            }
        }
    }
    println!(
        "rabbit-ear, {} Hz, {trials} subjects, seed {seed}",
        setup.sensor.rate_hz
    );
    println!("no plan (path misses the planned vein): {no_plan}");
    println!("default    {default:?}");
    println!("predictive {predictive:?}");
    Ok(())
}
