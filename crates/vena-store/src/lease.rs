//! Whether a running trial's writer is still there: the writer holds an exclusive lock
//! (`flock`) on a small file beside the database, `DB-trial-ID.lock`, from the trial's start
//! to its end. The kernel releases the lock when the writer's process ends, however it ends
//! (`kill -9`, a crash, a power cut), so a reader that can take the lock knows the writer is
//! gone, and shows the trial as interrupted; a reader in the writer's own process cannot take
//! it either (a lock belongs to its open file). The file is removed when the trial is
//! finished; it stays, unlocked, beside an interrupted one (a few bytes). A trial of an older
//! vena, with no such file, falls back on its writer's process id.

use std::fs::File;
use std::path::{Path, PathBuf};

use rustix::fs::{FlockOperation, flock};

/// The lock file of trial `id` of the database at `db`.
pub fn lock_path(db: &Path, id: i64) -> PathBuf {
    let mut name = db.as_os_str().to_owned();
    name.push(format!("-trial-{id}.lock"));
    PathBuf::from(name)
}

/// A running trial's lock, held by its writer.
#[derive(Debug)]
pub struct Lease {
    file: File,
    path: PathBuf,
}

impl Lease {
    /// Takes trial `id`'s lock. `None` if the file cannot be made or locked (a folder the
    /// writer may not write in): the trial is then told by its process id alone.
    pub fn take(db: &Path, id: i64) -> Option<Lease> {
        let path = lock_path(db, id);
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(true)
            .write(true)
            .open(&path)
            .ok()?;
        flock(&file, FlockOperation::NonBlockingLockExclusive).ok()?;
        Some(Lease { file, path })
    }

    /// The trial is finished: the lock and its file go.
    pub fn release(self) {
        let _ = std::fs::remove_file(&self.path);
        drop(self.file);
    }
}

/// Whether trial `id`'s writer still holds its lock: `Some(true)` it does, `Some(false)` it
/// is gone, `None` there is no lock file (an older writer, or one that could not make it).
pub fn writer_alive(db: &Path, id: i64) -> Option<bool> {
    let file = File::open(lock_path(db, id)).ok()?;
    match flock(&file, FlockOperation::NonBlockingLockShared) {
        // Taken: nobody holds it. Closing the file releases it again.
        Ok(()) => Some(false),
        Err(e) if e == rustix::io::Errno::WOULDBLOCK => Some(true),
        Err(_) => None,
    }
}
