//! Helpers: run the built `vena` binary.

use std::process::{Command, Output};

/// Runs `vena` with `args` in `dir` (or the current directory).
pub fn vena_in(dir: Option<&std::path::Path>, args: &[&str]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vena"));
    cmd.args(args);
    if let Some(d) = dir {
        cmd.current_dir(d);
    }
    cmd.output().expect("vena runs")
}

/// Runs `vena` with `args`.
pub fn vena(args: &[&str]) -> Output {
    vena_in(None, args)
}

/// Stdout as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Parses stdout as JSON.
pub fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}\nstderr: {}",
            stdout(o),
            stderr(o)
        )
    })
}

/// A PNG of `w` x `h` pixels of `colour` and `depth`.
pub fn png_bytes(
    w: u32,
    h: u32,
    colour: png::ColorType,
    depth: png::BitDepth,
    px: &[u8],
) -> Vec<u8> {
    let mut out = Vec::new();
    let mut e = png::Encoder::new(&mut out, w, h);
    e.set_color(colour);
    e.set_depth(depth);
    let mut wr = e.write_header().unwrap();
    wr.write_image_data(px).unwrap();
    wr.finish().unwrap();
    out
}

/// An 8-bit grey PNG.
pub fn png_gray(w: u32, h: u32, px: &[u8]) -> Vec<u8> {
    png_bytes(w, h, png::ColorType::Grayscale, png::BitDepth::Eight, px)
}
