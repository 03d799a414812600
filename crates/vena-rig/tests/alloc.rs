//! The runner's steady-state cycle on the simulated rig allocates nothing.
//!
//! Its own test binary, because `allocation_counter` replaces the global allocator: a wrapper
//! around `std::alloc::System` that counts each allocation on the thread that makes it. Only
//! the measuring thread counts. (The drivers' cycle on the devices is `vena-rig-sim`'s.)
#![allow(clippy::unwrap_used, clippy::expect_used)]

use allocation_counter::measure;

/// The runner's cycle on the simulated rig allocates nothing in steady state (with a
/// confirmation channel, and with the feed-forward, too): the same trial
/// with a hold 1 s longer (1000 more cycles: the sensor sampled, the plant advanced, the
/// controller and supervisor updated, a frame offered to an observer) makes exactly as many
/// allocations. What it does allocate (the rig, the controller, the log's reserve, the plant's
/// events) is per trial and per event.
#[test]
fn runner_cycles_allocate_nothing() {
    use vena_control::{Observers, StopSignal, TrialSettings};
    use vena_rig::{ClosedLoopConfig, SimTrial, run_trial_observed};

    let profile = vena_sim::Profile::load("rabbit-ear").unwrap();
    let setup = profile
        .setup(&vena_sim::InsertionOverrides {
            rate_hz: Some(1000.0),
            ..vena_sim::InsertionOverrides::default()
        })
        .unwrap();
    let trial = SimTrial::nominal(&setup, &vena_control::RobotLimits::default(), 1).unwrap();
    // Without a confirmation channel, with the impedance meter gating the stop, and with the
    // predictor fed forward.
    let gate = vena_control::ConfirmSettings {
        mode: vena_control::ConfirmMode::Gate,
        ..vena_control::ConfirmSettings::default()
    };
    for (confirmation, predictive) in [(None, false), (Some(gate), false), (None, true)] {
        let run = |hold: f64| {
            let config = ClosedLoopConfig {
                settings: TrialSettings {
                    hold,
                    confirmation,
                    ..TrialSettings::default()
                },
                predictive,
                ..ClosedLoopConfig::default()
            };
            let mut observers = Observers::new();
            let rx = observers.subscribe(64);
            let stop = StopSignal::new();
            let mut result = None;
            let info = measure(|| {
                result = Some(run_trial_observed(&trial, &config, &mut observers, &stop).unwrap());
            });
            drop(rx);
            (info.count_total, result.unwrap())
        };
        let (short, a) = run(0.5);
        let (long, b) = run(1.5);
        assert_eq!(a.outcome, vena_control::Outcome::Success);
        assert_eq!(b.outcome, a.outcome);
        let cycles = |r: &vena_rig::TrialResult| r.log.transitions.last().unwrap().t;
        assert!(
            cycles(&b) - cycles(&a) > 0.99,
            "{} {}",
            cycles(&a),
            cycles(&b)
        );
        assert_eq!(
            long, short,
            "allocations: {short} with a 0.5 s hold, {long} with 1.5 s"
        );
        // The counter counts (a trial allocates its rig and log), and not much.
        assert!(short > 0 && short < 200, "{short} allocations in one trial");
    }
}
