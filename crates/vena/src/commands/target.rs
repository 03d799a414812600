//! `vena target`, `vena target-train`, `vena target-eval`: the puncture site from a
//! near-infrared vein image (vena-vision), its model's training and its cross-validation.

use std::path::Path;

use serde::Serialize;
use vena_runtime::image_plan::{self, ImagePlanError};
use vena_vision::eval::{cross_validate, draw_samples, load_dataset, train as train_model};
use vena_vision::{Site, SiteRules, TrainConfig, VeinModel};

use crate::cli::{TargetArgs, TargetEvalArgs, TargetTrainArgs};
use crate::error::bad;
use crate::output::{num, print_json, write_atomic};
use crate::paths;

/// The scale of `--mm-per-px`, checked, or the default.
pub fn mm_per_px(given: Option<f64>) -> anyhow::Result<f64> {
    image_plan::mm_per_px("--mm-per-px", given).map_err(image_error)
}

/// An image's error with its exit code: bad input (2) but for an unreadable file or no vein
/// (1, never an invented site).
pub fn image_error(e: ImagePlanError) -> anyhow::Error {
    if e.is_bad_input() {
        bad(e.to_string())
    } else {
        anyhow::anyhow!(e.to_string())
    }
}

/// The model of `--model`, or the built-in one.
pub fn model(path: Option<&Path>) -> anyhow::Result<VeinModel> {
    let Some(path) = path else {
        return Ok(VeinModel::builtin());
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        bad(format!(
            "cannot read the model {}: {e}",
            paths::display(path)
        ))
    })?;
    VeinModel::from_json(&text).map_err(|e| bad(format!("{}: {e}", paths::display(path))))
}

#[derive(Serialize)]
struct TargetReport<'a> {
    image: String,
    sha256: &'a str,
    width_px: usize,
    height_px: usize,
    mm_per_px: f64,
    vein_px: usize,
    sites: &'a [Site],
}

/// Runs `vena target`.
pub fn run(args: &TargetArgs) -> anyhow::Result<()> {
    let mut inputs = vec![("image", args.image.as_path())];
    inputs.extend(args.model.as_deref().map(|m| ("--model", m)));
    let outputs: Vec<(&str, &Path)> = [
        ("--mask-out", &args.mask_out),
        ("--overlay-out", &args.overlay_out),
    ]
    .into_iter()
    .filter_map(|(flag, p)| p.as_deref().map(|p| (flag, p)))
    .collect();
    paths::check_outputs(&inputs, &outputs)?;
    let mm = mm_per_px(args.mm_per_px)?;
    let model = model(args.model.as_deref())?;
    let t = image_plan::target_image(&args.image, mm, &model).map_err(image_error)?;
    let a = &t.analysis;
    if let Some(path) = &args.mask_out {
        write_atomic(path, &a.mask.to_png()?)?;
    }
    if let Some(path) = &args.overlay_out {
        let travel_px = t.rules.travel_mm / mm;
        let picture = vena_vision::overlay::overlay(&t.gray, &a.mask, &a.sites, travel_px);
        write_atomic(path, &picture.to_png()?)?;
    }
    if a.sites.is_empty() {
        return Err(image_error(image_plan::no_vein(&args.image)));
    }
    let report = TargetReport {
        image: args.image.display().to_string(),
        sha256: &t.sha256,
        width_px: t.gray.width,
        height_px: t.gray.height,
        mm_per_px: mm,
        vein_px: a.mask.count(),
        sites: &a.sites,
    };
    if args.json {
        return print_json(&report);
    }
    outln!(
        "{}: {} x {} px at {} mm/px, {} vein px, {} sites (best first)",
        paths::display(&args.image),
        report.width_px,
        report.height_px,
        num(mm),
        report.vein_px,
        a.sites.len()
    )?;
    outln!("   x_px    y_px    x_mm    y_mm  dir_deg  width_mm  straight_mm  score")?;
    for s in &a.sites {
        outln!(
            "{:7.1} {:7.1} {:7.1} {:7.1} {:8.1} {:9.2} {:12.1} {:6.3}",
            s.x_px,
            s.y_px,
            s.x_mm,
            s.y_mm,
            s.direction_deg,
            s.width_mm,
            s.straight_mm,
            s.score
        )?;
    }
    Ok(())
}

/// Runs `vena target-train`.
pub fn train(args: &TargetTrainArgs) -> anyhow::Result<()> {
    let examples = load_dataset(&args.dir)?;
    let config = TrainConfig::default();
    let samples = draw_samples(&examples, &config);
    let all: Vec<usize> = (0..examples.len()).collect();
    let model = train_model(&examples, &samples, &all, &config)?;
    let mut text = serde_json::to_string(&model)?;
    text.push('\n');
    write_atomic(&args.out, text.as_bytes())?;
    outln!(
        "trained on {} images ({} pixels); thresholds {:?}; wrote {}",
        examples.len(),
        samples.iter().map(|s| s.y.len()).sum::<usize>(),
        model.segmentation,
        crate::paths::display(&args.out)
    )?;
    Ok(())
}

/// Runs `vena target-eval`.
pub fn eval(args: &TargetEvalArgs) -> anyhow::Result<()> {
    let examples = load_dataset(&args.dir)?;
    if args.baseline {
        let b = vena_vision::eval::frangi_baseline(&examples);
        if args.json {
            return print_json(&b);
        }
        outln!(
            "reference (Frangi vesselness, top 3% of the arm) on {} images: Dice {:.3} (pooled {:.3}), IoU {:.3}; strongest response on a vein in {} of {}",
            b.images,
            b.mean_dice,
            b.pooled_dice,
            b.mean_iou,
            b.strongest_on_vein,
            b.images
        )?;
        return Ok(());
    }
    let report = cross_validate(
        &examples,
        &TrainConfig::default(),
        &SiteRules::default(),
        |fold| {
            if !args.json {
                eprintln!("fold {}/{}", fold + 1, vena_vision::eval::FOLDS);
            }
        },
    )?;
    if args.json {
        return print_json(&report);
    }
    outln!(
        "{} images, {} fixed folds (pair i in fold i % {}), each fold's model trained without its test images",
        report.images.len(),
        vena_vision::eval::FOLDS,
        vena_vision::eval::FOLDS
    )?;
    outln!(
        "Dice {:.3} (pooled {:.3}), IoU {:.3} (pooled {:.3})",
        report.mean_dice,
        report.pooled_dice,
        report.mean_iou,
        report.pooled_iou
    )?;
    outln!(
        "site on vein: {} of {} images ({} with a site; within {} px of a vein pixel, direction within {} deg)",
        report.site_on_vein,
        report.images.len(),
        report.with_site,
        vena_vision::eval::SITE_DISTANCE_PX,
        vena_vision::eval::SITE_ANGLE_DEG
    )?;
    Ok(())
}
