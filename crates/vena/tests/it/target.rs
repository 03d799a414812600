//! `vena target` and `vena run --target-image`: the sites of a vein image, the mask and the
//! overlay, bad input, a blank image, the plan and the trial's record.

use std::path::PathBuf;

use crate::support::{json, stderr, vena};

fn image() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../vena-vision/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png")
        .display()
        .to_string()
}

#[test]
fn target_json_mask_and_overlay() {
    let dir = tempfile::tempdir().unwrap();
    let mask = dir.path().join("mask.png");
    let overlay = dir.path().join("overlay.png");
    let o = vena(&[
        "target",
        &image(),
        "--mm-per-px",
        "0.35",
        "--mask-out",
        mask.to_str().unwrap(),
        "--overlay-out",
        overlay.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    let sites = v["sites"].as_array().unwrap();
    assert!(!sites.is_empty());
    for key in [
        "x_px",
        "y_px",
        "x_mm",
        "y_mm",
        "direction_deg",
        "width_mm",
        "straight_mm",
        "score",
    ] {
        assert!(sites[0][key].is_number(), "{key}: {}", sites[0]);
    }
    let x = sites[0]["x_px"].as_f64().unwrap();
    assert!((sites[0]["x_mm"].as_f64().unwrap() - 0.35 * x).abs() < 1e-3);
    assert_eq!(v["sha256"].as_str().unwrap().len(), 64);
    let m = vena_vision::image::decode_mask(&std::fs::read(&mask).unwrap()).unwrap();
    assert_eq!((m.width, m.height), (512, 512));
    assert_eq!(m.count() as u64, v["vein_px"].as_u64().unwrap());
    let ov = vena_vision::image::decode(&std::fs::read(&overlay).unwrap()).unwrap();
    assert_eq!((ov.width, ov.height), (512, 512));
}

#[test]
fn target_refuses_bad_images_and_finds_no_vein_in_a_blank_one() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    let o = vena(&["target", text.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a PNG"), "{}", stderr(&o));
    let blank = dir.path().join("blank.png");
    let g = vena_vision::Mask::empty(256, 256);
    std::fs::write(&blank, g.to_png().unwrap()).unwrap();
    let o = vena(&["target", blank.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no vein found"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let o = vena(&["target", &image(), "--mm-per-px", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--mm-per-px"), "{}", stderr(&o));
}

#[test]
fn run_plans_from_the_image_and_records_its_hash_and_site() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let out = dir.path().join("run");
    let o = vena(&[
        "run",
        "--target-image",
        &image(),
        "--mm-per-px",
        "0.4",
        "--db",
        db.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(json(&o)["outcome"], "success");
    let o = vena(&[
        "trials",
        "--db",
        db.to_str().unwrap(),
        "show",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = &json(&o)["config"]["target_image"];
    let bytes = std::fs::read(image()).unwrap();
    assert_eq!(t["sha256"], vena_vision::image::sha256_hex(&bytes));
    assert!(t["site"]["x_px"].is_number());
    let (x, y, yaw) = (
        t["stage_x_mm"].as_f64().unwrap(),
        t["stage_y_mm"].as_f64().unwrap(),
        t["stage_yaw_deg"].as_f64().unwrap(),
    );
    assert!(
        (0.0..=70.0).contains(&x) && (0.0..=80.0).contains(&y),
        "{t}"
    );
    assert!(yaw.abs() <= 45.0, "{t}");
    // The yaw runs along the vein's direction in the image.
    let dir_deg = t["site"]["direction_deg"].as_f64().unwrap();
    let d = (yaw - dir_deg).rem_euclid(180.0);
    assert!(d.min(180.0 - d) < 1e-6, "{t}");
    // At 5 mm per px the image is a metre wide: no site is in the workspace.
    let o = vena(&[
        "run",
        "--target-image",
        &image(),
        "--mm-per-px",
        "5",
        "--no-record",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("fits the robot"), "{}", stderr(&o));
}
