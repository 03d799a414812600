//! Labelled traces on disk: the layout `vena evaluate --traces DIR` reads and
//! `vena evaluate --write-traces DIR` writes.
//!
//! # Layout
//!
//! - `DIR/*.csv` except `labels.csv`: one trace each, in the format `vena detect` reads
//!   ([`vena_detect::trace`]: `t_s`, `fz_n` or `force_n`, optional `depth_mm`; other columns
//!   ignored).
//! - `DIR/NAME.json` beside `DIR/NAME.csv` (optional): the trace's metadata ([`TraceMeta`]):
//!   `needle_gauge`, `tip`, `tissue`, `rate_hz`, `speed_mm_s`, and `vein_depth_mm`, the planned
//!   depth of the vein's upper wall in the trace's `depth_mm` convention (the depth-gated
//!   detector uses it). Every field is optional; unknown fields are ignored.
//! - `DIR/labels.csv`: the columns `trace` (a trace's file name, `NAME.csv`) and `entry_t_s`
//!   (the time of a true vessel entry, in s, in the trace's time); one row per entry, several
//!   rows for several entries; a trace with no row has no entry. Other columns are ignored.
//!
//! # Bad input
//!
//! Every error names the file and, for a cell, its line (the header is line 1): a directory
//! with no trace or no `labels.csv`; a label naming a trace that is not there, outside the
//! trace's time, or given twice; a sidecar that is not JSON, has a field out of range, or
//! whose `rate_hz` disagrees with the trace's own sample spacing by more than 10%.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vena_detect::{ForceSample, TraceError, read_trace};

/// The labels' file name.
pub const LABELS_FILE: &str = "labels.csv";

/// Largest `labels.csv` read, in bytes.
pub const MAX_LABELS_BYTES: u64 = 16 << 20;

/// Largest sidecar read, in bytes.
pub const MAX_SIDECAR_BYTES: u64 = 1 << 20;

/// Most traces in a directory.
pub const MAX_TRACES: usize = 100_000;

/// A trace's metadata, from its JSON sidecar. Every field is optional.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TraceMeta {
    /// Needle gauge, 10..=34.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub needle_gauge: Option<u32>,
    /// The needle's tip, in words (`bevel 12 deg`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<String>,
    /// The tissue or phantom, in words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tissue: Option<String>,
    /// The force's sample rate, in Hz, 0.1..=100000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Insertion speed, in mm/s, 0.01..=100.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mm_s: Option<f64>,
    /// Planned depth of the vein's upper wall, in mm, in the trace's `depth_mm` convention,
    /// -1000..=1000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vein_depth_mm: Option<f64>,
}

/// One labelled trace.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledTrace {
    /// The trace's file name (`NAME.csv`), as `labels.csv` names it.
    pub name: String,
    /// The samples.
    pub samples: Vec<ForceSample>,
    /// Times of the true entries, in s, ascending.
    pub entries_s: Vec<f64>,
    /// The sidecar's metadata (default when there is none).
    pub meta: TraceMeta,
    /// The impedance at the tip, in ohm, one per sample, when the set was simulated (the
    /// `impedance_ohm` column; empty when read: no detector of the benchmark uses it yet).
    pub impedance_ohm: Vec<f64>,
}

/// Why a directory of labelled traces could not be read.
#[derive(Debug, thiserror::Error)]
pub enum LabelledError {
    /// The path is not a directory.
    #[error("{0}: not a directory")]
    NotADirectory(PathBuf),
    /// No trace CSV in the directory.
    #[error("{0}: no trace (no .csv file besides {LABELS_FILE})")]
    Empty(PathBuf),
    /// More traces than [`MAX_TRACES`].
    #[error("{0}: more than {MAX_TRACES} traces")]
    TooManyTraces(PathBuf),
    /// No labels file.
    #[error("{0}: missing (the labels: columns trace,entry_t_s)")]
    NoLabels(PathBuf),
    /// A file is larger than allowed.
    #[error("{path}: larger than {max} bytes")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, in bytes.
        max: u64,
    },
    /// A file could not be read.
    #[error("{path}: cannot read")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A trace is not a valid trace.
    #[error("{path}: {source}")]
    Trace {
        /// The trace's file.
        path: PathBuf,
        /// The cause, with its line.
        #[source]
        source: TraceError,
    },
    /// A sidecar is not valid JSON of the expected shape.
    #[error("{path}: line {line}, column {column}: {reason}")]
    Sidecar {
        /// The sidecar's file.
        path: PathBuf,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        column: usize,
        /// What is wrong.
        reason: String,
    },
    /// A sidecar field out of range, or at odds with its trace.
    #[error("{path}: {field} = {value} is out of range: {allowed}")]
    SidecarRange {
        /// The sidecar's file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The allowed range, or the disagreement.
        allowed: String,
    },
    /// `labels.csv` is malformed at a line.
    #[error("{path}: line {line}: {reason}")]
    Labels {
        /// The labels' file.
        path: PathBuf,
        /// Line (the header is line 1).
        line: u64,
        /// What is wrong.
        reason: String,
    },
}

impl LabelledError {
    /// Whether the error is the input's fault (everything but a read error).
    #[must_use]
    pub const fn is_bad_input(&self) -> bool {
        !matches!(self, Self::Io { .. })
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> LabelledError + '_ {
    move |source| LabelledError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Reads a file of at most `max` bytes.
fn read_bounded(path: &Path, max: u64) -> Result<Vec<u8>, LabelledError> {
    use std::io::Read as _;
    let file = std::fs::File::open(path).map_err(io(path))?;
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(io(path))?;
    if bytes.len() as u64 > max {
        return Err(LabelledError::TooLarge {
            path: path.to_owned(),
            max,
        });
    }
    Ok(bytes)
}

/// Reads every labelled trace of `dir` (see the [module docs](self)), sorted by name.
///
/// # Errors
/// [`LabelledError`], naming the file and line.
pub fn read_labelled(dir: &Path) -> Result<Vec<LabelledTrace>, LabelledError> {
    if !dir.is_dir() {
        return Err(LabelledError::NotADirectory(dir.to_owned()));
    }
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".csv") && name != LABELS_FILE && entry.path().is_file() {
            names.push(name);
            if names.len() > MAX_TRACES {
                return Err(LabelledError::TooManyTraces(dir.to_owned()));
            }
        }
    }
    if names.is_empty() {
        return Err(LabelledError::Empty(dir.to_owned()));
    }
    let labels_path = dir.join(LABELS_FILE);
    if !labels_path.is_file() {
        return Err(LabelledError::NoLabels(labels_path));
    }
    names.sort();
    let mut traces = Vec::with_capacity(names.len());
    for name in names {
        let path = dir.join(&name);
        let file = std::fs::File::open(&path).map_err(io(&path))?;
        let samples =
            read_trace(std::io::BufReader::new(file)).map_err(|source| LabelledError::Trace {
                path: path.clone(),
                source,
            })?;
        let sidecar = path.with_extension("json");
        let meta = if sidecar.is_file() {
            read_sidecar(&sidecar, &samples)?
        } else {
            TraceMeta::default()
        };
        traces.push(LabelledTrace {
            name,
            samples,
            entries_s: Vec::new(),
            meta,
            impedance_ohm: Vec::new(),
        });
    }
    read_labels(&labels_path, &mut traces)?;
    Ok(traces)
}

fn range_error(path: &Path, field: &'static str, value: f64, allowed: &str) -> LabelledError {
    LabelledError::SidecarRange {
        path: path.to_owned(),
        field,
        value,
        allowed: allowed.to_owned(),
    }
}

/// Reads and checks a sidecar; `samples` is its trace (for the rate's check).
fn read_sidecar(path: &Path, samples: &[ForceSample]) -> Result<TraceMeta, LabelledError> {
    let bytes = read_bounded(path, MAX_SIDECAR_BYTES)?;
    let meta: TraceMeta = serde_json::from_slice(&bytes).map_err(|e| LabelledError::Sidecar {
        path: path.to_owned(),
        line: e.line(),
        column: e.column(),
        reason: e.to_string(),
    })?;
    let check = |field, value: Option<f64>, lo: f64, hi: f64, allowed: &str| match value {
        Some(v) if !(v.is_finite() && (lo..=hi).contains(&v)) => {
            Err(range_error(path, field, v, allowed))
        }
        _ => Ok(()),
    };
    check(
        "needle_gauge",
        meta.needle_gauge.map(f64::from),
        10.0,
        34.0,
        "must be 10..=34",
    )?;
    check("rate_hz", meta.rate_hz, 0.1, 1e5, "must be 0.1..=100000 Hz")?;
    check(
        "speed_mm_s",
        meta.speed_mm_s,
        0.01,
        100.0,
        "must be 0.01..=100 mm/s",
    )?;
    check(
        "vein_depth_mm",
        meta.vein_depth_mm,
        -1000.0,
        1000.0,
        "must be -1000..=1000 mm",
    )?;
    if let (Some(rate), Some(spacing)) = (meta.rate_hz, median_spacing_s(samples)) {
        let measured = 1.0 / spacing;
        if (rate - measured).abs() > 0.1 * measured {
            return Err(range_error(
                path,
                "rate_hz",
                rate,
                &format!(
                    "the trace's median sample spacing says {measured:.4} Hz (more than 10% apart)"
                ),
            ));
        }
    }
    Ok(meta)
}

/// The median time between samples, in s (none for a single sample).
fn median_spacing_s(samples: &[ForceSample]) -> Option<f64> {
    let mut d: Vec<f64> = samples.windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// Reads `labels.csv` into the traces' entries.
fn read_labels(path: &Path, traces: &mut [LabelledTrace]) -> Result<(), LabelledError> {
    let bytes = read_bounded(path, MAX_LABELS_BYTES)?;
    let at = |line: u64, reason: String| LabelledError::Labels {
        path: path.to_owned(),
        line,
        reason,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let header = reader
        .headers()
        .map_err(|e| at(1, format!("malformed header: {e}")))?
        .clone();
    let column = |name: &str| -> Result<usize, LabelledError> {
        let mut found = header.iter().enumerate().filter(|(_, h)| *h == name);
        match (found.next(), found.next()) {
            (Some((i, _)), None) => Ok(i),
            (Some(_), Some(_)) => Err(at(1, format!("column {name} appears more than once"))),
            (None, _) => Err(at(
                1,
                format!(
                    "missing column {name} (the header must have trace,entry_t_s; found: {})",
                    header.iter().collect::<Vec<_>>().join(",")
                ),
            )),
        }
    };
    let (trace_col, time_col) = (column("trace")?, column("entry_t_s")?);
    // (trace index, time) -> line of its first appearance.
    let mut seen: Vec<(usize, f64, u64)> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, csv::Position::line);
            at(line, format!("malformed CSV: {e}"))
        })?;
        let line = record.position().map_or(0, csv::Position::line);
        let name = record.get(trace_col).unwrap_or("");
        let text = record.get(time_col).unwrap_or("");
        if name.is_empty() && text.is_empty() {
            continue;
        }
        let Some(k) = traces.iter().position(|t| t.name == name) else {
            let mut reason = format!("trace `{name}` is not in the directory");
            if !name.ends_with(".csv") && traces.iter().any(|t| t.name == format!("{name}.csv")) {
                let _ = write!(reason, " (did you mean `{name}.csv`?)");
            }
            return Err(at(line, reason));
        };
        let t_s: f64 = text.parse().map_err(|_| {
            at(
                line,
                format!("entry_t_s `{text}` is not a number (a time in s)"),
            )
        })?;
        let trace = &mut traces[k];
        let (first, last) = (
            trace.samples[0].t_s,
            trace.samples[trace.samples.len() - 1].t_s,
        );
        if !(t_s.is_finite() && t_s >= first && t_s <= last) {
            return Err(at(
                line,
                format!(
                    "entry_t_s = {text} is outside trace `{name}`, which spans {first}..{last} s"
                ),
            ));
        }
        if let Some(&(_, _, earlier)) = seen.iter().find(|s| s.0 == k && s.1 == t_s) {
            return Err(at(
                line,
                format!("duplicate label: trace `{name}` at {text} s is already on line {earlier}"),
            ));
        }
        seen.push((k, t_s, line));
        trace.entries_s.push(t_s);
    }
    for t in traces.iter_mut() {
        t.entries_s.sort_by(f64::total_cmp);
    }
    Ok(())
}

/// Formats a trace as the layout's CSV: `t_s,depth_mm,fz_n` and, when given, `impedance_ohm`
/// (one value per sample).
#[must_use]
pub fn trace_csv(samples: &[ForceSample], impedance_ohm: Option<&[f64]>) -> String {
    let mut out = String::from("t_s,depth_mm,fz_n");
    if impedance_ohm.is_some() {
        out.push_str(",impedance_ohm");
    }
    out.push('\n');
    for (k, s) in samples.iter().enumerate() {
        let depth = s.depth_m.map_or(String::new(), |d| format!("{}", d * 1e3));
        let _ = write!(out, "{},{depth},{}", s.t_s, s.force_n);
        if let Some(z) = impedance_ohm.and_then(|z| z.get(k)) {
            let _ = write!(out, ",{z:.3}");
        }
        out.push('\n');
    }
    out
}

/// Formats the labels of `traces` as `labels.csv`.
#[must_use]
pub fn labels_csv<'a>(traces: impl IntoIterator<Item = (&'a str, &'a [f64])>) -> String {
    let mut out = String::from("trace,entry_t_s\n");
    for (name, entries) in traces {
        for t in entries {
            let _ = writeln!(out, "{name},{t}");
        }
    }
    out
}
