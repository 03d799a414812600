//! Force alone against force confirmed by the bio-impedance at the tip, on an open-loop cohort
//! (`vena_lab::confirmation`): false stops, back walls and the rest, per policy.
//!
//! ```sh
//! cargo run -p vena-lab --example confirmation -- [PROFILE] [RATE_HZ] [TRIALS] [SEED] [PITCH_DEG SPEED_MM_S]
//! cargo run -p vena-lab --example confirmation -- rabbit-ear 20 10000 1
//! ```
//!
//! Prints a Markdown table (the one in docs/detection.md).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)]

use vena_lab::confirmation::{ConfirmationConfig, PolicyOutcomes, evaluate_confirmation};
use vena_sim::{InsertionOverrides, Profile};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_owned());
    let profile = Profile::load(&arg(0, "rabbit-ear")).expect("profile");
    let overrides = InsertionOverrides {
        rate_hz: Some(arg(1, "20").parse().expect("RATE_HZ")),
        pitch_deg: args.get(4).map(|p| p.parse().expect("PITCH_DEG")),
        speed_mm_s: args.get(5).map(|s| s.parse().expect("SPEED_MM_S")),
        ..InsertionOverrides::default()
    };
    let config = ConfirmationConfig {
        trials: arg(2, "1000").parse().expect("TRIALS"),
        seed: arg(3, "1").parse().expect("SEED"),
        ..ConfirmationConfig::default()
    };
    let r = evaluate_confirmation(&profile, &overrides, &config).unwrap();
    println!(
        "{}: {} trials, seed {}, force at {} Hz ({}), impedance at {} kHz, blood above {:.3} S/m; {} force events rejected; wall ruptured in {}, lumen entered in {}",
        r.profile,
        r.trials,
        r.seed,
        r.rate_hz,
        r.detector,
        r.frequency_hz / 1e3,
        r.threshold_s_m,
        r.rejected_force_events,
        r.entered,
        r.lumen_entered
    );
    println!(
        "| policy | success (in lumen) | false stop | back wall | passed through | missed | fired, no entry | delay after rupture p50 / p95 ms |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let pct = |n: usize| {
        #[allow(clippy::cast_precision_loss)]
        let p = 100.0 * n as f64 / r.trials as f64;
        format!("{p:.2}%")
    };
    let row = |name: &str, o: &PolicyOutcomes| {
        let ms = |x: Option<f64>| x.map_or("-".to_owned(), |x| format!("{:.1}", x * 1e3));
        println!(
            "| {name} | {} ({}) | {} | {} | {} | {} | {} | {} / {} |",
            pct(o.success),
            pct(o.in_lumen),
            pct(o.false_stop),
            pct(o.back_wall),
            pct(o.passed_through),
            pct(o.missed),
            pct(o.fired_no_entry),
            ms(o.delay_after_rupture_s.p50),
            ms(o.delay_after_rupture_s.p95)
        );
    };
    row("force alone", &r.force_alone);
    row("force, confirmed by impedance", &r.force_confirmed);
    row("impedance alone", &r.impedance_alone);
}
