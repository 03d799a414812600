//! The confirmation channel on the simulated rig: the verdicts recorded beside the force's,
//! and the gate (stop on the force, advance only on blood).

use vena_control::{
    ConfirmMode, ConfirmSettings, Outcome, Phase, StopReason, TrialEvent, TrialSettings, Verdict,
};
use vena_rig::{ClosedLoopConfig, RigFaults, SimTrial, run_trial};
use vena_sim::{InsertionOverrides, Profile};

fn nominal(seed: u64) -> SimTrial {
    let p = Profile::load("rabbit-ear").unwrap();
    let s = p.setup(&InsertionOverrides::default()).unwrap();
    SimTrial::nominal(&s, &vena_control::RobotLimits::default(), seed).unwrap()
}

fn with(mode: ConfirmMode) -> ClosedLoopConfig {
    ClosedLoopConfig {
        settings: TrialSettings {
            confirmation: Some(ConfirmSettings {
                mode,
                ..ConfirmSettings::default()
            }),
            ..TrialSettings::default()
        },
        ..ClosedLoopConfig::default()
    }
}

fn phases(r: &vena_rig::TrialResult) -> Vec<Phase> {
    r.log.transitions.iter().map(|t| t.phase).collect()
}

#[test]
fn recorded_verdicts_leave_the_trial_as_it_was_and_read_blood_at_rest() {
    let plain = run_trial(&nominal(1), &ClosedLoopConfig::default()).unwrap();
    let r = run_trial(&nominal(1), &with(ConfirmMode::Record)).unwrap();
    // The force's stop and where the needle rests are the same trial's.
    assert_eq!(r.outcome, Outcome::Success);
    assert_eq!(r.log.samples, plain.log.samples);
    assert_eq!(r.log.rest, plain.log.rest);
    assert!(plain.log.confirmations.is_empty() && !plain.log.confirmation_channel);
    // 100 readings a second, air (nothing) above the skin, tissue, then blood at rest.
    let n = r.log.confirmations.len() as f64;
    let span = r.log.transitions.last().unwrap().t;
    assert!((n / span - 100.0).abs() < 2.0, "{n} readings in {span} s");
    let changes: Vec<Verdict> = r.log.verdict_changes().map(|c| c.verdict).collect();
    assert_eq!(
        &changes[..3],
        [Verdict::Unknown, Verdict::Tissue, Verdict::Blood],
        "{changes:?}"
    );
    assert_eq!(r.log.verdict_at_rest(), Some(Verdict::Blood));
    // The force falls as the outer wall ruptures: the tip is still in the wall then.
    assert_eq!(r.log.verdict_at_detection, Some(Verdict::Tissue));
    let z_blood = r
        .log
        .confirmations
        .iter()
        .find(|c| c.t >= r.log.rest.unwrap().t)
        .and_then(|c| c.value.magnitude_ohm())
        .unwrap();
    assert!(
        (1000.0..2500.0).contains(&z_blood),
        "{z_blood} ohm in blood"
    );
}

#[test]
fn the_gate_confirms_the_forces_stop_at_rest() {
    let plain = run_trial(&nominal(1), &ClosedLoopConfig::default()).unwrap();
    let r = run_trial(&nominal(1), &with(ConfirmMode::Gate)).unwrap();
    assert_eq!(r.outcome, Outcome::Success, "{:?}", r.stop_reason);
    assert_eq!(r.stop_reason, Some(StopReason::VesselEntered));
    assert_eq!(
        phases(&r),
        [
            Phase::Tare,
            Phase::Approach,
            Phase::Insertion,
            Phase::Advance,
            Phase::Confirming,
            Phase::Hold,
            Phase::Withdraw,
            Phase::Done
        ]
    );
    assert!(r.log.rejections.is_empty());
    // The same detection as the force's alone; the advance read blood before the planned
    // centre and ended the least entry advance (0.3 mm) past it, short of the force's rest.
    assert_eq!(r.log.detection, plain.log.detection);
    let (gated_rest, plain_rest) = (r.log.rest.unwrap(), plain.log.rest.unwrap());
    assert!(
        gated_rest.position < plain_rest.position - 0.1e-3,
        "{gated_rest:?} {plain_rest:?}"
    );
    let first_blood = r
        .log
        .confirmations
        .iter()
        .find(|c| c.verdict == Verdict::Blood)
        .unwrap();
    assert!(first_blood.t < r.log.stop_commanded_t.unwrap());
    assert_eq!(r.medium_at_rest, Some(vena_model::path::Medium::Lumen));
    // The blood reading at rest came within one reading period (10 ms) of the rest.
    let rest = r.log.rest.unwrap().t;
    let hold = r
        .log
        .transitions
        .iter()
        .find(|t| t.phase == Phase::Hold)
        .unwrap()
        .t;
    assert!((0.0..=0.011).contains(&(hold - rest)), "{rest} {hold}");
    assert_eq!(r.log.verdict_at_rest(), Some(Verdict::Blood));
}

#[test]
fn a_silent_channel_aborts_a_gated_trial_not_a_recorded_one() {
    let faults = RigFaults {
        confirmation_dropout_after: Some(0.3),
        ..RigFaults::default()
    };
    let gated = ClosedLoopConfig {
        faults,
        ..with(ConfirmMode::Gate)
    };
    let r = run_trial(&nominal(1), &gated).unwrap();
    let Some(StopReason::ConfirmationTimeout { age_s }) = r.stop_reason else {
        panic!("{:?}", r.stop_reason);
    };
    assert!(age_s > 0.1 && age_s < 0.112, "{age_s}");
    assert_eq!(r.outcome, Outcome::Fault);
    let t = r.log.stop_commanded_t.unwrap();
    assert!((0.39..0.4).contains(&t), "stopped at {t} s");
    // Recorded only: the force goes on alone, the outcome as without a channel.
    let recorded = ClosedLoopConfig {
        faults,
        ..with(ConfirmMode::Record)
    };
    let r = run_trial(&nominal(1), &recorded).unwrap();
    assert_eq!(r.outcome, Outcome::Success);
}

#[test]
fn the_runner_publishes_each_verdict_change() {
    let trial = nominal(1);
    let mut observers = vena_control::Observers::new();
    let rx = observers.subscribe(1_000_000);
    let r = vena_rig::run_trial_observed(
        &trial,
        &with(ConfirmMode::Record),
        &mut observers,
        &vena_control::StopSignal::new(),
    )
    .unwrap();
    let mut verdicts = Vec::new();
    let mut readings = 0;
    for m in rx.try_iter() {
        match m {
            vena_control::Message::Event(TrialEvent::Verdict(c)) => verdicts.push(c),
            vena_control::Message::Cycle(f) => readings += usize::from(f.confirmation.is_some()),
            _ => {}
        }
    }
    let logged: Vec<_> = r.log.verdict_changes().collect();
    assert_eq!(verdicts, logged);
    assert_eq!(readings, r.log.confirmations.len());
}

/// Gated, a stop in the wall is rejected and the insertion resumes: the trial's outcome is
/// where the needle rests at the end (the rig notes its truth at the latest rest after a
/// forward stop, not at the first). Stopped on the detection (no entry advance), the nominal
/// subject's tip rests in the wall, reads tissue, and the resumed insertion stops in blood.
#[test]
fn a_resumed_insertion_is_judged_where_it_rests_last() {
    let stop_on_detection = |mode| {
        let mut c = with(mode);
        c.settings.entry_advance = (0.0, 0.0);
        c
    };
    let recorded = run_trial(&nominal(1), &stop_on_detection(ConfirmMode::Record)).unwrap();
    assert_eq!(
        recorded.outcome,
        Outcome::FalseStop,
        "{:?}",
        recorded.medium_at_rest
    );
    assert_eq!(recorded.log.verdict_at_rest(), Some(Verdict::Tissue));
    let trial = nominal(1);
    let config = stop_on_detection(ConfirmMode::Gate);
    let mut rig = trial.rig(&config);
    let r = vena_control::run_trial(
        &mut rig,
        &mut vena_control::ManualClock::new(),
        &trial.runner_config(&config),
        &mut vena_control::Observers::new(),
        &vena_control::StopSignal::new(),
    )
    .unwrap();
    assert_eq!(r.log.rejections.len(), 1, "{:?}", r.log.rejections);
    assert_eq!(r.log.stop_reason, Some(StopReason::VesselEntered));
    let rest = rig.truth_at_rest().unwrap();
    assert_eq!(rest.medium, Some(vena_model::path::Medium::Lumen));
    // Noted where the needle rests last: past the rejected stop.
    let rejected_at = r.log.rejections[0].position - trial.approach;
    assert!(
        rest.feed > rejected_at + 1e-4,
        "{} {rejected_at}",
        rest.feed
    );
    let gated = run_trial(&nominal(1), &config).unwrap();
    assert_eq!(gated.outcome, Outcome::Success);
    assert_eq!(gated.log.verdict_at_rest(), Some(Verdict::Blood));
}
