//! Training and cross-validation on a folder laid out as the VEINCV-RL dataset:
//! `images/Image_NAME.png` with `masks/mask_NAME.png`.
//!
//! Folds are fixed: the pairs sorted by name, in [`FOLDS`] contiguous blocks (pair `i` of `n`
//! in fold `i * FOLDS / n`), so that neighbouring names (one person's two arms, one session)
//! share a fold. Each fold's model is trained on the other folds only: the classic model here
//! (its features' scaling and its thresholds too), the U-Net by `train/train_unet.py` (its
//! fold models are built in, and their manifest is checked against the folds).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::features::features;
use crate::model::{Samples, SplitMix};
use crate::morph::{angle_between, principal_direction, thin};
use crate::segment::{dice, fit_params, iou, overlap};
use crate::{
    Gray, Mask, Segmenter, Site, SiteRules, TrainConfig, UnetModel, VeinModel, VisionError, analyse,
};

/// Folds of the cross-validation.
pub const FOLDS: usize = 5;
/// A site is on the vein within this distance of a mask pixel, in px.
pub const SITE_DISTANCE_PX: f32 = 5.0;
/// ... and with its direction within this angle of the vein's, in deg.
pub const SITE_ANGLE_DEG: f32 = 15.0;

/// One image with its true vein mask.
#[derive(Clone, Debug)]
pub struct Example {
    /// The pair's name (`NAME` in `Image_NAME.png`).
    pub name: String,
    /// The image.
    pub gray: Gray,
    /// The true vein mask.
    pub truth: Mask,
}

/// The fold of pair `i` (sorted by name) of `n`.
pub fn fold_of(i: usize, n: usize) -> usize {
    i * FOLDS / n.max(1)
}

/// The image and mask files of a dataset folder, sorted by name.
///
/// # Errors
/// [`VisionError::Layout`] if `dir` has no `images/` folder, an image has no mask, or there is
/// no pair at all; [`VisionError::Io`] if a folder cannot be read.
pub fn pairs(dir: &Path) -> Result<Vec<(String, PathBuf, PathBuf)>, VisionError> {
    let images = dir.join("images");
    let entries = std::fs::read_dir(&images).map_err(|source| VisionError::Io {
        path: images.display().to_string(),
        source,
    })?;
    let mut out = Vec::new();
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(name) = file
            .strip_prefix("Image_")
            .and_then(|f| f.strip_suffix(".png"))
        else {
            continue;
        };
        let mask = dir.join("masks").join(format!("mask_{name}.png"));
        if !mask.is_file() {
            return Err(VisionError::Layout(format!(
                "{}: no mask {}",
                entry.path().display(),
                mask.display()
            )));
        }
        out.push((name.to_owned(), entry.path(), mask));
    }
    if out.is_empty() {
        return Err(VisionError::Layout(format!(
            "{}: no images/Image_NAME.png with masks/mask_NAME.png",
            dir.display()
        )));
    }
    out.sort();
    Ok(out)
}

/// Loads every pair of a dataset folder (see [`pairs`]).
///
/// # Errors
/// As [`pairs`], the loader's, and [`VisionError::Layout`] for a mask not the image's size.
pub fn load_dataset(dir: &Path) -> Result<Vec<Example>, VisionError> {
    pairs(dir)?
        .into_iter()
        .map(|(name, image, mask)| {
            let gray = crate::image::load(&image)?.gray;
            let bytes = std::fs::read(&mask).map_err(|source| VisionError::Io {
                path: mask.display().to_string(),
                source,
            })?;
            let truth = crate::image::decode_mask(&bytes)?;
            if (truth.width, truth.height) != (gray.width, gray.height) {
                return Err(VisionError::Layout(format!(
                    "{}: the mask is {} x {} px, the image {} x {}",
                    mask.display(),
                    truth.width,
                    truth.height,
                    gray.width,
                    gray.height
                )));
            }
            Ok(Example { name, gray, truth })
        })
        .collect()
}

/// The training pixels of each example (the same whichever fold it is in: each image's draw
/// has its own seed, from the config's and its index).
pub fn draw_samples(examples: &[Example], config: &TrainConfig) -> Vec<Samples> {
    examples
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let mut s = Samples::default();
            let mut rng = SplitMix(config.seed.wrapping_mul(1_000_003).wrapping_add(i as u64));
            s.draw(&features(&e.gray), &e.truth, config, &mut rng);
            s
        })
        .collect()
}

/// Trains a model on the examples at `train` (indices), from their drawn samples, and fits
/// the segmentation's thresholds on every third of them.
///
/// # Errors
/// As [`VeinModel::train`].
pub fn train(
    examples: &[Example],
    samples: &[Samples],
    train: &[usize],
    config: &TrainConfig,
) -> Result<VeinModel, VisionError> {
    let mut all = Samples::default();
    for &i in train {
        all.x.extend_from_slice(&samples[i].x);
        all.y.extend_from_slice(&samples[i].y);
    }
    let mut model = VeinModel::train(&all, config)?;
    let maps: Vec<(Vec<f32>, Mask)> = train
        .iter()
        .step_by(3)
        .map(|&i| {
            let e = &examples[i];
            (model.probability(&features(&e.gray)), e.truth.clone())
        })
        .collect();
    model.segmentation = fit_params(&maps);
    model.trained_images = train.len();
    Ok(model)
}

/// The score of one test image.
#[derive(Clone, Debug, Serialize)]
pub struct ImageScore {
    /// The pair's name.
    pub name: String,
    /// Its fold.
    pub fold: usize,
    /// Dice's coefficient of the mask.
    pub dice: f64,
    /// Intersection over union of the mask.
    pub iou: f64,
    /// clDice (Shit et al. 2021): the harmonic mean of the predicted centreline's share
    /// inside the true mask and the true centreline's share inside the predicted mask.
    pub cl_dice: f64,
    /// Overlap counts: (both, predicted, true) pixels.
    pub counts: (u64, u64, u64),
    /// The best site, if any.
    pub site: Option<Site>,
    /// Whether the best site is within [`SITE_DISTANCE_PX`] of a true vein pixel.
    pub site_near_vein: bool,
    /// Whether it is, and its direction within [`SITE_ANGLE_DEG`] of the true centreline's
    /// (see [`site_on_vein`]): a correct site.
    pub site_on_vein: bool,
}

/// The cross-validation's result.
#[derive(Clone, Debug, Serialize)]
pub struct CvReport {
    /// Per image, in the dataset's order.
    pub images: Vec<ImageScore>,
    /// Mean Dice over the images.
    pub mean_dice: f64,
    /// Mean IoU over the images.
    pub mean_iou: f64,
    /// Dice of all test pixels pooled.
    pub pooled_dice: f64,
    /// IoU of all test pixels pooled.
    pub pooled_iou: f64,
    /// Mean clDice over the images.
    pub mean_cl_dice: f64,
    /// Images whose best site is within [`SITE_DISTANCE_PX`] of a true vein pixel.
    pub site_near_vein: usize,
    /// Images whose best site is correct: near a true vein and along it.
    pub site_on_vein: usize,
    /// Images with a site at all (the others: "no safe site").
    pub with_site: usize,
    /// The model: `unet` or `classic`.
    pub model: String,
}

/// Which model [`cross_validate`] scores.
#[derive(Clone, Copy, Debug)]
pub enum CvModel {
    /// The built-in U-Net fold models (trained by `train/train_unet.py`).
    Unet,
    /// The classic network, trained here per fold.
    Classic(TrainConfig),
}

/// clDice of a predicted mask against the truth (1 when both are empty).
pub fn cl_dice(pred: &Mask, truth: &Mask) -> f64 {
    let (sp, st) = (thin(pred), thin(truth));
    let share = |skel: &Mask, mask: &Mask| -> Option<f64> {
        let n = skel.count();
        (n > 0).then(|| {
            skel.px
                .iter()
                .zip(&mask.px)
                .filter(|(s, m)| **s && **m)
                .count() as f64
                / n as f64
        })
    };
    match (share(&sp, truth), share(&st, pred)) {
        (None, None) => 1.0,
        (Some(p), Some(s)) if p + s > 0.0 => 2.0 * p * s / (p + s),
        _ => 0.0,
    }
}

/// The built-in U-Net of each fold, checked against its manifest: the model of fold `k` must
/// not have been trained on any of fold `k`'s pairs.
///
/// # Errors
/// [`VisionError::Model`] if the manifest cannot be read; [`VisionError::Layout`] if a fold's
/// model was trained on one of its test pairs.
pub fn unet_folds(names: &[String]) -> Result<Vec<&'static UnetModel>, VisionError> {
    let manifest: serde_json::Value = serde_json::from_str(crate::unet::MANIFEST)
        .map_err(|e| VisionError::Model(format!("the U-Net manifest: {e}")))?;
    let n = names.len();
    (0..FOLDS)
        .map(|fold| {
            let trained: Vec<&str> = manifest[fold.to_string()]["trained_on"]
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_str()).collect())
                .ok_or_else(|| VisionError::Model(format!("the manifest has no fold {fold}")))?;
            if let Some(seen) = (0..n)
                .filter(|&i| fold_of(i, n) == fold)
                .find(|&i| trained.contains(&names[i].as_str()))
            {
                return Err(VisionError::Layout(format!(
                    "{} is in fold {fold}, but the built-in U-Net of that fold was trained on it: \
                     the folds of this folder are not the ones the models were trained for",
                    names[seen]
                )));
            }
            Ok(UnetModel::fold(fold))
        })
        .collect()
}

/// Whether `site` lies within [`SITE_DISTANCE_PX`] of a pixel of `truth` and its direction
/// within [`SITE_ANGLE_DEG`] of the true vein's local direction (the principal direction of
/// the true mask's centreline within 8 px of its centreline pixel nearest the site).
pub fn site_on_vein(site: &Site, truth: &Mask, truth_centreline: &Mask) -> bool {
    site_check(site, truth, truth_centreline).1
}

/// Whether `site` is within [`SITE_DISTANCE_PX`] of a pixel of `truth`, and whether it also
/// runs along the vein (see [`site_on_vein`]).
pub fn site_check(site: &Site, truth: &Mask, truth_centreline: &Mask) -> (bool, bool) {
    let near = site_near(site, truth);
    (near, near && site_along(site, truth_centreline))
}

fn site_near(site: &Site, truth: &Mask) -> bool {
    nearest(site, truth, SITE_DISTANCE_PX).is_some()
}

fn nearest(site: &Site, m: &Mask, r: f32) -> Option<(f32, f32)> {
    let (sx, sy) = (site.x_px as f32, site.y_px as f32);
    let mut best: Option<(f32, (f32, f32))> = None;
    let ri = r.ceil() as i64;
    for y in (sy as i64 - ri).max(0)..=(sy as i64 + ri).min(m.height as i64 - 1) {
        for x in (sx as i64 - ri).max(0)..=(sx as i64 + ri).min(m.width as i64 - 1) {
            let d = (x as f32 - sx).hypot(y as f32 - sy);
            if d <= r && m.px[y as usize * m.width + x as usize] && best.is_none_or(|(b, _)| d < b)
            {
                best = Some((d, (x as f32, y as f32)));
            }
        }
    }
    best.map(|(_, p)| p)
}

fn site_along(site: &Site, truth_centreline: &Mask) -> bool {
    let Some((cx, cy)) = nearest(site, truth_centreline, 20.0) else {
        return false;
    };
    let Some((vein, _)) = principal_direction(truth_centreline, cx, cy, 8.0) else {
        return false;
    };
    let site_angle = (site.direction_deg as f32).to_radians();
    angle_between(site_angle, vein) <= SITE_ANGLE_DEG.to_radians()
}

/// Cross-validates `which` over [`FOLDS`] fixed folds; `progress` is told each fold's number
/// as it starts.
///
/// # Errors
/// As [`train`] (the classic model), [`unet_folds`] (the U-Net) and [`analyse`].
pub fn cross_validate(
    examples: &[Example],
    which: CvModel,
    rules: &SiteRules,
    mut progress: impl FnMut(usize),
) -> Result<CvReport, VisionError> {
    let n = examples.len();
    let names: Vec<String> = examples.iter().map(|e| e.name.clone()).collect();
    let (unets, samples, config) = match which {
        CvModel::Unet => (unet_folds(&names)?, Vec::new(), TrainConfig::default()),
        CvModel::Classic(config) => (Vec::new(), draw_samples(examples, &config), config),
    };
    let mut images = Vec::with_capacity(n);
    // The fold's number picks its test pairs as well as its model.
    #[allow(clippy::needless_range_loop)]
    for fold in 0..FOLDS {
        progress(fold);
        let (test, train_idx): (Vec<usize>, Vec<usize>) =
            (0..n).partition(|&i| fold_of(i, n) == fold);
        let classic;
        let model = match which {
            CvModel::Unet => Segmenter::Unet(unets[fold]),
            CvModel::Classic(_) => {
                classic = train(examples, &samples, &train_idx, &config)?;
                Segmenter::Classic(&classic)
            }
        };
        for i in test {
            images.push(score(&examples[i], fold, model, rules)?);
        }
    }
    Ok(summarise(
        images,
        match which {
            CvModel::Unet => "unet",
            CvModel::Classic(_) => "classic",
        },
    ))
}

/// The score of one test image by `model` (of `fold`).
///
/// # Errors
/// As [`analyse`].
pub fn score(
    e: &Example,
    fold: usize,
    model: Segmenter<'_>,
    rules: &SiteRules,
) -> Result<ImageScore, VisionError> {
    let a = analyse(&e.gray, model, rules)?;
    let counts = overlap(&a.mask, &e.truth);
    let site = a.sites.first().copied();
    let (near, on) = site.map_or((false, false), |s| {
        site_check(&s, &e.truth, &thin(&e.truth))
    });
    Ok(ImageScore {
        name: e.name.clone(),
        fold,
        dice: dice(counts),
        iou: iou(counts),
        cl_dice: cl_dice(&a.mask, &e.truth),
        counts,
        site,
        site_near_vein: near,
        site_on_vein: on,
    })
}

/// The report of the images' scores (sorted by name).
pub fn summarise(mut images: Vec<ImageScore>, model: &str) -> CvReport {
    images.sort_by(|a, b| a.name.cmp(&b.name));
    let n = images.len().max(1) as f64;
    let pooled = images.iter().fold((0, 0, 0), |acc, s| {
        (acc.0 + s.counts.0, acc.1 + s.counts.1, acc.2 + s.counts.2)
    });
    CvReport {
        mean_dice: images.iter().map(|s| s.dice).sum::<f64>() / n,
        mean_iou: images.iter().map(|s| s.iou).sum::<f64>() / n,
        pooled_dice: dice(pooled),
        pooled_iou: iou(pooled),
        mean_cl_dice: images.iter().map(|s| s.cl_dice).sum::<f64>() / n,
        site_near_vein: images.iter().filter(|s| s.site_near_vein).count(),
        site_on_vein: images.iter().filter(|s| s.site_on_vein).count(),
        with_site: images.iter().filter(|s| s.site.is_some()).count(),
        model: model.to_owned(),
        images,
    }
}

/// The reference the issue measures against, on the same features: Frangi's vesselness
/// (Frangi et al. 1998, for dark vessels: `l1 > 0`; beta = 0.5, c = half the image's largest
/// Hessian norm) at the best of the scales, keeping the top 3% of the arm's pixels.
#[derive(Clone, Debug, Serialize)]
pub struct BaselineReport {
    /// Mean Dice over the images.
    pub mean_dice: f64,
    /// Dice of all pixels pooled.
    pub pooled_dice: f64,
    /// Mean IoU over the images.
    pub mean_iou: f64,
    /// Images whose strongest vesselness lies within [`SITE_DISTANCE_PX`] of a true vein pixel.
    pub strongest_on_vein: usize,
    /// Images.
    pub images: usize,
}

/// Frangi's vesselness of each pixel, from the features' eigenvalues.
pub fn vesselness(f: &crate::features::Features) -> Vec<f32> {
    let n = f.width * f.height;
    let scales = crate::features::SCALES.len();
    let mut c = 0.0f32;
    for i in 0..n {
        for k in 0..scales {
            let v = f.of(i);
            c = c.max(v[3 + 3 * k].hypot(v[4 + 3 * k]));
        }
    }
    let c = (0.5 * c).max(1e-6);
    (0..n)
        .map(|i| {
            let v = f.of(i);
            (0..scales)
                .map(|k| {
                    let (l1, l2) = (v[3 + 3 * k], v[4 + 3 * k]);
                    if l1 <= 0.0 {
                        return 0.0;
                    }
                    let rb = l2 / l1;
                    let s2 = l1 * l1 + l2 * l2;
                    (-rb * rb / 0.5).exp() * (1.0 - (-s2 / (2.0 * c * c)).exp())
                })
                .fold(0.0, f32::max)
        })
        .collect()
}

/// Scores the reference on every example (nothing is trained).
pub fn frangi_baseline(examples: &[Example]) -> BaselineReport {
    let mut pooled = (0, 0, 0);
    let (mut dice_sum, mut iou_sum, mut on) = (0.0, 0.0, 0);
    for e in examples {
        let f = features(&e.gray);
        let v = vesselness(&f);
        let arm = crate::segment::arm_mask(&f.brightness);
        let mut inside: Vec<f32> = (0..v.len()).filter(|&i| arm.px[i]).map(|i| v[i]).collect();
        inside.sort_by(|a, b| b.total_cmp(a));
        let cut = inside
            .get(inside.len() * 3 / 100)
            .copied()
            .unwrap_or(f32::INFINITY);
        let mask = Mask {
            width: e.gray.width,
            height: e.gray.height,
            px: v.iter().zip(&arm.px).map(|(&v, &a)| a && v > cut).collect(),
        };
        let counts = overlap(&mask, &e.truth);
        pooled = (
            pooled.0 + counts.0,
            pooled.1 + counts.1,
            pooled.2 + counts.2,
        );
        dice_sum += dice(counts);
        iou_sum += iou(counts);
        let best = (0..v.len())
            .filter(|&i| arm.px[i])
            .max_by(|&a, &b| v[a].total_cmp(&v[b]));
        if let Some(b) = best {
            let (bx, by) = ((b % e.gray.width) as i64, (b / e.gray.width) as i64);
            let r = SITE_DISTANCE_PX as i64;
            let near = (-r..=r).any(|dy| {
                (-r..=r).any(|dx| {
                    let (x, y) = (bx + dx, by + dy);
                    dx * dx + dy * dy <= r * r
                        && x >= 0
                        && y >= 0
                        && x < e.gray.width as i64
                        && y < e.gray.height as i64
                        && e.truth.px[y as usize * e.gray.width + x as usize]
                })
            });
            on += usize::from(near);
        }
    }
    let n = examples.len().max(1) as f64;
    BaselineReport {
        mean_dice: dice_sum / n,
        pooled_dice: dice(pooled),
        mean_iou: iou_sum / n,
        strongest_on_vein: on,
        images: examples.len(),
    }
}
