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
use crate::filter::{Hessian, box_mean, gaussian};

/// The Gaussian scales, in px: vein half-widths of about 1.5 to 6 px (the masks' veins are 3
/// to 12 px wide).
pub const SCALES: [f32; 4] = [1.5, 2.5, 4.0, 6.0];
/// The half-side of the box of the contrast normalisation, in px.
pub const CONTRAST_RADIUS: usize = 24;
/// Features per pixel.
pub const DIM: usize = 3 + 3 * SCALES.len();

/// The features of every pixel of an image.
#[derive(Clone, Debug)]
pub struct Features {
    /// Width, in px.
    pub width: usize,
    /// Height, in px.
    pub height: usize,
    /// `DIM` values per pixel, pixel after pixel (row-major).
    pub values: Vec<f32>,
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
    let mut smooth = z;
    let mut sigma_done = 0.0f32;
    for (k, &s) in SCALES.iter().enumerate() {
        // Cascade: smoothing by sqrt(s² - done²) on top of what is done gives s.
        smooth = gaussian(&smooth, (s * s - sigma_done * sigma_done).sqrt());
        sigma_done = s;
        let s2 = s * s;
        for y in 0..h {
            let row = |y: usize| &smooth.px[y * w..(y + 1) * w];
            let (up, mid, down) = (row(y.saturating_sub(1)), row(y), row((y + 1).min(h - 1)));
            for x in 0..w {
                let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
                let c = mid[x];
                let hess = Hessian {
                    xx: mid[xp] - 2.0 * c + mid[xm],
                    yy: down[x] - 2.0 * c + up[x],
                    xy: 0.25 * (down[xp] - down[xm] - up[xp] + up[xm]),
                };
                let (gx, gy) = (0.5 * (mid[xp] - mid[xm]), 0.5 * (down[x] - up[x]));
                let (l1, l2) = hess.eigenvalues();
                let i = y * w + x;
                let f = &mut values[i * DIM..(i + 1) * DIM];
                f[3 + 3 * k] = l1 * s2;
                f[4 + 3 * k] = l2 * s2;
                f[5 + 3 * k] = (gx * gx + gy * gy).sqrt() * s;
                if k == 0 {
                    f[0] = c;
                }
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
        brightness: mean,
    }
}
