//! The recorded-trace reader.

use vena_detect::{ForceSample, TraceError, TraceLimits, read_trace, read_trace_with};

fn read(text: &str) -> Result<Vec<ForceSample>, TraceError> {
    read_trace(text.as_bytes())
}

#[test]
fn reads_the_full_trace_format() {
    let text = "t_s,depth_mm,fx_n,fy_n,fz_n,tx_nmm,ty_nmm,tz_nmm,stage,layer\n\
                0.00,0.0,0.1,0.2,0.0125,0,0,0,approach,none\n\
                0.05,0.5,0.1,0.2,0.0250,0,0,0,insertion,skin\n";
    let samples = read(text).unwrap();
    assert_eq!(
        samples,
        [
            ForceSample::with_depth(0.0, 0.0125, 0.0),
            ForceSample::with_depth(0.05, 0.025, 0.5e-3),
        ]
    );
}

#[test]
fn takes_force_n_when_there_is_no_fz_n() {
    let samples = read("force_n,t_s\n1.0,0.0\n").unwrap();
    assert_eq!(samples, [ForceSample::new(0.0, 1.0)]);
}

#[test]
fn an_ambiguous_header_is_refused() {
    for (text, what) in [
        ("force_n,t_s,fz_n\n1.0,0.0,2.0\n", "both fz_n and force_n"),
        ("t_s,fz_n,t_s\n0,1,2\n", "column t_s appears more than once"),
        (
            "t_s,fz_n,fz_n\n0,1,2\n",
            "column fz_n appears more than once",
        ),
        ("t_s,fz_n,depth_mm,depth_mm\n0,1,2,3\n", "column depth_mm"),
    ] {
        let err = read(text).unwrap_err();
        assert!(
            matches!(err, TraceError::Ambiguous { .. }),
            "{text}: {err:?}"
        );
        assert!(err.to_string().contains(what), "{err}");
    }
}

#[test]
fn absurd_values_are_out_of_range_with_the_bounds() {
    for (text, column, allowed) in [
        ("t_s,fz_n\n0,1e308\n", "fz_n", "-1000..1000 N"),
        ("t_s,force_n\n0,-2000\n", "force_n", "-1000..1000 N"),
        ("t_s,fz_n\n0,0\n1e300,0\n", "t_s", "-86400..86400 s"),
        ("t_s,fz_n,depth_mm\n0,0,1e6\n", "depth_mm", "-1000..1000 mm"),
    ] {
        let err = read(text).unwrap_err();
        assert!(
            matches!(&err, TraceError::OutOfRange { column: c, .. } if *c == column),
            "{text}: {err:?}"
        );
        assert!(err.to_string().contains(allowed), "{err}");
    }
}

#[test]
fn an_endless_line_fails_at_the_line_limit() {
    // /dev/zero, as a reader: no line end ever comes.
    let err = read_trace(std::io::repeat(0)).unwrap_err();
    assert!(
        matches!(err, TraceError::LineTooLong { line: 1, max: 4096 }),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "line 1 is longer than 4096 bytes (the longest line a trace may have)"
    );
    // A long line after good ones names its line.
    let text = format!("t_s,fz_n\n0,0\n1,{}\n", "1".repeat(5000));
    let err = read(&text).unwrap_err();
    assert!(
        matches!(err, TraceError::LineTooLong { line: 3, .. }),
        "{err:?}"
    );
}

/// An endless, well-formed trace: a header, then rows with increasing times.
struct EndlessTrace {
    pending: Vec<u8>,
    row: u64,
}

impl std::io::Read for EndlessTrace {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        if self.pending.is_empty() {
            self.pending = format!("{},0.1\n", self.row as f64 * 1e-3).into_bytes();
            self.row += 1;
        }
        let n = buf.len().min(self.pending.len());
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }
}

fn endless() -> EndlessTrace {
    EndlessTrace {
        pending: b"t_s,fz_n\n".to_vec(),
        row: 0,
    }
}

#[test]
fn endless_rows_fail_at_the_row_and_size_limits() {
    let limits = TraceLimits {
        max_rows: 1000,
        ..TraceLimits::default()
    };
    let err = read_trace_with(endless(), &limits).unwrap_err();
    assert!(
        matches!(err, TraceError::TooManyRows { max: 1000 }),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "the trace has more than 1000 rows (the most a trace may have)"
    );
    let limits = TraceLimits {
        max_bytes: 64 << 10,
        ..TraceLimits::default()
    };
    let err = read_trace_with(endless(), &limits).unwrap_err();
    assert!(
        matches!(err, TraceError::TooLarge { max: 65536 }),
        "{err:?}"
    );
    assert!(err.to_string().contains("65536 bytes"), "{err}");
    // Exactly at the limits is fine.
    let text = "t_s,fz_n\n0,0\n1,0\n";
    let exact = TraceLimits {
        max_rows: 2,
        max_bytes: text.len() as u64,
        max_line_bytes: 8,
    };
    assert_eq!(read_trace_with(text.as_bytes(), &exact).unwrap().len(), 2);
}

#[test]
fn the_default_limits_bound_an_endless_trace() {
    // 2,000,000 rows of about 10 bytes: the row limit comes first, well before 256 MiB.
    let err = read_trace(endless()).unwrap_err();
    assert!(
        matches!(err, TraceError::TooManyRows { max: 2_000_000 }),
        "{err:?}"
    );
}

#[test]
fn quoted_cells_are_read() {
    let samples = read("\"t_s\",\"fz_n\",note\n\"0.5\",1,\"a, \"\"b\"\"\"\n").unwrap();
    assert_eq!(samples, [ForceSample::new(0.5, 1.0)]);
    let err = read("t_s,fz_n\n0,\"1\n").unwrap_err();
    assert!(
        matches!(err, TraceError::Malformed { line: 2, .. }),
        "{err:?}"
    );
}

#[test]
fn errors_say_their_cause_once() {
    let err = read("t_s,fz_n\n0.0,0\n0.1\n").unwrap_err();
    assert_eq!(
        err.to_string(),
        "line 3: malformed CSV: 1 cells, but the header has 2 columns"
    );
    let err = read_trace(&b"t_s,fz_n\n0,\xff\n"[..]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "line 2: malformed CSV: invalid UTF-8 at byte 2 of the line"
    );
    assert!(std::error::Error::source(&err).is_none());
    let io = read_trace(std::fs::File::open("/").unwrap()).unwrap_err();
    assert_eq!(io.to_string(), "read error");
    assert!(std::error::Error::source(&io).is_some());
}

#[test]
fn converts_depth_from_mm_and_allows_empty_depth_cells() {
    let samples = read("t_s, fz_n, depth_mm\n0.0, 0.1, 12.5\n0.1, 0.2,\n").unwrap();
    assert_eq!(samples[0].depth_m, Some(12.5e-3));
    assert_eq!(samples[1].depth_m, None);
    assert_eq!(samples[1].force_n, 0.2);
}

#[test]
fn accepts_irregular_spacing() {
    let samples = read("t_s,fz_n\n0.0,0\n0.001,0\n0.5,0\n0.5001,0\n").unwrap();
    assert_eq!(samples.len(), 4);
}

#[test]
fn an_empty_file_or_a_bare_header_is_empty() {
    assert!(matches!(read(""), Err(TraceError::Empty)));
    assert!(matches!(read("t_s,fz_n\n"), Err(TraceError::Empty)));
}

#[test]
fn a_missing_column_lists_the_columns_found() {
    let err = read("time,fz_n\n0,1\n").unwrap_err();
    match &err {
        TraceError::MissingColumn { column, found } => {
            assert_eq!(*column, "t_s");
            assert_eq!(found, &["time", "fz_n"]);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        err.to_string(),
        "missing column t_s; found columns: time, fz_n"
    );
    let err = read("t_s,fx_n\n0,1\n").unwrap_err();
    assert_eq!(
        err.to_string(),
        "missing column fz_n or force_n; found columns: t_s, fx_n"
    );
}

#[test]
fn unparseable_cells_name_their_line_and_column() {
    // The header is line 1, so the third data row is line 4.
    let err = read("t_s,fz_n\n0.0,0.1\n0.1,0.2\n0.2,abc\n").unwrap_err();
    assert!(
        matches!(&err, TraceError::Unparseable { line: 4, column: "fz_n", value } if value == "abc"),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "line 4: column fz_n: `abc` is not a number"
    );
    let err = read("t_s,fz_n\n,0.1\n").unwrap_err();
    assert!(
        matches!(
            err,
            TraceError::Unparseable {
                line: 2,
                column: "t_s",
                ..
            }
        ),
        "{err:?}"
    );
    let err = read("t_s,fz_n,depth_mm\n0,0.1,deep\n").unwrap_err();
    assert!(
        matches!(
            err,
            TraceError::Unparseable {
                line: 2,
                column: "depth_mm",
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn non_finite_cells_are_rejected() {
    for (text, line, column) in [
        ("t_s,fz_n\n0,NaN\n", 2, "fz_n"),
        ("t_s,fz_n\n0,0\n1,0\ninf,0\n", 4, "t_s"),
        ("t_s,force_n\n0,-inf\n", 2, "force_n"),
        ("t_s,fz_n,depth_mm\n0,0,0\n1,0,NaN\n", 3, "depth_mm"),
    ] {
        let err = read(text).unwrap_err();
        match err {
            TraceError::NonFinite {
                line: l, column: c, ..
            } => {
                assert_eq!((l, c), (line, column), "{text}");
            }
            other => panic!("{text}: {other:?}"),
        }
    }
}

#[test]
fn duplicated_and_unsorted_timestamps_name_their_line() {
    let err = read("t_s,fz_n\n0.0,0\n0.1,0\n0.1,0\n").unwrap_err();
    assert!(
        matches!(err, TraceError::DuplicateTime { line: 4, t_s } if t_s == 0.1),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "line 4: duplicated timestamp t_s = 0.1 (timestamps must strictly increase)"
    );
    let err = read("t_s,fz_n\n0.0,0\n0.2,0\n0.1,0\n").unwrap_err();
    assert!(
        matches!(err, TraceError::Unsorted { line: 4, t_s, previous_t_s } if t_s == 0.1 && previous_t_s == 0.2),
        "{err:?}"
    );
}

#[test]
fn blank_lines_still_count_in_line_numbers() {
    let err = read("t_s,fz_n\n0.0,0\n\n0.1,x\n").unwrap_err();
    assert!(
        matches!(err, TraceError::Unparseable { line: 4, .. }),
        "{err:?}"
    );
}

#[test]
fn ragged_rows_are_malformed_csv() {
    let err = read("t_s,fz_n\n0.0,0\n0.1\n").unwrap_err();
    assert!(
        matches!(err, TraceError::Malformed { line: 3, .. }),
        "{err:?}"
    );
}

#[test]
fn crlf_line_ends_and_a_bom_are_accepted() {
    let samples = read("\u{feff}t_s,fz_n\r\n0.0,0.1\r\n0.1,0.2\r\n").unwrap();
    assert_eq!(samples.len(), 2);
    let err = read("t_s,fz_n\r\n0.0,0.1\r\n\r\n0.1,nope\r\n").unwrap_err();
    assert!(
        matches!(err, TraceError::Unparseable { line: 4, .. }),
        "{err:?}"
    );
}
