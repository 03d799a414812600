//! The time to find the sites of one 512 x 512 NIR image (target: at most 100 ms on one core,
//! end to end: load, segment, site), and its parts; the classic model for comparison.
//!
//! Each is measured twice: the wall time (criterion's default), and the CPU time of the
//! benchmark's thread (`/proc/thread-self/schedstat`, names ending in `(cpu)`): what one core
//! spends on it, whatever else the shared machine runs (its wall time there includes the waits
//! for a core). The analysis is single-threaded (tract runs on the calling thread).
//!
//! `cargo bench -p vena-vision`; results in the README ("Puncture site from a vein image").

#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{Criterion, Throughput};
use vena_vision::{Gray, Segmenter, SiteRules, UnetModel, VeinModel, analyse, unet};

/// The calling thread's time on a CPU, in ns (the first field of
/// `/proc/thread-self/schedstat`; Linux).
fn thread_cpu_ns() -> u64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse().unwrap()
}

/// Criterion's measurement of the benchmark thread's CPU time.
struct ThreadCpu;

impl Measurement for ThreadCpu {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns() - start
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &Millis
    }
}

/// Values in ns, shown in ms.
struct Millis;

impl ValueFormatter for Millis {
    fn scale_values(&self, _typical: f64, values: &mut [f64]) -> &'static str {
        values.iter_mut().for_each(|v| *v *= 1e-6);
        "ms"
    }
    fn scale_throughputs(
        &self,
        _typical: f64,
        _t: &Throughput,
        _values: &mut [f64],
    ) -> &'static str {
        "ms"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

const IMAGE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png"
);

fn load() -> Gray {
    vena_vision::image::load(Path::new(black_box(IMAGE)))
        .unwrap()
        .gray
}

/// The benchmarks, under `suffix`, by the measurement `M`.
fn run<M: Measurement + 'static>(c: &mut Criterion<M>, suffix: &str) {
    let gray = load();
    let net = UnetModel::builtin();
    let classic = VeinModel::builtin();
    let rules = SiteRules::default();
    let prepared = unet::prepare(&gray);
    let logits = net.logits(&prepared.z).unwrap();
    let a = analyse(&gray, Segmenter::Unet(net), &rules).unwrap();
    let mut bench = |name: &str, f: &mut dyn FnMut()| {
        c.bench_function(&format!("{name}{suffix}"), |b| b.iter(&mut *f));
    };
    bench("target_512x512_unet (load, segment, sites)", &mut || {
        black_box(analyse(&load(), Segmenter::Unet(net), &rules).unwrap());
    });
    bench("unet_prepare_512x512", &mut || {
        black_box(unet::prepare(black_box(&gray)));
    });
    bench("unet_network_256x256", &mut || {
        black_box(net.logits(black_box(&prepared.z)).unwrap());
    });
    bench("unet_upsample_512x512", &mut || {
        black_box(prepared.back(black_box(&logits)));
    });
    bench("mask_and_sites_512x512", &mut || {
        let params = vena_vision::SegmentParams {
            high: net.threshold,
            low: net.threshold,
            min_component_px: vena_vision::UNET_MIN_COMPONENT_PX,
        };
        let mask = vena_vision::segment::segment(&a.probability, 512, 512, &params);
        black_box(vena_vision::site::find_sites(
            &mask,
            &a.probability,
            &a.arm,
            &rules,
        ));
    });
    bench("target_512x512_classic (load, segment, sites)", &mut || {
        black_box(analyse(&load(), Segmenter::Classic(&classic), &rules).unwrap());
    });
    bench("load_png_512x512", &mut || {
        black_box(load());
    });
}

fn main() {
    let config = || {
        Criterion::default()
            .measurement_time(Duration::from_secs(5))
            .sample_size(20)
            .configure_from_args()
    };
    let mut wall: Criterion<WallTime> = config();
    run(&mut wall, "");
    wall.final_summary();
    let mut cpu = config().with_measurement(ThreadCpu);
    run(&mut cpu, " (cpu)");
    cpu.final_summary();
}
