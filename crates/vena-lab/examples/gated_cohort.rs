//! The confirmation channel on closed-loop cohorts (`vena_lab::gated_cohort`): force alone,
//! the verdict only, and the gate, on the same subjects; first attempts.
//!
//! ```sh
//! cargo run -p vena-lab --example gated_cohort -- [PROFILE] [TRIALS] [SEED] [RATE_HZ]
//! cargo run -p vena-lab --example gated_cohort -- rabbit-ear 2000 1
//! ```
//!
//! Prints a Markdown table row per policy (the README's).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)]

use vena_lab::CohortConfig;
use vena_lab::gated_cohort::run_gated_cohort;
use vena_sim::{InsertionOverrides, Profile};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_owned());
    let name = arg(0, "rabbit-ear");
    let profile = Profile::load(&name).expect("profile");
    let overrides = InsertionOverrides {
        rate_hz: args.get(3).map(|r| r.parse().expect("RATE_HZ")),
        ..InsertionOverrides::default()
    };
    let config = CohortConfig {
        trials: arg(1, "2000").parse().expect("TRIALS"),
        seed: arg(2, "1").parse().expect("SEED"),
        ..CohortConfig::default()
    };
    let r = run_gated_cohort(&profile, &overrides, &config).unwrap();
    let n = r.trials;
    #[allow(clippy::cast_precision_loss)]
    let pct = |k: usize| format!("{:.2}%", 100.0 * k as f64 / n as f64);
    println!("| cohort | policy | success | false stop | back wall | miss | other |");
    println!("|---|---|---|---|---|---|---|");
    for (i, (policy, o)) in [
        ("force alone", &r.force_alone),
        ("verdict only", &r.verdict_only),
        ("gated", &r.gated),
    ]
    .into_iter()
    .enumerate()
    {
        let other =
            o.values().sum::<usize>() - o["success"] - o["false_stop"] - o["back_wall"] - o["miss"];
        let cohort = if i == 0 {
            format!("{name}, {n}, seed {}", r.seed)
        } else {
            String::new()
        };
        println!(
            "| {cohort} | {policy} | {} | {} | {} | {} | {} |",
            pct(o["success"]),
            pct(o["false_stop"]),
            pct(o["back_wall"]),
            pct(o["miss"]),
            pct(other)
        );
    }
    println!("gated, every outcome: {:?}", r.gated);
    println!(
        "verdict only: false stops flagged {} of {}, back walls flagged {} of {}, successes confirmed {} of {}; gated: {} rejections, stop to confirmed hold p50 {:?} ms",
        r.false_stops_flagged,
        r.verdict_only["false_stop"],
        r.back_walls_flagged,
        r.verdict_only["back_wall"],
        r.successes_confirmed,
        r.verdict_only["success"],
        r.rejections,
        r.gated_confirm_wait_ms_p50
    );
}
