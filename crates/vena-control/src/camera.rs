//! The camera's image-to-stage transform, fitted from marks: points seen in the image (px)
//! whose stage coordinates are known (the needle tip jogged onto each, in mm). It maps an
//! image point to the workspace's x, y (mm); `vena calibrate-camera` fits it and stores it in
//! the rig configuration ([`CameraCalibration`]).
//!
//! The transform is **affine** (6 parameters), fitted by linear least squares: a camera looking
//! down on the skin plane, not quite square to it and with pixels not quite square, maps the
//! plane affinely to first order (scale per axis, rotation, shear, offset); a similarity (4
//! parameters: one scale, a rotation and an offset) would leave the shear and the aspect ratio
//! as residual. Three marks not on one line fix it exactly (no residual to check it by), so use
//! four or more; marks on one line leave it undetermined and are refused.

use serde::{Deserialize, Serialize};

/// The largest residual (RMS over the marks, mm) a calibration may have.
pub const MAX_RESIDUAL_MM: f64 = 1.0;
/// The most marks a calibration takes.
pub const MAX_MARKS: usize = 10_000;

/// A point seen in the image at a known stage position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mark {
    /// In the image, in px (u to the right, v down).
    pub pixel: [f64; 2],
    /// On the stages, in mm (x, y of the workspace).
    pub stage_mm: [f64; 2],
}

/// The fitted transform, stored in the rig configuration's `[camera]` table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraCalibration {
    /// The affine map, in mm from px: `x = m[0][0] u + m[0][1] v + m[0][2]`,
    /// `y = m[1][0] u + m[1][1] v + m[1][2]`.
    pub image_to_stage_mm: [[f64; 3]; 2],
    /// The residual of the fit, RMS over the marks, in mm.
    pub residual_mm: f64,
    /// The marks it was fitted to.
    pub marks: u32,
}

impl CameraCalibration {
    /// Where image point `pixel` (px) is on the stages, in mm.
    pub fn to_stage_mm(&self, pixel: [f64; 2]) -> [f64; 2] {
        let m = &self.image_to_stage_mm;
        [
            m[0][0] * pixel[0] + m[0][1] * pixel[1] + m[0][2],
            m[1][0] * pixel[0] + m[1][1] * pixel[1] + m[1][2],
        ]
    }
}

/// Why marks give no calibration.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CameraFitError {
    /// Fewer than three marks (or more than [`MAX_MARKS`]).
    #[error("{count} marks: the affine fit needs 3..{MAX_MARKS} (4 or more to check it)")]
    Count {
        /// Marks given.
        count: usize,
    },
    /// A coordinate that is not a finite number.
    #[error("mark {index}: a coordinate is not a finite number")]
    NotFinite {
        /// The mark, from 1.
        index: usize,
    },
    /// The marks' pixels are (nearly) on one line: the transform across it is unknown.
    #[error(
        "the marks are collinear in the image (spread across their line {across_px:.3} px): \
         place them around the image, not on one line"
    )]
    Collinear {
        /// Their spread across the best line, in px (RMS).
        across_px: f64,
    },
    /// The fit's residual is over [`MAX_RESIDUAL_MM`].
    #[error(
        "the fit's residual is {residual_mm:.3} mm (RMS; the worst mark, {worst}, {worst_mm:.3} \
         mm), over {MAX_RESIDUAL_MM} mm: a mark's pixel or stage coordinates are wrong, or the \
         camera's lens is not corrected"
    )]
    Residual {
        /// RMS over the marks, in mm.
        residual_mm: f64,
        /// The worst mark, from 1.
        worst: usize,
        /// Its error, in mm.
        worst_mm: f64,
    },
}

/// Fits the affine image-to-stage transform to `marks` by least squares.
///
/// # Errors
/// [`CameraFitError`]: too few marks, a coordinate not finite, collinear marks, or a residual
/// over [`MAX_RESIDUAL_MM`].
pub fn fit_camera(marks: &[Mark]) -> Result<CameraCalibration, CameraFitError> {
    if !(3..=MAX_MARKS).contains(&marks.len()) {
        return Err(CameraFitError::Count { count: marks.len() });
    }
    if let Some(index) = marks
        .iter()
        .position(|m| !m.pixel.iter().chain(&m.stage_mm).all(|v| v.is_finite()))
    {
        return Err(CameraFitError::NotFinite { index: index + 1 });
    }
    let n = marks.len() as f64;
    // Centred on the marks' mean pixel: the normal equations stay well conditioned.
    let mean = |f: &dyn Fn(&Mark) -> f64| marks.iter().map(f).sum::<f64>() / n;
    let (cu, cv) = (mean(&|m| m.pixel[0]), mean(&|m| m.pixel[1]));
    let (suu, suv, svv) = marks.iter().fold((0.0, 0.0, 0.0), |(a, b, c), m| {
        let (u, v) = (m.pixel[0] - cu, m.pixel[1] - cv);
        (a + u * u, b + u * v, c + v * v)
    });
    // The spread across the marks' best line: the smaller eigenvalue of their covariance.
    let (cuu, cuv, cvv) = (suu / n, suv / n, svv / n);
    let half = 0.5 * (cuu + cvv);
    let smaller = half - (0.25 * (cuu - cvv).powi(2) + cuv * cuv).sqrt();
    let across_px = smaller.max(0.0).sqrt();
    let along_px = (2.0 * half - smaller).max(0.0).sqrt();
    // Collinear: across the line under a thousandth of along it, or under a tenth of a pixel.
    if across_px < 1e-3 * along_px || across_px < 0.1 {
        return Err(CameraFitError::Collinear { across_px });
    }
    let det = suu * svv - suv * suv;
    let mut m = [[0.0; 3]; 2];
    for (k, row) in m.iter_mut().enumerate() {
        let c = mean(&|mk| mk.stage_mm[k]);
        let (su, sv) = marks.iter().fold((0.0, 0.0), |(a, b), mk| {
            let d = mk.stage_mm[k] - c;
            (a + (mk.pixel[0] - cu) * d, b + (mk.pixel[1] - cv) * d)
        });
        // The 2x2 normal equations of the centred fit, by Cramer's rule.
        let a = (su * svv - sv * suv) / det;
        let b = (sv * suu - su * suv) / det;
        *row = [a, b, c - a * cu - b * cv];
    }
    let mut calibration = CameraCalibration {
        image_to_stage_mm: m,
        residual_mm: 0.0,
        marks: marks.len() as u32,
    };
    let errors: Vec<f64> = marks
        .iter()
        .map(|mk| {
            let p = calibration.to_stage_mm(mk.pixel);
            (p[0] - mk.stage_mm[0]).hypot(p[1] - mk.stage_mm[1])
        })
        .collect();
    let residual_mm = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
    calibration.residual_mm = residual_mm;
    if !(residual_mm <= MAX_RESIDUAL_MM) {
        let (worst, worst_mm) = errors
            .iter()
            .copied()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::NAN));
        return Err(CameraFitError::Residual {
            residual_mm,
            worst: worst + 1,
            worst_mm,
        });
    }
    Ok(calibration)
}

/// Reads marks from CSV text: a header `u_px,v_px,x_mm,y_mm`, then one mark a line (blank
/// lines and lines from `#` on skipped).
///
/// # Errors
/// A message naming `origin`, the line and what is wrong.
pub fn parse_marks(text: &str, origin: &str) -> Result<Vec<Mark>, String> {
    let mut marks = Vec::new();
    let mut header = false;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if !header {
            if fields != ["u_px", "v_px", "x_mm", "y_mm"] {
                return Err(format!(
                    "{origin} line {}: the header must be u_px,v_px,x_mm,y_mm, not {line:?}",
                    i + 1
                ));
            }
            header = true;
            continue;
        }
        if fields.len() != 4 {
            return Err(format!(
                "{origin} line {}: {} fields, expected 4 (u_px,v_px,x_mm,y_mm)",
                i + 1,
                fields.len()
            ));
        }
        let mut v = [0.0; 4];
        for (k, f) in fields.iter().enumerate() {
            v[k] = f
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{origin} line {}: {f:?} is not a finite number", i + 1))?;
        }
        marks.push(Mark {
            pixel: [v[0], v[1]],
            stage_mm: [v[2], v[3]],
        });
        if marks.len() > MAX_MARKS {
            return Err(format!("{origin}: more than {MAX_MARKS} marks"));
        }
    }
    if !header {
        return Err(format!("{origin}: no header u_px,v_px,x_mm,y_mm"));
    }
    Ok(marks)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// A camera 0.1 mm/px, rotated 7°, pixels 3 % taller than wide, slightly sheared.
    const TRUTH: [[f64; 3]; 2] = [[0.0993, -0.0124, 12.5], [0.0122, 0.1021, -3.25]];

    fn synthetic(n: usize, noise_mm: f64, seed: u64) -> Vec<Mark> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let truth = CameraCalibration {
            image_to_stage_mm: TRUTH,
            residual_mm: 0.0,
            marks: 0,
        };
        (0..n)
            .map(|_| {
                let pixel = [rng.random_range(0.0..640.0), rng.random_range(0.0..480.0)];
                let p = truth.to_stage_mm(pixel);
                let mut noisy = || rng.random_range(-1.0..1.0) * noise_mm;
                Mark {
                    pixel,
                    stage_mm: [p[0] + noisy(), p[1] + noisy()],
                }
            })
            .collect()
    }

    #[test]
    fn a_known_transform_is_recovered_within_a_tenth_of_a_mm() {
        for seed in 0..20 {
            // Nine marks, each to 0.03 mm (placing the tip on a mark by eye through the camera).
            let marks = synthetic(9, 0.03, seed);
            let fit = fit_camera(&marks).unwrap();
            assert!(fit.residual_mm < 0.1, "{}", fit.residual_mm);
            let truth = CameraCalibration {
                image_to_stage_mm: TRUTH,
                residual_mm: 0.0,
                marks: 0,
            };
            // Over the whole image, not only at the marks.
            for u in [0.0, 320.0, 640.0] {
                for v in [0.0, 240.0, 480.0] {
                    let (a, b) = (fit.to_stage_mm([u, v]), truth.to_stage_mm([u, v]));
                    let e = (a[0] - b[0]).hypot(a[1] - b[1]);
                    assert!(e < 0.1, "seed {seed} at ({u}, {v}): {e} mm");
                }
            }
        }
        // Exact marks: exact.
        let fit = fit_camera(&synthetic(3, 0.0, 7)).unwrap();
        for (k, row) in fit.image_to_stage_mm.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert!((v - TRUTH[k][j]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn collinear_marks_and_a_large_residual_are_refused() {
        let line: Vec<Mark> = (0..5)
            .map(|i| Mark {
                pixel: [10.0 * f64::from(i), 5.0 * f64::from(i) + 1.0],
                stage_mm: [f64::from(i), 0.0],
            })
            .collect();
        let e = fit_camera(&line).unwrap_err();
        assert!(matches!(e, CameraFitError::Collinear { .. }), "{e}");
        assert!(e.to_string().contains("collinear"), "{e}");
        let mut marks = synthetic(12, 0.0, 1);
        marks[4].stage_mm[0] += 5.0;
        let e = fit_camera(&marks).unwrap_err();
        let CameraFitError::Residual {
            residual_mm, worst, ..
        } = e
        else {
            panic!("{e}")
        };
        assert!(residual_mm > 1.0);
        assert_eq!(worst, 5);
        let e = fit_camera(&marks[..2]).unwrap_err();
        assert_eq!(e, CameraFitError::Count { count: 2 });
        let mut nan = synthetic(4, 0.0, 1);
        nan[2].pixel[1] = f64::NAN;
        assert_eq!(
            fit_camera(&nan),
            Err(CameraFitError::NotFinite { index: 3 })
        );
    }

    #[test]
    fn marks_parse_from_csv_with_each_error_naming_its_line() {
        let text = "# marks\nu_px,v_px,x_mm,y_mm\n10,20,1.5,2\n\n30, 40, 3, 4 # tip\n";
        let marks = parse_marks(text, "m.csv").unwrap();
        assert_eq!(marks.len(), 2);
        assert_eq!(marks[1].pixel, [30.0, 40.0]);
        let e = parse_marks("u,v\n", "m.csv").unwrap_err();
        assert!(e.contains("m.csv line 1: the header"), "{e}");
        let e = parse_marks("u_px,v_px,x_mm,y_mm\n1,2,3\n", "m.csv").unwrap_err();
        assert!(e.contains("line 2: 3 fields"), "{e}");
        let e = parse_marks("u_px,v_px,x_mm,y_mm\n1,2,3,inf\n", "m.csv").unwrap_err();
        assert!(e.contains("line 2: \"inf\" is not a finite number"), "{e}");
        assert!(parse_marks("", "m.csv").unwrap_err().contains("no header"));
    }
}
