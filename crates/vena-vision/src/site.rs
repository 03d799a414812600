//! Puncture sites a clinician would choose, on the centreline of a vein mask (issue 24).
//!
//! The mask is thinned to its centreline and the thinning's short spurs are pruned. The
//! centreline is cut at its junctions (bifurcations and crossings: a crossing number of 3 or
//! more, or 3 or more branches leaving the 5 x 5 box around a pixel) into segments, each an ordered path of pixels with its arc length. A site is a
//! centreline pixel where the needle's path lies along the vein: the centreline within the
//! needle's travel on both sides of it (the planner may drive the needle either way along the
//! vein) is the *stretch*, and the stretch must
//!
//! - stay on one segment (no junction, no free end on it) and be straight: no stretch pixel
//!   farther from the needle's line (through the site along the stretch's principal
//!   direction) than the vein's narrowest radius less the needle's, so a straight needle
//!   along it stays inside the vein;
//! - be wide enough for the needle's gauge everywhere: the vein at least
//!   [`SiteRules::needle_od_mm`] / [`SiteRules::max_needle_to_vein`] wide (the
//!   needle-to-vein ratio of vascular-access guidelines);
//! - keep clear of junctions by [`SiteRules::junction_clear_mm`] (plus the vein's width), of
//!   the arm's edge by [`SiteRules::arm_edge_mm`] and of the image's border by
//!   [`SiteRules::border_px`];
//! - have a confidence (the mean vein probability along the needle's line) of at least
//!   [`SiteRules::min_confidence`].
//!
//! The direction is the stretch's line: the centreline's local tangent over the needle's path,
//! not the blob's. A segment without such a site gives one [`Rejected`] candidate with its
//! reasons (at the pixel that breaks the fewest rules), so `--json` and the overlay can say
//! why. No site at all is "no safe site": never a poor one.

use serde::Serialize;

use crate::Mask;
use crate::morph::{angle_between, crossings, distance, principal_direction, thin};

/// The rules a site must meet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SiteRules {
    /// Scale of the image, in mm per px (default: [`crate::DEFAULT_MM_PER_PX`]).
    pub mm_per_px: f64,
    /// The needle's planned path in the vein, in mm (default: 6); the stretch is this long on
    /// each side of the site.
    pub travel_mm: f64,
    /// The needle's outer diameter, in mm (default: 0.55, the paper's 24 G needle).
    pub needle_od_mm: f64,
    /// The largest needle-to-vein diameter ratio (default: 0.45).
    pub max_needle_to_vein: f64,
    /// Narrowest vein whatever the needle, in px (default: 3).
    pub min_width_px: f32,
    /// Clearance of the stretch from a junction, beyond the vein's width, in mm (default: 2).
    pub junction_clear_mm: f64,
    /// Closest the stretch comes to the arm's edge, in mm (default: 6).
    pub arm_edge_mm: f64,
    /// Closest the stretch comes to the image's border, in px (default: 16).
    pub border_px: f32,
    /// Lowest confidence of a site, in [0, 1] (default: 0.6).
    pub min_confidence: f64,
    /// Most sites returned (default: 10).
    pub max_sites: usize,
}

impl Default for SiteRules {
    fn default() -> Self {
        Self {
            mm_per_px: crate::DEFAULT_MM_PER_PX,
            travel_mm: 6.0,
            needle_od_mm: 0.55,
            max_needle_to_vein: 0.45,
            min_width_px: 3.0,
            junction_clear_mm: 2.0,
            arm_edge_mm: 6.0,
            border_px: 16.0,
            min_confidence: 0.6,
            max_sites: 10,
        }
    }
}

impl SiteRules {
    /// The needle's travel, in px.
    pub fn travel_px(&self) -> f32 {
        (self.travel_mm / self.mm_per_px) as f32
    }

    /// The narrowest vein the needle fits, in px.
    pub fn needed_width_px(&self) -> f32 {
        ((self.needle_od_mm / self.max_needle_to_vein / self.mm_per_px) as f32)
            .max(self.min_width_px)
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
    /// The vein's direction over the needle's path, in deg from +x (columns) towards +y
    /// (rows), in [0, 180).
    pub direction_deg: f64,
    /// The vein's narrowest width along the stretch, in mm.
    pub width_mm: f64,
    /// The length of the straight stretch through the site (the centreline within the
    /// needle's travel each way), in mm.
    pub straight_mm: f64,
    /// The length of the unbranched centreline segment the site is on, in mm.
    pub segment_mm: f64,
    /// The largest distance of the stretch's centreline from the needle's line, in mm.
    pub deviation_mm: f64,
    /// The mean vein probability along the needle's line, in [0, 1].
    pub confidence: f64,
    /// Score, in [0, 1]: higher is better (the confidence weighted by length, width and the
    /// angle to the arm's axis).
    pub score: f64,
}

/// A rule a candidate broke: its name, the candidate's value and the rule's limit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Reason {
    /// The rule.
    pub rule: Rule,
    /// The candidate's value, in `unit`.
    pub value: f64,
    /// The rule's limit, in `unit`.
    pub limit: f64,
}

/// The rules of a site (one letter each on the overlay).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rule {
    /// The segment is shorter than the stretch (S): value and limit in mm.
    Short,
    /// The stretch bends more than the vein's radius allows (K): mm.
    Bent,
    /// The vein is narrower than the needle needs (W): mm.
    Narrow,
    /// A junction (bifurcation, crossing) is too near (B): mm.
    Junction,
    /// The arm's edge is too near (E): mm.
    ArmEdge,
    /// The image's border is too near (F): px.
    Border,
    /// The vein probability along the needle's line is too low (C): in [0, 1].
    Confidence,
}

impl Rule {
    /// Its letter on the overlay.
    pub fn letter(self) -> char {
        match self {
            Self::Short => 'S',
            Self::Bent => 'K',
            Self::Narrow => 'W',
            Self::Junction => 'B',
            Self::ArmEdge => 'E',
            Self::Border => 'F',
            Self::Confidence => 'C',
        }
    }
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (what, cmp, unit) = match self.rule {
            Rule::Short => ("straight stretch", "<", "mm"),
            Rule::Bent => ("bend off the needle's line", ">", "mm"),
            Rule::Narrow => ("vein width", "<", "mm"),
            Rule::Junction => ("junction at", "<", "mm"),
            Rule::ArmEdge => ("arm's edge at", "<", "mm"),
            Rule::Border => ("image border at", "<", "px"),
            Rule::Confidence => ("confidence", "<", ""),
        };
        write!(
            f,
            "{what} {:.2} {unit} {cmp} {:.2} {unit}",
            self.value, self.limit
        )
    }
}

/// A segment of centreline without a site, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rejected {
    /// Column of the candidate that broke the fewest rules, in px.
    pub x_px: f64,
    /// Its row, in px.
    pub y_px: f64,
    /// The centreline's length of its segment, in mm.
    pub segment_mm: f64,
    /// The rules it broke.
    pub reasons: Vec<Reason>,
}

/// The sites of a mask, best first, and the candidates rejected.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Sites {
    /// The sites, best first (empty: no safe site).
    pub sites: Vec<Site>,
    /// One per segment of centreline without a site, longest first.
    pub rejected: Vec<Rejected>,
}

/// Segments shorter than this, in px, are not reported as rejected (thinning's debris).
const REPORT_MIN_PX: f32 = 10.0;
/// At most this many rejected candidates are reported.
const REPORT_MAX: usize = 40;

/// The 8 neighbours' offsets.
const RING: [(i64, i64); 8] = [
    (0, -1),
    (1, -1),
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
];

fn neighbours(m: &Mask, i: usize) -> impl Iterator<Item = usize> + '_ {
    let (w, h) = (m.width as i64, m.height as i64);
    let (x, y) = ((i % m.width) as i64, (i / m.width) as i64);
    RING.iter().filter_map(move |&(dx, dy)| {
        let (nx, ny) = (x + dx, y + dy);
        (nx >= 0 && ny >= 0 && nx < w && ny < h && m.px[(ny * w + nx) as usize])
            .then_some((ny * w + nx) as usize)
    })
}

/// Removes the centreline's spurs: paths from a free end to a junction shorter than
/// `max_len(junction)` px (thinning leaves one at every bump of a mask's outline).
fn prune(skeleton: &mut Mask, max_len: impl Fn(usize) -> f32) {
    let w = skeleton.width;
    for _ in 0..2 {
        let ends: Vec<usize> = (0..skeleton.px.len())
            .filter(|&i| skeleton.px[i] && neighbours(skeleton, i).count() == 1)
            .collect();
        let mut removed = false;
        for end in ends {
            if !skeleton.px[end] {
                continue;
            }
            let mut path = vec![end];
            let mut len = 0.0f32;
            let mut at = end;
            let junction = loop {
                let next: Vec<usize> = neighbours(skeleton, at)
                    .filter(|n| !path.contains(n))
                    .collect();
                if let Some(&j) = next.iter().find(|&&n| crossings(skeleton, n) >= 3) {
                    break Some(j);
                }
                if next.len() != 1 || len > 64.0 {
                    break None;
                }
                let n = next[0];
                let diagonal = n % w != at % w && n / w != at / w;
                len += if diagonal {
                    std::f32::consts::SQRT_2
                } else {
                    1.0
                };
                path.push(n);
                at = n;
            };
            if let Some(j) = junction
                && len <= max_len(j)
            {
                for p in path {
                    skeleton.px[p] = false;
                }
                removed = true;
            }
        }
        if !removed {
            break;
        }
    }
}

/// The branches of the centreline leaving the 5 x 5 box around pixel `i`: the runs of set
/// pixels on the box's outline. 2 along a line, 3 or more at a junction, even where thinning
/// leaves a crossing's centre as a small block whose pixels' own crossing numbers are 2.
fn branches(m: &Mask, i: usize) -> usize {
    let (w, h) = (m.width as i64, m.height as i64);
    let (x, y) = ((i % m.width) as i64, (i / m.width) as i64);
    let mut ring = Vec::with_capacity(16);
    for k in -2..2 {
        ring.push((k, -2));
    }
    for k in -2..2 {
        ring.push((2, k));
    }
    for k in -2..2 {
        ring.push((-k, 2));
    }
    for k in -2..2 {
        ring.push((-2, -k));
    }
    let set = |&(dx, dy): &(i64, i64)| {
        let (nx, ny) = (x + dx, y + dy);
        nx >= 0 && ny >= 0 && nx < w && ny < h && m.px[(ny * w + nx) as usize]
    };
    let on: Vec<bool> = ring.iter().map(set).collect();
    (0..on.len())
        .filter(|&k| !on[k] && on[(k + 1) % on.len()])
        .count()
}

/// The ordered paths of the centreline between its junctions.
fn segments(skeleton: &Mask, junction: &[bool]) -> Vec<Vec<usize>> {
    let n = skeleton.px.len();
    let on = |i: usize| skeleton.px[i] && !junction[i];
    let mut seen = vec![false; n];
    let mut out = Vec::new();
    let degree = |i: usize| neighbours(skeleton, i).filter(|&j| on(j)).count();
    // Start at ends (degree <= 1 within the cut centreline) first, then what is left (loops).
    let starts: Vec<usize> = (0..n)
        .filter(|&i| on(i) && degree(i) <= 1)
        .chain((0..n).filter(|&i| on(i)))
        .collect();
    for start in starts {
        if seen[start] {
            continue;
        }
        let mut path = vec![start];
        seen[start] = true;
        let mut at = start;
        loop {
            // Prefer 4-neighbours: a staircase's corner pixel is skipped otherwise.
            let next = neighbours(skeleton, at)
                .filter(|&j| on(j) && !seen[j])
                .min_by_key(|&j| {
                    usize::from(
                        j % skeleton.width != at % skeleton.width
                            && j / skeleton.width != at / skeleton.width,
                    )
                });
            let Some(j) = next else { break };
            seen[j] = true;
            path.push(j);
            at = j;
        }
        out.push(path);
    }
    out
}

/// Everything a candidate is checked against, per pixel.
struct Maps {
    half_width: Vec<f32>,
    junction_distance: Vec<f32>,
    arm_distance: Vec<f32>,
}

/// The sites of a vein mask, best first, with the rejected candidates. `prob` is the vein
/// probability of each pixel, `arm` the arm's mask.
pub fn find_sites(mask: &Mask, prob: &[f32], arm: &Mask, rules: &SiteRules) -> Sites {
    let (w, h) = (mask.width, mask.height);
    let mm = rules.mm_per_px as f32;
    let half_width = distance(mask, false);
    let mut skeleton = thin(mask);
    prune(&mut skeleton, |j| 2.0 * half_width[j] + 2.0);
    let junction: Vec<bool> = (0..w * h)
        .map(|i| skeleton.px[i] && (crossings(&skeleton, i) >= 3 || branches(&skeleton, i) >= 3))
        .collect();
    let not_junction = Mask {
        width: w,
        height: h,
        px: junction.iter().map(|j| !j).collect(),
    };
    let maps = Maps {
        half_width,
        junction_distance: distance(&not_junction, false),
        arm_distance: distance(arm, true),
    };
    let travel = rules.travel_px();
    let arm_axis = principal_direction(arm, 0.5 * w as f32, 0.5 * h as f32, (w * w + h * h) as f32)
        .map_or(0.0, |(a, _)| a);
    let mut candidates: Vec<Site> = Vec::new();
    let mut rejected: Vec<Rejected> = Vec::new();
    for seg in segments(&skeleton, &junction) {
        let xy: Vec<(f32, f32)> = seg
            .iter()
            .map(|&i| ((i % w) as f32, (i / w) as f32))
            .collect();
        let mut s = vec![0.0f32; seg.len()];
        for k in 1..seg.len() {
            s[k] = s[k - 1] + (xy[k].0 - xy[k - 1].0).hypot(xy[k].1 - xy[k - 1].1);
        }
        let length = s.last().copied().unwrap_or(0.0);
        let mut best_site: Option<Site> = None;
        let mut fewest: Option<(usize, usize, Vec<Reason>)> = None;
        let reach = xy
            .iter()
            .map(|p| (p.0 - xy[0].0).hypot(p.1 - xy[0].1))
            .fold(0.0f32, f32::max);
        if reach < 2.0 * travel {
            if length >= REPORT_MIN_PX {
                let k = seg.len() / 2;
                rejected.push(Rejected {
                    x_px: f64::from(xy[k].0),
                    y_px: f64::from(xy[k].1),
                    segment_mm: f64::from(length * mm),
                    reasons: vec![Reason {
                        rule: Rule::Short,
                        value: f64::from(length * mm),
                        limit: f64::from(2.0 * travel * mm),
                    }],
                });
            }
            continue;
        }
        for k in 0..seg.len() {
            // The stretch: the centreline from the last pixel a travel behind the site to the
            // first a travel ahead (straight-line distance); none if the segment ends first.
            let far = |j: usize| (xy[j].0 - xy[k].0).hypot(xy[j].1 - xy[k].1) >= travel;
            let (Some(hi), Some(lo)) = (
                (k + 1..seg.len()).find(|&j| far(j)),
                (0..k).rev().find(|&j| far(j)),
            ) else {
                continue;
            };
            let stretch: Vec<usize> = (lo..=hi).collect();
            let (site, reasons) = check(&seg, &xy, &stretch, k, prob, &maps, rules, (w, h));
            if reasons.is_empty() {
                let mut site = site;
                let along = angle_between(site.direction_deg.to_radians() as f32, arm_axis)
                    .cos()
                    .powi(2);
                let long = (length / (4.0 * travel)).min(1.0);
                let wide = (site.width_mm / 3.0).min(1.0) as f32;
                site.segment_mm = round(f64::from(length * mm), 1e3);
                site.score = round(
                    site.confidence
                        * f64::from((0.6 + 0.2 * long + 0.2 * wide) * (0.5 + 0.5 * along)),
                    1e4,
                );
                if best_site.is_none_or(|b| site.score > b.score) {
                    best_site = Some(site);
                }
            } else if fewest.as_ref().is_none_or(|(n, _, _)| reasons.len() < *n) {
                fewest = Some((reasons.len(), k, reasons));
            }
        }
        if let Some(site) = best_site {
            candidates.push(site);
        } else if length >= REPORT_MIN_PX {
            let (k, reasons) = fewest.map_or_else(
                || {
                    let short = Reason {
                        rule: Rule::Short,
                        value: round(f64::from(length * mm), 1e3),
                        limit: round(f64::from(2.0 * travel * mm), 1e3),
                    };
                    (seg.len() / 2, vec![short])
                },
                |(_, k, r)| (k, r),
            );
            rejected.push(Rejected {
                x_px: f64::from(xy[k].0),
                y_px: f64::from(xy[k].1),
                segment_mm: round(f64::from(length * mm), 1e3),
                reasons,
            });
        }
    }
    candidates.sort_by(|a, b| b.score.total_cmp(&a.score));
    let spacing = f64::from(travel.max(20.0));
    let mut sites: Vec<Site> = Vec::new();
    for c in candidates {
        if sites
            .iter()
            .all(|s| (s.x_px - c.x_px).hypot(s.y_px - c.y_px) >= spacing)
        {
            sites.push(c);
            if sites.len() == rules.max_sites {
                break;
            }
        }
    }
    rejected.sort_by(|a, b| b.segment_mm.total_cmp(&a.segment_mm));
    rejected.truncate(REPORT_MAX);
    Sites { sites, rejected }
}

/// Rounded to `per_unit` steps.
fn round(v: f64, per_unit: f64) -> f64 {
    (v * per_unit).round() / per_unit
}

/// The site at `seg[k]` with the stretch `stretch` (indices into `seg`), and the rules it
/// breaks.
#[allow(clippy::too_many_arguments)]
fn check(
    seg: &[usize],
    xy: &[(f32, f32)],
    stretch: &[usize],
    k: usize,
    prob: &[f32],
    maps: &Maps,
    rules: &SiteRules,
    (w, h): (usize, usize),
) -> (Site, Vec<Reason>) {
    let mm = rules.mm_per_px as f32;
    let (x, y) = xy[k];
    // The stretch's line: its principal direction through its mean (the centreline's tangent
    // over the needle's path).
    let n = stretch.len() as f32;
    let (mx, my) = stretch
        .iter()
        .fold((0.0, 0.0), |(a, b), &j| (a + xy[j].0 / n, b + xy[j].1 / n));
    let (mut cxx, mut cyy, mut cxy) = (0.0f32, 0.0f32, 0.0f32);
    for &j in stretch {
        let (dx, dy) = (xy[j].0 - mx, xy[j].1 - my);
        cxx += dx * dx;
        cyy += dy * dy;
        cxy += dx * dy;
    }
    let angle = (0.5 * (2.0 * cxy).atan2(cxx - cyy)).rem_euclid(std::f32::consts::PI);
    let (ux, uy) = (angle.cos(), angle.sin());
    // The needle's line runs through the site along that direction: how far the centreline
    // strays from it over the stretch.
    let deviation = stretch
        .iter()
        .map(|&j| (-(xy[j].0 - x) * uy + (xy[j].1 - y) * ux).abs())
        .fold(0.0f32, f32::max);
    let radius = stretch
        .iter()
        .map(|&j| maps.half_width[seg[j]])
        .fold(f32::INFINITY, f32::min);
    let needle_radius = 0.5 * (rules.needle_od_mm as f32) / mm;
    let arc: f32 = stretch
        .windows(2)
        .map(|p| (xy[p[1]].0 - xy[p[0]].0).hypot(xy[p[1]].1 - xy[p[0]].1))
        .sum();
    let width = 2.0 * radius;
    let junction = stretch
        .iter()
        .map(|&j| maps.junction_distance[seg[j]])
        .fold(f32::INFINITY, f32::min);
    let arm = stretch
        .iter()
        .map(|&j| maps.arm_distance[seg[j]])
        .fold(f32::INFINITY, f32::min);
    let border = stretch
        .iter()
        .map(|&j| {
            let (px, py) = xy[j];
            px.min(py).min(w as f32 - 1.0 - px).min(h as f32 - 1.0 - py)
        })
        .fold(f32::INFINITY, f32::min);
    // The needle's line: the site +- the travel along the stretch's direction.
    let travel = rules.travel_px();
    let steps = (2.0 * travel).ceil() as usize;
    let mut sum = 0.0f32;
    for t in 0..=steps {
        let d = -travel + 2.0 * travel * t as f32 / steps as f32;
        let (px, py) = ((x + d * ux).round(), (y + d * uy).round());
        if px >= 0.0 && py >= 0.0 && px < w as f32 && py < h as f32 {
            sum += prob[py as usize * w + px as usize];
        }
    }
    let confidence = sum / (steps + 1) as f32;
    let mut reasons = Vec::new();
    let mut rule = |rule: Rule, bad: bool, value: f32, limit: f32| {
        if bad {
            reasons.push(Reason {
                rule,
                value: round(f64::from(value), 1e3),
                limit: round(f64::from(limit), 1e3),
            });
        }
    };
    let allowed = (radius - needle_radius).max(0.0);
    rule(
        Rule::Bent,
        deviation > allowed,
        deviation * mm,
        allowed * mm,
    );
    let needed = rules.needed_width_px();
    rule(Rule::Narrow, width < needed, width * mm, needed * mm);
    let clear = (rules.junction_clear_mm as f32) / mm + width;
    rule(Rule::Junction, junction < clear, junction * mm, clear * mm);
    let edge = (rules.arm_edge_mm as f32) / mm;
    rule(Rule::ArmEdge, arm < edge, arm * mm, edge * mm);
    rule(
        Rule::Border,
        border < rules.border_px,
        border,
        rules.border_px,
    );
    rule(
        Rule::Confidence,
        f64::from(confidence) < rules.min_confidence,
        confidence,
        rules.min_confidence as f32,
    );
    let mmf = f64::from(mm);
    let site = Site {
        x_px: f64::from(x),
        y_px: f64::from(y),
        x_mm: round(f64::from(x) * mmf, 1e3),
        y_mm: round(f64::from(y) * mmf, 1e3),
        direction_deg: round(f64::from(angle.to_degrees()), 100.0).rem_euclid(180.0),
        width_mm: round(f64::from(width) * mmf, 1e3),
        straight_mm: round(f64::from(arc) * mmf, 1e3),
        segment_mm: 0.0,
        deviation_mm: round(f64::from(deviation) * mmf, 1e3),
        confidence: round(f64::from(confidence), 1e4),
        score: 0.0,
    };
    (site, reasons)
}
