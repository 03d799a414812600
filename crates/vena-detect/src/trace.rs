//! Recorded force traces: CSV with a header, one row per sample (DESIGN "Conventions at the
//! edges": `t_s,depth_mm,fx_n,fy_n,fz_n,...`).
//!
//! Columns, by header name (surrounding spaces ignored, other columns ignored):
//!
//! - `t_s` (required): time in s; strictly increasing, any spacing, within
//!   [`MAX_ABS_TIME_S`] of zero.
//! - `fz_n` or `force_n` (exactly one of them): axial force in N, at most [`MAX_ABS_FORCE_N`]
//!   in magnitude.
//! - `depth_mm` (optional): insertion depth in mm, converted to m, at most
//!   [`MAX_ABS_DEPTH_MM`] in magnitude; an empty cell means unknown.
//! - `phase` (optional, [`read_trace_rows`] only): the controller's phase, as text; an empty
//!   cell means none.
//!
//! A column the reader uses may appear only once, and a trace that gives both `fz_n` and
//! `force_n` is refused: which one is the axial force would be a guess.
//!
//! The input is read line by line through a bounded reader ([`TraceLimits`]): a line, the
//! number of rows and the file's size are capped, so a hostile file (`/dev/zero`, a file with
//! no line end) fails fast with the limit in the error instead of filling the memory. Cells are
//! separated by commas; a cell may be quoted (`"..."`, `""` for a quote) but may not span
//! lines.
//!
//! Errors name the line of the file, counting the header as line 1.

use std::io::{BufRead, BufReader, Read};

use crate::ForceSample;

/// Largest magnitude of a force accepted, in N (the Nano17's range is 70 N on its axis; a
/// force sensor on a needle that reads more is not reading a needle).
pub const MAX_ABS_FORCE_N: f64 = 1000.0;
/// Largest magnitude of a timestamp accepted, in s (one day).
pub const MAX_ABS_TIME_S: f64 = 86_400.0;
/// Largest magnitude of a depth accepted, in mm (one metre).
pub const MAX_ABS_DEPTH_MM: f64 = 1000.0;

/// What a trace may hold at most. The defaults hold an hour at 500 Hz or 5 minutes at 7 kHz.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TraceLimits {
    /// Largest file, in bytes (default: 256 MiB).
    pub max_bytes: u64,
    /// Longest line, in bytes without its line end (default: 4096).
    pub max_line_bytes: usize,
    /// Most data rows (default: 2,000,000).
    pub max_rows: usize,
}

impl Default for TraceLimits {
    fn default() -> Self {
        Self {
            max_bytes: 256 << 20,
            max_line_bytes: 4096,
            max_rows: 2_000_000,
        }
    }
}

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
    /// The header names a column twice, or gives both force columns.
    #[error("the header is ambiguous: {what}")]
    Ambiguous {
        /// What is ambiguous.
        what: String,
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
    /// A cell is a number outside the physical bounds of its column.
    #[error("line {line}: column {column}: `{value}` is out of range (allowed: {allowed})")]
    OutOfRange {
        /// Line of the file (the header is line 1).
        line: u64,
        /// Column name.
        column: &'static str,
        /// The cell's text.
        value: String,
        /// The allowed range, with its unit.
        allowed: &'static str,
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
    /// A row is not well-formed CSV (ragged, invalid UTF-8, an unterminated quote).
    #[error("line {line}: malformed CSV: {reason}")]
    Malformed {
        /// Line of the file (the header is line 1).
        line: u64,
        /// What is wrong with it.
        reason: String,
    },
    /// A line is longer than [`TraceLimits::max_line_bytes`].
    #[error("line {line} is longer than {max} bytes (the longest line a trace may have)")]
    LineTooLong {
        /// Line of the file (the header is line 1).
        line: u64,
        /// The limit, in bytes.
        max: usize,
    },
    /// More data rows than [`TraceLimits::max_rows`].
    #[error("the trace has more than {max} rows (the most a trace may have)")]
    TooManyRows {
        /// The limit.
        max: usize,
    },
    /// The file is larger than [`TraceLimits::max_bytes`].
    #[error("the trace is larger than {max} bytes (the largest a trace may be)")]
    TooLarge {
        /// The limit, in bytes.
        max: u64,
    },
    /// The file could not be read.
    #[error("read error")]
    Io(#[source] std::io::Error),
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

fn parse_cell(line: u64, column: &'static str, text: &str) -> Result<f64, TraceError> {
    let value: f64 = text.parse().map_err(|_| TraceError::Unparseable {
        line,
        column,
        value: text.to_owned(),
    })?;
    if !value.is_finite() {
        return Err(TraceError::NonFinite {
            line,
            column,
            value: text.to_owned(),
        });
    }
    let (max, allowed) = match column {
        TIME => (MAX_ABS_TIME_S, "-86400..86400 s"),
        DEPTH => (MAX_ABS_DEPTH_MM, "-1000..1000 mm"),
        _ => (MAX_ABS_FORCE_N, "-1000..1000 N"),
    };
    if value.abs() > max {
        return Err(TraceError::OutOfRange {
            line,
            column,
            value: text.to_owned(),
            allowed,
        });
    }
    Ok(value)
}

/// Splits one line into its trimmed cells, into `cells` (reused: no allocation per row once
/// the buffers are grown).
fn split_line(line: u64, text: &str, cells: &mut Vec<String>) -> Result<(), TraceError> {
    let mut n = 0;
    let mut chars = text.chars().peekable();
    loop {
        if cells.len() == n {
            cells.push(String::new());
        }
        let cell = &mut cells[n];
        cell.clear();
        n += 1;
        // Leading spaces, then a quoted or a plain cell.
        while chars.peek().is_some_and(|c| c.is_whitespace()) {
            chars.next();
        }
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next() {
                    Some('"') if chars.peek() == Some(&'"') => {
                        chars.next();
                        cell.push('"');
                    }
                    Some('"') => break,
                    Some(c) => cell.push(c),
                    None => {
                        return Err(TraceError::Malformed {
                            line,
                            reason: "a quoted cell is not closed on its line".into(),
                        });
                    }
                }
            }
            while chars.peek().is_some_and(|c| c.is_whitespace()) {
                chars.next();
            }
            match chars.next() {
                None => break,
                Some(',') => continue,
                Some(c) => {
                    return Err(TraceError::Malformed {
                        line,
                        reason: format!("`{c}` after a quoted cell (expected a comma)"),
                    });
                }
            }
        }
        let mut ended = true;
        for c in chars.by_ref() {
            if c == ',' {
                ended = false;
                break;
            }
            cell.push(c);
        }
        let trimmed = cell.trim_end().len();
        cell.truncate(trimmed);
        if ended {
            break;
        }
    }
    cells.truncate(n);
    Ok(())
}

/// Reads the next line into `buf` (without its line end), at most `max` bytes; `Ok(false)` at
/// the end of the input.
fn next_line(
    reader: &mut impl BufRead,
    buf: &mut Vec<u8>,
    line: u64,
    limits: &TraceLimits,
    total: &mut u64,
) -> Result<bool, TraceError> {
    buf.clear();
    let cap = limits.max_line_bytes as u64 + 2; // room for "\r\n"
    let n = reader
        .by_ref()
        .take(cap)
        .read_until(b'\n', buf)
        .map_err(TraceError::Io)?;
    *total += n as u64;
    if *total > limits.max_bytes {
        return Err(TraceError::TooLarge {
            max: limits.max_bytes,
        });
    }
    if n == 0 {
        return Ok(false);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
        if buf.last() == Some(&b'\r') {
            buf.pop();
        }
    }
    if buf.len() > limits.max_line_bytes {
        return Err(TraceError::LineTooLong {
            line,
            max: limits.max_line_bytes,
        });
    }
    Ok(true)
}

/// Reads a recorded trace (see the [module docs](self) for the columns) with the default
/// [`TraceLimits`].
///
/// # Errors
/// [`TraceError`]: an empty file, a missing or ambiguous column, a bad cell or timestamp (with
/// its line), malformed CSV, a limit passed, or a read error.
pub fn read_trace(reader: impl Read) -> Result<Vec<ForceSample>, TraceError> {
    read_trace_with(reader, &TraceLimits::default())
}

/// [`read_trace`] with the given limits.
///
/// # Errors
/// As [`read_trace`].
pub fn read_trace_with(
    reader: impl Read,
    limits: &TraceLimits,
) -> Result<Vec<ForceSample>, TraceError> {
    Ok(read_trace_rows_with(reader, limits)?
        .into_iter()
        .map(|r| ForceSample {
            t_s: r.t_s,
            force_n: r.force_n,
            depth_m: r.depth_mm.map(|d| d * 1e-3),
        })
        .collect())
}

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

/// Reads a recorded trace's rows as written: depth in mm, and the `phase` column too (what
/// `vena trials export` writes, so an import keeps every column), with the default limits.
///
/// # Errors
/// As [`read_trace`].
pub fn read_trace_rows(reader: impl Read) -> Result<Vec<TraceRow>, TraceError> {
    read_trace_rows_with(reader, &TraceLimits::default())
}

/// [`read_trace_rows`] with the given limits.
///
/// # Errors
/// As [`read_trace`].
pub fn read_trace_rows_with(
    reader: impl Read,
    limits: &TraceLimits,
) -> Result<Vec<TraceRow>, TraceError> {
    let mut reader = BufReader::new(reader);
    let mut buf = Vec::new();
    let mut total = 0u64;
    let mut cells = Vec::new();
    let mut line = 1u64;
    let text_of = |buf: &[u8], line: u64| -> Result<String, TraceError> {
        String::from_utf8(buf.to_vec()).map_err(|e| TraceError::Malformed {
            line,
            reason: format!(
                "invalid UTF-8 at byte {} of the line",
                e.utf8_error().valid_up_to()
            ),
        })
    };
    if !next_line(&mut reader, &mut buf, line, limits, &mut total)? {
        return Err(TraceError::Empty);
    }
    let header_text = text_of(&buf, line)?;
    let header_text = header_text.strip_prefix('\u{feff}').unwrap_or(&header_text);
    split_line(line, header_text, &mut cells)?;
    let header: Vec<String> = cells.clone();
    if header.iter().all(String::is_empty) {
        return Err(TraceError::Empty);
    }
    for name in [TIME, FZ, FORCE, DEPTH, PHASE] {
        if header.iter().filter(|h| *h == name).count() > 1 {
            return Err(TraceError::Ambiguous {
                what: format!("column {name} appears more than once"),
            });
        }
    }
    let find = |name: &str| header.iter().position(|h| h == name);
    let missing = |column| TraceError::MissingColumn {
        column,
        found: header.clone(),
    };
    let time_col = find(TIME).ok_or_else(|| missing(TIME))?;
    let (force_col, force_name) = match (find(FZ), find(FORCE)) {
        (Some(_), Some(_)) => {
            return Err(TraceError::Ambiguous {
                what: "both fz_n and force_n are given (keep the axial force in one of them)"
                    .into(),
            });
        }
        (Some(i), None) => (i, FZ),
        (None, Some(i)) => (i, FORCE),
        (None, None) => return Err(missing("fz_n or force_n")),
    };
    let depth_col = find(DEPTH);
    let phase_col = find(PHASE);

    let mut samples = Vec::new();
    loop {
        line += 1;
        if !next_line(&mut reader, &mut buf, line, limits, &mut total)? {
            break;
        }
        let text = std::str::from_utf8(&buf).map_err(|e| TraceError::Malformed {
            line,
            reason: format!("invalid UTF-8 at byte {} of the line", e.valid_up_to()),
        })?;
        if text.trim().is_empty() {
            continue;
        }
        if samples.len() == limits.max_rows {
            return Err(TraceError::TooManyRows {
                max: limits.max_rows,
            });
        }
        split_line(line, text, &mut cells)?;
        if cells.len() != header.len() {
            return Err(TraceError::Malformed {
                line,
                reason: format!(
                    "{} cells, but the header has {} columns",
                    cells.len(),
                    header.len()
                ),
            });
        }
        let t_s = parse_cell(line, TIME, &cells[time_col])?;
        let force_n = parse_cell(line, force_name, &cells[force_col])?;
        let depth_mm = match depth_col.map(|i| cells[i].as_str()) {
            None | Some("") => None,
            Some(text) => Some(parse_cell(line, DEPTH, text)?),
        };
        let phase = phase_col
            .map(|i| cells[i].as_str())
            .filter(|p| !p.is_empty())
            .map(str::to_string);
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
