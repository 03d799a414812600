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
pub mod numbers;
mod schema;
mod store;
mod writer;

pub use export::{
    CSV_HEADER, Echo, ExportError, StoredSamples, TrialExport, samples_csv, write_csv_row,
    write_samples_csv, write_trial_json,
};
pub use store::{
    SqliteCause, Store, StoreError, TrialFilter, TrialMeta, TrialRow, TrialStatus, TrialSummary,
};
pub use vena_record::{
    Event, EventKind, ImageSite, LinkMetrics, Named, OutcomeFrom, ParseNameError,
    PositioningRecord, RedirectTrigger, RigConfig, StagePoseRecord, StopReason, SuccessBy,
    TrialConfig, TrialKind, TrialMetrics, TrialOutcome, VeinSite, Verdict,
};
pub use writer::{RecordedReading, RecordedSample, TrialWriter};

pub use numbers::{echo, echo_json, echoed, record_text, significant};

/// The application id vena writes in its databases' header ("VENA").
pub const APPLICATION_ID: i32 = 0x5645_4E41;
