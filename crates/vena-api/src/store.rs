//! Opening the trial database to read it (`vena trials`, `vena report`, `vena.Store`).

use std::path::Path;

use vena_store::{Store, StoreError};

/// Opens the trial database for reading: read-only, never created (a missing file is bad input
/// naming it). Only an older schema is written: it is upgraded, as on any open.
pub fn open_for_reading(db: &Path) -> Result<Store, StoreError> {
    match Store::open_read_only(db) {
        Err(StoreError::Outdated { .. }) => Store::open(db),
        other => other,
    }
}
