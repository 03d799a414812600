//! Writing results: atomically (a temporary file renamed into place, so nothing is ever
//! half-written) and the trace CSV of DESIGN.md.
//!
//! Folders: a file given by path (`--out FILE`, `--write FILE`) is written only into a folder
//! that exists; none is created (a typo would otherwise make a tree up to the root). A
//! command's output folder (`--out DIR` of `run`, `simulate`, `report`) is created if missing,
//! one level: its parent must exist. Only the default folders (`out/run`, `out/simulate`,
//! `out/report`, under the current folder) are created whole.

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

use crate::error::bad;

/// The folder `path` is in (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Writes `bytes` to `path` atomically. Its folder must exist (bad input naming it otherwise):
/// no folder is created for a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = folder_of(path);
    if !dir.is_dir() {
        return Err(bad(format!(
            "cannot write {}: the folder {} does not exist (vena creates no folder for a file)",
            path.display(),
            dir.display()
        )));
    }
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

/// Makes sure a command's output folder `dir` exists, before the command runs: created if
/// missing, one level (its parent must exist; bad input naming it otherwise), or whole when it
/// is the command's `default` (`out/run` ...).
pub fn output_dir(dir: &Path, default: &str) -> anyhow::Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if dir.exists() {
        return Err(bad(format!("--out {}: not a folder", dir.display())));
    }
    if dir == Path::new(default) {
        return std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create {}", dir.display()));
    }
    let parent = folder_of(dir);
    if !parent.is_dir() {
        return Err(bad(format!(
            "--out {}: the folder {} does not exist (vena creates the output folder, not its parents)",
            dir.display(),
            parent.display()
        )));
    }
    match std::fs::create_dir(dir) {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => {
            Err(anyhow::Error::new(e).context(format!("cannot create {}", dir.display())))
        }
        _ => Ok(()),
    }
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
