//! Outputs onto what they should write into (a symlink, a FIFO, a device), onto an input or
//! onto each other; inputs that are folders, missing or FIFOs; file names with control
//! characters (issue 26, items 1, 2 and 4). Never the real /dev/null: a FIFO and links in a
//! temporary folder.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::{stderr, stdout, vena, vena_in};

fn image() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../vena-vision/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png")
}

fn mkfifo(path: &Path) {
    assert!(Command::new("mkfifo").arg(path).status().unwrap().success());
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn an_output_onto_an_input_or_onto_another_output_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    std::fs::copy(image(), &a).unwrap();
    let before = std::fs::read(&a).unwrap();
    let o = vena(&["target", s(&a), "--mask-out", s(&a)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("does not write over its own input"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(&a).unwrap(), before, "the image is intact");
    // Another spelling of the same file, through a link.
    let link = dir.path().join("same.png");
    std::os::unix::fs::symlink(&a, &link).unwrap();
    let o = vena(&["target", s(&a), "--overlay-out", s(&link)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(&a).unwrap(), before);
    let x = dir.path().join("x.png");
    let dotted = dir.path().join(".").join("x.png");
    let o = vena(&[
        "target",
        s(&a),
        "--mask-out",
        s(&x),
        "--overlay-out",
        s(&dotted),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--mask-out and --overlay-out are both"),
        "{}",
        stderr(&o)
    );
    assert!(!x.exists(), "nothing written");
    // trials export onto its own database.
    let db = dir.path().join("t.db");
    let o = vena(&["run", "--db", s(&db), "--out", s(&dir.path().join("run"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let size = std::fs::metadata(&db).unwrap().len();
    let o = vena(&["trials", "--db", s(&db), "export", "1", "--out", s(&db)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(std::fs::metadata(&db).unwrap().len() >= size);
    assert!(vena(&["trials", "--db", s(&db), "list"]).status.success());
}

#[test]
fn links_fifos_and_folders_as_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.png");
    std::fs::copy(image(), &a).unwrap();
    // A link to a regular file: the file it points to is replaced, the link stays a link.
    let real = dir.path().join("real-mask.png");
    std::fs::write(&real, "old").unwrap();
    let link = dir.path().join("mask.png");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let o = vena(&["target", s(&a), "--mask-out", s(&link)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(std::fs::read(&real).unwrap().starts_with(b"\x89PNG"));
    // A link to nothing: refused, nothing made.
    let dangling = dir.path().join("dangling.png");
    std::os::unix::fs::symlink(dir.path().join("none.png"), &dangling).unwrap();
    let o = vena(&["target", s(&a), "--mask-out", s(&dangling)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!dir.path().join("none.png").exists());
    // A FIFO (as /dev/null would be, a character device): written through, never replaced.
    let fifo = dir.path().join("fifo");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_end(&mut bytes)
                .unwrap();
            bytes
        })
    };
    // The reader opens first (bounded: the writer below refuses a FIFO without a reader).
    let mut got = None;
    for _ in 0..100 {
        let o = vena(&["target", s(&a), "--overlay-out", s(&fifo)]);
        if o.status.success() {
            got = Some(reader.join().unwrap());
            break;
        }
        assert!(stderr(&o).contains("no process reads"), "{}", stderr(&o));
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(got.unwrap().starts_with(b"\x89PNG"));
    use std::os::unix::fs::FileTypeExt as _;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    // No reader: refused at once, not waited on.
    let o = vena(&["target", s(&a), "--mask-out", s(&fifo)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    // A folder: bad input.
    let o = vena(&["target", s(&a), "--mask-out", s(dir.path())]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("it is a directory"), "{}", stderr(&o));
    // sweep --out and trials export --out go through the same rule.
    let o = vena(&[
        "sweep",
        "--pitch",
        "20",
        "--speed",
        "1",
        "--out",
        s(&dangling),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn folders_missing_files_and_fifos_as_inputs_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("camera.png");
    mkfifo(&fifo);
    for (path, says) in [
        (dir.path().to_path_buf(), "a directory, not an image file"),
        (dir.path().join("missing.png"), "no such file"),
        (fifo.clone(), "a FIFO, not an image file"),
    ] {
        let o = vena(&["target", s(&path)]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: {}",
            path.display(),
            stderr(&o)
        );
        assert!(stderr(&o).contains(says), "{}", stderr(&o));
    }
}

#[test]
fn file_names_are_printed_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let name = "a\u{1b}[31mred\u{7}.png";
    std::fs::copy(image(), dir.path().join(name)).unwrap();
    let o = vena_in(Some(dir.path()), &["target", name]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(!out.contains('\u{1b}') && !out.contains('\u{7}'), "{out:?}");
    assert!(out.contains("a\\u{1b}[31mred\\u{7}.png"), "{out}");
    let o = vena_in(Some(dir.path()), &["target", "missing\u{1b}[2J.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains('\u{1b}'), "{:?}", stderr(&o));
    assert!(
        stderr(&o).contains("missing\\u{1b}[2J.png"),
        "{}",
        stderr(&o)
    );
}
