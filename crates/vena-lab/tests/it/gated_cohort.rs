//! The confirmation channel on a small closed-loop cohort: the gate cuts the false stops of
//! force alone, and the verdict flags them.

use vena_lab::CohortConfig;
use vena_lab::gated_cohort::run_gated_cohort;
use vena_sim::{InsertionOverrides, Profile};

#[test]
fn the_gate_cuts_false_stops_and_the_verdict_flags_them() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let config = CohortConfig {
        trials: 400,
        seed: 1,
        ..CohortConfig::default()
    };
    let r = run_gated_cohort(&profile, &InsertionOverrides::default(), &config).unwrap();
    let (alone, verdict, gated) = (&r.force_alone, &r.verdict_only, &r.gated);
    // The verdict changes no stop: the same trials, the same outcomes.
    assert_eq!(alone, verdict);
    assert!(alone["false_stop"] > 0, "{alone:?}");
    assert!(
        gated["false_stop"] * 2 <= alone["false_stop"],
        "gated {gated:?}, alone {alone:?}"
    );
    assert!(
        gated["back_wall"] <= alone["back_wall"],
        "{gated:?} {alone:?}"
    );
    assert!(gated["success"] >= alone["success"], "{gated:?} {alone:?}");
    assert!(r.rejections > 0);
    // Every false stop of force alone reads other than blood at rest; nearly every success reads
    // blood.
    assert_eq!(r.false_stops_flagged, alone["false_stop"]);
    assert!(
        r.successes_confirmed * 100 >= alone["success"] * 95,
        "{} of {}",
        r.successes_confirmed,
        alone["success"]
    );
}
