//! Other processes at once: two openers creating one new database, and a writer killed in
//! the middle of its trial (a child process: this test binary run again as the writer).

use std::io::{BufRead as _, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use vena_store::{Store, TrialStatus};

use super::{all, meta, sample};

/// Set in the child: the database it records into.
const CHILD_DB: &str = "VENA_STORE_TEST_CHILD_DB";

#[test]
fn openers_at_once_create_one_database_and_all_record() {
    // Threads, each its own connection, as processes are: the migration's lock is SQLite's.
    for round in 0..5 {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("new.db");
        let barrier = std::sync::Arc::new(std::sync::Barrier::new(4));
        let handles: Vec<_> = (0..4)
            .map(|_| {
                let (db, barrier) = (db.clone(), barrier.clone());
                std::thread::spawn(move || {
                    barrier.wait();
                    let store = Store::open(&db).map_err(|e| format!("{:?}", e))?;
                    let w = store.begin_trial(&meta()).map_err(|e| e.to_string())?;
                    w.finish(None, None).map_err(|e| e.to_string())
                })
            })
            .collect();
        for h in handles {
            h.join()
                .unwrap()
                .unwrap_or_else(|e| panic!("round {round}: {e}"));
        }
        let store = Store::open_read_only(&db).unwrap();
        assert_eq!(store.list(&all()).unwrap().len(), 4, "round {round}");
    }
}

/// The writer of the test below, when run as its child; a no-op otherwise.
#[test]
fn child_writer() {
    let Ok(db) = std::env::var(CHILD_DB) else {
        return;
    };
    let store = Store::open(std::path::Path::new(&db)).unwrap();
    let mut w = store.begin_trial(&meta()).unwrap();
    for i in 0..20 {
        w.push(sample(i)).unwrap();
    }
    w.flush().unwrap();
    println!("recording {}", w.id());
    // Until killed (bounded: the parent kills it within seconds).
    std::thread::sleep(Duration::from_secs(60));
}

#[test]
fn a_trial_whose_writer_was_killed_reads_interrupted_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("vena.db");
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "concurrent::child_writer",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_DB, &db)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut line = String::new();
    while !line.contains("recording") {
        line.clear();
        assert!(out.read_line(&mut line).unwrap() > 0, "the child ended");
        assert!(
            Instant::now() < deadline,
            "the child did not start recording"
        );
    }
    let store = Store::open_read_only(&db).unwrap();
    assert_eq!(store.list(&all()).unwrap()[0].status, TrialStatus::Running);
    child.kill().unwrap(); // SIGKILL
    // Not waited for yet: a zombie keeps its /proc entry, never its lock. The kernel releases
    // the lock as the process ends: poll, bounded.
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        let s = store.list(&all()).unwrap()[0].status;
        if s != TrialStatus::Running || Instant::now() > deadline {
            break s;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let pid = child.id();
    assert!(
        std::path::Path::new(&format!("/proc/{pid}")).exists(),
        "the killed child is still a zombie, unreaped"
    );
    assert_eq!(status, TrialStatus::Interrupted);
    let rows = store.list(&all()).unwrap();
    assert_eq!(rows[0].samples, 20);
    child.wait().unwrap();
}
