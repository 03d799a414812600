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
use crate::paths;

/// The folder `path` is in (`.` for a bare file name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Writes `bytes` to `path`: atomically for a regular file, through a character device or a
/// FIFO, refused for the rest ([`crate::paths`]: one rule for every output). Its folder must
/// exist (bad input naming it otherwise): no folder is created for a file. A path that cannot
/// be a file (a folder, or one under a file) is bad input too, said once.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_atomic_with(path, &mut |out| Ok(out.write_all(bytes)?))
}

/// [`write_atomic`], the bytes written by `write` as they come (an export streamed from the
/// store): into the temporary file, renamed into place only once `write` succeeded.
pub fn write_atomic_with(
    path: &Path,
    write: &mut dyn FnMut(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let given = path;
    let path = match paths::destination(given)? {
        paths::Destination::Through(path) => return paths::write_through_with(&path, write),
        paths::Destination::Replace(path) => path,
    };
    let path = path.as_path();
    let dir = folder_of(path);
    if let Some(a) = dir.ancestors().find(|a| a.exists())
        && !a.is_dir()
    {
        return Err(bad(format!(
            "cannot write {}: {} is not a directory",
            paths::display(given),
            paths::display(a)
        )));
    }
    if !dir.is_dir() {
        return Err(bad(format!(
            "cannot write {}: the folder {} does not exist (vena creates no folder for a file)",
            paths::display(given),
            paths::display(dir)
        )));
    }
    let context = || format!("cannot write {}", paths::display(given));
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("cannot write in {}", paths::display(dir)))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // Outputs are for everyone to read, as a plain file would be (the temporary is 0600).
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .with_context(context)?;
    }
    {
        let mut buffered = std::io::BufWriter::new(tmp.as_file_mut());
        write(&mut buffered)
            .and_then(|()| Ok(buffered.flush()?))
            .with_context(context)?;
    }
    tmp.as_file().sync_all().with_context(context)?;
    tmp.persist(path).with_context(context)?;
    Ok(())
}

/// Checks that a command's output folder `dir` can be made: it is a folder, or its parent is
/// (bad input naming it otherwise), or it is the command's `default` (`out/run` ...), whose
/// parents are then made. Creates nothing else.
pub fn check_output_dir(dir: &Path, default: &str) -> anyhow::Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if dir.exists() {
        return Err(bad(format!("--out {}: not a folder", dir.display())));
    }
    if let Some(a) = dir.ancestors().skip(1).find(|a| a.exists())
        && !a.is_dir()
    {
        return Err(bad(format!(
            "--out {}: {} is not a directory",
            dir.display(),
            a.display()
        )));
    }
    let parent = folder_of(dir);
    if dir == Path::new(default) {
        return std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()));
    }
    if !parent.is_dir() {
        return Err(bad(format!(
            "--out {}: the folder {} does not exist (vena creates the output folder, not its parents)",
            dir.display(),
            parent.display()
        )));
    }
    Ok(())
}

/// Makes sure a command's output folder `dir` exists, before the command runs: created if
/// missing, one level (its parent must exist; bad input naming it otherwise), or whole when it
/// is the command's `default` (`out/run` ...).
pub fn output_dir(dir: &Path, default: &str) -> anyhow::Result<()> {
    check_output_dir(dir, default)?;
    match std::fs::create_dir(dir) {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => {
            Err(anyhow::Error::new(e).context(format!("cannot create {}", dir.display())))
        }
        _ => Ok(()),
    }
}

/// Writes the files `(name, bytes)` into the output folder `dir` whole or not at all: into a
/// temporary folder first, then, when `dir` is new, the folder is renamed into place; when it
/// exists, each file is (the last one last: the index of the others). On an error nothing is
/// left. `dir` is checked as [`output_dir`] does.
pub fn write_folder_atomic(
    dir: &Path,
    default: &str,
    files: &[(String, Vec<u8>)],
) -> anyhow::Result<()> {
    check_output_dir(dir, default)?;
    let fresh = !dir.exists();
    let parent = if fresh { folder_of(dir) } else { dir };
    let tmp = tempfile::Builder::new()
        .prefix(".vena-tmp-")
        .tempdir_in(parent)
        .with_context(|| format!("cannot write in {}", parent.display()))?;
    for (name, bytes) in files {
        let path = tmp.path().join(name);
        std::fs::write(&path, bytes)
            .and_then(|()| std::fs::File::open(&path)?.sync_all())
            .with_context(|| format!("cannot write {}", dir.join(name).display()))?;
    }
    if fresh {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // A folder for everyone to read, as a plain one would be (the temporary is 0700).
            std::fs::set_permissions(tmp.path(), std::fs::Permissions::from_mode(0o755))
                .with_context(|| format!("cannot write {}", dir.display()))?;
        }
        std::fs::rename(tmp.path(), dir)
            .with_context(|| format!("cannot write {}", dir.display()))?;
        let _ = tmp.keep();
    } else {
        for (name, _) in files {
            std::fs::rename(tmp.path().join(name), dir.join(name))
                .with_context(|| format!("cannot write {}", dir.join(name).display()))?;
        }
    }
    Ok(())
}

/// The trace as CSV:
/// `t_s,depth_mm,fx_n,fy_n,fz_n,tx_nmm,ty_nmm,tz_nmm,stage,layer,feed_mm,true_fz_n,impedance_ohm`
/// (`impedance_ohm`: one value per sample, the bio-impedance at the tip at 100 kHz).
pub fn trace_csv(scenario: &Scenario, trace: &[TraceSample], impedance_ohm: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(trace.len() * 106 + 128);
    out.extend_from_slice(
        b"t_s,depth_mm,fx_n,fy_n,fz_n,tx_nmm,ty_nmm,tz_nmm,stage,layer,feed_mm,true_fz_n,impedance_ohm\n",
    );
    for (s, z) in trace.iter().zip(impedance_ohm) {
        let f = s.wrench.force;
        let tq = s.wrench.torque;
        let layer = s.medium.map_or("air", |m| scenario.medium_name(m));
        // Writing to a Vec cannot fail.
        let _ = writeln!(
            out,
            "{:.6},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{:.3},{},{},{:.4},{:.5},{:.1}",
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
            num(s.true_axial),
            num(*z)
        );
    }
    out
}

/// Prints a JSON document on stdout ([`json_text`]).
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    let text = json_text(value)?;
    out!("{text}")?;
    Ok(())
}

/// A JSON document as every command writes it: pretty, ending in a line break, its numbers
/// as a record keeps them (`vena_store::numbers`: 12 significant digits, no `-1e-13` noise).
pub fn json_text(value: &impl serde::Serialize) -> anyhow::Result<String> {
    Ok(serde_json::to_string_pretty(&vena_store::echoed(value)?)? + "\n")
}

/// Whether an error is stdout's reader having gone away (`vena ... | head`).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

// A number as a person reads it, and text safe to show: in `vena_report`, shared with the
// console.
pub use vena_report::text::{num, shown};

// How numbers are echoed: in `vena_api`, shared with the Python bindings.
pub use vena_api::numbers::{echo, exact};

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::{echo, exact, write_folder_atomic};

    #[test]
    fn a_folder_is_written_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let listing = |d: &std::path::Path| {
            let mut v: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        let out = dir.path().join("report");
        let good = vec![
            ("a.svg".to_string(), b"a".to_vec()),
            ("index.html".into(), b"i".to_vec()),
        ];
        // The second file cannot be written: nothing is left, not the first one.
        let bad = vec![
            ("a.svg".to_string(), b"a".to_vec()),
            ("no/such.png".into(), b"p".to_vec()),
        ];
        assert!(write_folder_atomic(&out, "out/report", &bad).is_err());
        assert!(listing(dir.path()).is_empty(), "{:?}", listing(dir.path()));
        write_folder_atomic(&out, "out/report", &good).unwrap();
        assert_eq!(listing(&out), ["a.svg", "index.html"]);
        // Into an existing folder: the old files stay until the new ones replace them.
        let newer = vec![
            ("a.svg".to_string(), b"A".to_vec()),
            ("no/such.png".into(), b"p".to_vec()),
        ];
        assert!(write_folder_atomic(&out, "out/report", &newer).is_err());
        assert_eq!(listing(&out), ["a.svg", "index.html"]);
        assert_eq!(std::fs::read(out.join("a.svg")).unwrap(), b"a");
        assert_eq!(listing(dir.path()), ["report"]);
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
