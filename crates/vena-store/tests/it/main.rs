//! Tests of the trial store: opening, refusing, upgrading, recording, reading while locked.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

use std::borrow::Cow;

use rusqlite::Connection;
use vena_store::{RecordedSample, Store, StoreError, TrialKind, TrialMeta, TrialStatus};

fn meta() -> TrialMeta {
    TrialMeta {
        kind: TrialKind::Run,
        label: None,
        profile: Some("rabbit-ear".into()),
        config: serde_json::json!({ "seed": 1, "rate_hz": 20.0 }),
    }
}

fn sample(i: usize) -> RecordedSample {
    RecordedSample {
        t_s: i as f64 * 0.05,
        depth_mm: Some(i as f64 * 0.01),
        fz_n: 0.01 * i as f64,
        phase: Some("insertion".into()),
    }
}

#[test]
fn a_new_database_records_a_complete_trial() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    assert_eq!(store.version().unwrap(), 2);
    let mut w = store.begin_trial(&meta()).unwrap();
    for i in 0..100 {
        w.push(sample(i)).unwrap();
    }
    w.event(1.0, "detection", &serde_json::json!({ "force_n": 0.2 }))
        .unwrap();
    let id = w.id();
    w.finish(
        Some("success"),
        &serde_json::json!({ "peak_force_n": 0.23 }),
    )
    .unwrap();
    let rows = store.list(None).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].status, TrialStatus::Complete);
    assert_eq!(rows[0].samples, 100);
    assert_eq!(rows[0].outcome.as_deref(), Some("success"));
    let s = store.show(id).unwrap();
    assert_eq!(s.events.len(), 1);
    assert_eq!(s.metrics.unwrap()["peak_force_n"], 0.23);
    assert_eq!(
        s.software_version.as_deref(),
        Some(env!("CARGO_PKG_VERSION"))
    );
    let samples = store.samples(id).unwrap();
    assert_eq!(samples[42], sample(42));
    assert_eq!(store.list(Some("success")).unwrap().len(), 1);
    assert_eq!(store.list(Some("back_wall")).unwrap().len(), 0);
    store.delete(id).unwrap();
    assert!(matches!(store.delete(id), Err(StoreError::NoTrial(_))));
    assert!(matches!(store.samples(id), Err(StoreError::NoTrial(_))));
    let n: i64 = Connection::open(&db)
        .unwrap()
        .query_row("SELECT COUNT(*) FROM samples", [], |r| r.get(0))
        .unwrap();
    assert_eq!(n, 0, "samples go with their trial");
}

#[test]
fn a_foreign_or_corrupt_file_is_refused_and_left_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.db");
    std::fs::write(&text, b"these are my notes, not a database\n").unwrap();
    let e = Store::open(&text).unwrap_err();
    assert!(matches!(e, StoreError::NotADatabase { .. }), "{e}");
    assert!(e.to_string().contains("left untouched"));
    assert_eq!(
        std::fs::read(&text).unwrap(),
        b"these are my notes, not a database\n"
    );

    let other = dir.path().join("other.db");
    Connection::open(&other)
        .unwrap()
        .execute_batch("CREATE TABLE accounts (id INTEGER); INSERT INTO accounts VALUES (1);")
        .unwrap();
    let before = std::fs::read(&other).unwrap();
    let e = Store::open(&other).unwrap_err();
    assert!(matches!(e, StoreError::Foreign { .. }), "{e}");
    assert_eq!(std::fs::read(&other).unwrap(), before);

    let newer = dir.path().join("newer.db");
    Store::open(&newer).unwrap();
    Connection::open(&newer)
        .unwrap()
        .pragma_update(None, "user_version", 99)
        .unwrap();
    assert!(matches!(
        Store::open(&newer).unwrap_err(),
        StoreError::TooNew { found: 99, .. }
    ));

    // A damaged file: the header is SQLite's, the pages are garbage.
    let broken = dir.path().join("broken.db");
    let mut bytes = b"SQLite format 3\0".to_vec();
    bytes.extend(std::iter::repeat_n(0xA5u8, 8192));
    std::fs::write(&broken, &bytes).unwrap();
    let e = Store::open(&broken).unwrap_err();
    assert!(
        matches!(e, StoreError::Corrupt { .. } | StoreError::Sqlite { .. }),
        "{e}"
    );
    assert_eq!(std::fs::read(&broken).unwrap(), bytes);
}

#[test]
fn an_older_database_is_upgraded() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("v1.db");
    {
        let c = Connection::open(&db).unwrap();
        c.pragma_update(None, "application_id", vena_store::APPLICATION_ID)
            .unwrap();
        c.execute_batch(
            "CREATE TABLE trials (id INTEGER PRIMARY KEY, started_at TEXT NOT NULL, finished_at TEXT,
              status TEXT NOT NULL CHECK (status IN ('running', 'complete', 'interrupted')), pid INTEGER,
              kind TEXT NOT NULL, label TEXT, profile TEXT, config_json TEXT NOT NULL, outcome TEXT,
              metrics_json TEXT);
             CREATE TABLE samples (trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
              seq INTEGER NOT NULL, t_s REAL NOT NULL, depth_mm REAL, fz_n REAL NOT NULL, phase TEXT,
              PRIMARY KEY (trial_id, seq)) WITHOUT ROWID;
             INSERT INTO trials (started_at, status, kind, config_json, outcome)
              VALUES ('2026-01-01T00:00:00Z', 'complete', 'run', '{}', 'success');
             PRAGMA user_version = 1;",
        )
        .unwrap();
    }
    let store = Store::open(&db).unwrap();
    assert_eq!(store.version().unwrap(), 2);
    let rows = store.list(None).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(store.show(rows[0].id).unwrap().events, vec![]);
}

#[test]
fn a_trial_left_running_by_a_dead_process_is_interrupted_with_its_batches() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    for i in 0..50 {
        w.push(sample(i)).unwrap();
    }
    w.flush().unwrap();
    let id = w.id();
    std::mem::forget(w); // as if the process died here
    assert_eq!(store.list(None).unwrap()[0].status, TrialStatus::Running);
    // Another process's trial, that process gone.
    Connection::open(&db)
        .unwrap()
        .execute("UPDATE trials SET pid = 2147483646 WHERE id = ?1", [id])
        .unwrap();
    let rows = store.list(None).unwrap();
    assert_eq!(rows[0].status, TrialStatus::Interrupted);
    assert_eq!(rows[0].samples, 50);
    assert_eq!(store.list(Some("interrupted")).unwrap().len(), 1);
}

#[test]
fn the_list_reads_while_a_trial_holds_the_write_lock() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    let w = store.begin_trial(&meta()).unwrap();
    w.finish(Some("success"), &serde_json::json!({})).unwrap();
    let writer = Connection::open(&db).unwrap();
    writer.execute_batch("BEGIN IMMEDIATE; INSERT INTO trials (started_at, status, kind, config_json) VALUES ('x', 'running', 'run', '{}');").unwrap();
    let reader = Store::open(&db).unwrap();
    assert_eq!(
        reader.list(None).unwrap().len(),
        1,
        "sees the committed trial"
    );
    writer.execute_batch("COMMIT").unwrap();
    assert_eq!(reader.list(None).unwrap().len(), 2);
}

#[test]
fn imports_are_complete_trials_with_their_label() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let samples: Vec<_> = (0..10).map(sample).collect();
    let id = store.import("phantom 3", "trace.csv", &samples).unwrap();
    let row = &store.list(Some("phantom 3")).unwrap()[0];
    assert_eq!((row.id, row.samples, row.kind.as_str()), (id, 10, "import"));
    assert_eq!(store.samples(id).unwrap(), samples);
}

#[test]
fn a_recorded_phase_borrows_the_controllers_name() {
    const PHASE: &str = "insertion";
    let s = RecordedSample {
        t_s: 0.0,
        depth_mm: None,
        fz_n: 0.1,
        phase: Some(PHASE.into()),
    };
    assert!(
        matches!(&s.phase, Some(Cow::Borrowed(p)) if std::ptr::eq(*p, PHASE)),
        "no allocation per sample"
    );
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    w.push(s.clone()).unwrap();
    let id = w.id();
    w.finish(None, &serde_json::json!({})).unwrap();
    assert_eq!(store.samples(id).unwrap(), vec![s]);
}
