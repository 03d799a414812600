//! The predictor fed forward on the simulated rig: a vessel that rolls away from an off-axis
//! needle is missed as before without it, and entered after a redirection toward it under the
//! same skin puncture with it; on the nominal subject there is no redirection.

use std::sync::Arc;

use vena_control::{Outcome, Phase, RedirectTrigger};

use vena_rig::{ClosedLoopConfig, SimTrial, run_trial};
use vena_sim::{InsertionOverrides, Profile};

/// The rabbit ear's nominal subject, planned on its nominal vein, with the needle `offset`
/// vessel radii off the vessel's axis and the vessel on a tether of `tether` N/m.
fn off_axis(offset: f64, tether: f64) -> SimTrial {
    let p = Profile::load("rabbit-ear").unwrap();
    let s = p.setup(&InsertionOverrides::default()).unwrap();
    let mut trial = SimTrial::nominal(&s, &vena_control::RobotLimits::default(), 1).unwrap();
    let mut sc = (*trial.scenario).clone();
    sc.vessel.tether_stiffness = tether;
    sc.pose.entry[1] += offset * sc.vessel.outer_radius;
    trial.scenario = Arc::new(sc);
    trial
}

fn predictive() -> ClosedLoopConfig {
    ClosedLoopConfig {
        predictive: true,
        ..ClosedLoopConfig::default()
    }
}

#[test]
fn a_vessel_rolling_away_is_entered_after_a_redirection_toward_it() {
    let trial = off_axis(0.5, 50.0);
    let plain = run_trial(&trial, &ClosedLoopConfig::default()).unwrap();
    assert_eq!(plain.outcome, Outcome::Miss, "{:?}", plain.stop_reason);
    assert!(plain.truth.rolled_away.is_some());
    assert!(plain.log.redirections.is_empty());

    let r = run_trial(&trial, &predictive()).unwrap();
    assert_eq!(
        r.outcome,
        Outcome::Success,
        "{:?} {:?}",
        r.stop_reason,
        r.log.redirections
    );
    let n = r.log.redirections.len();
    assert!((1..=2).contains(&n), "{:?}", r.log.redirections);
    let first = r.log.redirections[0];
    assert_eq!(first.number, 1);
    assert_ne!(first.trigger, RedirectTrigger::WallAfterEntry, "{first:?}");
    // Withdrawn, never out of the skin: the contact's position is below the withdraw target.
    let contact = r.log.contact.unwrap().position;
    assert!(first.withdraw_to > contact && first.withdraw_to < first.from_position);
    // The needle was +y of the vessel: the pivot takes the tip toward -y.
    assert!(first.yaw_delta < 0.0, "{first:?}");
    assert!(r.log.transitions.iter().any(|t| t.phase == Phase::Redirect));
}

#[test]
fn the_nominal_subject_is_entered_without_a_redirection() {
    let trial = off_axis(0.0, f64::INFINITY);
    let r = run_trial(&trial, &predictive()).unwrap();
    assert_eq!(r.outcome, Outcome::Success, "{:?}", r.stop_reason);
    assert!(r.log.redirections.is_empty(), "{:?}", r.log.redirections);
}
