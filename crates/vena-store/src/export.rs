//! A trial's samples as CSV (`vena trials export`, the console's export).

use crate::RecordedSample;

/// Samples as CSV in the trace schema `vena detect` reads. Numbers are written in full (the
/// shortest text that reads back as the same number), so `trials import` gets back every
/// sample exactly.
pub fn samples_csv(samples: &[RecordedSample]) -> String {
    use std::fmt::Write as _;
    let mut out = String::from("t_s,depth_mm,fz_n,phase\n");
    for s in samples {
        let _ = write!(out, "{},", s.t_s);
        if let Some(d) = s.depth_mm {
            let _ = write!(out, "{d}");
        }
        let _ = writeln!(
            out,
            ",{},{}",
            s.fz_n,
            csv_text(s.phase.as_deref().unwrap_or(""))
        );
    }
    out
}

/// A CSV cell: quoted when it holds a comma, a quote or a line break.
fn csv_text(text: &str) -> std::borrow::Cow<'_, str> {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\"")).into()
    } else {
        text.into()
    }
}
