//! The predictor fed forward on a small closed-loop cohort (rabbit-ear, its rate and speed,
//! 400 subjects, seed 5: not a seed anything was tuned on): more first skin punctures succeed
//! than with today's default, with no more false stops and no back wall added.

use vena_lab::{CohortConfig, run_cohort};
use vena_rig::ClosedLoopConfig;
use vena_sim::{InsertionOverrides, Profile};

#[test]
fn the_feed_forward_raises_first_puncture_success_above_the_default() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let run = |predictive: bool| {
        let config = CohortConfig {
            trials: 400,
            seed: 5,
            trial: ClosedLoopConfig {
                predictive,
                ..ClosedLoopConfig::default()
            },
            ..CohortConfig::default()
        };
        run_cohort(&profile, &InsertionOverrides::default(), &config, &|| {})
            .unwrap()
            .0
    };
    let (default, fed) = (run(false), run(true));
    assert_eq!(default.first_attempt_redirections, 0);
    assert!(fed.first_attempt_redirections > 0, "{fed:?}");
    assert!(
        fed.first_attempt_success_rate > default.first_attempt_success_rate,
        "feed-forward {} vs default {}",
        fed.first_attempt_success_rate,
        default.first_attempt_success_rate
    );
    let first = |r: &vena_lab::CohortReport, k: &str| r.first_attempt_outcomes[k];
    assert!(
        first(&fed, "false_stop") <= first(&default, "false_stop"),
        "{:?} vs {:?}",
        fed.first_attempt_outcomes,
        default.first_attempt_outcomes
    );
    assert!(first(&fed, "back_wall") <= first(&default, "back_wall"));
}
