//! Tests of the trial store: opening, refusing, upgrading, recording, reading while locked.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod batches;
mod concurrent;
mod migrate;
mod open;
mod read_only;

use std::borrow::Cow;

use rusqlite::Connection;
use vena_store::{
    EventKind, RecordedSample, Store, StoreError, TrialFilter, TrialKind, TrialMeta, TrialOutcome,
    TrialStatus,
};

fn all() -> TrialFilter {
    TrialFilter::default()
}

fn meta() -> TrialMeta {
    TrialMeta {
        kind: TrialKind::Run,
        label: None,
        profile: Some("rabbit-ear".into()),
        config: vena_store::TrialConfig {
            seed: Some(1),
            rate_hz: Some(20.0),
            ..vena_store::TrialConfig::default()
        },
    }
}

fn sample(i: usize) -> RecordedSample {
    RecordedSample {
        t_s: i as f64 * 0.05,
        depth_mm: Some(i as f64 * 0.01),
        fz_n: 0.01 * i as f64,
        phase: Some("insertion".into()),
        fx_n: Some(-0.001 * i as f64),
        fy_n: Some(0.002 * i as f64),
        tx_nmm: Some(0.1),
        ty_nmm: Some(-0.2),
        tz_nmm: Some(i as f64 * 1e-3),
        axis_mm: Some(2.0 + i as f64 * 0.5),
        command_mm_s: Some(if i < 3 { 10.0 } else { 0.0 }),
    }
}

#[test]
fn a_new_database_records_a_complete_trial() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    assert_eq!(store.version().unwrap(), 5);
    let mut w = store.begin_trial(&meta()).unwrap();
    for i in 0..100 {
        w.push(sample(i)).unwrap();
    }
    w.event(&crate::event(1.0, EventKind::Detection)).unwrap();
    let id = w.id();
    w.finish(Some(TrialOutcome::Success), Some(&crate::peak(0.23)))
        .unwrap();
    let rows = store.list(&all()).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].status, TrialStatus::Complete);
    assert_eq!(rows[0].samples, 100);
    assert_eq!(rows[0].outcome, Some(TrialOutcome::Success));
    assert_eq!(rows[0].kind, TrialKind::Run);
    let s = store.show(id).unwrap();
    assert_eq!(s.events.len(), 1);
    assert_eq!(s.events[0].kind(), Some(EventKind::Detection));
    assert_eq!(s.metrics.unwrap().peak_force_n, Some(0.23));
    assert_eq!(
        s.software_version.as_deref(),
        Some(env!("CARGO_PKG_VERSION"))
    );
    let samples = store.samples(id).unwrap();
    assert_eq!(samples[42], sample(42));
    let outcome = |o| TrialFilter {
        outcome: Some(o),
        ..all()
    };
    assert_eq!(
        store.list(&outcome(TrialOutcome::Success)).unwrap().len(),
        1
    );
    assert_eq!(
        store.list(&outcome(TrialOutcome::BackWall)).unwrap().len(),
        0
    );
    // An entry the confirmation channel did not confirm: its own outcome, listed by it, with
    // the channel's verdict among the events.
    let mut w = store.begin_trial(&meta()).unwrap();
    w.event(&crate::event(1.0, EventKind::Confirmation))
        .unwrap();
    let unconfirmed = w.id();
    w.finish(Some(TrialOutcome::Unconfirmed), None).unwrap();
    let rows = store.list(&outcome(TrialOutcome::Unconfirmed)).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].id, unconfirmed);
    assert_eq!(
        "unconfirmed".parse::<TrialOutcome>(),
        Ok(TrialOutcome::Unconfirmed)
    );
    let s = store.show(unconfirmed).unwrap();
    assert_eq!(s.events, [crate::event(1.0, EventKind::Confirmation)]);
    store.delete(unconfirmed).unwrap();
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
    assert_eq!(store.version().unwrap(), 5);
    let rows = store.list(&all()).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].outcome, Some(TrialOutcome::Success));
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
    assert_eq!(store.list(&all()).unwrap()[0].status, TrialStatus::Running);
    // A trial of an older vena (no lock file: told by its process id), that process gone.
    std::fs::remove_file(format!("{}-trial-{id}.lock", db.display())).unwrap();
    Connection::open(&db)
        .unwrap()
        .execute("UPDATE trials SET pid = 2147483646 WHERE id = ?1", [id])
        .unwrap();
    let rows = store.list(&all()).unwrap();
    assert_eq!(rows[0].status, TrialStatus::Interrupted);
    assert_eq!(rows[0].samples, 50);
}

#[test]
fn the_list_reads_while_a_trial_holds_the_write_lock() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    let w = store.begin_trial(&meta()).unwrap();
    w.finish(Some(TrialOutcome::Success), None).unwrap();
    let writer = Connection::open(&db).unwrap();
    writer.execute_batch("BEGIN IMMEDIATE; INSERT INTO trials (started_at, status, kind, config_json) VALUES ('x', 'running', 'run', '{}');").unwrap();
    let reader = Store::open(&db).unwrap();
    assert_eq!(
        reader.list(&all()).unwrap().len(),
        1,
        "sees the committed trial"
    );
    writer.execute_batch("COMMIT").unwrap();
    assert_eq!(reader.list(&all()).unwrap().len(), 2);
}

#[test]
fn imports_are_complete_trials_with_their_label() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let samples: Vec<_> = (0..10).map(sample).collect();
    let id = store.import("phantom 3", "trace.csv", &samples).unwrap();
    let label = TrialFilter {
        label: Some("phantom 3".into()),
        ..all()
    };
    let row = &store.list(&label).unwrap()[0];
    assert_eq!((row.id, row.samples, row.kind), (id, 10, TrialKind::Import));
    assert_eq!(
        store.samples(id).unwrap(),
        samples.iter().map(recorded).collect::<Vec<_>>()
    );
}

/// `s` as the store keeps it: each number to a record's digits (`vena_store::numbers`).
fn recorded(s: &RecordedSample) -> RecordedSample {
    let e = |x: Option<f64>| x.map(vena_store::echo);
    RecordedSample {
        t_s: vena_store::echo(s.t_s),
        depth_mm: e(s.depth_mm),
        fz_n: vena_store::echo(s.fz_n),
        phase: s.phase.clone(),
        fx_n: e(s.fx_n),
        fy_n: e(s.fy_n),
        tx_nmm: e(s.tx_nmm),
        ty_nmm: e(s.ty_nmm),
        tz_nmm: e(s.tz_nmm),
        axis_mm: e(s.axis_mm),
        command_mm_s: e(s.command_mm_s),
    }
}

/// Issue 26 item 16: the store holds what a run prints (0.4, not 0.39999999999999997), in its
/// samples, its events and its JSON columns; an exported CSV read back is the record.
#[test]
fn the_store_holds_numbers_as_they_are_printed() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let noisy = RecordedSample {
        t_s: 0.15000000000000002,
        fz_n: -0.000000000000000001734723475976807,
        depth_mm: Some(0.39999999999999997),
        ..RecordedSample::default()
    };
    let meta = TrialMeta {
        kind: TrialKind::Run,
        label: None,
        profile: None,
        config: vena_store::TrialConfig {
            speed_mm_s: Some(0.6000000000000001),
            ..vena_store::TrialConfig::default()
        },
    };
    let mut w = store.begin_trial(&meta).unwrap();
    w.push(noisy).unwrap();
    w.event(&vena_store::Event::Detection {
        t_s: 0.39999999999999997,
        axis_mm: None,
        force_n: 0.3,
        peak_force_n: 0.85,
        peak_t_s: 0.2,
        drop_pct: 64.70588235294117,
    })
    .unwrap();
    let id = w.id();
    w.finish(
        None,
        Some(&vena_store::TrialMetrics {
            overshoot_mm: Some(-1.1535911115245767e-13),
            ..vena_store::TrialMetrics::empty()
        }),
    )
    .unwrap();
    let s = &store.samples(id).unwrap()[0];
    assert_eq!((s.t_s, s.fz_n, s.depth_mm), (0.15, 0.0, Some(0.4)));
    let t = store.show(id).unwrap();
    assert_eq!(t.config.speed_mm_s, Some(0.6));
    assert_eq!(t.metrics.unwrap().overshoot_mm, Some(0.0));
    assert_eq!(t.events[0].t_s(), 0.4);
    match &t.events[0] {
        vena_store::Event::Detection { drop_pct, .. } => assert_eq!(*drop_pct, 64.7058823529),
        other => panic!("{other:?}"),
    }
    let csv = vena_store::samples_csv(&store.samples(id).unwrap());
    assert_eq!(csv, "t_s,depth_mm,fz_n,phase\n0.15,0.4,0,\n");
}

/// Issue 26 item 5: the exports are written as read, and the same as the samples in memory
/// would give; `list_page` pages the list newest first.
#[test]
fn streamed_exports_are_the_record_and_the_list_pages() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let samples: Vec<_> = (0..50).map(sample).collect();
    let id = store.import("a", "trace.csv", &samples).unwrap();
    let mut csv = Vec::new();
    vena_store::write_samples_csv(&store, id, &mut csv).unwrap();
    assert_eq!(
        String::from_utf8(csv).unwrap(),
        vena_store::samples_csv(&store.samples(id).unwrap())
    );
    for pretty in [false, true] {
        let mut json = Vec::new();
        let export = vena_store::TrialExport {
            id,
            trial: None,
            samples: vena_store::StoredSamples::new(&store, id),
        };
        vena_store::write_trial_json(&export, pretty, &mut json).unwrap();
        let text = String::from_utf8(json).unwrap();
        let whole = serde_json::json!({ "id": id, "samples": store.samples(id).unwrap() });
        assert_eq!(
            serde_json::from_str::<serde_json::Value>(&text).unwrap(),
            whole
        );
        if pretty {
            assert_eq!(text, serde_json::to_string_pretty(&whole).unwrap() + "\n");
        }
    }
    let empty = store.import("b", "none.csv", &[]).unwrap();
    let mut json = Vec::new();
    let export = vena_store::TrialExport {
        id: empty,
        trial: None,
        samples: vena_store::StoredSamples::new(&store, empty),
    };
    vena_store::write_trial_json(&export, true, &mut json).unwrap();
    assert_eq!(
        String::from_utf8(json).unwrap(),
        format!("{{\n  \"id\": {empty},\n  \"samples\": []\n}}\n")
    );
    // A trial that is not there: the store's error, not a write error.
    let export = vena_store::TrialExport {
        id: 99,
        trial: None,
        samples: vena_store::StoredSamples::new(&store, 99),
    };
    assert!(matches!(
        vena_store::write_trial_json(&export, false, &mut Vec::new()),
        Err(vena_store::ExportError::Store(StoreError::NoTrial(99)))
    ));
    assert!(matches!(
        vena_store::write_samples_csv(&store, 99, &mut Vec::new()),
        Err(vena_store::ExportError::Store(StoreError::NoTrial(99)))
    ));
    // Pages: newest first, each below the last id of the one before.
    let more: Vec<i64> = (0..5)
        .map(|i| store.import(&format!("p{i}"), "x", &[]).unwrap())
        .collect();
    let first = store.list_page(&all(), None, Some(3)).unwrap();
    assert_eq!(
        first.iter().map(|r| r.id).collect::<Vec<_>>(),
        [more[4], more[3], more[2]]
    );
    let rest = store
        .list_page(&all(), Some(first[2].id), Some(100))
        .unwrap();
    assert_eq!(
        rest.iter().map(|r| r.id).collect::<Vec<_>>(),
        [more[1], more[0], empty, id]
    );
}

/// A store with three finished trials: (run, rabbit-ear, success), (cohort, rabbit-ear,
/// false_stop, labelled), (cohort, paper-ansys, success, labelled), and an import.
fn three_trials_and_an_import(store: &Store) -> [i64; 4] {
    let trial = |kind, profile: &str, label: Option<&str>, outcome| {
        let w = store
            .begin_trial(&TrialMeta {
                kind,
                label: label.map(str::to_string),
                profile: Some(profile.into()),
                config: vena_store::TrialConfig::default(),
            })
            .unwrap();
        let id = w.id();
        w.finish(Some(outcome), None).unwrap();
        id
    };
    let a = trial(TrialKind::Run, "rabbit-ear", None, TrialOutcome::Success);
    let b = trial(
        TrialKind::Cohort,
        "rabbit-ear",
        Some("it's 100% a label"),
        TrialOutcome::FalseStop,
    );
    let c = trial(
        TrialKind::Cohort,
        "paper-ansys",
        Some("cohort seed 1"),
        TrialOutcome::Success,
    );
    let d = store.import("phantom", "x.csv", &[sample(0)]).unwrap();
    [a, b, c, d]
}

#[test]
fn the_list_filters_combine_on_typed_fields() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let [a, b, c, d] = three_trials_and_an_import(&store);
    let ids =
        |f: TrialFilter| -> Vec<i64> { store.list(&f).unwrap().iter().map(|r| r.id).collect() };
    assert_eq!(ids(all()), vec![d, c, b, a], "newest first");
    let kind = |k| TrialFilter {
        kind: Some(k),
        ..all()
    };
    assert_eq!(ids(kind(TrialKind::Cohort)), vec![c, b]);
    assert_eq!(ids(kind(TrialKind::Import)), vec![d]);
    let success = TrialFilter {
        outcome: Some(TrialOutcome::Success),
        ..all()
    };
    assert_eq!(ids(success.clone()), vec![c, a]);
    // AND: a cohort trial that succeeded.
    assert_eq!(
        ids(TrialFilter {
            kind: Some(TrialKind::Cohort),
            ..success.clone()
        }),
        vec![c]
    );
    assert_eq!(
        ids(TrialFilter {
            profile: Some("rabbit-ear".into()),
            ..success
        }),
        vec![a]
    );
    // A value is a bound parameter, matched exactly: quotes and wildcards are plain text.
    let label = |l: &str| TrialFilter {
        label: Some(l.into()),
        ..all()
    };
    assert_eq!(ids(label("it's 100% a label")), vec![b]);
    assert_eq!(ids(label("%")), Vec::<i64>::new());
    assert_eq!(ids(label("' OR 1=1 --")), Vec::<i64>::new());
    // A profile named like an outcome is a profile, not an outcome (the old single filter
    // matched either).
    assert_eq!(
        ids(TrialFilter {
            profile: Some("success".into()),
            ..all()
        }),
        Vec::<i64>::new()
    );
}

/// A new database with one finished trial: every event kind, the outcome overforce, metrics.
fn one_trial_with_every_event(db: &std::path::Path) -> (Store, i64) {
    let store = Store::open(db).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    for (t, kind) in EventKind::ALL.iter().enumerate() {
        w.event(&crate::event(t as f64, *kind)).unwrap();
    }
    let id = w.id();
    w.finish(Some(TrialOutcome::Overforce), Some(&crate::peak(0.2)))
        .unwrap();
    (store, id)
}

#[test]
fn names_read_back_typed_and_are_stored_as_before() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let (store, id) = one_trial_with_every_event(&db);
    let s = store.show(id).unwrap();
    let kinds: Vec<EventKind> = s
        .events
        .iter()
        .filter_map(vena_store::Event::kind)
        .collect();
    assert_eq!(kinds, EventKind::ALL);
    // Stored as the same text as before: the schema is unchanged.
    let raw = Connection::open(&db).unwrap();
    let texts: Vec<String> = raw
        .prepare("SELECT kind FROM events ORDER BY t_s")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(
        texts,
        [
            "contact",
            "detection",
            "stop",
            "rest",
            "abort",
            "confirmation",
            "rejection",
            "redirection"
        ]
    );
    let (kind, outcome): (String, String) = raw
        .query_row("SELECT kind, outcome FROM trials", [], |r| {
            Ok((r.get(0)?, r.get(1)?))
        })
        .unwrap();
    assert_eq!((kind.as_str(), outcome.as_str()), ("run", "overforce"));
    // And the JSON of `trials show` is as before: the names as strings.
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["events"][1]["kind"], "detection");
    assert_eq!(json["kind"], "run");
    assert_eq!(json["outcome"], "overforce");
}

#[test]
fn an_unknown_name_in_the_database_is_an_error_naming_the_trial_and_column() {
    for (sql, column, value) in [
        (
            "UPDATE events SET kind = 'wobble' WHERE kind = 'rest'",
            "events.kind",
            "wobble",
        ),
        ("UPDATE trials SET kind = 'replay'", "trials.kind", "replay"),
        (
            "UPDATE trials SET outcome = 'triumph'",
            "trials.outcome",
            "triumph",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("vena.db");
        let (store, id) = one_trial_with_every_event(&db);
        Connection::open(&db).unwrap().execute_batch(sql).unwrap();
        let e = store.show(id).unwrap_err();
        match &e {
            StoreError::UnknownName {
                trial,
                column: c,
                value: v,
                ..
            } => assert_eq!((*trial, *c, v.as_str()), (id, column, value), "{e}"),
            other => panic!("{sql}: {other}"),
        }
        assert!(!e.is_bad_input(), "{e}");
        assert!(e.to_string().contains(&format!("trial {id}")), "{e}");
        if column.starts_with("trials.") {
            assert!(
                matches!(store.list(&all()), Err(StoreError::UnknownName { .. })),
                "{sql}"
            );
        }
    }
}

#[test]
fn corrupt_json_in_a_trial_is_an_error_naming_the_trial_and_column() {
    for (sql, column) in [
        (
            "UPDATE trials SET config_json = '{\"seed\": 1'",
            "trials.config_json",
        ),
        (
            "UPDATE trials SET metrics_json = 'not json'",
            "trials.metrics_json",
        ),
        (
            "UPDATE events SET detail_json = '{axis_mm: 1}' WHERE kind = 'stop'",
            "events.detail_json",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("vena.db");
        let (store, id) = one_trial_with_every_event(&db);
        Connection::open(&db).unwrap().execute_batch(sql).unwrap();
        let e = store.show(id).unwrap_err();
        match &e {
            StoreError::CorruptJson {
                trial, column: c, ..
            } => assert_eq!((*trial, *c), (id, column), "{e}"),
            other => panic!("{sql}: {other}"),
        }
        assert!(
            std::error::Error::source(&e).is_some_and(|s| s.is::<serde_json::Error>()),
            "the parser's error is the cause"
        );
        assert!(!e.is_bad_input());
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("trial {id}")) && msg.contains(column),
            "{msg}"
        );
    }
    // A trial still running has no metrics yet: that is not corrupt.
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let w = store.begin_trial(&meta()).unwrap();
    let running = w.id();
    std::mem::forget(w);
    assert_eq!(store.show(running).unwrap().metrics, None);
}

#[test]
fn a_recorded_phase_borrows_the_controllers_name() {
    const PHASE: &str = "insertion";
    let s = RecordedSample {
        t_s: 0.0,
        depth_mm: None,
        fz_n: 0.1,
        phase: Some(PHASE.into()),
        ..RecordedSample::default()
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
    w.finish(None, None).unwrap();
    assert_eq!(store.samples(id).unwrap(), vec![s]);
}

#[test]
fn names_parse_from_text_and_an_unknown_one_lists_the_allowed() {
    assert_eq!("cohort".parse::<TrialKind>(), Ok(TrialKind::Cohort));
    assert_eq!(
        "false_stop".parse::<TrialOutcome>(),
        Ok(TrialOutcome::FalseStop)
    );
    assert_eq!("abort".parse::<EventKind>(), Ok(EventKind::Abort));
    let e = "Run".parse::<TrialKind>().unwrap_err();
    assert!(e.is_bad_input());
    assert_eq!(
        e.to_string(),
        "unknown trial kind 'Run' (allowed: run, cohort, import)"
    );
    let e = "rolled_away".parse::<TrialOutcome>().unwrap_err();
    assert_eq!(
        e.allowed,
        "success, false_stop, back_wall, miss, overforce, fault, unconfirmed"
    );
    for k in TrialKind::ALL {
        assert_eq!(k.to_string().parse::<TrialKind>(), Ok(*k));
    }
    // Printed in tables: the width is honoured.
    assert_eq!(format!("[{:<7}]", TrialKind::Run), "[run    ]");
}

#[test]
fn refused_files_and_missing_trials_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.db");
    std::fs::write(&text, b"these are my notes, not a database\n").unwrap();
    assert!(Store::open(&text).unwrap_err().is_bad_input());
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    assert!(store.show(42).unwrap_err().is_bad_input());
    // A directory where the file should be: the user's path (open.rs).
    assert!(Store::open(dir.path()).unwrap_err().is_bad_input());
}

/// A typed event of `kind` at `t_s`, as the recorder writes one.
pub(crate) fn event(t_s: f64, kind: EventKind) -> vena_store::Event {
    use vena_store::Event;
    let reason = vena_control_reason();
    match kind {
        EventKind::Contact => Event::Contact { t_s, axis_mm: 1.0 },
        EventKind::Detection => Event::Detection {
            t_s,
            axis_mm: Some(1.5),
            force_n: 0.2,
            peak_force_n: 0.25,
            peak_t_s: t_s - 0.01,
            drop_pct: 20.0,
        },
        EventKind::Stop => Event::Stop { t_s, reason },
        EventKind::Rest => Event::Rest { t_s, axis_mm: 1.0 },
        EventKind::Abort => Event::Abort { t_s, reason },
        EventKind::Confirmation => Event::Confirmation {
            t_s,
            verdict: vena_store::Verdict::Blood,
            impedance_ohm: Some(1489.0),
        },
        EventKind::Rejection => Event::Rejection { t_s, axis_mm: 1.2 },
        EventKind::Redirection => Event::Redirection {
            t_s,
            trigger: vena_store::RedirectTrigger::PushedAside,
            number: 1,
            axis_mm: 14.0,
            withdraw_to_mm: 12.5,
            yaw_delta_deg: 1.5,
        },
    }
}

/// The entry's stop reason, as the record keeps it.
fn vena_control_reason() -> vena_store::StopReason {
    vena_store::StopReason::VesselEntered
}

/// Metrics with a peak of `peak_force_n` (N).
pub(crate) fn peak(peak_force_n: f64) -> vena_store::TrialMetrics {
    vena_store::TrialMetrics {
        peak_force_n: Some(peak_force_n),
        ..vena_store::TrialMetrics::empty()
    }
}

/// Schema 5: a trial's confirmation readings are kept apart from its samples, at their own
/// rate, in time order, and go with the trial when it is deleted.
#[test]
fn the_confirmation_readings_are_recorded_and_deleted_with_their_trial() {
    use vena_store::{RecordedReading, Verdict};
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("vena.db")).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    let readings: Vec<RecordedReading> = (0..25)
        .map(|i| RecordedReading {
            t_s: f64::from(i) * 0.01,
            impedance_ohm: (i > 0).then_some(if i < 20 { 2600.5 } else { 1400.25 }),
            verdict: match i {
                0 => Verdict::Unknown,
                1..20 => Verdict::Tissue,
                _ => Verdict::Blood,
            },
        })
        .collect();
    for (i, r) in readings.iter().enumerate() {
        if i % 5 == 0 {
            w.push(sample(i / 5)).unwrap();
        }
        w.reading(*r).unwrap();
    }
    let id = w.id();
    w.finish(Some(TrialOutcome::Success), None).unwrap();
    assert_eq!(store.readings(id).unwrap(), readings);
    assert_eq!(store.samples(id).unwrap().len(), 5);
    // A trial without a channel has none; a trial not in the store is refused.
    let w = store.begin_trial(&meta()).unwrap();
    let plain = w.id();
    w.finish(None, None).unwrap();
    assert!(store.readings(plain).unwrap().is_empty());
    assert!(matches!(store.readings(999), Err(StoreError::NoTrial(999))));
    store.delete(id).unwrap();
    let left: i64 = Connection::open(dir.path().join("vena.db"))
        .unwrap()
        .query_row("SELECT count(*) FROM readings", [], |r| r.get(0))
        .unwrap();
    assert_eq!(left, 0);
}
