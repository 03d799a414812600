//! `vena calibrate-camera`: fits the image-to-stage transform to a file of marks and writes it
//! into a new rig file's `[camera]` table (the rest of the rig file kept as it was).

use anyhow::Context;
use serde::Serialize;
use toml_edit::{Array, DocumentMut, Item, Table, value};
use vena_control::RigConfig;
use vena_control::camera::{CameraCalibration, fit_camera, parse_marks};
use vena_control::rig_config::PAPER_ROBOT_TOML;

use crate::cli::CalibrateCameraArgs;
use crate::error::bad;
use crate::output::{print_json, write_atomic};

#[derive(Serialize)]
struct Report<'a> {
    marks: u32,
    residual_mm: f64,
    image_to_stage_mm: [[f64; 3]; 2],
    rig: &'a str,
    out: String,
}

/// Runs `vena calibrate-camera`.
pub fn run(args: &CalibrateCameraArgs) -> anyhow::Result<()> {
    let origin = args.marks.display().to_string();
    let text = std::fs::read_to_string(&args.marks)
        .map_err(|e| bad(format!("cannot read the marks file {origin}: {e}")))?;
    let marks = parse_marks(&text, &origin).map_err(bad)?;
    let calibration = fit_camera(&marks).map_err(|e| bad(format!("{origin}: {e}")))?;
    let (rig_text, rig_name) = match &args.rig {
        Some(path) => {
            if same_file(path, &args.out) {
                return Err(bad(format!(
                    "--out {} is the --rig file: write the calibrated rig to a new file",
                    args.out.display()
                )));
            }
            let text = std::fs::read_to_string(path)
                .map_err(|e| bad(format!("cannot read the rig file {}: {e}", path.display())))?;
            (text, path.display().to_string())
        }
        None => (PAPER_ROBOT_TOML.to_owned(), "built-in".to_owned()),
    };
    // The rig must be one before it gets a camera.
    RigConfig::parse(&rig_text, &rig_name).map_err(|e| bad(format!("--rig: {e}")))?;
    let calibrated = with_camera(&rig_text, &rig_name, &calibration)?;
    // What is written reads back as a rig with this camera.
    let check = RigConfig::parse(&calibrated, &args.out.display().to_string())
        .context("the calibrated rig file does not read back")?;
    anyhow::ensure!(
        check.camera == Some(calibration),
        "the calibrated rig file reads back with another camera"
    );
    write_atomic(&args.out, calibrated.as_bytes())?;
    let report = Report {
        marks: calibration.marks,
        residual_mm: calibration.residual_mm,
        image_to_stage_mm: calibration.image_to_stage_mm,
        rig: &rig_name,
        out: args.out.display().to_string(),
    };
    if args.json {
        print_json(&report)?;
    } else {
        let m = &calibration.image_to_stage_mm;
        outln!(
            "camera calibrated on {} marks: residual {:.3} mm (RMS)",
            calibration.marks,
            calibration.residual_mm
        )?;
        outln!(
            "  x_mm = {:.6} u + {:.6} v + {:.3}\n  y_mm = {:.6} u + {:.6} v + {:.3}",
            m[0][0],
            m[0][1],
            m[0][2],
            m[1][0],
            m[1][1],
            m[1][2]
        )?;
        if calibration.marks == 3 {
            outln!("  (3 marks fix the transform exactly: add a 4th to check it)")?;
        }
        outln!("wrote {} (from {rig_name})", args.out.display())?;
    }
    Ok(())
}

/// The rig's text with its `[camera]` table set to `calibration` (the rest unchanged).
fn with_camera(
    rig_text: &str,
    rig_name: &str,
    calibration: &CameraCalibration,
) -> anyhow::Result<String> {
    let mut doc: DocumentMut = rig_text
        .parse()
        .map_err(|e| bad(format!("rig file {rig_name}: {e}")))?;
    let mut table = Table::new();
    table.decor_mut().set_prefix(
        "\n# The camera's image-to-stage transform (vena calibrate-camera): affine, mm from px.\n",
    );
    let rows: Array = calibration
        .image_to_stage_mm
        .iter()
        .map(|row| toml_edit::Value::Array(row.iter().copied().collect::<Array>()))
        .collect();
    table.insert("image_to_stage_mm", value(rows));
    table.insert("residual_mm", value(calibration.residual_mm));
    table.insert("marks", value(i64::from(calibration.marks)));
    doc.insert("camera", Item::Table(table));
    Ok(doc.to_string())
}

fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}
