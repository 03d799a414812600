//! The confirmation channel on a small closed-loop cohort: the verdict tells the false stops
//! from the successes (force alone, on the devices, calls every entry a success), and the gate
//! cuts the false stops.

use vena_lab::CohortConfig;
use vena_lab::gated_cohort::run_gated_cohort;
use vena_sim::{InsertionOverrides, Profile};

#[test]
fn the_verdict_flags_every_false_stop_and_the_gate_cuts_them() {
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
    // Every false stop reads other than blood at rest (on the devices: `false_stop` or
    // `unconfirmed`, not the `success` force alone would call it); every success reads blood.
    assert_eq!(r.false_stops_flagged, alone["false_stop"]);
    assert_eq!(r.successes_confirmed, alone["success"]);
    // The gate rejects events and resumes: it cuts the false stops (to at most a quarter of
    // force alone's), turns them into successes, and its back walls stay at most one in 400.
    assert!(r.rejections > 0);
    assert!(
        4 * gated["false_stop"] <= alone["false_stop"],
        "{gated:?} {alone:?}"
    );
    assert!(gated["success"] > alone["success"], "{gated:?} {alone:?}");
    assert!(gated["back_wall"] <= 1, "{gated:?} {alone:?}");
    assert_eq!(gated["miss"], alone["miss"], "{gated:?} {alone:?}");
}
