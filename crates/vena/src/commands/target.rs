//! `vena target`, `vena target-train`, `vena target-eval`: the puncture site from a
//! near-infrared vein image (vena-vision), its model's training and its cross-validation.

use std::path::Path;

use serde::Serialize;
use vena_vision::eval::{cross_validate, draw_samples, load_dataset, train as train_model};
use vena_vision::{Analysis, DEFAULT_MM_PER_PX, Site, SiteRules, TrainConfig, VeinModel};

use crate::cli::{TargetArgs, TargetEvalArgs, TargetTrainArgs};
use crate::error::bad;
use crate::output::{exact, num, print_json, write_atomic};

/// The range of `--mm-per-px`.
pub const MM_PER_PX: (f64, f64) = (0.01, 5.0);

/// The scale given, checked, or the default.
pub fn mm_per_px(given: Option<f64>) -> anyhow::Result<f64> {
    let v = given.unwrap_or(DEFAULT_MM_PER_PX);
    if !(v.is_finite() && (MM_PER_PX.0..=MM_PER_PX.1).contains(&v)) {
        return Err(bad(format!(
            "--mm-per-px {} is out of range: must be {}..{} mm per px",
            exact(v),
            MM_PER_PX.0,
            MM_PER_PX.1
        )));
    }
    Ok(v)
}

/// The model of `--model`, or the built-in one.
pub fn model(path: Option<&Path>) -> anyhow::Result<VeinModel> {
    let Some(path) = path else {
        return Ok(VeinModel::builtin());
    };
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("cannot read the model {}: {e}", path.display())))?;
    VeinModel::from_json(&text).map_err(|e| bad(format!("{}: {e}", path.display())))
}

/// An image analysed: what `vena target` prints and `vena run --target-image` plans from.
#[derive(Debug)]
pub struct Targeted {
    /// SHA-256 of the image file.
    pub sha256: String,
    /// The analysis.
    pub analysis: Analysis,
    /// The image, grey.
    pub gray: vena_vision::Gray,
    /// The rules the sites were found by.
    pub rules: SiteRules,
}

/// Loads and analyses an image.
pub fn target_image(image: &Path, mm_per_px: f64, model: &VeinModel) -> anyhow::Result<Targeted> {
    let loaded = vena_vision::image::load(image)
        .map_err(|e| anyhow::Error::new(e).context(format!("{}", image.display())))?;
    let rules = SiteRules {
        mm_per_px,
        ..SiteRules::default()
    };
    let analysis = vena_vision::analyse(&loaded.gray, model, &rules);
    Ok(Targeted {
        sha256: loaded.sha256,
        analysis,
        gray: loaded.gray,
        rules,
    })
}

/// The error of an image with no site: a runtime failure (exit 1), never an invented site.
pub fn no_vein(image: &Path) -> anyhow::Error {
    anyhow::anyhow!(
        "no vein found in {}: no straight, unbranched stretch of vein of the needle's travel \
         away from the image's border and the arm's edge",
        image.display()
    )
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
    let mm = mm_per_px(args.mm_per_px)?;
    let model = model(args.model.as_deref())?;
    let t = target_image(&args.image, mm, &model)?;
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
        return Err(no_vein(&args.image));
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
        report.image,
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
        args.out.display()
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

/// The plan of `vena run --target-image`: the first site, best first, that the robot can reach
/// with a yaw in its range, and what the trial record keeps of it.
#[derive(Debug)]
pub struct ImagePlan {
    /// The plan.
    pub plan: vena_control::Plan,
    /// The image's hash, the chosen site and the stages' pose, for the trial's configuration.
    pub record: serde_json::Value,
}

/// The camera's frame on the robot's: the image's centre over the workspace's centre, image
/// columns (+x) along the robot's +x, rows (+y, downwards in the image) along its +y. Returns
/// the site in the robot's frame, in m, and the vein's direction there in (-90, 90] deg: a
/// vein has no sense, so the needle may run either way along it, and the way nearer the
/// robot's +x is the one within its yaw range.
pub fn to_robot(site: &Site, image_mm: (f64, f64), workspace: [f64; 3]) -> ([f64; 2], f64) {
    let x = (site.x_mm - 0.5 * image_mm.0) * 1e-3 + 0.5 * workspace[0];
    let y = (site.y_mm - 0.5 * image_mm.1) * 1e-3 + 0.5 * workspace[1];
    let direction = if site.direction_deg > 90.0 {
        site.direction_deg - 180.0
    } else {
        site.direction_deg
    };
    ([x, y], direction)
}

/// Plans an insertion from a vein image: each site in turn (best first) until one is in the
/// workspace and the yaw range; the vein's depth and radius, the pitch and the yaw to the
/// vein are the profile's (`template`, as `vena_rig::plan_for` makes it).
///
/// # Errors
/// "no vein found" (a runtime failure) when the image has no site; a bad-input error naming
/// each site's reason when none fits.
pub fn plan_from_image(
    image: &Path,
    mm_per_px: f64,
    template: &vena_control::Target,
    approach: f64,
) -> anyhow::Result<ImagePlan> {
    let t = target_image(image, mm_per_px, &VeinModel::builtin())?;
    let sites = &t.analysis.sites;
    if sites.is_empty() {
        return Err(no_vein(image));
    }
    let limits = vena_control::RobotLimits::default();
    let image_mm = (
        t.gray.width as f64 * mm_per_px,
        t.gray.height as f64 * mm_per_px,
    );
    let mut why = Vec::new();
    for (rank, site) in sites.iter().enumerate() {
        let (xy, direction_deg) = to_robot(site, image_mm, limits.workspace);
        let target = vena_control::Target {
            site: xy,
            vein_direction: direction_deg.to_radians(),
            ..*template
        };
        match limits.plan(&target, approach) {
            Ok(plan) => {
                let record = serde_json::json!({
                    "image": image.display().to_string(),
                    "sha256": t.sha256,
                    "mm_per_px": mm_per_px,
                    "site_rank": rank + 1,
                    "site": site,
                    "stage_x_mm": xy[0] * 1e3,
                    "stage_y_mm": xy[1] * 1e3,
                    "stage_yaw_deg": plan.pose.yaw.to_degrees(),
                });
                return Ok(ImagePlan { plan, record });
            }
            Err(e) => why.push(format!(
                "site {} ({:.0}, {:.0}) px: {e}",
                rank + 1,
                site.x_px,
                site.y_px
            )),
        }
    }
    Err(bad(format!(
        "{}: none of its {} sites fits the robot (the image's centre is over the workspace's \
         centre): {}",
        image.display(),
        sites.len(),
        why.join("; ")
    )))
}
