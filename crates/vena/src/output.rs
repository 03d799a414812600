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
    // A path that cannot be a file is the user's (exit 2), said once.
    if path.is_dir() {
        return Err(crate::error::bad(format!(
            "cannot write {}: it is a directory",
            path.display()
        )));
    }
    if let Some(a) = dir.ancestors().find(|a| a.exists())
        && !a.is_dir()
    {
        return Err(crate::error::bad(format!(
            "cannot write {}: {} is not a directory",
            path.display(),
            a.display()
        )));
    }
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
            s.t,
            s.depth * 1e3,
            f[0],
            f[1],
            f[2],
            tq[0] * 1e3,
            tq[1] * 1e3,
            tq[2] * 1e3,
            s.stage.as_str(),
            layer,
            s.feed * 1e3,
            s.true_axial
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

/// A number for a heading: at most four decimals, trailing zeros dropped (`29.999999999999996`
/// prints as `30`).
pub fn short(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn short_numbers() {
        assert_eq!(short(29.999999999999996), "30");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(1000.0), "1000");
        assert_eq!(short(-0.00001), "0");
        assert_eq!(short(2.34567), "2.3457");
    }
}
