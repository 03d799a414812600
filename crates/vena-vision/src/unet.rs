//! The learned segmentation (issue 24): a small U-Net (Ronneberger et al. 2015; 4 levels of
//! 8, 16, 32, 64 channels, 121 033 weights) trained in PyTorch by `train/train_unet.py`,
//! exported to ONNX and run here by tract (pure Rust, one thread).
//!
//! The network sees the image resampled to [`SIDE`] px on its longer side (box-averaged: the
//! dataset's 512 px images are halved, as in training), its contrast normalised locally; its vein
//! logit is interpolated back to every pixel of the image (bilinear) before the logistic, so
//! its memory and time are the same for every accepted image size.

use std::sync::OnceLock;

use tract_onnx::prelude::{
    DatumType, Framework, InferenceFact, InferenceModelExt, Tensor, TractError, TypedModel,
    TypedRunnableModel, tvec,
};

use crate::filter::box_mean;
use crate::{Gray, VisionError};

/// The network's input side, in px.
pub const SIDE: usize = 256;
/// The standardisation's floor on the grey levels' standard deviation (as in training).
pub const STD_FLOOR: f32 = 0.01;
/// Cross-validation folds whose models are built in (`data/unet/fold0.onnx` ..).
pub const FOLD_MODELS: usize = 5;

const ALL: &[u8] = include_bytes!("../data/unet/all.onnx");
const FOLDS: [&[u8]; FOLD_MODELS] = [
    include_bytes!("../data/unet/fold0.onnx"),
    include_bytes!("../data/unet/fold1.onnx"),
    include_bytes!("../data/unet/fold2.onnx"),
    include_bytes!("../data/unet/fold3.onnx"),
    include_bytes!("../data/unet/fold4.onnx"),
];
/// The built-in models' manifest: each one's file, SHA-256 and training images.
pub const MANIFEST: &str = include_str!("../data/unet/manifest.json");

/// The network, ready to run.
pub struct UnetModel {
    plan: TypedRunnableModel<TypedModel>,
    /// SHA-256 of the ONNX file, lower-case hex.
    pub sha256: String,
    /// The mask's threshold on the vein probability: the one `train_unet.py` fitted on the
    /// model's own training pairs (`threshold` in [`MANIFEST`], found by the file's SHA-256),
    /// or [`crate::UNET_THRESHOLD`] for a model the manifest does not list.
    pub threshold: f32,
}

/// The threshold the manifest gives the model of SHA-256 `sha256`, if it lists it.
fn manifest_threshold(sha256: &str) -> Option<f32> {
    let manifest: serde_json::Value = serde_json::from_str(MANIFEST).ok()?;
    manifest
        .as_object()?
        .values()
        .find(|m| m["sha256"] == sha256)?
        .get("threshold")?
        .as_f64()
        .map(|t| t as f32)
}

impl std::fmt::Debug for UnetModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UnetModel")
            .field("sha256", &self.sha256)
            .field("threshold", &self.threshold)
            .finish_non_exhaustive()
    }
}

impl UnetModel {
    /// Loads an ONNX model of one 1 x 1 x [`SIDE`] x [`SIDE`] input and one output of that
    /// shape, and optimises it for that shape.
    ///
    /// # Errors
    /// [`VisionError::Model`] if the bytes are not such a model.
    pub fn from_onnx(bytes: &[u8]) -> Result<Self, VisionError> {
        let err = |e: TractError| VisionError::Model(format!("ONNX: {e}"));
        let fact = InferenceFact::dt_shape(DatumType::F32, [1, 1, SIDE, SIDE]);
        let plan = tract_onnx::onnx()
            .model_for_read(&mut &bytes[..])
            .map_err(err)?
            .with_input_fact(0, fact)
            .map_err(err)?
            .into_optimized()
            .map_err(err)?
            .into_runnable()
            .map_err(err)?;
        let sha256 = crate::image::sha256_hex(bytes);
        let threshold = manifest_threshold(&sha256).unwrap_or(crate::UNET_THRESHOLD);
        let model = Self {
            plan,
            sha256,
            threshold,
        };
        // Checked once: the output must be the input's shape.
        let out = model.logits(&vec![0.0; SIDE * SIDE])?;
        if out.len() != SIDE * SIDE {
            return Err(VisionError::Model(format!(
                "the output has {} values, not {SIDE} x {SIDE}",
                out.len()
            )));
        }
        Ok(model)
    }

    /// The model trained on all the dataset's pairs (`data/unet/all.onnx`), loaded once.
    pub fn builtin() -> &'static Self {
        static MODEL: OnceLock<UnetModel> = OnceLock::new();
        #[allow(clippy::expect_used)]
        MODEL.get_or_init(|| Self::from_onnx(ALL).expect("the built-in network is valid"))
    }

    /// The model of cross-validation fold `fold` (trained without that fold's pairs: see
    /// [`MANIFEST`]), loaded once.
    ///
    /// # Panics
    /// If `fold` is not below [`FOLD_MODELS`].
    pub fn fold(fold: usize) -> &'static Self {
        static MODELS: [OnceLock<UnetModel>; FOLD_MODELS] =
            [const { OnceLock::new() }; FOLD_MODELS];
        #[allow(clippy::expect_used)]
        MODELS[fold].get_or_init(|| Self::from_onnx(FOLDS[fold]).expect("a built-in fold model"))
    }

    /// The vein logits of a prepared input ([`prepare`]), [`SIDE`] x [`SIDE`], row-major.
    ///
    /// # Errors
    /// [`VisionError::Model`] if the network fails (it does not on an input of its shape).
    pub fn logits(&self, z: &[f32]) -> Result<Vec<f32>, VisionError> {
        let err = |e: TractError| VisionError::Model(format!("ONNX: {e}"));
        let input = Tensor::from_shape(&[1, 1, SIDE, SIDE], z).map_err(err)?;
        let out = self.plan.run(tvec!(input.into())).map_err(err)?;
        let view = out[0].as_slice::<f32>().map_err(err)?;
        Ok(view.to_vec())
    }

    /// The vein probability of each pixel of `gray`.
    ///
    /// # Errors
    /// As [`UnetModel::logits`].
    pub fn probability(&self, gray: &Gray) -> Result<Vec<f32>, VisionError> {
        let p = prepare(gray);
        let logits = self.logits(&p.z)?;
        Ok(p.back(&logits))
    }
}

/// The contrast normalisation's box radius, in network px: the classic model's
/// ([`crate::features::CONTRAST_RADIUS`] at 512 px) at the network's scale.
pub const LOCAL_RADIUS: usize = 12;

/// `z = (g - mean) / max(std, STD_FLOOR)`, the mean and standard deviation over the
/// (2 [`LOCAL_RADIUS`] + 1)² box around each pixel, the edges clamped (`standardise_local`
/// in `train_unet.py`): the veins' contrast, whatever the illumination around them.
pub fn local_contrast(g: &Gray) -> Vec<f32> {
    let mean = box_mean(g, LOCAL_RADIUS);
    let sq = Gray {
        width: g.width,
        height: g.height,
        px: g.px.iter().map(|v| v * v).collect(),
    };
    let mean_sq = box_mean(&sq, LOCAL_RADIUS);
    g.px.iter()
        .zip(mean.px.iter().zip(&mean_sq.px))
        .map(|(&v, (&m, &m2))| (v - m) / (m2 - m * m).max(0.0).sqrt().max(STD_FLOOR))
        .collect()
}

/// An image resampled for the network.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The standardised grey levels, [`SIDE`] x [`SIDE`] (0 outside the image).
    pub z: Vec<f32>,
    /// The resampled image's width and height within the input, in network px.
    pub size: (usize, usize),
    /// Network px per image px.
    pub scale: f64,
    /// The image's width and height, in px.
    pub image: (usize, usize),
}

/// The source pixels (first, last) that the network pixel `u` covers at `scale`: those whose
/// centres fall within it, or the nearest when none does (upsampling).
fn span(u: usize, scale: f64, n: usize) -> (usize, usize) {
    let lo = (u as f64 / scale - 0.5).ceil().max(0.0) as usize;
    let hi = (((u + 1) as f64 / scale - 0.5).ceil() as i64 - 1).min(n as i64 - 1);
    if hi < lo as i64 {
        let c = (((u as f64 + 0.5) / scale) as usize).min(n - 1);
        (c, c)
    } else {
        (lo.min(n - 1), hi as usize)
    }
}

/// Resamples `gray` to [`SIDE`] px on its longer side (box average; a 512 px image is halved
/// 2 x 2, exactly as `train_unet.py` does), normalises its contrast locally
/// ([`local_contrast`]) and pads it with 0 to [`SIDE`] x [`SIDE`].
pub fn prepare(gray: &Gray) -> Prepared {
    let (w, h) = (gray.width, gray.height);
    let scale = SIDE as f64 / w.max(h) as f64;
    let (nw, nh) = (
        ((w as f64 * scale).round() as usize).clamp(1, SIDE),
        ((h as f64 * scale).round() as usize).clamp(1, SIDE),
    );
    let cols: Vec<(usize, usize)> = (0..nw).map(|u| span(u, scale, w)).collect();
    let mut small = Vec::with_capacity(nw * nh);
    for v in 0..nh {
        let (y0, y1) = span(v, scale, h);
        for &(x0, x1) in &cols {
            let mut sum = 0.0f32;
            for y in y0..=y1 {
                sum += gray.px[y * w + x0..=y * w + x1].iter().sum::<f32>();
            }
            small.push(sum / ((y1 - y0 + 1) * (x1 - x0 + 1)) as f32);
        }
    }
    let z_small = local_contrast(&Gray {
        width: nw,
        height: nh,
        px: small,
    });
    let mut z = vec![0.0f32; SIDE * SIDE];
    for v in 0..nh {
        z[v * SIDE..v * SIDE + nw].copy_from_slice(&z_small[v * nw..(v + 1) * nw]);
    }
    Prepared {
        z,
        size: (nw, nh),
        scale,
        image: (w, h),
    }
}

impl Prepared {
    /// The probability at every image pixel from the network's logits: bilinear
    /// interpolation of the logits (pixel centres aligned), then the logistic.
    ///
    /// Separable: each network row is interpolated along x once, to the image's width, and
    /// each image row is the blend of two such rows (the same arithmetic, in the same order,
    /// as interpolating each pixel from its four network pixels, so the same floats).
    pub fn back(&self, logits: &[f32]) -> Vec<f32> {
        let (w, h) = self.image;
        let (nw, nh) = self.size;
        let xs = self.axis(w, nw);
        let ys = self.axis(h, nh);
        let mut along_x = vec![0.0f32; nh * w];
        for (v, row) in along_x.chunks_exact_mut(w).enumerate() {
            let src = &logits[v * SIDE..v * SIDE + nw];
            for (o, &(x0, x1, fx)) in row.iter_mut().zip(&xs) {
                *o = src[x0] + fx * (src[x1] - src[x0]);
            }
        }
        let mut out = vec![0.0f32; w * h];
        for (row, &(y0, y1, fy)) in out.chunks_exact_mut(w).zip(&ys) {
            let top = &along_x[y0 * w..(y0 + 1) * w];
            let bottom = &along_x[y1 * w..(y1 + 1) * w];
            for ((o, &t), &b) in row.iter_mut().zip(top).zip(bottom) {
                let l = t + fy * (b - t);
                *o = 1.0 / (1.0 + (-l).exp());
            }
        }
        out
    }

    /// For each of `n` image px along an axis, the two network px (of `m`) it lies between
    /// and its fraction of the way from the first to the second.
    fn axis(&self, n: usize, m: usize) -> Vec<(usize, usize, f32)> {
        (0..n)
            .map(|x| {
                let t = ((x as f64 + 0.5) * self.scale - 0.5).clamp(0.0, (m - 1) as f64);
                let i0 = t.floor() as usize;
                let i1 = (i0 + 1).min(m - 1);
                (i0, i1, (t - i0 as f64) as f32)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_512_image_is_halved_two_by_two() {
        // A 2 x 2 checkerboard of 0 and 1 halves to a constant 0.5: no contrast left, z = 0
        // everywhere (the floor keeps it finite).
        let mut g = Gray::filled(512, 512, 0.0);
        for (i, p) in g.px.iter_mut().enumerate() {
            *p = (((i % 512) + (i / 512)) % 2) as f32;
        }
        let p = prepare(&g);
        assert_eq!(p.size, (256, 256));
        assert!(p.z.iter().all(|v| v.abs() < 1e-3), "{:?}", &p.z[..4]);
    }

    #[test]
    fn the_local_contrast_is_train_unet_py_s() {
        // The same image in `standardise_local` of train_unet.py gives these (float64 there).
        let (w, h) = (40, 30);
        let px = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                ((x * 7 + y * 13) % 17) as f32 / 17.0 * 0.5 + if x > 20 { 0.2 } else { 0.0 }
            })
            .collect();
        let z = local_contrast(&Gray {
            width: w,
            height: h,
            px,
        });
        for (x, y, want) in [
            (0, 0, -1.095_040_1),
            (5, 7, -0.089_822_18),
            (20, 15, 0.127_734_4),
            (21, 15, -0.454_990_4),
            (39, 29, -0.679_734_5),
        ] {
            let got = z[y * w + x];
            assert!((got - want).abs() < 1e-4, "({x}, {y}): {got} != {want}");
        }
    }

    #[test]
    fn the_local_contrast_ignores_gain_and_offset_and_shows_a_dark_line() {
        let (w, h) = (64, 64);
        let base: Vec<f32> = (0..w * h)
            .map(|i| 0.3 + 0.004 * (i % w) as f32 - if i % w == 30 { 0.2 } else { 0.0 })
            .collect();
        let z = local_contrast(&Gray {
            width: w,
            height: h,
            px: base.clone(),
        });
        // The dark column stands out; the illumination's ramp does not.
        assert!(z[32 * w + 30] < -3.0, "{}", z[32 * w + 30]);
        assert!(z[32 * w + 50].abs() < 1.0, "{}", z[32 * w + 50]);
        let brighter = Gray {
            width: w,
            height: h,
            px: base.iter().map(|v| 1.7 * v + 0.1).collect(),
        };
        let z2 = local_contrast(&brighter);
        assert!(z.iter().zip(&z2).all(|(a, b)| (a - b).abs() < 1e-3));
    }

    /// The interpolation as first written: each pixel from its four network pixels.
    fn back_per_pixel(p: &Prepared, logits: &[f32]) -> Vec<f32> {
        let (w, h) = p.image;
        let (xs, ys) = (p.axis(w, p.size.0), p.axis(h, p.size.1));
        let mut out = Vec::with_capacity(w * h);
        for &(y0, y1, fy) in &ys {
            let (r0, r1) = (&logits[y0 * SIDE..], &logits[y1 * SIDE..]);
            for &(x0, x1, fx) in &xs {
                let top = r0[x0] + fx * (r0[x1] - r0[x0]);
                let bottom = r1[x0] + fx * (r1[x1] - r1[x0]);
                let l = top + fy * (bottom - top);
                out.push(1.0 / (1.0 + (-l).exp()));
            }
        }
        out
    }

    #[test]
    fn the_separable_interpolation_gives_the_per_pixel_floats() {
        // Logits of every sign and size (a fixed LCG), images smaller and larger than the input.
        let mut state = 24u64;
        let logits: Vec<f32> = (0..SIDE * SIDE)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 30.0
            })
            .collect();
        for (w, h) in [(512, 512), (64, 64), (100, 300), (2048, 700), (513, 511)] {
            let p = prepare(&Gray::filled(w, h, 0.5));
            let fast = p.back(&logits);
            let slow = back_per_pixel(&p, &logits);
            assert_eq!(fast.len(), slow.len());
            let differ = fast
                .iter()
                .zip(&slow)
                .filter(|(a, b)| a.to_bits() != b.to_bits());
            assert_eq!(differ.count(), 0, "{w} x {h}");
        }
    }

    #[test]
    fn other_sizes_keep_their_aspect_and_come_back_to_every_pixel() {
        for (w, h) in [(64, 64), (100, 300), (2048, 700), (513, 511)] {
            let g = Gray::filled(w, h, 0.5);
            let p = prepare(&g);
            assert!(p.size.0.max(p.size.1) == SIDE, "{w} x {h}: {:?}", p.size);
            // A constant image has no contrast: the floor keeps it finite (all 0).
            assert!(p.z.iter().all(|v| v.abs() < 1e-3));
            let logits: Vec<f32> = (0..SIDE * SIDE).map(|i| (i % SIDE) as f32 * 0.01).collect();
            let prob = p.back(&logits);
            assert_eq!(prob.len(), w * h);
            assert!(prob.iter().all(|v| (0.5..1.0).contains(v)));
        }
    }
}
