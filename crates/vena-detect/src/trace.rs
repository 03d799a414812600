//! Recorded force traces: CSV with a header, one row per sample (DESIGN "Conventions at the
//! edges": `t_s,depth_mm,fx_n,fy_n,fz_n,...`).
//!
//! Columns, by header name (surrounding spaces ignored, other columns ignored):
//!
//! - `t_s` (required): time in s; strictly increasing, any spacing.
//! - `fz_n` or `force_n` (one required; `fz_n` wins if both are there): axial force in N.
//! - `depth_mm` (optional): insertion depth in mm, converted to m; an empty cell means unknown.
//! - `phase` (optional, [`read_trace_rows`] only): the controller's phase, as text; an empty
//!   cell means none.
//!
//! Errors name the line of the file, counting the header as line 1.

use std::io::Read;

use crate::ForceSample;

/// Why a recorded trace could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file has no data row (it is empty or holds only a header).
    #[error("the trace has no samples (the file is empty or holds only a header)")]
    Empty,
    /// A required column is not in the header.
    #[error("missing column {column}; found columns: {}", found_list(.found))]
    MissingColumn {
        /// The column(s) looked for.
        column: &'static str,
        /// The header's columns.
        found: Vec<String>,
    },
    /// A cell is not a number.
    #[error("line {line}: column {column}: `{value}` is not a number")]
    Unparseable {
        /// Line of the file (the header is line 1).
        line: u64,
        /// Column name.
        column: &'static str,
        /// The cell's text.
        value: String,
    },
    /// A cell is NaN or infinite.
    #[error("line {line}: column {column}: `{value}` is not finite")]
    NonFinite {
        /// Line of the file (the header is line 1).
        line: u64,
        /// Column name.
        column: &'static str,
        /// The cell's text.
        value: String,
    },
    /// A sample has the same time as the one before.
    #[error("line {line}: duplicated timestamp t_s = {t_s} (timestamps must strictly increase)")]
    DuplicateTime {
        /// Line of the file (the header is line 1).
        line: u64,
        /// The repeated time, in s.
        t_s: f64,
    },
    /// A sample is earlier than the one before.
    #[error(
        "line {line}: t_s = {t_s} is before the previous sample's {previous_t_s} \
         (timestamps must strictly increase)"
    )]
    Unsorted {
        /// Line of the file (the header is line 1).
        line: u64,
        /// This sample's time, in s.
        t_s: f64,
        /// The previous sample's time, in s.
        previous_t_s: f64,
    },
    /// The CSV itself is malformed (ragged rows, invalid UTF-8) or could not be read.
    #[error("malformed CSV: {0}")]
    Csv(#[from] csv::Error),
}

fn found_list(found: &[String]) -> String {
    if found.is_empty() {
        "(none)".to_owned()
    } else {
        found.join(", ")
    }
}

const TIME: &str = "t_s";
const FZ: &str = "fz_n";
const FORCE: &str = "force_n";
const DEPTH: &str = "depth_mm";
const PHASE: &str = "phase";

/// One row of a recorded trace as written, in the file's units (mm), with its phase.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceRow {
    /// Time, in s.
    pub t_s: f64,
    /// Axial force, in N.
    pub force_n: f64,
    /// Depth, in mm, if the file has it.
    pub depth_mm: Option<f64>,
    /// The controller's phase, if the file has it.
    pub phase: Option<String>,
}

/// 1-based line of a byte offset, for offsets visited in increasing order.
#[derive(Debug, Default)]
struct LineCounter {
    offset: usize,
    newlines: u64,
}

impl LineCounter {
    fn line_at(&mut self, bytes: &[u8], offset: u64) -> u64 {
        let mut offset = usize::try_from(offset)
            .unwrap_or(usize::MAX)
            .min(bytes.len());
        // A record's position is where the previous one ended: skip the blank lines between.
        while matches!(bytes.get(offset), Some(b'\n' | b'\r')) {
            offset += 1;
        }
        if offset > self.offset {
            let seen = bytes[self.offset..offset].iter().filter(|&&b| b == b'\n');
            self.newlines += seen.count() as u64;
            self.offset = offset;
        }
        self.newlines + 1
    }
}

fn parse_cell(line: u64, column: &'static str, text: &str) -> Result<f64, TraceError> {
    let value: f64 = text.parse().map_err(|_| TraceError::Unparseable {
        line,
        column,
        value: text.to_owned(),
    })?;
    if value.is_finite() {
        Ok(value)
    } else {
        Err(TraceError::NonFinite {
            line,
            column,
            value: text.to_owned(),
        })
    }
}

/// Reads a recorded trace (see the [module docs](self) for the columns).
///
/// # Errors
/// [`TraceError`]: an empty file, a missing column, a bad cell or timestamp (with its line), or
/// malformed CSV.
pub fn read_trace(reader: impl Read) -> Result<Vec<ForceSample>, TraceError> {
    Ok(read_trace_rows(reader)?
        .into_iter()
        .map(|r| ForceSample {
            t_s: r.t_s,
            force_n: r.force_n,
            depth_m: r.depth_mm.map(|d| d * 1e-3),
        })
        .collect())
}

/// Reads a recorded trace's rows as written: depth in mm, and the `phase` column too (what
/// `vena trials export` writes, so an import keeps every column).
///
/// # Errors
/// As [`read_trace`].
pub fn read_trace_rows(mut reader: impl Read) -> Result<Vec<TraceRow>, TraceError> {
    // Whole-file read: traces are small, and the bytes give exact line numbers (the csv crate's
    // own line count skips blank lines).
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| TraceError::Csv(csv::Error::from(e)))?;
    let mut lines = LineCounter::default();
    let mut csv = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let header = csv.headers()?.clone();
    if header.is_empty() {
        return Err(TraceError::Empty);
    }
    let find = |name: &str| header.iter().position(|h| h == name);
    let missing = |column| TraceError::MissingColumn {
        column,
        found: header.iter().map(str::to_owned).collect(),
    };
    let time_col = find(TIME).ok_or_else(|| missing(TIME))?;
    let (force_col, force_name) = match (find(FZ), find(FORCE)) {
        (Some(i), _) => (i, FZ),
        (None, Some(i)) => (i, FORCE),
        (None, None) => return Err(missing("fz_n or force_n")),
    };
    let depth_col = find(DEPTH);
    let phase_col = find(PHASE);

    let mut samples = Vec::new();
    let mut record = csv::StringRecord::new();
    while csv.read_record(&mut record)? {
        let line = record
            .position()
            .map_or(0, |p| lines.line_at(&bytes, p.byte()));
        let cell = |i: usize| record.get(i).unwrap_or("");
        let t_s = parse_cell(line, TIME, cell(time_col))?;
        let force_n = parse_cell(line, force_name, cell(force_col))?;
        let depth_mm = match depth_col.map(cell) {
            None | Some("") => None,
            Some(text) => Some(parse_cell(line, DEPTH, text)?),
        };
        let phase = match phase_col.map(cell) {
            None | Some("") => None,
            Some(text) => Some(text.to_owned()),
        };
        if let Some(prev) = samples.last().map(|s: &TraceRow| s.t_s) {
            if t_s == prev {
                return Err(TraceError::DuplicateTime { line, t_s });
            }
            if t_s < prev {
                return Err(TraceError::Unsorted {
                    line,
                    t_s,
                    previous_t_s: prev,
                });
            }
        }
        samples.push(TraceRow {
            t_s,
            force_n,
            depth_mm,
            phase,
        });
    }
    if samples.is_empty() {
        return Err(TraceError::Empty);
    }
    Ok(samples)
}
