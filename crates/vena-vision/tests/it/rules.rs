//! The site rules on drawn masks, over random scenes (property tests): a site lies on a
//! straight stretch whose needle line stays inside the vein, along the vein, clear of
//! junctions and the arm's edge; a vein too narrow, too bent, too short or at the arm's edge
//! gives no site, and its rejection says why.

use proptest::prelude::*;
use vena_vision::Mask;
use vena_vision::site::{Rule, SiteRules, Sites, find_sites};

const W: usize = 400;
const H: usize = 400;

/// A vein: a segment from `a` to `b`, `width` px wide.
#[derive(Clone, Copy, Debug)]
struct Vein {
    a: (f32, f32),
    b: (f32, f32),
    width: f32,
}

fn draw(veins: &[Vein]) -> Mask {
    let mut m = Mask::empty(W, H);
    for v in veins {
        let (dx, dy) = (v.b.0 - v.a.0, v.b.1 - v.a.1);
        let len2 = dx * dx + dy * dy;
        for y in 0..H {
            for x in 0..W {
                let (px, py) = (x as f32 - v.a.0, y as f32 - v.a.1);
                let t = ((px * dx + py * dy) / len2).clamp(0.0, 1.0);
                let (cx, cy) = (px - t * dx, py - t * dy);
                if cx * cx + cy * cy <= 0.25 * v.width * v.width {
                    m.px[y * W + x] = true;
                }
            }
        }
    }
    m
}

/// The whole frame is arm but for a margin of `margin` px.
fn arm(margin: usize) -> Mask {
    let mut m = Mask::empty(W, H);
    for y in margin..H - margin {
        for x in margin..W - margin {
            m.px[y * W + x] = true;
        }
    }
    m
}

fn sites(mask: &Mask, arm: &Mask) -> Sites {
    let prob: Vec<f32> = mask
        .px
        .iter()
        .map(|&v| if v { 0.95 } else { 0.05 })
        .collect();
    find_sites(mask, &prob, arm, &SiteRules::default())
}

fn inside_within(mask: &Mask, x: f64, y: f64, tolerance: i64) -> bool {
    let (xi, yi) = (x.round() as i64, y.round() as i64);
    (-tolerance..=tolerance).any(|dy| {
        (-tolerance..=tolerance).any(|dx| {
            let (u, v) = (xi + dx, yi + dy);
            u >= 0
                && v >= 0
                && (u as usize) < mask.width
                && (v as usize) < mask.height
                && mask.px[v as usize * mask.width + u as usize]
        })
    })
}

/// Every site's needle line (the travel each way) lies inside the vein (within a pixel of
/// rounding), and its width and confidence meet the rules.
fn check_safe(mask: &Mask, found: &Sites) {
    let rules = SiteRules::default();
    let travel = f64::from(rules.travel_px());
    for s in &found.sites {
        let a = s.direction_deg.to_radians();
        for k in -20..=20 {
            let t = travel * f64::from(k) / 20.0;
            let (x, y) = (s.x_px + t * a.cos(), s.y_px + t * a.sin());
            assert!(
                inside_within(mask, x, y, 1),
                "{s:?}: ({x:.1}, {y:.1}) is off the vein"
            );
        }
        assert!(s.width_mm + 1e-9 >= f64::from(rules.needed_width_px()) * rules.mm_per_px);
        assert!(s.confidence >= rules.min_confidence);
    }
}

fn angle_off(deg: f64, vein: f64) -> f64 {
    let d = (deg - vein).rem_euclid(180.0);
    d.min(180.0 - d)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// One straight vein at any angle and width: a site on its centreline, along it.
    #[test]
    fn a_straight_vein_gets_a_site_on_it_along_it(angle in 0.0f32..180.0, width in 4.0f32..12.0, off in -20.0f32..20.0) {
        let r = angle.to_radians();
        let (c, s) = (r.cos(), r.sin());
        let (cx, cy) = (200.0 - off * s, 200.0 + off * c);
        let v = Vein { a: (cx - 130.0 * c, cy - 130.0 * s), b: (cx + 130.0 * c, cy + 130.0 * s), width };
        let mask = draw(&[v]);
        let found = sites(&mask, &arm(10));
        prop_assert!(!found.sites.is_empty(), "{v:?}: {:?}", found.rejected);
        check_safe(&mask, &found);
        for site in &found.sites {
            let across = (-(site.x_px - f64::from(cx)) * f64::from(s) + (site.y_px - f64::from(cy)) * f64::from(c)).abs();
            prop_assert!(across <= 1.5, "{site:?} is {across} px off the centreline");
            prop_assert!(angle_off(site.direction_deg, f64::from(angle)) <= 3.0, "{site:?} vs {angle}");
        }
    }

    /// Two veins crossing: no site's stretch comes near the crossing.
    #[test]
    fn no_site_near_a_crossing(angle in 0.0f32..180.0, cross in 35.0f32..90.0, width in 5.0f32..10.0) {
        let rules = SiteRules::default();
        let mk = |deg: f32| {
            let r = deg.to_radians();
            let (c, s) = (r.cos(), r.sin());
            Vein { a: (200.0 - 150.0 * c, 200.0 - 150.0 * s), b: (200.0 + 150.0 * c, 200.0 + 150.0 * s), width }
        };
        let mask = draw(&[mk(angle), mk(angle + cross)]);
        let found = sites(&mask, &arm(10));
        check_safe(&mask, &found);
        let travel = f64::from(rules.travel_px());
        for site in &found.sites {
            let d = (site.x_px - 200.0).hypot(site.y_px - 200.0);
            prop_assert!(d >= travel + f64::from(width), "{site:?} is {d} px from the crossing");
        }
        prop_assert!(!found.sites.is_empty(), "four long arms, none with a site: {:?}", found.rejected);
    }

    /// A vein narrower than the needle needs gets no site: rejected as narrow.
    #[test]
    fn a_narrow_vein_is_rejected(angle in 0.0f32..180.0) {
        let r = angle.to_radians();
        let (c, s) = (r.cos(), r.sin());
        let v = Vein { a: (200.0 - 130.0 * c, 200.0 - 130.0 * s), b: (200.0 + 130.0 * c, 200.0 + 130.0 * s), width: 2.0 };
        let found = sites(&draw(&[v]), &arm(10));
        prop_assert!(found.sites.is_empty(), "{:?}", found.sites);
        prop_assert!(found.rejected.iter().any(|r| r.reasons.iter().any(|q| q.rule == Rule::Narrow)), "{:?}", found.rejected);
    }

    /// A tight bend: no straight stretch, rejected as bent (or short, where the bend leaves
    /// too little).
    #[test]
    fn a_tight_bend_has_no_site(radius in 14.0f32..22.0, start in 0.0f32..360.0) {
        let mut veins = Vec::new();
        for k in 0..60 {
            let a0 = (start + 5.0 * k as f32).to_radians();
            let a1 = (start + 5.0 * (k + 1) as f32).to_radians();
            veins.push(Vein { a: (200.0 + radius * a0.cos(), 200.0 + radius * a0.sin()), b: (200.0 + radius * a1.cos(), 200.0 + radius * a1.sin()), width: 6.0 });
        }
        let found = sites(&draw(&veins), &arm(10));
        prop_assert!(found.sites.is_empty(), "{:?}", found.sites);
        prop_assert!(found.rejected.iter().any(|r| r.reasons.iter().any(|q| q.rule == Rule::Bent || q.rule == Rule::Short)), "{:?}", found.rejected);
    }

    /// A vein along the arm's edge, nearer than the rule allows: no site, rejected as at the
    /// edge; the same vein well inside the arm gets one.
    #[test]
    fn a_vein_at_the_arms_edge_is_rejected(gap in 2.0f32..10.0) {
        let margin = 60usize;
        let y = margin as f32 + gap;
        let v = Vein { a: (80.0, y), b: (320.0, y), width: 6.0 };
        let found = sites(&draw(&[v]), &arm(margin));
        prop_assert!(found.sites.is_empty(), "{:?}", found.sites);
        prop_assert!(found.rejected.iter().any(|r| r.reasons.iter().any(|q| q.rule == Rule::ArmEdge)), "{:?}", found.rejected);
        let inside = Vein { a: (80.0, 200.0), b: (320.0, 200.0), width: 6.0 };
        prop_assert!(!sites(&draw(&[inside]), &arm(margin)).sites.is_empty());
    }
}

#[test]
fn a_stub_is_too_short_and_says_so() {
    let rules = SiteRules::default();
    let len = 1.5 * rules.travel_px();
    let v = Vein {
        a: (200.0 - 0.5 * len, 200.0),
        b: (200.0 + 0.5 * len, 200.0),
        width: 6.0,
    };
    let found = sites(&draw(&[v]), &arm(10));
    assert!(found.sites.is_empty(), "{:?}", found.sites);
    let r = &found.rejected[0];
    assert_eq!(r.reasons[0].rule, Rule::Short, "{r:?}");
    assert!(
        r.reasons[0].to_string().contains("straight stretch"),
        "{}",
        r.reasons[0]
    );
}

#[test]
fn a_faint_vein_has_too_little_confidence() {
    let v = Vein {
        a: (70.0, 200.0),
        b: (330.0, 200.0),
        width: 6.0,
    };
    let mask = draw(&[v]);
    let prob: Vec<f32> = mask.px.iter().map(|&v| if v { 0.5 } else { 0.0 }).collect();
    let found = find_sites(&mask, &prob, &arm(10), &SiteRules::default());
    assert!(found.sites.is_empty(), "{:?}", found.sites);
    assert!(
        found
            .rejected
            .iter()
            .any(|r| r.reasons.iter().any(|q| q.rule == Rule::Confidence)),
        "{:?}",
        found.rejected
    );
}
