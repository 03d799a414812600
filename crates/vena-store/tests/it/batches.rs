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
    w.event(
        0.0,
        EventKind::Contact,
        &serde_json::json!({ "axis_mm": 1.0 }),
    )
    .unwrap();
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
    w.event(0.1, EventKind::Detection, &serde_json::json!({}))
        .unwrap();
    w.flush().unwrap();
    std::mem::forget(w);
    assert_eq!(seen(&reader), (1, 2));
}
