//! Speed of the simulator: one full insertion at 1 kHz (target: at least 50,000 insertions per
//! second per core, issue 23) and the whole Table 2 sweep (target: well under a second).
//!
//! `cargo bench -p vena-sim --bench insertion`
//!
//! Each insertion is timed by the wall clock and, `CPU time`, by the benchmark thread's CPU
//! time: the cost on one core even when the host is shared (time waiting for a core is not
//! counted; a busy host still slows it through shared caches and a sibling hyperthread).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rustix::time::{ClockId, clock_gettime};
use vena_sim::table2::{Columns, run_table};
use vena_sim::{InsertionConfig, Profile, simulate};

/// A built-in profile's nominal insertion to the vessel's centre, sampled at 1 kHz.
fn nominal_at_1khz(name: &str) -> (Profile, vena_sim::Scenario, InsertionConfig) {
    let profile = Profile::load(name).expect("built-in profile");
    let setup = profile.setup(&Default::default()).expect("valid profile");
    let mut config = setup.open_loop(&setup.scenario, 0.0, 1);
    config.sensor.rate_hz = 1000.0;
    (profile, setup.scenario, config)
}

fn insertion(c: &mut Criterion) {
    let mut group = c.benchmark_group("insertion");
    group.measurement_time(Duration::from_secs(5));
    group.throughput(Throughput::Elements(1));
    for name in ["paper-ansys", "rabbit-ear"] {
        let (_, sc, config) = nominal_at_1khz(name);
        let samples = simulate(&sc, &config).trace.len();
        group.bench_function(format!("{name} 1 kHz ({samples} samples)"), |b| {
            b.iter(|| black_box(simulate(black_box(&sc), &config)))
        });
        group.bench_function(format!("{name} 1 kHz ({samples} samples), CPU time"), |b| {
            b.iter_custom(|iters| {
                let start = thread_cpu_time();
                for _ in 0..iters {
                    black_box(simulate(black_box(&sc), &config));
                }
                thread_cpu_time().saturating_sub(start)
            })
        });
    }
    // The floor under the CPU times above at the same numbers: the sensor's noise alone, the nine
    // normal draws (bias drift, force and torque noise on three axes each) of every sample of
    // the rabbit-ear insertion, from the same generator.
    let (_, sc, config) = nominal_at_1khz("rabbit-ear");
    let draws = 9 * simulate(&sc, &config).trace.len();
    group.bench_function(
        format!("noise alone ({draws} normal draws), CPU time"),
        |b| {
            b.iter_custom(|iters| {
                let start = thread_cpu_time();
                for i in 0..iters {
                    let mut rng = ChaCha8Rng::seed_from_u64(i);
                    let mut acc = 0.0;
                    for _ in 0..draws {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        acc += z;
                    }
                    black_box(acc);
                }
                thread_cpu_time().saturating_sub(start)
            })
        },
    );
    group.finish();

    let (profile, _, _) = nominal_at_1khz("paper-ansys");
    let mut group = c.benchmark_group("table2");
    group.measurement_time(Duration::from_secs(5));
    group.bench_function("simulation columns (12 rows)", |b| {
        b.iter(|| black_box(run_table(&profile, Columns::Simulation).expect("rows")))
    });
    group.finish();
}

/// CPU time the calling thread has used.
fn thread_cpu_time() -> Duration {
    let t = clock_gettime(ClockId::ThreadCPUTime);
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

criterion_group!(benches, insertion);
criterion_main!(benches);
