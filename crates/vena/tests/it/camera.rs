//! Tests of `vena calibrate-camera`: a known transform recovered from marks and written into a
//! new rig file that reads back; collinear marks, a large residual and bad lines refused with
//! exit 2 and nothing written.

use std::path::Path;

use crate::support::{json, stderr, vena};

/// Marks of x = 0.1 u - 0.01 v + 5, y = 0.01 u + 0.1 v - 2 (mm from px), 0.01 mm off at most.
fn marks(dir: &Path, bad_mark_mm: f64) -> String {
    let mut text = String::from("u_px,v_px,x_mm,y_mm\n");
    for (k, (u, v)) in [
        (10.0, 20.0),
        (600.0, 40.0),
        (300.0, 450.0),
        (50.0, 400.0),
        (620.0, 470.0),
    ]
    .into_iter()
    .enumerate()
    {
        let off = if k == 2 {
            bad_mark_mm
        } else {
            0.01 * (k as f64 - 2.0) / 2.0
        };
        let x = 0.1 * u - 0.01 * v + 5.0 + off;
        let y = 0.01 * u + 0.1 * v - 2.0;
        text += &format!("{u},{v},{x:.4},{y:.4}\n");
    }
    let path = dir.join("marks.csv");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn a_known_transform_is_fitted_and_stored_in_a_new_rig_file() {
    let dir = tempfile::tempdir().unwrap();
    let marks = marks(dir.path(), 0.0);
    let out = dir.path().join("calibrated.toml");
    let o = vena(&[
        "calibrate-camera",
        &marks,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = json(&o);
    assert_eq!(j["marks"], 5);
    assert!(j["residual_mm"].as_f64().unwrap() < 0.01, "{j}");
    let m = &j["image_to_stage_mm"];
    assert!((m[0][0].as_f64().unwrap() - 0.1).abs() < 1e-4, "{j}");
    assert!((m[1][2].as_f64().unwrap() + 2.0).abs() < 0.05, "{j}");
    let text = std::fs::read_to_string(&out).unwrap();
    // The built-in rig's comments are kept; the camera is a table of its own.
    assert!(
        text.contains("# The paper's robot") && text.contains("[camera]"),
        "{text}"
    );
    let rig = vena_control::RigConfig::parse(&text, "out").unwrap();
    let camera = rig.camera.unwrap();
    let p = camera.to_stage_mm([320.0, 240.0]);
    assert!((p[0] - (32.0 - 2.4 + 5.0)).abs() < 0.1 && (p[1] - (3.2 + 24.0 - 2.0)).abs() < 0.1);
    // It is a rig file: calibrating again from it, to another file, works.
    let again = dir.path().join("again.toml");
    let o = vena(&[
        "calibrate-camera",
        &marks,
        "--rig",
        out.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Never over the rig it starts from.
    let o = vena(&[
        "calibrate-camera",
        &marks,
        "--rig",
        out.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("is the --rig file"), "{}", stderr(&o));
}

#[test]
fn collinear_marks_a_large_residual_and_bad_lines_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.toml");
    let run = |marks: &str| vena(&["calibrate-camera", marks, "--out", out.to_str().unwrap()]);
    let line = dir.path().join("line.csv");
    std::fs::write(
        &line,
        "u_px,v_px,x_mm,y_mm\n0,0,0,0\n10,10,1,1\n20,20,2,2\n30,30,3,3\n",
    )
    .unwrap();
    for (marks, part) in [
        (line.display().to_string(), "collinear"),
        (marks(dir.path(), 3.0), "residual"),
    ] {
        let o = run(&marks);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(part), "{}", stderr(&o));
        assert!(!out.exists());
    }
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "u_px,v_px,x_mm,y_mm\n1,2,3,x\n").unwrap();
    let o = run(bad.to_str().unwrap());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.csv line 2: \"x\" is not a finite number"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
