//! From a vein probability to a mask: hysteresis (pixels above `low` joined to one above
//! `high`) and a minimum size of each connected piece; and the arm's mask.

use serde::{Deserialize, Serialize};

use crate::{Gray, Mask};

/// The thresholds of the segmentation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentParams {
    /// A piece of vein must hold a pixel of at least this probability (default: 0.9).
    pub high: f32,
    /// Pixels of at least this probability join a piece they touch (default: 0.7).
    pub low: f32,
    /// Smallest piece kept, in px (default: 40).
    pub min_component_px: usize,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            high: 0.9,
            low: 0.7,
            min_component_px: 40,
        }
    }
}

/// The connected pieces (8-neighbours) of the pixels where `inside` holds: for each pixel its
/// piece's index or `u32::MAX`, and the pieces' pixel lists.
pub fn components(
    width: usize,
    height: usize,
    inside: impl Fn(usize) -> bool,
) -> (Vec<u32>, Vec<Vec<usize>>) {
    let n = width * height;
    let mut label = vec![u32::MAX; n];
    let mut pieces: Vec<Vec<usize>> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        if label[start] != u32::MAX || !inside(start) {
            continue;
        }
        let id = pieces.len() as u32;
        let mut piece = Vec::new();
        label[start] = id;
        stack.push(start);
        while let Some(p) = stack.pop() {
            piece.push(p);
            let (x, y) = (p % width, p / width);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= width as i64 || ny >= height as i64 {
                        continue;
                    }
                    let q = ny as usize * width + nx as usize;
                    if label[q] == u32::MAX && inside(q) {
                        label[q] = id;
                        stack.push(q);
                    }
                }
            }
        }
        pieces.push(piece);
    }
    (label, pieces)
}

/// The vein mask of a probability map.
pub fn segment(prob: &[f32], width: usize, height: usize, params: &SegmentParams) -> Mask {
    let (_, pieces) = components(width, height, |i| prob[i] >= params.low);
    let mut mask = Mask::empty(width, height);
    for piece in pieces {
        let seeded = piece.iter().any(|&p| prob[p] >= params.high);
        if seeded && piece.len() >= params.min_component_px {
            for p in piece {
                mask.px[p] = true;
            }
        }
    }
    mask
}

/// The arm: pixels whose local brightness is above Otsu's threshold of the image's
/// brightness (the arm is lit, the background dark), the largest bright piece.
pub fn arm_mask(brightness: &Gray) -> Mask {
    let t = otsu(&brightness.px);
    let (w, h) = (brightness.width, brightness.height);
    let (_, pieces) = components(w, h, |i| brightness.px[i] > t);
    let mut mask = Mask::empty(w, h);
    if let Some(largest) = pieces.iter().max_by_key(|p| p.len()) {
        for &p in largest {
            mask.px[p] = true;
        }
    }
    mask
}

/// Otsu's threshold of values in [0, 1] (256 bins).
pub fn otsu(values: &[f32]) -> f32 {
    let mut hist = [0u64; 256];
    for &v in values {
        hist[(v.clamp(0.0, 1.0) * 255.0) as usize] += 1;
    }
    let total = values.len() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0.0, 0.0, -1.0, 0usize);
    for (t, &c) in hist.iter().enumerate() {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let between = w0 * w1 * (sum0 / w0 - (sum_all - sum0) / w1).powi(2);
        if between > best {
            best = between;
            best_t = t;
        }
    }
    (best_t as f32 + 0.5) / 255.0
}

/// Overlap counts of a predicted mask with the truth: (both, predicted, true).
pub fn overlap(pred: &Mask, truth: &Mask) -> (u64, u64, u64) {
    let mut both = 0;
    let mut p = 0;
    let mut t = 0;
    for (&a, &b) in pred.px.iter().zip(&truth.px) {
        both += u64::from(a && b);
        p += u64::from(a);
        t += u64::from(b);
    }
    (both, p, t)
}

/// Dice's coefficient of overlap counts (1 when both are empty).
pub fn dice((both, p, t): (u64, u64, u64)) -> f64 {
    if p + t == 0 {
        1.0
    } else {
        2.0 * both as f64 / (p + t) as f64
    }
}

/// The intersection over union of overlap counts (1 when both are empty).
pub fn iou((both, p, t): (u64, u64, u64)) -> f64 {
    if p + t == 0 {
        1.0
    } else {
        both as f64 / (p + t - both) as f64
    }
}

/// The thresholds that give the best mean Dice over training images: a grid over `high`,
/// the ratio `low / high` and the minimum size.
pub fn fit_params(maps: &[(Vec<f32>, Mask)]) -> SegmentParams {
    let mut best = (f64::NEG_INFINITY, SegmentParams::default());
    for hi in [0.6f32, 0.7, 0.8, 0.85, 0.9, 0.93, 0.95, 0.97, 0.98, 0.99] {
        for ratio in [0.6f32, 0.8, 0.9, 1.0] {
            for min_component_px in [20usize, 60, 150, 300] {
                let params = SegmentParams {
                    high: hi,
                    low: hi * ratio,
                    min_component_px,
                };
                let score: f64 = maps
                    .iter()
                    .map(|(prob, truth)| {
                        dice(overlap(
                            &segment(prob, truth.width, truth.height, &params),
                            truth,
                        ))
                    })
                    .sum();
                if score > best.0 {
                    best = (score, params);
                }
            }
        }
    }
    best.1
}
