//! Integration tests of vena-vision: the loader on hostile bytes, the segmentation and the
//! sites on the dataset's images (three copied into `tests/data/veins`), training's
//! reproducibility.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod cv;
mod loader;
mod rules;
mod sites;
mod training;

use std::path::PathBuf;

/// The test data folder (VEINCV-RL layout).
pub fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/veins")
}

/// The crate's data folder (the built-in models, the recorded cross-validation).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data")
}

/// Asserts that an image's score (`ImageScore` as JSON) is the recorded one: the same fold
/// and verdicts, Dice, IoU and clDice within 0.002, the site within 1.5 px and 1 deg.
pub fn same_score(got: &serde_json::Value, want: &serde_json::Value) {
    let name = &want["name"];
    for k in ["name", "fold", "site_near_vein", "site_on_vein"] {
        assert_eq!(got[k], want[k], "{name}: {k}");
    }
    for k in ["dice", "iou", "cl_dice"] {
        let (a, b) = (got[k].as_f64().unwrap(), want[k].as_f64().unwrap());
        assert!((a - b).abs() <= 2e-3, "{name}: {k} {a} vs recorded {b}");
    }
    assert_eq!(
        got["site"].is_null(),
        want["site"].is_null(),
        "{name}: site"
    );
    if !want["site"].is_null() {
        let f = |v: &serde_json::Value, k: &str| v["site"][k].as_f64().unwrap();
        let moved = (f(got, "x_px") - f(want, "x_px")).hypot(f(got, "y_px") - f(want, "y_px"));
        assert!(moved <= 1.5, "{name}: the site moved {moved} px");
        let turn = (f(got, "direction_deg") - f(want, "direction_deg")).rem_euclid(180.0);
        assert!(
            turn.min(180.0 - turn) <= 1.0,
            "{name}: the site turned {turn} deg"
        );
    }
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
