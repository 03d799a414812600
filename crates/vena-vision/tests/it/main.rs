//! Integration tests of vena-vision: the loader on hostile bytes, the segmentation and the
//! sites on the dataset's images (three copied into `tests/data/veins`), training's
//! reproducibility.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod loader;
mod sites;
mod training;

use std::path::PathBuf;

/// The test data folder (VEINCV-RL layout).
pub fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/veins")
}

/// A PNG of `w` x `h` 8-bit pixels of `colour`.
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
