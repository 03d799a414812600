//! Trial records in an embedded SQLite database (WAL mode): each trial's configuration, its
//! samples (written while it runs, in batches no older than 100 ms), its events, outcome and
//! metrics. The schema is versioned (`PRAGMA user_version`) and older databases are upgraded
//! on open; a file that is not a vena database is refused and left untouched.
//!
//! Writers open with [`Store::open`] (creating the file if needed); readers with
//! [`Store::open_read_only`], which never creates a file (a missing one is
//! [`StoreError::Missing`]) and writes nothing, not even SQLite's `-wal` and `-shm`.

mod export;
mod lease;
mod schema;
mod store;
mod writer;

pub use export::samples_csv;
pub use store::{
    SqliteCause, Store, StoreError, TrialFilter, TrialMeta, TrialRow, TrialStatus, TrialSummary,
};
pub use vena_record::{
    Event, EventKind, ImageSite, LinkMetrics, Named, OutcomeFrom, ParseNameError, RigConfig,
    StopReason, TrialConfig, TrialKind, TrialMetrics, TrialOutcome,
};
pub use writer::{RecordedSample, TrialWriter};

/// A configuration value as a record keeps it: `x` to 12 significant digits, so that a value
/// that went through radians (`29.999999999999996`) reads back as the user's `30`.
pub fn echo(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

/// The application id vena writes in its databases' header ("VENA").
pub const APPLICATION_ID: i32 = 0x5645_4E41;
