//! Chooses the published baselines' defaults on simulated *training* traces, never on a
//! benchmark set: rabbit-ear at 20 Hz and at 1 kHz, 200 traces each, seed
//! `vena_detect::baseline::TRAINING_SEED` (which `vena evaluate --write-traces` refuses).
//! Each candidate is scored with the benchmark's F1 at 50 ms tolerance; the best sum of F1 over
//! the two rates wins (ties: fewer false stops, then the earlier grid point).
//!
//! ```sh
//! cargo run -p vena-lab --example tune_baselines
//! ```
//!
//! Prints, per baseline, the grid's best five candidates and the chosen one; the defaults in
//! `vena_detect::baseline` and the table in docs/detection.md come from this output.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)]

use std::sync::Arc;

use vena_detect::baseline::{
    BocpdConfig, BocpdDetector, CusumConfig, CusumDetector, DerivativeConfig, DerivativeDetector,
    TRAINING_SEED,
};
use vena_detect::{EntryDetector, SENSOR_RESOLUTION_N};
use vena_lab::benchmark::{BenchDetector, BenchmarkConfig, benchmark};
use vena_lab::labelled::LabelledTrace;
use vena_lab::simulated_set::training_or_benchmark;
use vena_sim::{InsertionOverrides, Profile};

const TRACES: usize = 200;

fn custom<D: EntryDetector + Clone + Sync + 'static>(name: String, det: D) -> BenchDetector {
    BenchDetector::Custom(
        name,
        Arc::new(move |_: &LabelledTrace| Ok(Box::new(det.clone()) as Box<dyn EntryDetector>)),
    )
}

fn main() {
    let profile = Profile::load("rabbit-ear").expect("rabbit-ear");
    let sets: Vec<(f64, Vec<LabelledTrace>)> = [20.0, 1000.0]
        .into_iter()
        .map(|rate_hz| {
            let overrides = InsertionOverrides {
                rate_hz: Some(rate_hz),
                ..InsertionOverrides::default()
            };
            (
                rate_hz,
                training_or_benchmark(&profile, &overrides, TRACES, TRAINING_SEED).unwrap(),
            )
        })
        .collect();

    let mut derivative = Vec::new();
    for window_s in [0.01, 0.02, 0.05, 0.1, 0.2] {
        for slope in [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0] {
            let cfg = DerivativeConfig {
                window_s,
                slope_threshold_n_s: slope,
                ..DerivativeConfig::default()
            };
            derivative.push(custom(
                format!("window_s {window_s}, slope_threshold_n_s {slope}"),
                DerivativeDetector::new(cfg).unwrap(),
            ));
        }
    }
    let mut cusum = Vec::new();
    for k in [0.0, 0.5, 1.0, 2.0, 4.0] {
        for h in [1.0, 2.0, 4.0, 8.0, 16.0, 32.0] {
            let cfg = CusumConfig {
                k,
                h,
                ..CusumConfig::default()
            };
            cusum.push(custom(
                format!("k {k}, h {h}"),
                CusumDetector::new(cfg).unwrap(),
            ));
        }
    }
    let mut bocpd = Vec::new();
    for hazard_time_s in [0.1, 1.0, 10.0] {
        for fire_probability in [0.1, 0.5, 0.9] {
            for prior_sd_n in [SENSOR_RESOLUTION_N, 0.05] {
                let cfg = BocpdConfig {
                    hazard_time_s,
                    fire_probability,
                    prior_sd_n,
                    ..BocpdConfig::default()
                };
                bocpd.push(custom(
                    format!(
                        "hazard_time_s {hazard_time_s}, fire_probability {fire_probability}, prior_sd_n {prior_sd_n}"
                    ),
                    BocpdDetector::new(cfg).unwrap(),
                ));
            }
        }
    }

    let config = BenchmarkConfig {
        bootstrap: 0,
        ..BenchmarkConfig::default()
    };
    for (baseline, grid) in [
        ("derivative", derivative),
        ("cusum", cusum),
        ("bocpd", bocpd),
    ] {
        // (name, F1 per rate, false stops per rate)
        let mut rows: Vec<(String, Vec<f64>, Vec<usize>)> = grid
            .iter()
            .map(|d| (d.name(), Vec::new(), Vec::new()))
            .collect();
        for (_, traces) in &sets {
            let b = benchmark(traces, &grid, &config).unwrap();
            for (row, s) in rows.iter_mut().zip(&b.detectors) {
                row.1.push(s.f1.unwrap_or(0.0));
                row.2.push(s.false_stops);
            }
        }
        let key = |r: &(String, Vec<f64>, Vec<usize>)| {
            (
                r.1.iter().sum::<f64>(),
                std::cmp::Reverse(r.2.iter().sum::<usize>()),
            )
        };
        let mut order: Vec<usize> = (0..rows.len()).collect();
        // Stable: ties keep the grid order.
        order.sort_by(|&a, &b| {
            let (fa, sa) = key(&rows[a]);
            let (fb, sb) = key(&rows[b]);
            fb.total_cmp(&fa).then(sb.cmp(&sa))
        });
        println!(
            "\n{baseline}: {} candidates, {TRACES} training traces per rate",
            rows.len()
        );
        println!("| candidate | F1 20 Hz | F1 1 kHz | false stops 20 Hz / 1 kHz |");
        println!("|---|---|---|---|");
        for &i in order.iter().take(5) {
            let r = &rows[i];
            println!(
                "| {} | {:.3} | {:.3} | {} / {} |",
                r.0, r.1[0], r.1[1], r.2[0], r.2[1]
            );
        }
        println!("chosen: {}", rows[order[0]].0);
    }
}
