//! Opening a database at a bad path: one clear message, bad input.

use std::error::Error;

use vena_store::{Store, StoreError};

fn chain(e: &dyn Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(&format!(": {c}"));
        cause = c.source();
    }
    text
}

#[test]
fn a_directory_or_a_missing_directory_is_bad_input_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let err = Store::open(dir.path()).err().unwrap();
    assert!(matches!(err, StoreError::Open { .. }), "{err:?}");
    assert!(err.is_bad_input());
    assert_eq!(
        chain(&err),
        format!(
            "{}: cannot open the database: it is a directory, not a database file",
            dir.path().display()
        )
    );
    let missing = dir.path().join("no/such/dir/vena.db");
    let err = Store::open(&missing).err().unwrap();
    assert!(err.is_bad_input());
    let text = chain(&err);
    assert!(text.contains("does not exist"), "{text}");
    assert_eq!(text.matches("vena.db").count(), 1, "{text}");
}

#[test]
fn a_device_as_database_is_bad_input() {
    let err = Store::open(std::path::Path::new("/dev/null"))
        .err()
        .unwrap();
    assert!(err.is_bad_input(), "{err:?}");
    assert_eq!(
        chain(&err),
        "/dev/null: cannot open the database: it is not a regular file (a device, a pipe or a socket)"
    );
}
