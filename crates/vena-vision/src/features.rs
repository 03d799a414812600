//! The per-pixel features the vein model reads: local contrast normalisation, then a
//! multi-scale Hessian (the ingredients of Frangi's vesselness, Frangi et al. 1998) and the
//! gradient.
//!
//! The image is first normalised by its local mean and standard deviation (a box of
//! [`CONTRAST_RADIUS`] px): `z = (I - mean) / std`. At each scale `s` of [`SCALES`] the
//! normalised image is smoothed by a Gaussian of `s` px and its Hessian's eigenvalues
//! `l1 >= l2` are taken, scale-normalised by `s²` (Lindeberg's gamma = 1 for ridges of the
//! second derivative): a dark vein of half-width about `s` gives a large positive `l1` and a
//! small `l2`.

use crate::Gray;
use crate::filter::{box_mean, gaussian, hessian};

/// The Gaussian scales, in px: vein half-widths of about 1.5 to 6 px (the masks' veins are 3
/// to 12 px wide).
pub const SCALES: [f32; 4] = [1.5, 2.5, 4.0, 6.0];
/// The half-side of the box of the contrast normalisation, in px.
pub const CONTRAST_RADIUS: usize = 24;
/// Features per pixel.
pub const DIM: usize = 3 + 3 * SCALES.len();

/// The features of every pixel of an image, and the vein direction the Hessian gives.
#[derive(Clone, Debug)]
pub struct Features {
    /// Width, in px.
    pub width: usize,
    /// Height, in px.
    pub height: usize,
    /// `DIM` values per pixel, pixel after pixel (row-major).
    pub values: Vec<f32>,
    /// At each pixel, the direction along the vein, in rad in [0, pi) from +x towards +y, at
    /// the scale of the strongest ridge.
    pub along: Vec<f32>,
    /// The local mean grey level (box of [`CONTRAST_RADIUS`]): bright on the arm.
    pub brightness: Gray,
}

impl Features {
    /// The features of pixel `i` (row-major index).
    pub fn of(&self, i: usize) -> &[f32] {
        &self.values[i * DIM..(i + 1) * DIM]
    }
}

/// Computes the features of `img`.
// One index runs over several parallel per-pixel buffers: clearer than zipped iterators.
#[allow(clippy::needless_range_loop)]
pub fn features(img: &Gray) -> Features {
    let (w, h) = (img.width, img.height);
    let n = w * h;
    let mean = box_mean(img, CONTRAST_RADIUS);
    let sq = Gray {
        width: w,
        height: h,
        px: img.px.iter().map(|v| v * v).collect(),
    };
    let mean_sq = box_mean(&sq, CONTRAST_RADIUS);
    let mut std = vec![0.0f32; n];
    let mut z = Gray::filled(w, h, 0.0);
    for i in 0..n {
        let var = (mean_sq.px[i] - mean.px[i] * mean.px[i]).max(0.0);
        // A floor of 1% of the grey range keeps flat regions from blowing up.
        std[i] = var.sqrt().max(0.01);
        z.px[i] = (img.px[i] - mean.px[i]) / std[i];
    }
    let mut values = vec![0.0f32; n * DIM];
    let mut along = vec![0.0f32; n];
    let mut best = vec![f32::NEG_INFINITY; n];
    let mut smooth = z;
    let mut sigma_done = 0.0f32;
    for (k, &s) in SCALES.iter().enumerate() {
        // Cascade: smoothing by sqrt(s² - done²) on top of what is done gives s.
        smooth = gaussian(&smooth, (s * s - sigma_done * sigma_done).sqrt());
        sigma_done = s;
        let (hs, grad) = hessian(&smooth);
        for i in 0..n {
            let (l1, l2) = hs[i].eigenvalues();
            let f = &mut values[i * DIM..(i + 1) * DIM];
            f[3 + 3 * k] = l1 * s * s;
            f[4 + 3 * k] = l2 * s * s;
            f[5 + 3 * k] = grad[i] * s;
            if k == 0 {
                f[0] = smooth.px[i];
            }
            if l1 * s * s > best[i] {
                best[i] = l1 * s * s;
                along[i] = hs[i].along();
            }
        }
    }
    for i in 0..n {
        values[i * DIM + 1] = mean.px[i];
        values[i * DIM + 2] = std[i];
    }
    Features {
        width: w,
        height: h,
        values,
        along,
        brightness: mean,
    }
}
