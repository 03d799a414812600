//! The learned segmentation (issue 24): a small U-Net (Ronneberger et al. 2015; 4 levels of
//! 8, 16, 32, 64 channels, 121 033 weights) trained in PyTorch by `train/train_unet.py`,
//! exported to ONNX and run here by tract (pure Rust, one thread).
//!
//! The network sees the image resampled to [`SIDE`] px on its longer side (box-averaged: the
//! dataset's 512 px images are halved, as in training), standardised over the image; its vein
//! logit is interpolated back to every pixel of the image (bilinear) before the logistic, so
//! its memory and time are the same for every accepted image size.

use std::sync::OnceLock;

use tract_onnx::prelude::{
    DatumType, Framework, InferenceFact, InferenceModelExt, Tensor, TractError, TypedModel,
    TypedRunnableModel, tvec,
};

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
}

impl std::fmt::Debug for UnetModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UnetModel")
            .field("sha256", &self.sha256)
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
        let model = Self {
            plan,
            sha256: crate::image::sha256_hex(bytes),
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
/// 2 x 2, exactly as `train_unet.py` does), standardises it over the image (floor
/// [`STD_FLOOR`]) and pads it with 0 to [`SIDE`] x [`SIDE`].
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
    let n = small.len() as f64;
    let mean = small.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = small
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    let std = (var.sqrt() as f32).max(STD_FLOOR);
    let mean = mean as f32;
    let mut z = vec![0.0f32; SIDE * SIDE];
    for v in 0..nh {
        for u in 0..nw {
            z[v * SIDE + u] = (small[v * nw + u] - mean) / std;
        }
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
    pub fn back(&self, logits: &[f32]) -> Vec<f32> {
        let (w, h) = self.image;
        let (nw, nh) = self.size;
        let axis = |n: usize, m: usize| -> Vec<(usize, usize, f32)> {
            (0..n)
                .map(|x| {
                    let t = ((x as f64 + 0.5) * self.scale - 0.5).clamp(0.0, (m - 1) as f64);
                    let i0 = t.floor() as usize;
                    let i1 = (i0 + 1).min(m - 1);
                    (i0, i1, (t - i0 as f64) as f32)
                })
                .collect()
        };
        let xs = axis(w, nw);
        let ys = axis(h, nh);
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_512_image_is_halved_two_by_two_and_standardised() {
        let mut g = Gray::filled(512, 512, 0.0);
        for (i, p) in g.px.iter_mut().enumerate() {
            *p = ((i % 512) / 2) as f32 / 255.0;
        }
        let p = prepare(&g);
        assert_eq!(p.size, (256, 256));
        // Columns 2u and 2u + 1 average to u / 255: a ramp, standardised.
        let row: Vec<f32> = p.z[..256].to_vec();
        assert!(
            row.windows(2)
                .all(|w| (w[1] - w[0] - (row[1] - row[0])).abs() < 1e-4)
        );
        let mean: f32 = p.z.iter().sum::<f32>() / p.z.len() as f32;
        assert!(mean.abs() < 1e-4, "{mean}");
    }

    #[test]
    fn other_sizes_keep_their_aspect_and_come_back_to_every_pixel() {
        for (w, h) in [(64, 64), (100, 300), (2048, 700), (513, 511)] {
            let g = Gray::filled(w, h, 0.5);
            let p = prepare(&g);
            assert!(p.size.0.max(p.size.1) == SIDE, "{w} x {h}: {:?}", p.size);
            // A constant image has no contrast: the floor keeps it finite (all 0).
            assert!(p.z.iter().all(|v| *v == 0.0));
            let logits: Vec<f32> = (0..SIDE * SIDE).map(|i| (i % SIDE) as f32 * 0.01).collect();
            let prob = p.back(&logits);
            assert_eq!(prob.len(), w * h);
            assert!(prob.iter().all(|v| (0.5..1.0).contains(v)));
        }
    }
}
