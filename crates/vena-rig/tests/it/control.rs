//! The controller on the simulated rig: the state machine's path, replay, and the safety
//! invariants over random scenarios and injected faults.

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

use vena_control::{
    AxisCommand, ControlLoop, ControllerConfig, Observers, OperatorInputs, Outcome, Phase,
    SafetyLimits, StopReason, StopSignal, TrialSettings,
};
use vena_detect::DetectorKind;
use vena_rig::{ClosedLoopConfig, RigFaults, SimRig, SimTrial, plan_for, run_trial};
use vena_sim::{InsertionOverrides, Profile, Setup};

fn setup(o: InsertionOverrides) -> (Profile, Setup) {
    let p = Profile::load("rabbit-ear").unwrap();
    let s = p.setup(&o).unwrap();
    (p, s)
}

fn nominal(seed: u64) -> SimTrial {
    let (_, s) = setup(InsertionOverrides::default());
    SimTrial::nominal(&s, &vena_control::RobotLimits::default(), seed).unwrap()
}

fn nominal_trial(config: &ClosedLoopConfig, seed: u64) -> vena_rig::TrialResult {
    run_trial(&nominal(seed), config).unwrap()
}

#[test]
fn a_nominal_trial_goes_through_every_phase_in_order() {
    let r = nominal_trial(&ClosedLoopConfig::default(), 1);
    assert_eq!(r.outcome, Outcome::Success, "{:?}", r.stop_reason);
    assert_eq!(r.stop_reason, Some(StopReason::VesselEntered));
    let phases: Vec<Phase> = r.log.transitions.iter().map(|t| t.phase).collect();
    assert_eq!(
        phases,
        [
            Phase::Tare,
            Phase::Approach,
            Phase::Insertion,
            Phase::Advance,
            Phase::Stopping,
            Phase::Hold,
            Phase::Withdraw,
            Phase::Done
        ]
    );
    let contact_t = r.log.contact.unwrap().t;
    let detection = r.detection_t.unwrap();
    let rest_t = r.log.rest.unwrap().t;
    assert!(contact_t < detection && detection < rest_t);
    // Withdrawing, the needle leaves the skin: the last samples are unloaded.
    let last = r.log.samples.last().unwrap();
    assert!(last.axial.abs() < 0.02 && last.position < 1e-3, "{last:?}");
}

#[test]
fn the_papers_protocol_stops_on_the_detection_with_its_response_time() {
    let config = ClosedLoopConfig {
        settings: TrialSettings {
            detector: DetectorKind::Paper,
            entry_advance: (0.0, 0.0),
            ..TrialSettings::default()
        },
        response: Some(0.162),
        ..ClosedLoopConfig::default()
    };
    let r = nominal_trial(&config, 1);
    assert_eq!(r.outcome, Outcome::Success);
    assert!(
        (r.response.unwrap() - 0.162).abs() < 2e-3,
        "{:?}",
        r.response
    );
    // At 10 mm/s the needle runs on about 1.6 mm after the detection.
    assert!(
        (r.overshoot.unwrap() - 1.6e-3).abs() < 0.2e-3,
        "{:?}",
        r.overshoot
    );
    let after_peak = r.log.detection.unwrap().delay_after_peak_s();
    assert!((after_peak - 0.2).abs() < 0.051, "{after_peak}");
}

#[test]
fn same_seed_same_trial() {
    let config = ClosedLoopConfig::default();
    assert_eq!(nominal_trial(&config, 9), nominal_trial(&config, 9));
    assert_ne!(
        nominal_trial(&config, 9).log,
        nominal_trial(&config, 10).log
    );
}

#[test]
fn each_fault_stops_the_feed_with_its_reason() {
    let cases = [
        (
            RigFaults {
                sensor_dropout_after: Some(0.3),
                ..RigFaults::default()
            },
            "sensor_timeout",
        ),
        (
            RigFaults {
                sensor_status_error_after: Some(0.3),
                ..RigFaults::default()
            },
            "sensor_status",
        ),
        (
            RigFaults {
                sensor_saturate_after: Some(0.3),
                ..RigFaults::default()
            },
            "sensor_saturated",
        ),
        (
            RigFaults {
                axis_fault_after: Some(0.3),
                ..RigFaults::default()
            },
            "axis_fault",
        ),
        (
            RigFaults {
                axis_silent_after: Some(0.3),
                ..RigFaults::default()
            },
            "axis_fault",
        ),
    ];
    for (faults, reason) in cases {
        let config = ClosedLoopConfig {
            faults,
            ..ClosedLoopConfig::default()
        };
        let r = nominal_trial(&config, 1);
        assert_eq!(r.stop_reason.map(|s| s.name()), Some(reason), "{faults:?}");
        assert_eq!(r.outcome, Outcome::Fault, "{faults:?}");
        assert!(
            r.log.samples.iter().all(|s| s.phase != Phase::Withdraw),
            "no withdrawal after an abort"
        );
        assert_eq!(
            r.log.transitions.last().map(|t| t.phase),
            Some(Phase::Aborted)
        );
    }
    let config = ClosedLoopConfig {
        settings: TrialSettings {
            max_force: 0.15,
            ..TrialSettings::default()
        },
        ..ClosedLoopConfig::default()
    };
    let r = nominal_trial(&config, 1);
    assert_eq!(r.outcome, Outcome::Overforce);
}

/// One random case of the property test.
#[derive(Debug)]
struct Case {
    seed: u64,
    pitch: f64,
    speed: f64,
    rate: f64,
    max_force: f64,
    depth_margin: f64,
    paper: bool,
    faults: RigFaults,
    /// The impedance meter gates the stop (`--confirm-gate`).
    gate: bool,
    /// The predictor fed forward, redirections included (`--predictive`).
    predictive: bool,
    /// The vessel on a soft tether with the needle off its axis: it rolls away unless
    /// redirected.
    rolling: bool,
}

/// One closed-loop run stepped by hand, checking the invariants every cycle.
fn check_invariants(case: Case) -> Result<(), TestCaseError> {
    let Case {
        seed,
        pitch,
        speed,
        rate,
        max_force,
        depth_margin,
        paper,
        faults,
        gate,
        predictive,
        rolling,
    } = case;
    let (profile, s) = setup(InsertionOverrides {
        pitch_deg: Some(pitch),
        speed_mm_s: Some(speed),
        rate_hz: Some(rate),
        ..InsertionOverrides::default()
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut subject = profile.variability.sample(&s.scenario, &mut rng);
    if rolling {
        let r = subject.scenario.vessel.outer_radius;
        subject.scenario.vessel.tether_stiffness = 50.0;
        subject.scenario.pose.entry[1] += 0.7 * r;
    }
    let sc = &subject.scenario;
    let Ok(plan) = plan_for(
        &vena_control::RobotLimits::default(),
        sc,
        subject.planned_depth,
        s.scenario.vessel.outer_radius,
        s.approach,
    ) else {
        return Ok(());
    };
    let axis = vena_control::AxisModel::default();
    let rig = SimRig::new(
        Arc::new(sc.clone()),
        s.sensor,
        axis,
        s.approach,
        faults,
        seed,
    );
    let mut safety = SafetyLimits::for_rate(rate, 3.0);
    safety.max_force = max_force;
    let config = ControllerConfig {
        plan,
        speed: s.speed,
        approach: s.approach,
        contact_margin: 2e-3,
        contact_force: 0.04,
        entry_advance: (0.3e-3, 3e-3),
        entry_window: 0.5e-3,
        depth_margin,
        hold: 0.2,
        withdraw_speed: 10e-3,
        withdraw: true,
        detector: if paper {
            DetectorKind::Paper
        } else {
            DetectorKind::DEFAULT
        },
        safety,
        cycle: 1e-3,
        confirmation: gate.then(|| vena_control::ConfirmSettings {
            mode: vena_control::ConfirmMode::Gate,
            ..vena_control::ConfirmSettings::default()
        }),
        feed_forward: predictive
            .then(|| vena_rig::wall_plan(&s, subject.planned_depth))
            .flatten()
            .map(|wall| {
                let radius = (plan.centre_feed - plan.wall_feed) * wall.sin_pitch;
                vena_control::FeedForwardConfig::new(wall, 0.6 * radius)
            }),
    };
    if gate {
        safety.confirmation_watchdog = config.confirmation.map(|c| c.watchdog);
    }
    let config = ControllerConfig { safety, ..config };
    let mut rig = if gate {
        rig.with_impedance(vena_sim::impedance::ImpedanceModel::default())
    } else {
        rig
    };
    let mut c = ControlLoop::new(config, 0.0, 0.0).unwrap();
    let watchdog = safety.watchdog;
    let stop_time = safety.stop_latency + s.speed / safety.deceleration;
    let mut over_force_at: Option<f64> = None;
    let mut dropout_stop_seen = false;
    let mut yaw_at_trip: Option<f64> = None;
    for k in 0..20_000 {
        let now = k as f64 * 1e-3;
        let yaw_before = rig.plant().pose().yaw;
        let cmd = c.cycle(now, &mut rig, OperatorInputs::default());
        // Redirections: at most two per skin puncture; a pivot never after a latched stop; the
        // tip never out of the skin while redirecting.
        let log = c.controller().log();
        prop_assert!(log.redirections.len() <= 2, "{:?}", log.redirections);
        let yaw = rig.plant().pose().yaw;
        if c.supervisor().tripped().is_some() {
            prop_assert_eq!(cmd, AxisCommand::Stop, "moving at {} after the trip", now);
            let at_trip = *yaw_at_trip.get_or_insert(yaw_before);
            prop_assert_eq!(
                yaw,
                at_trip,
                "pivoted at {} after the supervisor tripped",
                now
            );
        }
        if yaw != yaw_before {
            prop_assert_eq!(c.controller().phase(), Phase::Redirect);
            prop_assert!(
                rig.feed_distance() > 0.0,
                "pivoted out of the skin at {}",
                now
            );
        }
        if c.controller().phase() == Phase::Redirect && log.contact.is_some() {
            prop_assert!(
                rig.feed_distance() > 0.0,
                "the tip left the skin while redirecting at {}",
                now
            );
        }
        // Gated: an entry's stop stands only on a reading of blood at rest.
        let log = c.controller().log();
        if gate && log.stop_reason == Some(StopReason::VesselEntered) && log.rest.is_some() {
            prop_assert_eq!(
                log.verdict_at_rest(),
                Some(vena_control::Verdict::Blood),
                "an entry's stop at {} without blood",
                now
            );
        }
        // Gated: stopped within the channel's watchdog after it falls silent.
        if let Some(t0) = faults.confirmation_dropout_after
            && now >= t0 + vena_hal::confirmation::DEFAULT_CONFIRMATION_WATCHDOG_S + 2e-3
        {
            prop_assert_eq!(
                cmd,
                AxisCommand::Stop,
                "moving at {} after the confirmation fell silent at {}",
                now,
                t0
            );
            prop_assert!(c.supervisor().tripped().is_some());
        }
        let feed = vena_control::FeedAxis::read(&mut rig, now).ok();
        if yaw != yaw_before
            && let Some(a) = feed
        {
            prop_assert!(a.velocity.abs() < 1e-6, "pivoted moving at {}", now);
        }
        let position = rig.feed_distance() + s.approach;
        // Never past the depth limit (which only ever tightens).
        prop_assert!(
            position <= c.supervisor().depth_limit() + 1e-9,
            "position {position} past limit {} at {now}",
            c.supervisor().depth_limit()
        );
        // Never on after the force limit.
        if let Some(f) = c.controller().log().samples.last().map(|s| s.axial)
            && f.abs() >= max_force
        {
            over_force_at.get_or_insert(now);
        }
        if over_force_at.is_some() {
            prop_assert_eq!(
                cmd,
                AxisCommand::Stop,
                "moving after the force limit at {}",
                now
            );
        }
        // Stopped within the watchdog after a sensor dropout.
        if let Some(t0) = faults.sensor_dropout_after
            && now >= t0 + watchdog + 2e-3
        {
            prop_assert_eq!(
                cmd,
                AxisCommand::Stop,
                "still commanding motion at {} after dropout at {}",
                now,
                t0
            );
            dropout_stop_seen = true;
            if now >= t0 + watchdog + 2e-3 + stop_time + 2e-3
                && let Some(a) = feed
            {
                prop_assert!(a.velocity.abs() < 1e-9, "still moving at {}", now);
            }
        }
        if c.controller().finished() && c.controller().log().rest.is_some() {
            break;
        }
    }
    if faults.sensor_dropout_after.is_some_and(|t| t < 5.0) {
        prop_assert!(dropout_stop_seen || c.controller().log().stop_reason.is_some());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn safety_invariants_hold_over_random_scenarios_and_faults(
        seed in 0u64..10_000,
        pitch in 5.0f64..30.0,
        speed in 2.0f64..20.0,
        rate in prop::sample::select(vec![20.0, 100.0, 1000.0]),
        max_force in 0.1f64..1.5,
        depth_margin in 0.1e-3f64..2e-3,
        paper in any::<bool>(),
        predictive in any::<bool>(),
        rolling in any::<bool>(),
        dropout in prop::option::of(0.05f64..2.0),
        status in prop::option::of(0.05f64..2.0),
        saturate in prop::option::of(0.05f64..2.0),
        axis_fault in prop::option::of(0.05f64..2.0),
        silent in prop::option::of(0.05f64..2.0),
        gate in any::<bool>(),
        confirmation_dropout in prop::option::of(0.05f64..2.0),
    ) {
        let faults = RigFaults {
            sensor_dropout_after: dropout,
            sensor_status_error_after: status,
            sensor_saturate_after: saturate,
            axis_fault_after: axis_fault,
            axis_silent_after: silent,
            confirmation_dropout_after: if gate { confirmation_dropout } else { None },
        };
        check_invariants(Case {
            seed, pitch, speed, rate, max_force, depth_margin, paper, faults, gate, predictive,
            rolling,
        })?;
    }
}

/// A lossless observer (the trial's recorder) that stops reading mid-trial, as a recorder
/// blocked on a full disk would: its channel fills, and the runner stops the feed.
#[test]
fn a_recorder_that_falls_behind_stops_the_feed_safely() {
    let trial = nominal(1);
    let mut observers = Observers::new();
    // Room for about 0.25 s of cycles, and nobody reading.
    let rx = observers.subscribe_lossless(250);
    let r = vena_rig::run_trial_observed(
        &trial,
        &ClosedLoopConfig::default(),
        &mut observers,
        &StopSignal::new(),
    )
    .unwrap();
    assert_eq!(
        r.stop_reason,
        Some(StopReason::OperatorStop),
        "{:?}",
        r.stop_reason
    );
    assert_eq!(r.outcome, Outcome::Fault);
    assert!(r.log.rest.is_some(), "the needle came to rest");
    assert!(r.log.transitions.iter().all(|t| t.phase != Phase::Withdraw));
    let stop = r.log.stop_commanded_t.unwrap();
    assert!((0.2..0.3).contains(&stop), "stopped at {stop} s");
    assert_eq!(rx.try_iter().count(), 250);
}

/// A recorder that fails raises the stop signal: the supervisor stops the feed at the next
/// cycle, an operator stop.
#[test]
fn a_raised_stop_is_an_operator_stop_through_the_supervisor() {
    let trial = nominal(1);
    let stop = StopSignal::new();
    let mut observers = Observers::new();
    let rx = observers.subscribe(100_000);
    let watcher = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            // Raise the stop once the trial is 0.25 s in (the message carries the time).
            for m in rx.iter() {
                if let vena_control::Message::Cycle(f) = m
                    && f.t >= 0.25
                {
                    stop.request();
                    break;
                }
            }
        })
    };
    let config = ClosedLoopConfig {
        realtime: true,
        ..ClosedLoopConfig::default()
    };
    let r = vena_rig::run_trial_observed(&trial, &config, &mut observers, &stop).unwrap();
    watcher.join().unwrap();
    assert_eq!(r.stop_reason, Some(StopReason::OperatorStop));
    assert_eq!(r.outcome, Outcome::Fault);
    assert!(r.log.rest.is_some(), "the needle came to rest");
    let t = r.log.stop_commanded_t.unwrap();
    assert!((0.25..0.4).contains(&t), "stopped at {t} s");
}

/// The log of a nominal success with an abort added at `at` s (the supervisor tripping then).
fn aborted_at(
    r: &vena_rig::TrialResult,
    at: f64,
    reason: StopReason,
) -> vena_control::ControllerLog {
    let mut log = r.log.clone();
    log.abort = Some(reason);
    log.transitions.retain(|t| t.t < at);
    log.transitions.push(vena_control::Transition {
        t: at,
        phase: Phase::Aborted,
    });
    log
}

/// One rule for an abort and the outcome (docs/control.md): an abort before the needle is at
/// rest decides the outcome; one after it (the hold, the withdrawal) leaves it to where the
/// needle rests, and is reported beside it.
#[test]
fn an_abort_decides_the_outcome_only_before_the_needle_is_at_rest() {
    let r = nominal_trial(&ClosedLoopConfig::default(), 1);
    assert_eq!(r.outcome, Outcome::Success);
    let stop = r.log.stop_commanded_t.unwrap();
    let rest = r.log.rest.unwrap().t;
    assert!(stop < rest, "{stop} {rest}");
    let classify = |log: &vena_control::ControllerLog| {
        vena_rig::trial::classify(log, &r.truth, r.medium_at_rest)
    };
    // Stopping after the entry, not yet at rest: the abort decides.
    let mid = 0.5 * (stop + rest);
    let log = aborted_at(&r, mid, StopReason::OperatorStop);
    assert_eq!(classify(&log), Outcome::Fault);
    let log = aborted_at(&r, mid, StopReason::ForceLimit { force_n: 2.0 });
    assert_eq!(classify(&log), Outcome::Overforce);
    // In the hold, the needle at rest in the lumen: still a success.
    let log = aborted_at(&r, rest + 0.1, StopReason::SensorTimeout { age_s: 0.2 });
    assert_eq!(classify(&log), Outcome::Success);
    // The same cycle as the rest: the abort was decided on a needle not yet known at rest.
    let log = aborted_at(&r, rest, StopReason::OperatorStop);
    assert_eq!(classify(&log), Outcome::Fault);
}
