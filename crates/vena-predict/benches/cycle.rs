//! Cost of one predictor cycle (one sample in, one prediction out), the budget being a 1 kHz
//! control cycle (1 ms): `cargo bench -p vena-predict`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vena_detect::{EntryDetector, ForceSample, SuddenDropConfig};
use vena_predict::{Plan, PredictiveDetector, Predictor, PredictorConfig, Sample};
use vena_sim::{InsertionOverrides, Profile, SensorModel, simulate};

fn cycle(c: &mut Criterion) {
    let profile = Profile::load("rabbit-ear").expect("built-in profile");
    let setup = profile
        .setup(&InsertionOverrides::default())
        .expect("valid");
    let mut config = setup.open_loop(&setup.scenario, 1e-3, 1);
    config.sensor = SensorModel {
        rate_hz: 1000.0,
        ..setup.sensor
    };
    let trace = simulate(&setup.scenario, &config).trace;
    let plan = Plan::from_scenario(&setup.scenario, setup.speed).expect("plan");
    let samples: Vec<Sample> = trace
        .iter()
        .map(|t| Sample {
            t_s: t.t,
            depth_m: t.depth,
            force_n: t.wrench.force[2],
            lateral_n: Some(t.wrench.force[0].hypot(t.wrench.force[1])),
        })
        .collect();
    let forces: Vec<ForceSample> = trace
        .iter()
        .map(|t| ForceSample::with_depth(t.t, t.wrench.force[2], t.depth))
        .collect();
    let n = samples.len() as u64;
    let mut group = c.benchmark_group("predictor");
    group.measurement_time(Duration::from_secs(4));
    group.throughput(Throughput::Elements(n));
    group.bench_function(format!("rabbit-ear 1 kHz trace ({n} cycles)"), |b| {
        b.iter(|| {
            let mut p = Predictor::new(plan, PredictorConfig::default());
            for s in &samples {
                black_box(p.update(black_box(s)));
            }
        })
    });
    group.bench_function(format!("predictive detector ({n} cycles)"), |b| {
        let mut d = PredictiveDetector::new(
            plan,
            PredictorConfig::default(),
            SuddenDropConfig::default(),
        )
        .expect("valid rule");
        b.iter(|| {
            d.reset();
            for s in &forces {
                black_box(d.update(black_box(s)));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, cycle);
criterion_main!(benches);
