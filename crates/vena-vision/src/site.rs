//! Puncture sites on the centreline of a vein mask.
//!
//! A site is a centreline pixel where a straight line along the vein's direction stays inside
//! the vein, without passing a branch, for at least the needle's travel, where the vein is at
//! least [`SiteRules::min_width_px`] wide, and which lies away from the image's border and the
//! arm's edge. Each is scored by the vein probability along that stretch, its length and its
//! width; sites closer than the needle's travel to a better one are dropped.

use serde::Serialize;

use crate::Mask;
use crate::morph::{angle_between, crossings, distance, principal_direction, thin};

/// The rules a site must meet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SiteRules {
    /// Scale of the image, in mm per px (default: [`crate::DEFAULT_MM_PER_PX`]).
    pub mm_per_px: f64,
    /// The needle's travel along the vein, in mm (default: 6).
    pub travel_mm: f64,
    /// Narrowest vein, in px (default: 3).
    pub min_width_px: f32,
    /// Closest to the image's border, in px (default: 24).
    pub border_px: f32,
    /// Closest to the arm's edge, in px (default: 12).
    pub arm_edge_px: f32,
    /// Most sites returned (default: 10).
    pub max_sites: usize,
}

impl Default for SiteRules {
    fn default() -> Self {
        Self {
            mm_per_px: crate::DEFAULT_MM_PER_PX,
            travel_mm: 6.0,
            min_width_px: 3.0,
            border_px: 24.0,
            arm_edge_px: 12.0,
            max_sites: 10,
        }
    }
}

/// A candidate puncture site.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Site {
    /// Column, in px.
    pub x_px: f64,
    /// Row, in px (downwards).
    pub y_px: f64,
    /// Column, in mm from the image's left edge.
    pub x_mm: f64,
    /// Row, in mm from the image's top edge.
    pub y_mm: f64,
    /// The vein's direction, in deg from +x (columns) towards +y (rows), in [0, 180).
    pub direction_deg: f64,
    /// The vein's width at the site, in mm.
    pub width_mm: f64,
    /// The straight, unbranched length of vein through the site, in mm.
    pub straight_mm: f64,
    /// Score, in [0, 1]: higher is better.
    pub score: f64,
}

/// The sites of a vein mask, best first. `prob` is the vein probability, `arm` the arm's mask.
pub fn find_sites(mask: &Mask, prob: &[f32], arm: &Mask, rules: &SiteRules) -> Vec<Site> {
    let (w, h) = (mask.width, mask.height);
    let skeleton = thin(mask);
    let half_width = distance(mask, false);
    let arm_distance = distance(arm, true);
    let branches: Vec<(f32, f32)> = (0..w * h)
        .filter(|&i| skeleton.px[i] && crossings(&skeleton, i) >= 3)
        .map(|i| ((i % w) as f32, (i / w) as f32))
        .collect();
    let travel_px = (rules.travel_mm / rules.mm_per_px) as f32;
    let arm_axis = principal_direction(arm, 0.5 * w as f32, 0.5 * h as f32, (w * w + h * h) as f32)
        .map_or(0.0, |(a, _)| a);
    let inside = |x: f32, y: f32| -> Option<usize> {
        let (xi, yi) = (x.round(), y.round());
        if xi < 0.0 || yi < 0.0 || xi >= w as f32 || yi >= h as f32 {
            return None;
        }
        let i = yi as usize * w + xi as usize;
        mask.px[i].then_some(i)
    };
    // Within 3 px of a branch point, precomputed as a mask.
    let mut branch_zone = vec![false; w * h];
    for &(bx, by) in &branches {
        for dy in -3i64..=3 {
            for dx in -3i64..=3 {
                let (x, y) = (bx as i64 + dx, by as i64 + dy);
                if dx * dx + dy * dy <= 9 && x >= 0 && y >= 0 && x < w as i64 && y < h as i64 {
                    branch_zone[y as usize * w + x as usize] = true;
                }
            }
        }
    }
    let near_branch = |x: f32, y: f32| {
        let (xi, yi) = (x.round() as i64, y.round() as i64);
        xi >= 0
            && yi >= 0
            && xi < w as i64
            && yi < h as i64
            && branch_zone[yi as usize * w + xi as usize]
    };
    let mut candidates = Vec::new();
    for i in (0..w * h).filter(|&i| skeleton.px[i]) {
        let (x, y) = ((i % w) as f32, (i / w) as f32);
        let border = x.min(y).min(w as f32 - 1.0 - x).min(h as f32 - 1.0 - y);
        let width_px = 2.0 * half_width[i];
        if border < rules.border_px
            || arm_distance[i] < rules.arm_edge_px
            || width_px < rules.min_width_px
            || near_branch(x, y)
        {
            continue;
        }
        let Some((angle, _)) = principal_direction(&skeleton, x, y, 6.0) else {
            continue;
        };
        let (dx, dy) = (angle.cos(), angle.sin());
        // Walk both ways along the direction while inside the vein and away from branches.
        let mut prob_sum = 0.0;
        let mut steps = 0usize;
        let mut reach = [0.0f32; 2];
        for (k, sign) in [1.0f32, -1.0].into_iter().enumerate() {
            let mut t = 0.5;
            while let Some(j) = inside(x + sign * t * dx, y + sign * t * dy) {
                let (px, py) = (x + sign * t * dx, y + sign * t * dy);
                if near_branch(px, py) || t > 4.0 * travel_px {
                    break;
                }
                prob_sum += prob[j];
                steps += 1;
                reach[k] = t;
                t += 0.5;
            }
        }
        let straight_px = reach[0] + reach[1];
        if straight_px < travel_px || steps == 0 {
            continue;
        }
        let mean_prob = prob_sum / steps as f32;
        // Longer (up to twice the travel), wider (up to 8 px) and centred stretches score more.
        let length = (straight_px / (2.0 * travel_px)).min(1.0);
        let wide = (width_px / 8.0).min(1.0);
        let centred = reach[0].min(reach[1]) / reach[0].max(reach[1]);
        // The forearm's veins run along it: a stretch across the arm is more likely a false
        // piece (and the robot's yaw is limited).
        let along_arm = angle_between(angle, arm_axis).cos().powi(2);
        let score =
            mean_prob * (0.4 + 0.3 * length + 0.2 * wide + 0.1 * centred) * (0.5 + 0.5 * along_arm);
        let mm = rules.mm_per_px;
        // Rounded to what the method resolves: 0.001 mm, 0.01 deg, 1e-4 of score.
        let round = |v: f64, per_unit: f64| (v * per_unit).round() / per_unit;
        candidates.push(Site {
            x_px: f64::from(x),
            y_px: f64::from(y),
            x_mm: round(f64::from(x) * mm, 1e3),
            y_mm: round(f64::from(y) * mm, 1e3),
            direction_deg: round(f64::from(angle.to_degrees()), 100.0).rem_euclid(180.0),
            width_mm: round(f64::from(width_px) * mm, 1e3),
            straight_mm: round(f64::from(straight_px) * mm, 1e3),
            score: round(f64::from(score), 1e4),
        });
    }
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    let spacing = f64::from(travel_px.max(20.0));
    let mut sites: Vec<Site> = Vec::new();
    for c in candidates {
        let far = sites
            .iter()
            .all(|s| (s.x_px - c.x_px).hypot(s.y_px - c.y_px) >= spacing);
        if far {
            sites.push(c);
            if sites.len() == rules.max_sites {
                break;
            }
        }
    }
    sites
}
