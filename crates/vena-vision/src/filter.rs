//! The linear filters the features are built from: Gaussian and box smoothing (separable, edges
//! clamped) and the Hessian of a smoothed image.

use crate::Gray;

/// Smooths `img` with a Gaussian of standard deviation `sigma` px (kernel cut at 3 sigma).
pub fn gaussian(img: &Gray, sigma: f32) -> Gray {
    let r = (3.0 * sigma).ceil().max(1.0) as usize;
    let mut k: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f32 - r as f32;
            (-0.5 * d * d / (sigma * sigma)).exp()
        })
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let rows = along_rows(img, |line, out| convolve(line, &k, r, out));
    let (w, h) = (img.width, img.height);
    // Down the columns a whole row at a time (contiguous, so it vectorises).
    let mut out = vec![0.0; w * h];
    for (y, dst) in out.chunks_exact_mut(w).enumerate() {
        for (j, kv) in k.iter().enumerate() {
            let sy = (y + j).saturating_sub(r).min(h - 1);
            for (d, v) in dst.iter_mut().zip(&rows[sy * w..(sy + 1) * w]) {
                *d += kv * v;
            }
        }
    }
    Gray {
        width: w,
        height: h,
        px: out,
    }
}

/// The mean over a (2r+1) x (2r+1) box around each pixel (edges clamped), by running sums.
pub fn box_mean(img: &Gray, r: usize) -> Gray {
    let rows = along_rows(img, |line, out| running_mean(line, r, out));
    let (w, h) = (img.width, img.height);
    let row = |y: isize| {
        let y = y.clamp(0, h as isize - 1) as usize;
        &rows[y * w..(y + 1) * w]
    };
    let ri = r as isize;
    let mut acc = vec![0.0f32; w];
    for y in -ri..=ri {
        for (a, v) in acc.iter_mut().zip(row(y)) {
            *a += v;
        }
    }
    let norm = 1.0 / (2 * r + 1) as f32;
    let mut out = vec![0.0; w * h];
    for (y, dst) in out.chunks_exact_mut(w).enumerate() {
        let y = y as isize;
        for ((d, a), (add, sub)) in dst
            .iter_mut()
            .zip(acc.iter_mut())
            .zip(row(y + ri + 1).iter().zip(row(y - ri)))
        {
            *d = *a * norm;
            *a += add - sub;
        }
    }
    Gray {
        width: w,
        height: h,
        px: out,
    }
}

/// Applies a 1-D filter along each row.
fn along_rows(img: &Gray, filter: impl Fn(&[f32], &mut [f32])) -> Vec<f32> {
    let w = img.width;
    let mut rows = vec![0.0; img.px.len()];
    for (src, dst) in img.px.chunks_exact(w).zip(rows.chunks_exact_mut(w)) {
        filter(src, dst);
    }
    rows
}

fn convolve(line: &[f32], k: &[f32], r: usize, out: &mut [f32]) {
    let n = line.len();
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        if i >= r && i + r < n {
            for (kv, v) in k.iter().zip(&line[i - r..=i + r]) {
                acc += kv * v;
            }
        } else {
            for (j, kv) in k.iter().enumerate() {
                let idx = (i + j).saturating_sub(r).min(n - 1);
                acc += kv * line[idx];
            }
        }
        *o = acc;
    }
}

fn running_mean(line: &[f32], r: usize, out: &mut [f32]) {
    let n = line.len() as isize;
    let at = |i: isize| line[i.clamp(0, n - 1) as usize];
    let r = r as isize;
    let mut sum: f32 = (-r..=r).map(at).sum();
    let norm = 1.0 / (2 * r + 1) as f32;
    for i in 0..n {
        out[i as usize] = sum * norm;
        sum += at(i + r + 1) - at(i - r);
    }
}

/// The Hessian of an image at one pixel: (xx, xy, yy), in grey levels per px².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hessian {
    /// d²I/dx².
    pub xx: f32,
    /// d²I/dx dy.
    pub xy: f32,
    /// d²I/dy².
    pub yy: f32,
}

impl Hessian {
    /// The eigenvalues, larger first.
    pub fn eigenvalues(&self) -> (f32, f32) {
        let mean = 0.5 * (self.xx + self.yy);
        let d = (0.25 * (self.xx - self.yy).powi(2) + self.xy * self.xy).sqrt();
        (mean + d, mean - d)
    }

    /// The direction of the eigenvector of the smaller eigenvalue, in rad in [0, pi), from +x
    /// towards +y: along a dark tube, the direction the intensity curves least.
    pub fn along(&self) -> f32 {
        let across = 0.5 * (2.0 * self.xy).atan2(self.xx - self.yy);
        (across + std::f32::consts::FRAC_PI_2).rem_euclid(std::f32::consts::PI)
    }
}

/// The Hessian of `img` (already smoothed) at every pixel, by central differences (edges
/// clamped), and its gradient magnitude.
pub fn hessian(img: &Gray) -> (Vec<Hessian>, Vec<f32>) {
    let (w, h) = (img.width, img.height);
    let mut hs = Vec::with_capacity(w * h);
    let mut grad = Vec::with_capacity(w * h);
    for y in 0..h {
        let (ym, yp) = (y.saturating_sub(1), (y + 1).min(h - 1));
        for x in 0..w {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let c = img.at(x, y);
            let xx = img.at(xp, y) - 2.0 * c + img.at(xm, y);
            let yy = img.at(x, yp) - 2.0 * c + img.at(x, ym);
            let xy = 0.25 * (img.at(xp, yp) - img.at(xm, yp) - img.at(xp, ym) + img.at(xm, ym));
            let gx = 0.5 * (img.at(xp, y) - img.at(xm, y));
            let gy = 0.5 * (img.at(x, yp) - img.at(x, ym));
            hs.push(Hessian { xx, xy, yy });
            grad.push((gx * gx + gy * gy).sqrt());
        }
    }
    (hs, grad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_keeps_a_constant_and_the_mean() {
        let img = Gray::filled(40, 30, 0.25);
        for g in [gaussian(&img, 2.0), box_mean(&img, 5)] {
            assert!(g.px.iter().all(|&v| (v - 0.25).abs() < 1e-5));
        }
    }

    #[test]
    fn a_dark_line_curves_across_and_runs_along() {
        // A dark horizontal line: positive curvature across (y), none along (x).
        let mut img = Gray::filled(64, 64, 1.0);
        for x in 0..64 {
            img.px[32 * 64 + x] = 0.0;
        }
        let (hs, _) = hessian(&gaussian(&img, 2.0));
        let h = hs[32 * 64 + 32];
        let (l1, l2) = h.eigenvalues();
        assert!(l1 > 0.01 && l2.abs() < 1e-4, "{l1} {l2}");
        assert!(h.along().abs() < 1e-3 || (h.along() - std::f32::consts::PI).abs() < 1e-3);
    }
}
