//! Opening for reading only: nothing is created or written, a read-only file or folder reads,
//! a missing file is an error naming it.

use std::os::unix::fs::PermissionsExt;
use std::path::Path;

use vena_store::{Store, StoreError, TrialOutcome};

use super::{all, meta, sample};

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A closed database with one complete trial: only `vena.db` in `dir`.
fn one_trial(dir: &Path) -> std::path::PathBuf {
    let db = dir.join("vena.db");
    let store = Store::open(&db).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    for i in 0..20 {
        w.push(sample(i)).unwrap();
    }
    w.finish(Some(TrialOutcome::Success), None).unwrap();
    drop(store);
    assert_eq!(
        listing(dir),
        ["vena.db"],
        "SQLite removes -wal and -shm on close"
    );
    db
}

#[test]
fn a_missing_database_is_not_created_and_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("typo.db");
    let e = Store::open_read_only(&db).unwrap_err();
    assert!(matches!(e, StoreError::Missing { .. }), "{e:?}");
    assert!(e.is_bad_input());
    assert!(e.to_string().contains(&db.display().to_string()), "{e}");
    assert!(!db.exists());
    assert!(listing(dir.path()).is_empty());
}

#[test]
fn a_read_only_file_opens_read_only_and_creates_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_trial(dir.path());
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    let before = std::fs::read(&db).unwrap();
    {
        let store = Store::open_read_only(&db).unwrap();
        assert!(store.is_read_only());
        let rows = store.list(&all()).unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(store.samples(rows[0].id).unwrap().len(), 20);
        // Even as root (who may write anyway), nothing is: no -wal, no -shm.
        assert_eq!(listing(dir.path()), ["vena.db"]);
        assert!(
            store.begin_trial(&meta()).is_err(),
            "a read-only store writes nothing"
        );
    }
    assert_eq!(listing(dir.path()), ["vena.db"]);
    assert_eq!(std::fs::read(&db).unwrap(), before, "not a byte changed");
}

#[test]
fn a_database_in_a_read_only_folder_reads() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("ro");
    std::fs::create_dir(&folder).unwrap();
    let db = one_trial(&folder);
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o555)).unwrap();
    let result = (|| {
        let store = Store::open_read_only(&db)?;
        assert!(store.is_read_only());
        let n = store.list(&all())?.len();
        assert_eq!(listing(&folder), ["vena.db"], "no -wal or -shm made");
        Ok::<_, StoreError>(n)
    })();
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert_eq!(result.unwrap(), 1);
    assert_eq!(listing(&folder), ["vena.db"]);
}

#[test]
fn a_reader_sees_the_batches_of_a_live_writer() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let store = Store::open(&db).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    for i in 0..30 {
        w.push(sample(i)).unwrap();
    }
    w.flush().unwrap();
    let reader = Store::open_read_only(&db).unwrap();
    assert_eq!(reader.list(&all()).unwrap()[0].samples, 30);
    for i in 30..40 {
        w.push(sample(i)).unwrap();
    }
    w.flush().unwrap();
    assert_eq!(reader.list(&all()).unwrap()[0].samples, 40);
    w.finish(None, None).unwrap();
}
