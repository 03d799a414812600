//! Writing results: atomically (a temporary file renamed into place, so nothing is ever
//! half-written) and the trace CSV of DESIGN.md.

/// `println!` that returns the write error (a closed pipe ends the program quietly in `main`).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `print!` that returns the write error.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
    }};
}

use std::io::Write;
use std::path::Path;

use anyhow::Context;
use vena_sim::{Scenario, TraceSample};

/// Writes `bytes` to `path` atomically, creating its directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("cannot write in {}", dir.display()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Outputs are for everyone to read, as a plain file would be (the temporary is 0600).
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    tmp.write_all(bytes)
        .and_then(|()| tmp.as_file().sync_all())
        .with_context(|| format!("cannot write {}", path.display()))?;
    tmp.persist(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// The trace as CSV: `t_s,depth_mm,fx_n,fy_n,fz_n,tx_nmm,ty_nmm,tz_nmm,stage,layer,feed_mm,true_fz_n`.
pub fn trace_csv(scenario: &Scenario, trace: &[TraceSample]) -> Vec<u8> {
    let mut out = Vec::with_capacity(trace.len() * 96 + 128);
    out.extend_from_slice(
        b"t_s,depth_mm,fx_n,fy_n,fz_n,tx_nmm,ty_nmm,tz_nmm,stage,layer,feed_mm,true_fz_n\n",
    );
    for s in trace {
        let f = s.wrench.force;
        let tq = s.wrench.torque;
        let layer = s.medium.map_or("air", |m| scenario.medium_name(m));
        // Writing to a Vec cannot fail.
        let _ = writeln!(
            out,
            "{:.6},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{},{},{:.4},{:.5}",
            num(s.t),
            num(s.depth * 1e3),
            num(f[0]),
            num(f[1]),
            num(f[2]),
            num(tq[0] * 1e3),
            num(tq[1] * 1e3),
            num(tq[2] * 1e3),
            s.stage.as_str(),
            layer,
            num(s.feed * 1e3),
            num(s.true_axial)
        );
    }
    out
}

/// Prints a JSON document on stdout.
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    outln!("{text}")?;
    Ok(())
}

/// Whether an error is stdout's reader having gone away (`vena ... | head`).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// A number as a person reads it, the one number formatter of the CLI's text (summaries,
/// tables, CSV, headings, figure labels). `{}` rounds to six significant digits and drops
/// trailing zeros (`29.999999999999996` prints `30`, `89.9` prints `89.9`), in exponent form
/// outside 1e-4..1e6 (`1e308`); `{:.N}` prints N decimals. Neither ever prints `-0` (`-0.00`
/// prints `0.00`). Width, alignment and `+` work as for `f64`. Data keeps full precision: this
/// is for display only.
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

/// Shorthand for [`Num`].
pub fn num(x: f64) -> Num {
    Num(x)
}

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        let mut s = match f.precision() {
            Some(digits) => format!("{x:.digits$}"),
            None => significant(x, 6),
        };
        if s.starts_with('-') && s[1..].bytes().all(|b| b == b'0' || b == b'.') {
            s.remove(0);
        }
        if f.sign_plus() && !s.starts_with('-') {
            s.insert(0, '+');
        }
        match (f.width(), f.align()) {
            (Some(w), Some(std::fmt::Alignment::Left)) => write!(f, "{s:<w$}"),
            (Some(w), Some(std::fmt::Alignment::Center)) => write!(f, "{s:^w$}"),
            (Some(w), _) => write!(f, "{s:>w$}"),
            (None, _) => f.write_str(&s),
        }
    }
}

/// `x` to `digits` significant digits, trailing zeros dropped; exponent form outside 1e-4..1e6.
fn significant(x: f64, digits: i32) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let trim = |s: String| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    let a = x.abs();
    if (1e-4..1e6).contains(&a) {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // |log10| < 5
        let decimals = (digits - 1 - a.log10().floor() as i32).max(0) as usize;
        let s = trim(format!("{x:.decimals$}"));
        // 999999.95 rounds up to 1000000: the exponent form keeps it short.
        if s.parse::<f64>().is_ok_and(|v| v.abs() < 1e6) {
            return s;
        }
    }
    #[allow(clippy::cast_sign_loss)]
    let precision = (digits - 1).max(0) as usize;
    let e = format!("{x:.precision$e}");
    match e.split_once('e') {
        Some((mantissa, exp)) => format!("{}e{exp}", trim(mantissa.to_string())),
        None => e,
    }
}

/// A user's number in an error message, exactly as given (its shortest form that reads back the
/// same), in exponent form outside 1e-4..1e6: `--pitch 1e308` echoes `1e308`, not 309 digits;
/// `90.0000001` stays `90.0000001`, since that is why it is refused.
pub fn exact(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// An echoed configuration value for JSON: `x` to 12 significant digits, so that a value that
/// went through radians (`29.999999999999996`) reads back as the user's `30`.
pub fn echo(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

#[cfg(test)]
mod tests {
    use super::{echo, exact, num};

    #[test]
    fn numbers_as_a_person_reads_them() {
        assert_eq!(num(29.999999999999996).to_string(), "30");
        assert_eq!(num(89.9).to_string(), "89.9");
        assert_eq!(num(89.9f64.to_radians().to_degrees()).to_string(), "89.9");
        assert_eq!(num(0.5).to_string(), "0.5");
        assert_eq!(num(1000.0).to_string(), "1000");
        assert_eq!(num(-0.0).to_string(), "0");
        assert_eq!(num(2.345_678_9).to_string(), "2.34568");
        assert_eq!(num(1e308).to_string(), "1e308");
        assert_eq!(num(-2.5e-7).to_string(), "-2.5e-7");
        assert_eq!(num(999_999.95).to_string(), "1e6");
        assert_eq!(num(f64::INFINITY).to_string(), "inf");
        assert_eq!(format!("{:.2}", num(-0.001)), "0.00");
        assert_eq!(format!("{:.2}", num(-0.006)), "-0.01");
        assert_eq!(format!("{:>6.1}", num(-0.04)), "   0.0");
        assert_eq!(format!("{:>+6.1}", num(-0.04)), "  +0.0");
        assert_eq!(format!("{:>+6.1}", num(2.0)), "  +2.0");
        assert_eq!(format!("{:<5}|", num(1.5)), "1.5  |");
        assert_eq!(format!("{:.0}", num(89.9)), "90");
    }

    #[test]
    fn exact_numbers_for_errors() {
        assert_eq!(exact(1e308), "1e308");
        assert_eq!(exact(-1e300), "-1e300");
        assert_eq!(exact(90.000_000_1), "90.0000001");
        assert_eq!(exact(1.5e-9), "1.5e-9");
        assert_eq!(exact(30.0), "30");
    }

    #[test]
    fn echoed_values_read_back_as_given() {
        assert_eq!(echo(30f64.to_radians().to_degrees()), 30.0);
        assert_eq!(echo(89.9f64.to_radians().to_degrees()), 89.9);
        assert_eq!(echo(0.0), 0.0);
    }
}
