//! What an output path is, decided once for every output (`--out`, `--mask-out`,
//! `--overlay-out`, `--write`, a command's output folder's files), and outputs kept off the
//! command's inputs and off each other.
//!
//! - A regular file, or nothing yet: written atomically (a temporary file renamed into place).
//! - A symbolic link: followed. To a regular file, the link's target is replaced atomically
//!   (the link stays a link); to a character device or a FIFO, written through as those are; a
//!   link to nothing is refused (vena makes no file at the far end of a link).
//! - A character device (`/dev/null`, a terminal) or a FIFO (`>(cat)`, `mkfifo`): written
//!   through, never replaced. A FIFO no process reads is refused at once, not waited on.
//! - A directory, a block device (a disk) or a socket: refused, bad input.
//!
//! An output onto one of the command's inputs (`vena target a.png --mask-out a.png`) and two
//! outputs on one file (`--mask-out x.png --overlay-out x.png`) are refused, bad input, before
//! anything runs. Two outputs on one character device or FIFO (`/dev/null`) are allowed: each
//! is written through.

use std::fs::Metadata;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};

use crate::error::bad;
use crate::output::shown;

/// Where an output's bytes go.
#[derive(Debug, PartialEq, Eq)]
pub enum Destination {
    /// A regular file (or none yet) at this path, replaced atomically: the path given, or
    /// the file a link given points to.
    Replace(PathBuf),
    /// A character device or a FIFO, written through (opened, never created or renamed over).
    Through(PathBuf),
}

/// A path as printed in a message: control characters escaped ([`shown`]).
pub fn display(path: &Path) -> String {
    shown(&path.display().to_string()).into_owned()
}

/// What the output `path` is (see the module's doc).
///
/// # Errors
/// Bad input for a directory, a block device, a socket or a link to nothing.
pub fn destination(path: &Path) -> anyhow::Result<Destination> {
    let refuse = |what: &str| {
        bad(format!(
            "cannot write {}: it is {what}; vena writes regular files, and writes through \
             character devices (like /dev/null) and FIFOs",
            display(path)
        ))
    };
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        // Nothing there (or a folder that is a file: the writer names it).
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            return Ok(Destination::Replace(path.to_path_buf()));
        }
        Err(e) => {
            return Err(anyhow::Error::new(e).context(format!("cannot write {}", display(path))));
        }
    };
    let meta = if meta.file_type().is_symlink() {
        match std::fs::metadata(path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(refuse("a symbolic link to a file that does not exist"));
            }
            Err(e) => {
                return Err(
                    anyhow::Error::new(e).context(format!("cannot write {}", display(path)))
                );
            }
        }
    } else {
        meta
    };
    let kind = meta.file_type();
    if kind.is_file() {
        // A link's target is replaced, not the link: the path with every link resolved.
        let real = std::fs::canonicalize(path).map_err(|e| {
            anyhow::Error::new(e).context(format!("cannot write {}", display(path)))
        })?;
        Ok(Destination::Replace(real))
    } else if kind.is_char_device() || kind.is_fifo() {
        Ok(Destination::Through(path.to_path_buf()))
    } else if kind.is_dir() {
        Err(refuse("a directory"))
    } else if kind.is_block_device() {
        Err(refuse("a block device"))
    } else {
        Err(refuse("a socket"))
    }
}

/// Writes what `write` writes through the character device or FIFO at `path`: opened without creating
/// or truncating anything; a FIFO that no process reads is refused at once.
pub fn write_through_with(
    path: &Path,
    write: &mut dyn FnMut(&mut dyn std::io::Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use rustix::fs::{OFlags, fcntl_getfl, fcntl_setfl};
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let context = || format!("cannot write {}", display(path));
    // Non-blocking to open: a FIFO without a reader fails (ENXIO) instead of waiting forever.
    let mut file = match std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(OFlags::NONBLOCK.bits().cast_signed())
        .open(path)
    {
        Ok(f) => f,
        Err(e) if e.raw_os_error() == Some(rustix::io::Errno::NXIO.raw_os_error()) => {
            return Err(anyhow::anyhow!(
                "cannot write {}: it is a FIFO that no process reads",
                display(path)
            ));
        }
        Err(e) => return Err(anyhow::Error::new(e).context(context())),
    };
    // Then blocking to write, as any output is (a reader that is slow is waited for).
    let flags = fcntl_getfl(&file).map_err(|e| anyhow::Error::new(e).context(context()))?;
    fcntl_setfl(&file, flags - OFlags::NONBLOCK)
        .map_err(|e| anyhow::Error::new(e).context(context()))?;
    write(&mut file)
        .and_then(|()| Ok(file.flush()?))
        .map_err(|e| e.context(context()))
}

/// A file's identity: its device and inode (links and `./` spellings resolved).
fn identity(meta: &Metadata) -> (u64, u64) {
    (meta.dev(), meta.ino())
}

/// Refuses (bad input) an output that is one of the command's `inputs`, or two outputs on
/// one file, each named by its flag: `outputs` are `(flag, path)`, as are `inputs`. Paths
/// that do not exist yet are compared by their folder's real path and their name.
pub fn check_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> anyhow::Result<()> {
    // What each output would write: None for a device or FIFO (written through, harmless twice).
    let mut targets: Vec<(&str, &Path, Target)> = Vec::new();
    for &(flag, path) in outputs {
        if let Some(t) = target(path) {
            targets.push((flag, path, t));
        }
    }
    for &(in_flag, input) in inputs {
        let Ok(meta) = std::fs::metadata(input) else {
            continue; // a missing input fails when it is read, naming itself
        };
        let id = Target::Existing(identity(&meta));
        if let Some((flag, path, _)) = targets.iter().find(|(_, _, t)| *t == id) {
            return Err(bad(format!(
                "{flag} {} is the {in_flag} {}: vena does not write over its own input",
                display(path),
                display(input)
            )));
        }
    }
    for (i, (flag_a, path_a, a)) in targets.iter().enumerate() {
        if let Some((flag_b, _, _)) = targets[i + 1..].iter().find(|(_, _, b)| b == a) {
            return Err(bad(format!(
                "{flag_a} and {flag_b} are both {}: give each output its own file",
                display(path_a)
            )));
        }
    }
    Ok(())
}

/// The file an output path names, to compare with others.
#[derive(Debug, PartialEq, Eq)]
enum Target {
    /// An existing file, by its identity.
    Existing((u64, u64)),
    /// A file to be made: its folder's real path and its name.
    New(PathBuf),
}

/// The file `path` names, or `None` for a character device or a FIFO (or a path whose
/// folder does not exist: writing it fails, naming it).
fn target(path: &Path) -> Option<Target> {
    match std::fs::metadata(path) {
        Ok(m) if m.file_type().is_char_device() || m.file_type().is_fifo() => None,
        Ok(m) => Some(Target::Existing(identity(&m))),
        Err(_) => {
            let folder = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            let name = path.file_name()?;
            Some(Target::New(std::fs::canonicalize(folder).ok()?.join(name)))
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::{Destination, check_outputs, destination};
    use crate::error::exit_code;

    fn mkfifo(path: &std::path::Path) {
        let mode = rustix::fs::Mode::from_raw_mode(0o600);
        rustix::fs::mkfifoat(rustix::fs::CWD, path, mode).unwrap();
    }

    #[test]
    fn each_kind_of_path_is_written_or_refused() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.csv");
        let new = dir.path().join("new.csv");
        std::fs::write(&file, "old").unwrap();
        let real = std::fs::canonicalize(&file).unwrap();
        assert_eq!(
            destination(&new).unwrap(),
            Destination::Replace(new.clone())
        );
        assert_eq!(
            destination(&file).unwrap(),
            Destination::Replace(real.clone())
        );
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&file, &link).unwrap();
        assert_eq!(destination(&link).unwrap(), Destination::Replace(real));
        let dangling = dir.path().join("dangling.csv");
        std::os::unix::fs::symlink(dir.path().join("none"), &dangling).unwrap();
        let e = destination(&dangling).unwrap_err();
        assert_eq!(exit_code(&e), 2, "{e:#}");
        assert!(e.to_string().contains("does not exist"), "{e:#}");
        let fifo = dir.path().join("fifo");
        mkfifo(&fifo);
        assert_eq!(
            destination(&fifo).unwrap(),
            Destination::Through(fifo.clone())
        );
        let e = destination(dir.path()).unwrap_err();
        assert_eq!(exit_code(&e), 2, "{e:#}");
        assert!(e.to_string().contains("a directory"), "{e:#}");
    }

    #[test]
    fn outputs_stay_off_inputs_and_each_other() {
        let dir = tempfile::tempdir().unwrap();
        let image = dir.path().join("a.png");
        std::fs::write(&image, "png").unwrap();
        let dotted = dir.path().join(".").join("a.png");
        let e = check_outputs(&[("image", &image)], &[("--mask-out", &dotted)]).unwrap_err();
        assert_eq!(exit_code(&e), 2, "{e:#}");
        assert!(e.to_string().contains("own input"), "{e:#}");
        let x = dir.path().join("x.png");
        let e = check_outputs(
            &[("image", &image)],
            &[("--mask-out", &x), ("--overlay-out", &x)],
        )
        .unwrap_err();
        assert!(e.to_string().contains("both"), "{e:#}");
        let y = dir.path().join("y.png");
        check_outputs(
            &[("image", &image)],
            &[("--mask-out", &x), ("--overlay-out", &y)],
        )
        .unwrap();
        let fifo = dir.path().join("fifo");
        mkfifo(&fifo);
        check_outputs(&[], &[("--mask-out", &fifo), ("--overlay-out", &fifo)]).unwrap();
    }
}
