//! A trial's samples as CSV and JSON (`vena trials export`, the console's exports), written as
//! they are read from the store: nothing of the trial is held in memory (issue 26 item 5).

use std::io::Write;

use crate::numbers::{echoed, record_text};
use crate::{RecordedSample, Store, StoreError};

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

/// Trial `id`'s samples as a JSON object, into `out` as they are read: the members `head`
/// holds (`"id"`, `"trial"` ...), then `"samples"`, an array of the samples' objects, numbers
/// as a record keeps them. `pretty`: indented as `serde_json`'s pretty printer does.
pub fn write_samples_json(
    store: &Store,
    id: i64,
    head: &serde_json::Map<String, serde_json::Value>,
    pretty: bool,
    out: &mut (impl Write + ?Sized),
) -> Result<(), ExportError> {
    let (nl, ind) = if pretty { ("\n", "  ") } else { ("", "") };
    let colon = if pretty { ": " } else { ":" };
    out.write_all(b"{")?;
    for (key, value) in head {
        let value = echoed(value).map_err(std::io::Error::other)?;
        write!(
            out,
            "{nl}{ind}{}{colon}",
            serde_json::Value::from(key.as_str())
        )?;
        if pretty {
            let text = serde_json::to_string_pretty(&value).map_err(std::io::Error::other)?;
            out.write_all(text.replace('\n', "\n  ").as_bytes())?;
        } else {
            serde_json::to_writer(&mut *out, &value).map_err(std::io::Error::other)?;
        }
        out.write_all(b",")?;
    }
    write!(out, "{nl}{ind}\"samples\"{colon}[")?;
    let mut first = true;
    store.each_sample(id, |s| {
        let value = echoed(&s).map_err(std::io::Error::other)?;
        if !first {
            out.write_all(b",")?;
        }
        first = false;
        if pretty {
            let text = serde_json::to_string_pretty(&value).map_err(std::io::Error::other)?;
            write!(out, "\n    {}", text.replace('\n', "\n    "))?;
        } else {
            serde_json::to_writer(&mut *out, &value).map_err(std::io::Error::other)?;
        }
        Ok::<(), ExportError>(())
    })?;
    let close = if first || !pretty { "" } else { "\n  " };
    write!(out, "{close}]{nl}}}{nl}")?;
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
