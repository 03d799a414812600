//! Schema 4 (the typed records) upgrades a schema-3 database written by the code before it
//! (`tests/fixtures/v3.db`, made with that build's binary: `tests/fixtures/README.md`).

use vena_store::{Event, StopReason, Store, TrialFilter, TrialKind, TrialOutcome};

/// A copy of the fixture, upgraded on open.
fn upgraded() -> (tempfile::TempDir, Store) {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("v3.db");
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/v3.db");
    std::fs::copy(fixture, &db).unwrap();
    let raw = rusqlite::Connection::open(&db).unwrap();
    let v: i32 = raw
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .unwrap();
    assert_eq!(v, 3, "the fixture is a schema-3 database");
    drop(raw);
    let store = Store::open(&db).unwrap();
    assert_eq!(store.version().unwrap(), 5);
    (dir, store)
}

fn trial_of(store: &Store, kind: TrialKind) -> vena_store::TrialSummary {
    let rows = store.list(&TrialFilter::of_kind(kind)).unwrap();
    assert_eq!(rows.len(), 1, "{kind}");
    store.show(rows[0].id).unwrap()
}

#[test]
fn a_cohort_attempt_of_schema_3_reads_as_the_typed_config() {
    let (_dir, store) = upgraded();
    let c = trial_of(&store, TrialKind::Cohort);
    // `default` was sudden-drop when it was recorded; the rate it did not record is absent.
    assert_eq!(c.config.detector.as_deref(), Some("sudden-drop"));
    assert_eq!(c.config.rate_hz, None);
    assert_eq!((c.config.subject, c.config.attempt), (Some(0), Some(1)));
    assert_eq!((c.config.seed, c.config.retries), (Some(2), Some(0)));
    // Its metrics say the outcome (the trial's row had it alone).
    let m = c.metrics.unwrap();
    assert_eq!(m.outcome, c.row.outcome);
    assert_eq!(m.stop_reason.as_deref(), Some("vessel_entered"));
    assert!((m.peak_force_n.unwrap() - 0.346875).abs() < 1e-12);
    // Its events in the one shape.
    let kinds: Vec<_> = c.events.iter().filter_map(Event::kind).collect();
    assert_eq!(kinds.len(), 4, "{:?}", c.events);
    assert!(matches!(
        c.events[1],
        Event::Detection { axis_mm: None, peak_t_s, .. } if (peak_t_s - 0.65).abs() < 1e-12
    ));
    assert!(matches!(
        c.events[2],
        Event::Stop { reason: StopReason::VesselEntered, t_s } if t_s > 0.0
    ));
    assert!(matches!(c.events[3], Event::Rest { axis_mm, .. } if (axis_mm - 8.85).abs() < 1e-6));
}

#[test]
fn a_run_of_schema_3_keeps_its_config_and_sheds_the_front_ends_keys() {
    let (_dir, store) = upgraded();
    let r = trial_of(&store, TrialKind::Run);
    assert_eq!(r.config.profile.as_deref(), Some("rabbit-ear"));
    assert_eq!(r.config.detector.as_deref(), Some("sudden-drop"));
    assert_eq!(r.config.rate_hz, Some(20.0));
    assert_eq!(r.config.advance_mm, Some([0.3, 3.0]));
    assert_eq!(r.config.response_s, None);
    let m = r.metrics.unwrap();
    assert_eq!(m.outcome, Some(TrialOutcome::Miss));
    assert!(matches!(
        r.events[1],
        Event::Stop { reason: StopReason::NoEntryInWindow { feed_mm }, .. } if feed_mm > 8.0
    ));
    // The metrics keep the summary only: the paths and the config's keys went.
    let raw = serde_json::to_value(m).unwrap();
    for key in [
        "force_svg",
        "trace_csv",
        "detector",
        "profile",
        "seed",
        "trial_id",
    ] {
        assert!(raw.get(key).is_none(), "{key}: {raw}");
    }
    // An import's empty metrics are none.
    let i = trial_of(&store, TrialKind::Import);
    assert_eq!(i.config.source.as_deref(), Some("ext.csv"));
    assert_eq!(i.metrics, None);
    assert_eq!(store.samples(i.row.id).unwrap().len(), 3);
}
