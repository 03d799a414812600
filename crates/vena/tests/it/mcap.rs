//! `vena trials export --mcap`: the file is written whole (MCAP's magic at both ends), one
//! trial or all; bad ids, an empty store and a missing `--out` are bad input and write nothing.
//! (The contents are checked in vena-mcap's tests and with the Python reader in `.ci/run`.)

use crate::support::{stderr, vena};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

#[test]
fn one_trial_or_all_into_a_file_and_bad_input_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let db = db.to_str().unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();

    let o = vena(&["run", "--db", db, "--out", &out("run")]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A store whose one trial was deleted has nothing to export.
    let empty = dir.path().join("empty.db");
    std::fs::copy(dir.path().join("vena.db"), &empty).unwrap();
    let empty = empty.to_str().unwrap();
    assert!(
        vena(&["trials", "delete", "1", "--db", empty])
            .status
            .success()
    );
    let o = vena(&[
        "trials",
        "export",
        "--all",
        "--mcap",
        "--out",
        &out("e.mcap"),
        "--db",
        empty,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no trial to export"), "{}", stderr(&o));
    assert!(!dir.path().join("e.mcap").exists());

    for args in [
        vec!["trials", "export", "1", "--mcap", "--out", &out("one.mcap")],
        vec![
            "trials",
            "export",
            "--all",
            "--mcap",
            "--out",
            &out("all.mcap"),
        ],
    ] {
        let o = vena(&[&args[..], &["--db", db]].concat());
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    for name in ["one.mcap", "all.mcap"] {
        let bytes = std::fs::read(dir.path().join(name)).unwrap();
        assert!(bytes.starts_with(MAGIC) && bytes.ends_with(MAGIC), "{name}");
    }
    // Into a pipe without --out: the same file.
    let o = vena(&["trials", "export", "1", "--mcap", "--db", db]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        o.stdout,
        std::fs::read(dir.path().join("one.mcap")).unwrap()
    );

    for args in [
        vec!["trials", "export", "7", "--mcap", "--out", &out("x.mcap")],
        vec!["trials", "export", "--all", "--out", &out("x.mcap")],
        vec!["trials", "export", "--all", "--mcap"],
        vec![
            "trials",
            "export",
            "1",
            "--all",
            "--mcap",
            "--out",
            &out("x.mcap"),
        ],
        vec!["trials", "export", "1", "--json", "--mcap"],
    ] {
        let o = vena(&[&args[..], &["--db", db]].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    assert!(!dir.path().join("x.mcap").exists());
}
