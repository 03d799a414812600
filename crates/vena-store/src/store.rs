//! Opening a store (checks, WAL, migrations) and reading, exporting, importing and deleting
//! trials.

use std::borrow::Cow;
use std::io::Read;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags, OptionalExtension, params};
use serde::{Deserialize, Serialize};

use crate::APPLICATION_ID;
use crate::schema::{LATEST, MIGRATIONS};
use crate::writer::{RecordedReading, RecordedSample, TrialWriter};
use vena_record::{
    Event, EventKind, Named, TrialConfig, TrialKind, TrialMetrics, TrialOutcome, Verdict,
};

/// What can go wrong with a store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The file is not an SQLite database (it was left untouched).
    #[error("{path}: not a vena database (not an SQLite file); it was left untouched")]
    NotADatabase {
        /// The file.
        path: PathBuf,
    },
    /// An SQLite database of another application (left untouched).
    #[error("{path}: an SQLite database of another application, not vena's; it was left untouched")]
    Foreign {
        /// The file.
        path: PathBuf,
    },
    /// Written by a newer vena.
    #[error("{path}: schema version {found} is newer than this vena's ({latest}); upgrade vena")]
    TooNew {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: i32,
        /// Ours.
        latest: i32,
    },
    /// The file is damaged.
    #[error("{path}: the database is damaged")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// SQLite's error.
        source: SqliteCause,
    },
    /// A read command was given a database that does not exist (it was not created).
    #[error(
        "{path}: no such database (it was not created; `vena run`, `vena cohort` and `vena trials import` record into a new one)"
    )]
    Missing {
        /// The file.
        path: PathBuf,
    },
    /// Opened read-only, a database of an older schema cannot be upgraded.
    #[error(
        "{path}: schema version {found} is older than this vena's ({latest}); it is upgraded by a command that writes"
    )]
    Outdated {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: i32,
        /// Ours.
        latest: i32,
    },
    /// No trial with that id.
    #[error("no trial {0} in this database")]
    NoTrial(i64),
    /// A trial's JSON column does not parse, or is not the record it should be (the row was
    /// damaged or edited).
    #[error("{path}: trial {trial}: {column} is not a valid record")]
    CorruptJson {
        /// The file.
        path: PathBuf,
        /// The trial.
        trial: i64,
        /// The column (`trials.config_json`, `trials.metrics_json`, `events.detail_json`).
        column: &'static str,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A trial's column holds a name this vena does not know (a kind, an outcome).
    #[error("{path}: trial {trial}: {column} is '{value}', not one this vena knows ({allowed})")]
    UnknownName {
        /// The file.
        path: PathBuf,
        /// The trial.
        trial: i64,
        /// The column (`trials.kind`, `trials.outcome`, `events.kind`).
        column: &'static str,
        /// What it holds.
        value: String,
        /// The names this vena knows, comma-separated.
        allowed: String,
    },
    /// The database cannot be opened at the path given (a directory, a missing directory, no
    /// permission): the user's path.
    #[error("{path}: cannot open the database: {reason}")]
    Open {
        /// The path given.
        path: PathBuf,
        /// Why, in one line.
        reason: String,
    },
    /// An SQLite error (a full disk, a write error, a lock held too long ...).
    #[error("database {path}")]
    Sqlite {
        /// The file.
        path: PathBuf,
        /// The error.
        source: SqliteCause,
    },
    /// A file could not be read.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// An SQLite error as a cause: its message once. (rusqlite's error gives the same message again
/// as its own source, so a chain printed whole would repeat it.)
#[derive(Debug)]
pub struct SqliteCause(pub rusqlite::Error);

impl std::fmt::Display for SqliteCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            rusqlite::Error::SqliteFailure(e, Some(msg)) => write!(f, "{msg} ({:?})", e.code),
            rusqlite::Error::SqliteFailure(e, None) => write!(f, "{:?}", e.code),
            other => write!(f, "{other}"),
        }
    }
}

impl std::error::Error for SqliteCause {}

impl From<rusqlite::Error> for SqliteCause {
    fn from(e: rusqlite::Error) -> Self {
        Self(e)
    }
}

impl StoreError {
    /// Whether the user's input is at fault: a `--db` file that is not a vena database (or is
    /// a newer vena's), a missing one given to a read command, a trial id that is not in it. A damaged database, one holding what
    /// this vena cannot read, and an SQLite or I/O failure are runtime failures.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::NotADatabase { .. }
            | Self::Foreign { .. }
            | Self::TooNew { .. }
            | Self::Missing { .. }
            | Self::Open { .. }
            | Self::NoTrial(_) => true,
            Self::Corrupt { .. }
            | Self::CorruptJson { .. }
            | Self::UnknownName { .. }
            | Self::Outdated { .. }
            | Self::Sqlite { .. }
            | Self::Io { .. } => false,
        }
    }
}

/// A trial's status as read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialStatus {
    /// Being recorded by a live process.
    Running,
    /// Finished and closed.
    Complete,
    /// Its process ended before closing it (killed, crashed): samples up to the last batch.
    Interrupted,
}

/// What a new trial records about itself.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialMeta {
    /// What produced it.
    pub kind: TrialKind,
    /// A label (for imports, the user's).
    pub label: Option<String>,
    /// The profile's name.
    pub profile: Option<String>,
    /// Its configuration: pose, speed, detector, rate, seed ...
    pub config: TrialConfig,
}

/// Which trials `list` returns: each field given must match (all of them: AND); `None`
/// matches any.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TrialFilter {
    /// What produced them.
    pub kind: Option<TrialKind>,
    /// How they ended (a trial without an outcome never matches one).
    pub outcome: Option<TrialOutcome>,
    /// Their profile's name, exactly.
    pub profile: Option<String>,
    /// Their label, exactly.
    pub label: Option<String>,
}

impl TrialFilter {
    /// The trials of one kind.
    pub fn of_kind(kind: TrialKind) -> Self {
        Self {
            kind: Some(kind),
            ..Self::default()
        }
    }
}

/// One row of `trials list`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Id.
    pub id: i64,
    /// When it started (RFC 3339, UTC).
    pub started_at: String,
    /// Status.
    pub status: TrialStatus,
    /// Outcome, when complete.
    pub outcome: Option<TrialOutcome>,
    /// Number of samples recorded.
    pub samples: i64,
    /// Profile.
    pub profile: Option<String>,
    /// What produced it.
    pub kind: TrialKind,
    /// Label.
    pub label: Option<String>,
}

/// A whole trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialSummary {
    /// The row.
    #[serde(flatten)]
    pub row: TrialRow,
    /// When it finished.
    pub finished_at: Option<String>,
    /// The software version that recorded it.
    pub software_version: Option<String>,
    /// Configuration.
    pub config: TrialConfig,
    /// Metrics (none for an import, or a trial not finished).
    pub metrics: Option<TrialMetrics>,
    /// Events, in time order.
    pub events: Vec<Event>,
}

/// An open store.
#[derive(Debug)]
pub struct Store {
    conn: Connection,
    path: PathBuf,
}

const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

impl Store {
    /// Opens (creating if needed) the database at `path`, refusing, untouched, a file that is
    /// not vena's, and upgrading an older schema.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let path_buf = path.to_path_buf();
        let cannot = |reason: String| StoreError::Open {
            path: path_buf.clone(),
            reason,
        };
        if path.is_dir() {
            return Err(cannot("it is a directory, not a database file".into()));
        }
        if path.exists() && !path.is_file() {
            return Err(cannot(
                "it is not a regular file (a device, a pipe or a socket)".into(),
            ));
        }
        match path.parent() {
            Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => {
                return Err(cannot(format!(
                    "its directory {} does not exist",
                    dir.display()
                )));
            }
            _ => {}
        }
        let exists = path.exists();
        if exists {
            check_header(path)?;
            check_identity(path)?;
        }
        let sqlite = |source: rusqlite::Error| StoreError::Sqlite {
            path: path_buf.clone(),
            source: source.into(),
        };
        let conn = Connection::open(path).map_err(|e| StoreError::Open {
            path: path_buf.clone(),
            reason: SqliteCause(e).to_string(),
        })?;
        conn.busy_timeout(OPEN_WAIT).map_err(sqlite)?;
        conn.pragma_update(None, "foreign_keys", true)
            .map_err(sqlite)?;
        // Another opener may be switching a new file to WAL at this moment: SQLite answers
        // busy at once then (its busy handler is not called for it), so wait and retry.
        let mode: String =
            retry_busy(|| conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0)))
                .map_err(sqlite)?;
        let _ = mode; // "wal", or "memory" for an in-memory database
        // In WAL mode NORMAL never corrupts the database; a power cut may lose the last commits.
        conn.pragma_update(None, "synchronous", "NORMAL")
            .map_err(sqlite)?;
        let version: i32 =
            retry_busy(|| conn.pragma_query_value(None, "user_version", |r| r.get(0)))
                .map_err(sqlite)?;
        let store = Self {
            conn,
            path: path_buf,
        };
        store.migrate(version)?;
        Ok(store)
    }

    /// Opens an existing database for reading only (`SQLITE_OPEN_READ_ONLY`): nothing is
    /// created or written, not even SQLite's `-wal` and `-shm` files, so a read-only file or
    /// folder reads as well as any. A missing file is [`StoreError::Missing`]; a file that is
    /// not vena's is refused as by [`Store::open`]; an older schema is
    /// [`StoreError::Outdated`] (only [`Store::open`] upgrades).
    ///
    /// While a writer has the database open, its `-wal` and `-shm` files exist and are used,
    /// so the reader sees every committed batch. Without them no process has it open, and the
    /// file is read as immutable (SQLite would otherwise create them, and cannot in a
    /// read-only folder).
    pub fn open_read_only(path: &Path) -> Result<Self, StoreError> {
        let path_buf = path.to_path_buf();
        if !path.exists() {
            return Err(StoreError::Missing { path: path_buf });
        }
        let cannot = |reason: &str| StoreError::Open {
            path: path_buf.clone(),
            reason: reason.into(),
        };
        if path.is_dir() {
            return Err(cannot("it is a directory, not a database file"));
        }
        if !path.is_file() {
            return Err(cannot(
                "it is not a regular file (a device, a pipe or a socket)",
            ));
        }
        check_header(path)?;
        check_identity(path)?;
        let sqlite = |source: rusqlite::Error| StoreError::Sqlite {
            path: path_buf.clone(),
            source: source.into(),
        };
        let conn = open_read_only_connection(path).map_err(sqlite)?;
        conn.busy_timeout(std::time::Duration::from_secs(5))
            .map_err(sqlite)?;
        let store = Self {
            conn,
            path: path_buf,
        };
        let version = store.version()?;
        if version < LATEST {
            return Err(StoreError::Outdated {
                path: store.path,
                found: version,
                latest: LATEST,
            });
        }
        Ok(store)
    }

    /// Whether the database is open read-only (SQLite's own answer).
    pub fn is_read_only(&self) -> bool {
        self.conn.is_readonly(rusqlite::MAIN_DB).unwrap_or(true)
    }

    fn sqlite(&self, source: rusqlite::Error) -> StoreError {
        let path = self.path.clone();
        let damaged = matches!(
            &source,
            rusqlite::Error::SqliteFailure(e, _) if matches!(
                e.code,
                rusqlite::ErrorCode::DatabaseCorrupt | rusqlite::ErrorCode::NotADatabase
            )
        );
        if damaged {
            StoreError::Corrupt {
                path,
                source: source.into(),
            }
        } else {
            StoreError::Sqlite {
                path,
                source: source.into(),
            }
        }
    }

    /// Brings the schema to [`LATEST`], one migration per transaction. Each takes the write
    /// lock first (`BEGIN IMMEDIATE`) and reads the version again under it: two processes
    /// opening one new (or old) database at once wait for each other, and the second finds
    /// the work done, never "table trials already exists".
    fn migrate(&self, from: i32) -> Result<(), StoreError> {
        if from >= LATEST {
            return Ok(());
        }
        let path = self.path.clone();
        let sqlite = |e: rusqlite::Error| StoreError::Sqlite {
            path: path.clone(),
            source: e.into(),
        };
        loop {
            let tx = retry_busy(|| {
                rusqlite::Transaction::new_unchecked(
                    &self.conn,
                    rusqlite::TransactionBehavior::Immediate,
                )
            })
            .map_err(sqlite)?;
            let version: i32 = tx
                .pragma_query_value(None, "user_version", |r| r.get(0))
                .map_err(sqlite)?;
            let Some(script) = usize::try_from(version)
                .ok()
                .and_then(|v| MIGRATIONS.get(v))
            else {
                return tx.commit().map_err(sqlite);
            };
            if version == 0 {
                tx.pragma_update(None, "application_id", APPLICATION_ID)
                    .map_err(sqlite)?;
            }
            tx.execute_batch(script)
                .and_then(|()| tx.pragma_update(None, "user_version", version + 1))
                .and_then(|()| tx.commit())
                .map_err(sqlite)?;
        }
    }

    /// The schema version of the open database.
    pub fn version(&self) -> Result<i32, StoreError> {
        self.conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(|e| self.sqlite(e))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Starts recording a trial: its row is written at once, as running.
    pub fn begin_trial(&self, meta: &TrialMeta) -> Result<TrialWriter<'_>, StoreError> {
        let now = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
        self.conn
            .execute(
                "INSERT INTO trials (started_at, status, pid, kind, label, profile, config_json, software_version)
                 VALUES (?1, 'running', ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    now,
                    std::process::id(),
                    meta.kind.as_str(),
                    meta.label,
                    meta.profile,
                    crate::numbers::record_json(&meta.config),
                    env!("CARGO_PKG_VERSION"),
                ],
            )
            .map_err(|e| self.sqlite(e))?;
        let id = self.conn.last_insert_rowid();
        Ok(TrialWriter::new(
            self,
            id,
            crate::lease::Lease::take(&self.path, id),
        ))
    }

    pub(crate) fn conn(&self) -> &Connection {
        &self.conn
    }

    pub(crate) fn error(&self, e: rusqlite::Error) -> StoreError {
        self.sqlite(e)
    }

    /// The trials `filter` selects, newest first.
    pub fn list(&self, filter: &TrialFilter) -> Result<Vec<TrialRow>, StoreError> {
        self.list_page(filter, None, None)
    }

    /// One page of [`Store::list`]: the trials `filter` selects whose id is below `before`
    /// (all, for `None`), newest first, at most `limit` of them (all, for `None`). The next
    /// page is the one before the last row's id.
    pub fn list_page(
        &self,
        filter: &TrialFilter,
        before: Option<i64>,
        limit: Option<usize>,
    ) -> Result<Vec<TrialRow>, StoreError> {
        let mut stmt = self
            .conn
            .prepare_cached(&format!(
                "{TRIAL_ROW_SELECT}
                 WHERE (?1 IS NULL OR t.kind = ?1)
                   AND (?2 IS NULL OR t.outcome = ?2)
                   AND (?3 IS NULL OR t.profile = ?3)
                   AND (?4 IS NULL OR t.label = ?4)
                   AND (?5 IS NULL OR t.id < ?5)
                 ORDER BY t.id DESC
                 LIMIT ?6"
            ))
            .map_err(|e| self.sqlite(e))?;
        // SQLite's LIMIT -1: no limit.
        let limit = limit.map_or(-1, |n| i64::try_from(n).unwrap_or(i64::MAX));
        let raw = stmt
            .query_map(
                params![
                    filter.kind.map(TrialKind::as_str),
                    filter.outcome.map(TrialOutcome::as_str),
                    filter.profile,
                    filter.label,
                    before,
                    limit,
                ],
                RawTrialRow::read,
            )
            .map_err(|e| self.sqlite(e))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| self.sqlite(e))?;
        raw.into_iter().map(|r| r.typed(&self.path)).collect()
    }

    /// One trial, whole but for its samples.
    pub fn show(&self, id: i64) -> Result<TrialSummary, StoreError> {
        let row = self
            .conn
            .query_row(
                &format!("{TRIAL_ROW_SELECT} WHERE t.id = ?1"),
                [id],
                RawTrialRow::read,
            )
            .optional()
            .map_err(|e| self.sqlite(e))?
            .ok_or(StoreError::NoTrial(id))?
            .typed(&self.path)?;
        let (finished_at, software_version, config, metrics): (
            Option<String>,
            Option<String>,
            String,
            Option<String>,
        ) = self
            .conn
            .query_row(
                "SELECT finished_at, software_version, config_json, metrics_json FROM trials WHERE id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?)),
            )
            .map_err(|e| self.sqlite(e))?;
        let mut stmt = self
            .conn
            .prepare("SELECT kind, detail_json FROM events WHERE trial_id = ?1 ORDER BY t_s")
            .map_err(|e| self.sqlite(e))?;
        let raw_events = stmt
            .query_map([id], |r| {
                Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?))
            })
            .map_err(|e| self.sqlite(e))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| self.sqlite(e))?;
        let mut events = Vec::with_capacity(raw_events.len());
        for (kind, detail) in raw_events {
            let _: EventKind = read_name(&self.path, id, "events.kind", kind)?;
            events.push(read_json::<Event>(
                &self.path,
                id,
                "events.detail_json",
                &detail,
            )?);
        }
        Ok(TrialSummary {
            row,
            finished_at,
            software_version,
            config: read_json(&self.path, id, "trials.config_json", &config)?,
            metrics: metrics
                .map(|m| read_json(&self.path, id, "trials.metrics_json", &m))
                .transpose()?,
            events,
        })
    }

    /// A trial's samples, in order.
    pub fn samples(&self, id: i64) -> Result<Vec<RecordedSample>, StoreError> {
        let mut all = Vec::new();
        self.each_sample(id, |s| {
            all.push(s);
            Ok::<(), StoreError>(())
        })?;
        Ok(all)
    }

    /// A trial's samples, in order, each handed to `f` as it is read: nothing of the trial is
    /// held in memory (the exports stream through it). Stops at `f`'s first error.
    pub fn each_sample<E: From<StoreError>>(
        &self,
        id: i64,
        mut f: impl FnMut(RecordedSample) -> Result<(), E>,
    ) -> Result<(), E> {
        self.require(id)?;
        let mut stmt = self
            .conn
            .prepare(
                "SELECT t_s, depth_mm, fz_n, phase, fx_n, fy_n, tx_nmm, ty_nmm, tz_nmm, axis_mm, command_mm_s
                 FROM samples WHERE trial_id = ?1 ORDER BY seq",
            )
            .map_err(|e| self.sqlite(e))?;
        let mut rows = stmt.query([id]).map_err(|e| self.sqlite(e))?;
        while let Some(r) = rows.next().map_err(|e| self.sqlite(e))? {
            let read = || -> rusqlite::Result<RecordedSample> {
                Ok(RecordedSample {
                    t_s: r.get(0)?,
                    depth_mm: r.get(1)?,
                    fz_n: r.get(2)?,
                    phase: r.get::<_, Option<String>>(3)?.map(Cow::Owned),
                    fx_n: r.get(4)?,
                    fy_n: r.get(5)?,
                    tx_nmm: r.get(6)?,
                    ty_nmm: r.get(7)?,
                    tz_nmm: r.get(8)?,
                    axis_mm: r.get(9)?,
                    command_mm_s: r.get(10)?,
                })
            };
            f(read().map_err(|e| self.sqlite(e))?)?;
        }
        Ok(())
    }

    /// [`StoreError::NoTrial`] unless trial `id` is in the store.
    fn require(&self, id: i64) -> Result<(), StoreError> {
        self.conn
            .query_row("SELECT 1 FROM trials WHERE id = ?1", [id], |_| Ok(()))
            .optional()
            .map_err(|e| self.sqlite(e))?
            .ok_or(StoreError::NoTrial(id))
    }

    /// A trial's readings of its confirmation channel, in time order (none without a channel).
    pub fn readings(&self, id: i64) -> Result<Vec<RecordedReading>, StoreError> {
        self.require(id)?;
        let mut stmt = self
            .conn
            .prepare(
                "SELECT t_s, impedance_ohm, verdict FROM readings WHERE trial_id = ?1 ORDER BY t_s",
            )
            .map_err(|e| self.sqlite(e))?;
        let rows = stmt
            .query_map([id], |r| {
                Ok((
                    r.get::<_, f64>(0)?,
                    r.get::<_, Option<f64>>(1)?,
                    r.get::<_, String>(2)?,
                ))
            })
            .map_err(|e| self.sqlite(e))?;
        let mut all = Vec::new();
        for row in rows {
            let (t_s, impedance_ohm, verdict) = row.map_err(|e| self.sqlite(e))?;
            let verdict = match verdict.as_str() {
                "blood" => Verdict::Blood,
                "tissue" => Verdict::Tissue,
                _ => Verdict::Unknown,
            };
            all.push(RecordedReading {
                t_s,
                impedance_ohm,
                verdict,
            });
        }
        Ok(all)
    }

    /// Deletes a trial with its samples and events.
    pub fn delete(&self, id: i64) -> Result<(), StoreError> {
        let n = self
            .conn
            .execute("DELETE FROM trials WHERE id = ?1", [id])
            .map_err(|e| self.sqlite(e))?;
        if n == 0 {
            return Err(StoreError::NoTrial(id));
        }
        // An interrupted trial's lock file goes with it (a finished one has none).
        let _ = std::fs::remove_file(crate::lease::lock_path(&self.path, id));
        Ok(())
    }

    /// Imports an external trace (already parsed) as a complete trial labelled `label`.
    pub fn import(
        &self,
        label: &str,
        source: &str,
        samples: &[RecordedSample],
    ) -> Result<i64, StoreError> {
        let meta = TrialMeta {
            kind: TrialKind::Import,
            label: Some(label.to_string()),
            profile: None,
            config: TrialConfig {
                source: Some(source.to_owned()),
                ..TrialConfig::default()
            },
        };
        let mut w = self.begin_trial(&meta)?;
        for s in samples {
            w.push(s.clone())?;
        }
        let id = w.id();
        w.finish(None, None)?;
        Ok(id)
    }
}

/// `f` again while SQLite answers busy without waiting itself (a database being created or
/// switched to WAL by another opener), for at most [`OPEN_WAIT`].
fn retry_busy<T>(mut f: impl FnMut() -> rusqlite::Result<T>) -> rusqlite::Result<T> {
    let deadline = std::time::Instant::now() + OPEN_WAIT;
    loop {
        match f() {
            Err(rusqlite::Error::SqliteFailure(e, _))
                if e.code == rusqlite::ErrorCode::DatabaseBusy
                    && std::time::Instant::now() < deadline =>
            {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            r => return r,
        }
    }
}

/// How long an opener waits for another (SQLite's busy timeout too).
const OPEN_WAIT: std::time::Duration = std::time::Duration::from_secs(5);

/// A running trial whose writer is gone was interrupted: its lock is free
/// ([`crate::lease`]), or, for a trial without one, its process is gone.
fn status_of(db: &Path, id: i64, status: &str, pid: Option<i64>) -> TrialStatus {
    match status {
        "complete" => TrialStatus::Complete,
        "running" => match crate::lease::writer_alive(db, id) {
            Some(true) => TrialStatus::Running,
            Some(false) => TrialStatus::Interrupted,
            None if pid.is_some_and(process_alive) => TrialStatus::Running,
            None => TrialStatus::Interrupted,
        },
        _ => TrialStatus::Interrupted,
    }
}

/// Whether process `pid` is alive (Linux: `/proc/PID`; elsewhere assumed alive only if it is
/// this process).
fn process_alive(pid: i64) -> bool {
    if pid == i64::from(std::process::id()) {
        return true;
    }
    let proc = Path::new("/proc");
    proc.exists() && proc.join(pid.to_string()).exists()
}

/// Refuses a non-empty file that does not start with SQLite's magic.
fn check_header(path: &Path) -> Result<(), StoreError> {
    let io = |source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(|e| StoreError::Open {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let mut head = [0u8; 16];
    let n = f.read(&mut head).map_err(io)?;
    if n == 0 {
        return Ok(()); // an empty file becomes a new database
    }
    if n < 16 || &head != SQLITE_MAGIC {
        return Err(StoreError::NotADatabase {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// `path` with `suffix` appended to its file name (SQLite's `-wal` and `-shm` files).
fn sidecar(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    PathBuf::from(name)
}

/// A read-only connection to `path` that creates no file: SQLite's `-wal` and `-shm` are
/// used when a writer has made them, otherwise the file is opened immutable.
fn open_read_only_connection(path: &Path) -> rusqlite::Result<Connection> {
    let live = sidecar(path, "-wal").exists() || sidecar(path, "-shm").exists();
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut uri = String::from("file://");
    for &b in absolute.as_os_str().as_encoded_bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            uri.push(char::from(b));
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri.push_str(if live {
        "?mode=ro"
    } else {
        "?mode=ro&immutable=1"
    });
    Connection::open_with_flags(
        uri,
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
}

/// Refuses, read-only, an SQLite database of another application or of a newer vena.
fn check_identity(path: &Path) -> Result<(), StoreError> {
    let conn = match open_read_only_connection(path) {
        Ok(c) => c,
        Err(_) => return Ok(()), // an empty file
    };
    let corrupt = |source: rusqlite::Error| StoreError::Corrupt {
        path: path.to_path_buf(),
        source: source.into(),
    };
    let app: i32 = conn
        .pragma_query_value(None, "application_id", |r| r.get(0))
        .map_err(corrupt)?;
    let version: i32 = conn
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .map_err(corrupt)?;
    let tables: i64 = conn
        .query_row("SELECT COUNT(*) FROM sqlite_master", [], |r| r.get(0))
        .map_err(corrupt)?;
    if app != APPLICATION_ID && (tables > 0 || version != 0) {
        return Err(StoreError::Foreign {
            path: path.to_path_buf(),
        });
    }
    if version > LATEST {
        return Err(StoreError::TooNew {
            path: path.to_path_buf(),
            found: version,
            latest: LATEST,
        });
    }
    Ok(())
}

/// The columns of a [`TrialRow`], with the trial's sample count.
const TRIAL_ROW_SELECT: &str = "SELECT id, started_at, status, pid, outcome, profile, kind, label,
        (SELECT COUNT(*) FROM samples s WHERE s.trial_id = t.id)
 FROM trials t";

/// A [`TrialRow`] as read, its names still text.
struct RawTrialRow {
    id: i64,
    started_at: String,
    /// `status` and `pid` as stored: what they mean is decided with the trial's lock.
    status: (String, Option<i64>),
    outcome: Option<String>,
    profile: Option<String>,
    kind: String,
    label: Option<String>,
    samples: i64,
}

impl RawTrialRow {
    /// From the columns of [`TRIAL_ROW_SELECT`].
    fn read(r: &rusqlite::Row<'_>) -> rusqlite::Result<Self> {
        Ok(Self {
            id: r.get(0)?,
            started_at: r.get(1)?,
            status: (r.get(2)?, r.get(3)?),
            outcome: r.get(4)?,
            profile: r.get(5)?,
            kind: r.get(6)?,
            label: r.get(7)?,
            samples: r.get(8)?,
        })
    }

    /// The row with its names read (a name this vena does not know is an error).
    fn typed(self, path: &Path) -> Result<TrialRow, StoreError> {
        Ok(TrialRow {
            id: self.id,
            started_at: self.started_at,
            status: status_of(path, self.id, &self.status.0, self.status.1),
            outcome: self
                .outcome
                .map(|o| read_name(path, self.id, "trials.outcome", o))
                .transpose()?,
            samples: self.samples,
            profile: self.profile,
            kind: read_name(path, self.id, "trials.kind", self.kind)?,
            label: self.label,
        })
    }
}

/// The member of `T` that trial `trial`'s `column` holds.
fn read_name<T: Named>(
    path: &Path,
    trial: i64,
    column: &'static str,
    value: String,
) -> Result<T, StoreError> {
    T::from_name(&value).map_err(|e| StoreError::UnknownName {
        path: path.to_path_buf(),
        trial,
        column,
        value,
        allowed: e.allowed,
    })
}

/// The typed record that trial `trial`'s `column` holds.
fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    trial: i64,
    column: &'static str,
    text: &str,
) -> Result<T, StoreError> {
    serde_json::from_str(text).map_err(|source| StoreError::CorruptJson {
        path: path.to_path_buf(),
        trial,
        column,
        source,
    })
}
