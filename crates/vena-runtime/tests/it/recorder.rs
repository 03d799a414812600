//! The recorder writes what the runner publishes, and a failing store raises the stop.

use std::time::{Duration, Instant};

use vena_control::{
    AxisCommand, AxisMark, CycleFrame, FrameSample, Message, Observers, Phase, StopSignal,
    TrialEvent, Wrench,
};
use vena_runtime::Recorder;
use vena_store::{Store, TrialKind, TrialMeta};

fn meta() -> TrialMeta {
    TrialMeta {
        kind: TrialKind::Run,
        label: Some("recorder test".into()),
        profile: None,
        config: vena_store::TrialConfig::default(),
    }
}

fn frame(t: f64, fz: f64) -> Message {
    Message::Cycle(CycleFrame {
        t,
        sample: Some(FrameSample {
            t,
            wrench: Wrench {
                force: [0.0, 0.0, fz],
                ..Wrench::default()
            },
            phase: Phase::Insertion,
        }),
        position: Some(t * 1e-2),
        velocity: Some(1e-2),
        feed: Some(t * 1e-2),
        depth: Some(t * 1e-2 * 0.5),
        command: AxisCommand::Velocity(1e-2),
        phase: Phase::Insertion,
        confirmation: None,
    })
}

/// A recorder on a new store `t.db` in a temporary folder, subscribed to fresh observers.
fn start() -> (tempfile::TempDir, Observers, StopSignal, Recorder) {
    let dir = tempfile::tempdir().unwrap();
    let mut observers = Observers::new();
    let stop = StopSignal::new();
    let store = Store::open(&dir.path().join("t.db")).unwrap();
    let recorder = Recorder::start(store, meta(), &mut observers, stop.clone()).unwrap();
    (dir, observers, stop, recorder)
}

#[test]
fn records_samples_events_and_the_outcome() {
    let (dir, mut observers, stop, recorder) = start();
    let path = dir.path().join("t.db");
    let id = recorder
        .id()
        .expect("a recorder started on a store has its id");
    assert!(
        observers.publish(Message::Event(TrialEvent::Contact(AxisMark {
            t: 0.0,
            position: 0.0,
        })))
    );
    for k in 0..500 {
        assert!(observers.publish(frame(k as f64 * 1e-3, 0.1)));
    }
    assert!(observers.publish(Message::End {
        t: 0.5,
        phase: Phase::Done,
    }));
    recorder
        .finish(
            Some(vena_control::Outcome::Success),
            vena_store::TrialMetrics {
                samples: Some(500),
                ..vena_store::TrialMetrics::empty()
            },
        )
        .unwrap();
    assert!(!stop.requested());
    let store = Store::open(&path).unwrap();
    let samples = store.samples(id).unwrap();
    assert_eq!(samples.len(), 500);
    assert!((samples[250].depth_mm.unwrap() - 1.25).abs() < 1e-9);
    let summary = store.show(id).unwrap();
    assert_eq!(
        summary.events,
        [vena_store::Event::Contact {
            t_s: 0.0,
            axis_mm: 0.0
        }]
    );
    assert_eq!(summary.metrics.unwrap().samples, Some(500));
}

#[test]
fn a_store_that_fails_mid_trial_raises_the_stop_and_reports_the_error() {
    let (dir, mut observers, stop, recorder) = start();
    let path = dir.path().join("t.db");
    for k in 0..10 {
        observers.publish(frame(k as f64 * 1e-3, 0.1));
    }
    // Another process breaks the database under the recorder (a full disk would do the same).
    let other = rusqlite::Connection::open(&path).unwrap();
    other.busy_timeout(Duration::from_secs(5)).unwrap();
    other.execute_batch("DROP TABLE samples;").unwrap();
    // The recorder's next batch (at most 100 ms old) fails: the stop is raised.
    let started = Instant::now();
    let mut k = 10;
    while !stop.requested() && started.elapsed() < Duration::from_secs(3) {
        observers.publish(frame(k as f64 * 1e-3, 0.1));
        k += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(stop.requested(), "the recorder did not raise the stop");
    observers.publish(Message::End {
        t: 1.0,
        phase: Phase::Aborted,
    });
    let err = recorder
        .finish(None, vena_store::TrialMetrics::failed("broken".into()))
        .expect_err("the failure is reported");
    assert!(
        err.to_string().contains("samples") || format!("{err:?}").contains("samples"),
        "{err:?}"
    );
}
