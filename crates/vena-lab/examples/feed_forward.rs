//! The predictor fed forward on closed-loop cohorts (issue 23, docs/prediction.md): the paper's
//! protocol, today's default, and the default with the feed-forward, on the same subjects; first
//! skin punctures, no retry.
//!
//! ```sh
//! cargo run --release -p vena-lab --example feed_forward -- [PROFILE] [TRIALS] [SEED] [RATE_HZ]
//! cargo run --release -p vena-lab --example feed_forward -- rabbit-ear 2000 101
//! ```
//!
//! Prints a Markdown table row per policy (the README's), then what the feed-forward's failures
//! were.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)]

use vena_control::{Outcome, TrialSettings};
use vena_detect::DetectorKind;
use vena_lab::{CohortConfig, CohortReport, SubjectRecord, run_cohort};
use vena_rig::ClosedLoopConfig;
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
    let trials: usize = arg(1, "2000").parse().expect("TRIALS");
    let seed: u64 = arg(2, "1").parse().expect("SEED");
    let rate = profile.setup(&overrides).expect("setup").sensor.rate_hz;
    let paper = ClosedLoopConfig {
        settings: TrialSettings {
            detector: DetectorKind::Paper,
            entry_advance: (0.0, 0.0),
            ..TrialSettings::default()
        },
        response: Some(0.162),
        ..ClosedLoopConfig::default()
    };
    let policies = [
        ("paper's rule (paper's protocol)", paper),
        ("default (today)", ClosedLoopConfig::default()),
        (
            "default, fed forward (`--predictive`)",
            ClosedLoopConfig {
                predictive: true,
                ..ClosedLoopConfig::default()
            },
        ),
    ];
    println!("{name}, {rate} Hz, {trials} subjects, seed {seed}");
    println!(
        "| policy | first puncture success | false stops | back walls | misses | other | redirections (attempts redirected, their successes) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut last = None;
    for (label, trial) in policies {
        let config = CohortConfig {
            trials,
            seed,
            trial,
            ..CohortConfig::default()
        };
        let (r, records) = run_cohort(&profile, &overrides, &config, &|| {}).unwrap();
        row(label, &r);
        if std::env::var("FAILURES").is_ok() {
            failures(&records);
        }
        last = Some(records);
    }
    if let Some(records) = last {
        failures(&records);
    }
}

fn row(label: &str, r: &CohortReport) {
    let o = &r.first_attempt_outcomes;
    let n = r.trials;
    #[allow(clippy::cast_precision_loss)]
    let pct = |k: usize| format!("{:.2}%", 100.0 * k as f64 / n as f64);
    let other = n - o["success"] - o["false_stop"] - o["back_wall"] - o["miss"];
    println!(
        "| {label} | {} | {} | {} | {} | {} | {} ({}, {}) |",
        pct(o["success"]),
        pct(o["false_stop"]),
        o["back_wall"],
        pct(o["miss"]),
        other,
        r.first_attempt_redirections,
        r.first_attempts_redirected,
        r.first_attempt_successes_redirected
    );
}

/// The feed-forward's failed first attempts: what stopped them, whether the vessel rolled away,
/// how many redirections they had.
fn failures(records: &[SubjectRecord]) {
    let mut rows: std::collections::BTreeMap<String, usize> = Default::default();
    for a in records.iter().filter_map(|r| r.attempts.first()) {
        if a.outcome == Outcome::Success {
            continue;
        }
        let reason = a
            .stop_reason
            .map_or("none".to_owned(), |s| format!("{s:?}"));
        let reason = reason.split([' ', '{']).next().unwrap_or("").to_owned();
        let key = format!(
            "{:?}, stop {reason}, rolled away {}, entered {}, path hits {}, {} redirections{}",
            a.outcome,
            a.truth.rolled_away.is_some(),
            a.truth.vessel_rupture().is_some(),
            a.truth.path_hits_vessel,
            a.log.redirections.len(),
            a.log
                .redirections
                .first()
                .map_or(String::new(), |r| format!(
                    " (first: {})",
                    r.trigger.as_str()
                ))
        );
        *rows.entry(key).or_default() += 1;
    }
    println!("\nfeed-forward's failed first punctures:");
    for (k, n) in rows {
        println!("{n:5}  {k}");
    }
}
