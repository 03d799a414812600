//! A trial's samples as CSV and JSON (`vena trials export`, the console's exports), written as
//! they are read from the store: nothing of the trial is held in memory (issue 26 item 5).

use std::io::Write;

use serde::Serialize;

use crate::numbers::{echoed, record_text};
use crate::{RecordedSample, Store, StoreError, TrialSummary};

/// The header of [`samples_csv`].
pub const CSV_HEADER: &str = "t_s,depth_mm,fz_n,phase\n";

/// Samples as CSV in the trace schema `vena detect` reads. Numbers are written as a record
/// keeps them ([`crate::numbers`]), so `trials import` gets back every sample of the record.
pub fn samples_csv(samples: &[RecordedSample]) -> String {
    let mut out = Vec::from(CSV_HEADER);
    for s in samples {
        // Writing to a Vec cannot fail.
        let _ = write_csv_row(&mut out, s);
    }
    String::from_utf8(out).unwrap_or_default()
}

/// One row of [`samples_csv`].
pub fn write_csv_row(out: &mut (impl Write + ?Sized), s: &RecordedSample) -> std::io::Result<()> {
    write!(out, "{},", record_text(s.t_s))?;
    if let Some(d) = s.depth_mm {
        out.write_all(record_text(d).as_bytes())?;
    }
    writeln!(
        out,
        ",{},{}",
        record_text(s.fz_n),
        csv_text(s.phase.as_deref().unwrap_or(""))
    )
}

/// Why a streamed export stopped.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The store.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The output (a closed pipe, a full disk, a client gone).
    #[error("writing the export: {0}")]
    Write(#[from] std::io::Error),
}

/// Trial `id`'s samples as [`samples_csv`], into `out` as they are read.
pub fn write_samples_csv(
    store: &Store,
    id: i64,
    out: &mut (impl Write + ?Sized),
) -> Result<(), ExportError> {
    out.write_all(CSV_HEADER.as_bytes())?;
    store.each_sample(id, |s| write_csv_row(out, &s).map_err(ExportError::from))
}

/// A trial's JSON export (`vena trials export --json`, the console's `export.json`):
/// `{"id", "trial", "samples"}`, numbers as a record keeps them ([`crate::numbers`]). The
/// samples are read from the store as they are serialized: the export is never whole in
/// memory (issue 26 item 5).
#[derive(Debug, Serialize)]
pub struct TrialExport<'a> {
    /// The trial's id.
    pub id: i64,
    /// The whole record (the console's export; the CLI's has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trial: Option<Echo<&'a TrialSummary>>,
    /// Every sample, in order.
    pub samples: StoredSamples<'a>,
}

/// A value serialized by the record's number rule ([`echoed`]).
#[derive(Debug)]
pub struct Echo<T>(pub T);

impl<T: Serialize> Serialize for Echo<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        echoed(&self.0)
            .map_err(serde::ser::Error::custom)?
            .serialize(s)
    }
}

/// A trial's samples in the store, serialized as an array while they are read; a store error
/// on the way is kept for [`write_trial_json`] to report as such.
pub struct StoredSamples<'a> {
    store: &'a Store,
    id: i64,
    failed: std::cell::RefCell<Option<StoreError>>,
}

impl std::fmt::Debug for StoredSamples<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StoredSamples")
            .field("id", &self.id)
            .finish_non_exhaustive()
    }
}

impl<'a> StoredSamples<'a> {
    /// Trial `id`'s samples in `store`.
    pub fn new(store: &'a Store, id: i64) -> Self {
        Self {
            store,
            id,
            failed: std::cell::RefCell::new(None),
        }
    }
}

/// Why the samples' serialization stopped: the store, or the serializer.
enum Stop<E> {
    Store(StoreError),
    Serializer(E),
}

impl<E> From<StoreError> for Stop<E> {
    fn from(e: StoreError) -> Self {
        Stop::Store(e)
    }
}

impl Serialize for StoredSamples<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error as _, SerializeSeq as _};
        let mut seq = s.serialize_seq(None)?;
        let read = self.store.each_sample(self.id, |sample| {
            seq.serialize_element(&Echo(&sample))
                .map_err(Stop::Serializer)
        });
        match read {
            Ok(()) => seq.end(),
            Err(Stop::Serializer(e)) => Err(e),
            Err(Stop::Store(e)) => {
                let text = e.to_string();
                *self.failed.borrow_mut() = Some(e);
                Err(S::Error::custom(text))
            }
        }
    }
}

/// `export` as JSON into `out`, as its samples are read (`pretty`: indented as `serde_json`'s
/// pretty printer does, with a final line break).
pub fn write_trial_json(
    export: &TrialExport<'_>,
    pretty: bool,
    out: &mut (impl Write + ?Sized),
) -> Result<(), ExportError> {
    let written = if pretty {
        serde_json::to_writer_pretty(&mut *out, export)
    } else {
        serde_json::to_writer(&mut *out, export)
    };
    if let Err(e) = written {
        return Err(match export.samples.failed.borrow_mut().take() {
            Some(store) => ExportError::Store(store),
            None => ExportError::Write(e.into()),
        });
    }
    if pretty {
        out.write_all(b"\n")?;
    }
    Ok(())
}

/// A CSV cell: quoted when it holds a comma, a quote or a line break.
fn csv_text(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}
