//! A trial's batches: its events go with its samples; depths known later reach their samples.

use vena_store::{EventKind, Store};

use super::{meta, sample};

#[test]
fn events_go_into_the_batch_with_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    let id = w.id();
    w.push(sample(0)).unwrap();
    w.event(&crate::event(0.0, EventKind::Contact)).unwrap();
    let reader = Store::open_read_only(&db).unwrap();
    let seen = |r: &Store| {
        (
            r.samples(id).unwrap().len(),
            r.show(id).unwrap().events.len(),
        )
    };
    assert_eq!(seen(&reader), (0, 0), "nothing before the batch");
    w.flush().unwrap();
    assert_eq!(seen(&reader), (1, 1), "the sample and the event together");
    // Killed now: what was flushed stays.
    w.event(&crate::event(0.1, EventKind::Detection)).unwrap();
    w.flush().unwrap();
    std::mem::forget(w);
    assert_eq!(seen(&reader), (1, 2));
}
#[test]
fn depths_set_later_reach_written_and_buffered_samples() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    let id = w.id();
    let bare = |i| vena_store::RecordedSample {
        depth_mm: None,
        ..sample(i)
    };
    w.push(bare(0)).unwrap();
    w.push(bare(1)).unwrap();
    w.flush().unwrap();
    assert_eq!(w.next_seq(), 2);
    w.push(bare(2)).unwrap();
    w.set_depths([(0, -0.3), (1, -0.2), (2, -0.1), (7, 1.0)]);
    w.push(sample(3)).unwrap();
    w.finish(None, None).unwrap();
    let depths: Vec<Option<f64>> = store
        .samples(id)
        .unwrap()
        .iter()
        .map(|s| s.depth_mm)
        .collect();
    assert_eq!(depths, [Some(-0.3), Some(-0.2), Some(-0.1), Some(0.03)]);
}
