//! `vena target`, `vena target-train`, `vena target-eval`: the puncture site from a
//! near-infrared vein image (vena-vision), the classic model's training and the
//! cross-validation of both models.

use std::path::Path;

use serde::Serialize;
use vena_runtime::image_plan::{self, ImagePlanError};
use vena_vision::eval::{
    CvModel, CvReport, cross_validate, draw_samples, load_dataset, train as train_model,
};
use vena_vision::{Rejected, Segmenter, Site, SiteRules, TrainConfig, UnetModel, VeinModel};

use crate::cli::{EvalModel, TargetArgs, TargetEvalArgs, TargetTrainArgs};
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

/// The segmentation model of `--model`.
#[derive(Debug)]
pub enum Model {
    /// The built-in U-Net.
    Unet,
    /// A U-Net from a file.
    UnetFile(UnetModel),
    /// The classic network (built in or from a file).
    Classic(VeinModel),
}

impl Model {
    /// The model to analyse with.
    pub fn segmenter(&self) -> Segmenter<'_> {
        match self {
            Self::Unet => Segmenter::unet(),
            Self::UnetFile(m) => Segmenter::Unet(m),
            Self::Classic(m) => Segmenter::Classic(m),
        }
    }

    fn name(&self) -> &'static str {
        match self {
            Self::Unet | Self::UnetFile(_) => "unet",
            Self::Classic(_) => "classic",
        }
    }
}

/// The model of `--model` (`unet`, `classic`, `FILE.onnx` or `FILE.json`), or the classic
/// one (the default while it cross-validates better than the U-Net: README).
pub fn model(arg: Option<&str>) -> anyhow::Result<Model> {
    match arg {
        Some("unet") => Ok(Model::Unet),
        None | Some("classic") => Ok(Model::Classic(VeinModel::builtin())),
        Some(path) => {
            let p = Path::new(path);
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
            if !matches!(ext, "onnx" | "json") {
                return Err(bad(format!(
                    "--model {path}: must be unet, classic, a FILE.onnx or a FILE.json"
                )));
            }
            let bytes = std::fs::read(p)
                .map_err(|e| bad(format!("--model: cannot read {}: {e}", paths::display(p))))?;
            let invalid =
                |e: vena_vision::VisionError| bad(format!("--model {}: {e}", paths::display(p)));
            if ext == "onnx" {
                Ok(Model::UnetFile(
                    UnetModel::from_onnx(&bytes).map_err(invalid)?,
                ))
            } else {
                let text = String::from_utf8_lossy(&bytes);
                Ok(Model::Classic(
                    VeinModel::from_json(&text).map_err(invalid)?,
                ))
            }
        }
    }
}

#[derive(Serialize)]
struct TargetReport<'a> {
    image: String,
    sha256: &'a str,
    model: &'a str,
    width_px: usize,
    height_px: usize,
    mm_per_px: f64,
    vein_px: usize,
    sites: &'a [Site],
    rejected: &'a [Rejected],
}

/// Runs `vena target`.
pub fn run(args: &TargetArgs) -> anyhow::Result<()> {
    let mut inputs = vec![("image", args.image.as_path())];
    // `--model unet` and `--model classic` name built-in models, not files.
    inputs.extend(
        args.model
            .as_deref()
            .filter(|m| !matches!(*m, "unet" | "classic"))
            .map(|m| ("--model", Path::new(m))),
    );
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
    let t = image_plan::target_image(&args.image, mm, model.segmenter()).map_err(image_error)?;
    let a = &t.analysis;
    if let Some(path) = &args.mask_out {
        write_atomic(path, &a.mask.to_png()?)?;
    }
    if let Some(path) = &args.overlay_out {
        let travel_px = t.rules.travel_mm / mm;
        let picture =
            vena_vision::overlay::overlay(&t.gray, &a.mask, &a.sites, &a.rejected, travel_px);
        write_atomic(path, &picture.to_png()?)?;
    }
    let report = TargetReport {
        image: paths::display(&args.image).to_string(),
        sha256: &t.sha256,
        model: model.name(),
        width_px: t.gray.width,
        height_px: t.gray.height,
        mm_per_px: mm,
        vein_px: a.mask.count(),
        sites: &a.sites,
        rejected: &a.rejected,
    };
    if args.json {
        print_json(&report)?;
    } else {
        print_sites(&report, mm)?;
    }
    if a.sites.is_empty() {
        return Err(image_error(image_plan::no_vein(&args.image)));
    }
    Ok(())
}

fn print_sites(report: &TargetReport<'_>, mm: f64) -> anyhow::Result<()> {
    outln!(
        "{}: {} x {} px at {} mm/px, {} vein px ({}), {} sites (best first), {} rejected",
        report.image,
        report.width_px,
        report.height_px,
        num(mm),
        report.vein_px,
        report.model,
        report.sites.len(),
        report.rejected.len()
    )?;
    if !report.sites.is_empty() {
        outln!(
            "   x_px    y_px    x_mm    y_mm  dir_deg  width_mm  straight_mm  confidence  score"
        )?;
    }
    for s in report.sites {
        outln!(
            "{:7.1} {:7.1} {:7.1} {:7.1} {:8.1} {:9.2} {:12.1} {:11.3} {:6.3}",
            s.x_px,
            s.y_px,
            s.x_mm,
            s.y_mm,
            s.direction_deg,
            s.width_mm,
            s.straight_mm,
            s.confidence,
            s.score
        )?;
    }
    for r in report.rejected {
        let why: Vec<String> = r.reasons.iter().map(ToString::to_string).collect();
        outln!(
            "rejected ({:.0}, {:.0}) px, segment {:.1} mm: {}",
            r.x_px,
            r.y_px,
            r.segment_mm,
            why.join("; ")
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
    let which: Vec<CvModel> = match args.model {
        Some(EvalModel::Unet) => vec![CvModel::Unet],
        Some(EvalModel::Classic) => vec![CvModel::Classic(TrainConfig::default())],
        None => vec![CvModel::Unet, CvModel::Classic(TrainConfig::default())],
    };
    let mut reports = Vec::new();
    for m in which {
        let report = cross_validate(&examples, m, &SiteRules::default(), |fold| {
            if !args.json {
                eprintln!("{m:?}: fold {}/{}", fold + 1, vena_vision::eval::FOLDS);
            }
        })?;
        reports.push(report);
    }
    if args.json {
        return print_json(&reports);
    }
    outln!(
        "{} images, {} fixed folds (sorted by name, contiguous blocks: pair i of n in fold i * {} / n), each fold's model trained without its test images",
        examples.len(),
        vena_vision::eval::FOLDS,
        vena_vision::eval::FOLDS
    )?;
    for r in &reports {
        print_cv(r)?;
    }
    Ok(())
}

fn print_cv(report: &CvReport) -> anyhow::Result<()> {
    let n = report.images.len();
    outln!(
        "{}: Dice {:.3} (pooled {:.3}), IoU {:.3} (pooled {:.3}), clDice {:.3}",
        report.model,
        report.mean_dice,
        report.pooled_dice,
        report.mean_iou,
        report.pooled_iou,
        report.mean_cl_dice
    )?;
    outln!(
        "{}: site within {} px of a vein: {} of {n}; and along it (within {} deg): {} of {n}; no safe site: {} of {n}",
        report.model,
        vena_vision::eval::SITE_DISTANCE_PX,
        report.site_near_vein,
        vena_vision::eval::SITE_ANGLE_DEG,
        report.site_on_vein,
        n - report.with_site
    )?;
    Ok(())
}
