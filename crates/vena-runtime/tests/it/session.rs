//! The session: a trial on the simulated rig recorded as its report says, and a cohort's
//! attempts recorded live from the runner's messages through one queue, with the same results
//! as without recording.

use std::sync::Arc;

use vena_control::StopSignal;
use vena_rig::{ClosedLoopConfig, SimTrial, run_trial};
use vena_runtime::{CohortAttempt, RecordQueue, Recording, Session, SimRun, Source};
use vena_sim::{InsertionOverrides, Profile};
use vena_store::{Store, TrialFilter, TrialKind};

/// `value` as a record keeps it (the store's number rule).
fn kept(value: &impl serde::Serialize) -> serde_json::Value {
    vena_store::echoed(value).unwrap()
}

/// The subject of `seed` of rabbit-ear, prepared.
fn sim(seed: u64) -> SimRun {
    let profile = Profile::load("rabbit-ear").unwrap();
    let setup = profile.setup(&InsertionOverrides::default()).unwrap();
    SimRun::prepare(&profile, &setup, seed, ClosedLoopConfig::default()).unwrap()
}

#[test]
fn a_recorded_trial_is_its_report() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("t.db")).unwrap();
    let run = sim(3);
    let alone = run_trial(&run.trial, &run.config).unwrap();
    let recording = Recording::Store {
        store,
        label: Some("session test".into()),
    };
    let report = Session::new(
        Source::Sim(Box::new(run.clone())),
        recording,
        StopSignal::new(),
    )
    .run()
    .unwrap();
    // Recording changes nothing of the trial.
    assert_eq!(report.sim(), Some(&alone));
    assert_eq!(report.outcome, alone.outcome);
    assert!(report.record_error.is_none());
    let id = report.trial_id.unwrap();
    let store = Store::open(&dir.path().join("t.db")).unwrap();
    let shown = store.show(id).unwrap();
    assert_eq!(shown.row.label.as_deref(), Some("session test"));
    assert_eq!(shown.row.kind, TrialKind::Run);
    assert_eq!(shown.config, run.config());
    assert_eq!(
        shown.row.outcome,
        Some(vena_runtime::trial_outcome(report.outcome))
    );
    // The store keeps numbers by the one number rule (12 significant digits): compare
    // both sides as the record keeps them.
    assert_eq!(kept(&shown.metrics), kept(&Some(&report.metrics)));
    // The record's events are the runner's, as the report lists them from the log.
    assert_eq!(kept(&shown.events), kept(&report.events));
    assert!(report.events.len() >= 4, "{:?}", report.events);
    let samples = store.samples(id).unwrap();
    assert_eq!(samples.len(), report.log().samples.len());
}

/// A cohort's attempts, queued on one writer while they run in parallel: every one is recorded
/// whole, of kind `cohort`, with its subject and attempt, and each result is the one without
/// recording.
#[test]
fn attempts_on_a_queue_are_recorded_live_and_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let queue = RecordQueue::start(Store::open(&dir.path().join("c.db")).unwrap()).unwrap();
    let base = sim(0);
    let attempts: Vec<SimRun> = (0..6u64)
        .map(|i| {
            let s = sim(i + 1);
            let trial = SimTrial {
                scenario: Arc::clone(&s.trial.scenario),
                ..s.trial.clone()
            };
            SimRun::of_trial(
                &s.profile,
                trial,
                base.config.clone(),
                s.target,
                Some(CohortAttempt {
                    seed: 7,
                    subject: i,
                    attempt: 1,
                    retries: 0,
                }),
            )
        })
        .collect();
    let reports: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = attempts
            .iter()
            .map(|a| {
                let (a, queue) = (a.clone(), queue.clone());
                scope.spawn(move || {
                    Session::new(
                        Source::Sim(Box::new(a)),
                        Recording::Queue(queue),
                        StopSignal::new(),
                    )
                    .run()
                    .unwrap()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(queue.close().unwrap(), attempts.len());
    let store = Store::open(&dir.path().join("c.db")).unwrap();
    let rows = store.list(&TrialFilter::default()).unwrap();
    assert_eq!(rows.len(), attempts.len());
    for (a, report) in attempts.iter().zip(&reports) {
        let alone = run_trial(&a.trial, &a.config).unwrap();
        assert_eq!(report.sim(), Some(&alone));
        let label = format!(
            "cohort seed 7 subject {} attempt 1",
            a.cohort.unwrap().subject
        );
        let row = rows
            .iter()
            .find(|r| r.label.as_deref() == Some(label.as_str()))
            .unwrap();
        assert_eq!(row.kind, TrialKind::Cohort);
        let shown = store.show(row.id).unwrap();
        assert_eq!(shown.config.subject, a.cohort.map(|c| c.subject));
        assert_eq!(shown.config.seed, Some(7));
        assert_eq!(kept(&shown.metrics), kept(&Some(&report.metrics)));
        assert_eq!(kept(&shown.events), kept(&report.events));
        // Every sample, from the frames that carry one (the recorder is sent no other), with
        // its time and force, and a depth: those before the skin's contact too.
        let recorded = store.samples(row.id).unwrap();
        assert_eq!(recorded.len(), alone.log.samples.len());
        for (r, l) in recorded.iter().zip(&alone.log.samples) {
            assert!((r.t_s - l.t).abs() < 1e-9, "{} vs {}", r.t_s, l.t);
            assert!((r.fz_n - l.axial).abs() < 1e-9, "{} vs {}", r.fz_n, l.axial);
            assert!(r.depth_mm.is_some(), "sample at {} s has no depth", r.t_s);
        }
    }
}
