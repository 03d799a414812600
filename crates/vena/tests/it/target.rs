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
        "deviation_mm",
        "confidence",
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
    assert!(stderr(&o).contains("no safe site"), "{}", stderr(&o));
    assert_eq!(json(&o)["sites"], serde_json::json!([]));
    for mm in ["0", "0.04", "2.5", "nan"] {
        let o = vena(&["target", &image(), "--mm-per-px", mm]);
        assert_eq!(o.status.code(), Some(2), "{mm}: {}", stderr(&o));
        // The value is echoed by the one number formatter (NaN as Rust spells it).
        let echoed = if mm == "nan" { "NaN" } else { mm };
        assert!(
            stderr(&o).contains(&format!(
                "--mm-per-px {echoed} is out of range: must be 0.05..2"
            )),
            "{}",
            stderr(&o)
        );
    }
    // A JPEG (its signature) is refused as not a PNG; a saturated image and noise have no
    // safe site (exit 1), and print no site.
    let jpeg = dir.path().join("photo.jpg");
    std::fs::write(
        &jpeg,
        [0xff, 0xd8, 0xff, 0xe0, 0, 16, b'J', b'F', b'I', b'F', 0],
    )
    .unwrap();
    let o = vena(&["target", jpeg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a PNG image"), "{}", stderr(&o));
    let (w, h) = (320u32, 240u32);
    let white = vec![255u8; (w * h) as usize];
    let mut state = 88172645463325252u64;
    let noise: Vec<u8> = (0..w * h)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 56) as u8
        })
        .collect();
    for (name, px) in [("white.png", white), ("noise.png", noise)] {
        let path = dir.path().join(name);
        std::fs::write(&path, crate::support::png_gray(w, h, &px)).unwrap();
        for model in ["unet", "classic"] {
            let o = vena(&["target", path.to_str().unwrap(), "--model", model, "--json"]);
            assert_eq!(o.status.code(), Some(1), "{name} {model}: {}", stderr(&o));
            assert_eq!(json(&o)["sites"], serde_json::json!([]), "{name} {model}");
        }
    }
    let o = vena(&["target", &image(), "--model", "bogus"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--model bogus"), "{}", stderr(&o));
}

#[test]
fn target_takes_16_bit_and_rgba_images_as_their_8_bit_grey() {
    // The test image as 16-bit grey and as RGBA: the same site as the original's grey.
    let gray = vena_vision::image::load(std::path::Path::new(&image()))
        .unwrap()
        .gray;
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (gray.width as u32, gray.height as u32);
    let g8: Vec<u8> = gray.px.iter().map(|v| (v * 255.0).round() as u8).collect();
    let sixteen: Vec<u8> = g8.iter().flat_map(|&v| [v, v]).collect();
    let rgba: Vec<u8> = g8.iter().flat_map(|&v| [v, v, v, 7]).collect();
    let mut found = Vec::new();
    for (name, colour, depth, px) in [
        (
            "g8.png",
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &g8,
        ),
        (
            "g16.png",
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
            &sixteen,
        ),
        (
            "rgba.png",
            png::ColorType::Rgba,
            png::BitDepth::Eight,
            &rgba,
        ),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, crate::support::png_bytes(w, h, colour, depth, px)).unwrap();
        let o = vena(&["target", path.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        found.push(json(&o)["sites"][0].clone());
    }
    assert_eq!(found[0], found[1]);
    assert_eq!(found[0], found[2]);
}

#[test]
fn target_explains_each_rejected_candidate_and_takes_the_unet() {
    let o = vena(&["target", &image(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["model"], "classic");
    for r in v["rejected"].as_array().unwrap() {
        let reasons = r["reasons"].as_array().unwrap();
        assert!(!reasons.is_empty(), "{r}");
        for q in reasons {
            assert!(q["rule"].is_string() && q["value"].is_number() && q["limit"].is_number());
        }
    }
    assert!(v["sites"][0]["confidence"].as_f64().unwrap() >= 0.6);
    let o = vena(&["target", &image(), "--model", "unet", "--json"]);
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(1),
        "{}",
        stderr(&o)
    );
    assert_eq!(json(&o)["model"], "unet");
    let text = vena(&["target", &image()]);
    assert!(text.status.success());
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(out.contains("confidence"), "{out}");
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
    // At 2 mm per px the image is a metre wide: no site is in the workspace.
    let o = vena(&[
        "run",
        "--target-image",
        &image(),
        "--mm-per-px",
        "2",
        "--no-record",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("fits the robot"), "{}", stderr(&o));
}

/// Issue 26 item 20: `vena run --target-image` says which site it chose, where the stages go
/// and the yaw, in its text and its JSON, as the record has them.
#[test]
fn run_prints_the_chosen_site_the_stage_position_and_the_yaw() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let out = dir.path().join("run");
    let img = image();
    let run = |json: bool| {
        let mut args = vec![
            "run",
            "--target-image",
            &img,
            "--db",
            db.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        if json {
            args.push("--json");
        }
        vena(&args)
    };
    let o = run(true);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = json(&o)["target_image"].clone();
    let shown = vena(&[
        "trials",
        "--db",
        db.to_str().unwrap(),
        "show",
        "1",
        "--json",
    ]);
    let recorded = json(&shown)["config"]["target_image"].clone();
    assert!(printed["stage_yaw_deg"].is_number(), "{printed}");
    assert_eq!(printed, recorded);
    let o = run(false);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let line = text
        .lines()
        .find(|l| l.starts_with("site: #1 of "))
        .unwrap_or_else(|| panic!("no site line: {text}"));
    let r = &recorded;
    for (what, v) in [
        ("stage at (", &r["stage_x_mm"]),
        (", ", &r["stage_y_mm"]),
        ("yaw ", &r["stage_yaw_deg"]),
    ] {
        let expected = format!("{what}{:.1}", v.as_f64().unwrap());
        assert!(line.contains(&expected), "{expected:?} not in {line}");
    }
}
