//! Shape tools on masks: the distance to the background, thinning to a centreline, and the
//! principal direction of a set of pixels.

use crate::Mask;

/// For each pixel, its distance in px to the nearest pixel outside `inside` (0 outside), by
/// the two-pass 3-4 chamfer (within 8% of the Euclidean distance); the image's edge counts as
/// outside when `edge_outside`.
pub fn distance(mask: &Mask, edge_outside: bool) -> Vec<f32> {
    let (w, h) = (mask.width, mask.height);
    let big = 3 * (w + h) as u32;
    let mut d: Vec<u32> = mask.px.iter().map(|&v| if v { big } else { 0 }).collect();
    let edge = if edge_outside { 3 } else { big };
    let get = |d: &[u32], x: i64, y: i64| -> u32 {
        if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
            edge.saturating_sub(3)
        } else {
            d[y as usize * w + x as usize]
        }
    };
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let m = (get(&d, x - 1, y) + 3)
                .min(get(&d, x, y - 1) + 3)
                .min(get(&d, x - 1, y - 1) + 4)
                .min(get(&d, x + 1, y - 1) + 4);
            d[i] = d[i].min(m);
        }
    }
    for y in (0..h as i64).rev() {
        for x in (0..w as i64).rev() {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let m = (get(&d, x + 1, y) + 3)
                .min(get(&d, x, y + 1) + 3)
                .min(get(&d, x + 1, y + 1) + 4)
                .min(get(&d, x - 1, y + 1) + 4);
            d[i] = d[i].min(m);
        }
    }
    d.iter().map(|&v| v as f32 / 3.0).collect()
}

/// Thins a mask to one-pixel-wide centrelines (Zhang & Suen 1984).
pub fn thin(mask: &Mask) -> Mask {
    let (w, h) = (mask.width, mask.height);
    let mut m = mask.clone();
    // The border row and column are cleared: the 3 x 3 test needs neighbours.
    for x in 0..w {
        m.px[x] = false;
        m.px[(h - 1) * w + x] = false;
    }
    for y in 0..h {
        m.px[y * w] = false;
        m.px[y * w + w - 1] = false;
    }
    let mut remove = Vec::new();
    loop {
        let mut changed = false;
        for pass in 0..2 {
            remove.clear();
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    let i = y * w + x;
                    if !m.px[i] {
                        continue;
                    }
                    // P2..P9 clockwise from north.
                    let p = [
                        m.px[i - w],
                        m.px[i - w + 1],
                        m.px[i + 1],
                        m.px[i + w + 1],
                        m.px[i + w],
                        m.px[i + w - 1],
                        m.px[i - 1],
                        m.px[i - w - 1],
                    ];
                    let b = p.iter().filter(|&&v| v).count();
                    let a = (0..8).filter(|&k| !p[k] && p[(k + 1) % 8]).count();
                    let (c1, c2) = if pass == 0 {
                        (p[0] && p[2] && p[4], p[2] && p[4] && p[6])
                    } else {
                        (p[0] && p[2] && p[6], p[0] && p[4] && p[6])
                    };
                    if (2..=6).contains(&b) && a == 1 && !c1 && !c2 {
                        remove.push(i);
                    }
                }
            }
            for &i in &remove {
                m.px[i] = false;
            }
            changed |= !remove.is_empty();
        }
        if !changed {
            return m;
        }
    }
}

/// The crossing number of pixel `i` of a centreline: the changes from unset to set going once
/// round its 8 neighbours. 1 at an end, 2 along a line (also on a diagonal's staircase,
/// where a pixel can have 3 neighbours), 3 or more at a branch.
pub fn crossings(m: &Mask, i: usize) -> usize {
    let (w, h) = (m.width as i64, m.height as i64);
    let (x, y) = ((i % m.width) as i64, (i / m.width) as i64);
    let ring = [
        (0, -1),
        (1, -1),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
        (-1, -1),
    ];
    let set = |(dx, dy): (i64, i64)| {
        let (nx, ny) = (x + dx, y + dy);
        nx >= 0 && ny >= 0 && nx < w && ny < h && m.px[(ny * w + nx) as usize]
    };
    (0..8)
        .filter(|&k| !set(ring[k]) && set(ring[(k + 1) % 8]))
        .count()
}

/// The principal direction of the pixels of `m` within `radius` px of (cx, cy), in rad in
/// [0, pi) from +x towards +y, and how elongated they are (1 - minor / major variance), or
/// `None` with fewer than 3 pixels.
pub fn principal_direction(m: &Mask, cx: f32, cy: f32, radius: f32) -> Option<(f32, f32)> {
    let r = radius.ceil() as i64;
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0f32, 0.0, 0.0, 0.0, 0.0, 0.0);
    for y in (cy as i64 - r).max(0)..=(cy as i64 + r).min(m.height as i64 - 1) {
        for x in (cx as i64 - r).max(0)..=(cx as i64 + r).min(m.width as i64 - 1) {
            let (dx, dy) = (x as f32 - cx, y as f32 - cy);
            if dx * dx + dy * dy <= radius * radius && m.px[y as usize * m.width + x as usize] {
                n += 1.0;
                sx += dx;
                sy += dy;
                sxx += dx * dx;
                syy += dy * dy;
                sxy += dx * dy;
            }
        }
    }
    if n < 3.0 {
        return None;
    }
    let (mx, my) = (sx / n, sy / n);
    let (cxx, cyy, cxy) = (sxx / n - mx * mx, syy / n - my * my, sxy / n - mx * my);
    let angle = (0.5 * (2.0 * cxy).atan2(cxx - cyy)).rem_euclid(std::f32::consts::PI);
    let mean = 0.5 * (cxx + cyy);
    let d = (0.25 * (cxx - cyy).powi(2) + cxy * cxy).sqrt();
    let elongation = if mean + d > 0.0 {
        1.0 - (mean - d) / (mean + d)
    } else {
        0.0
    };
    Some((angle, elongation))
}

/// The smallest angle between two undirected directions (rad), in [0, pi/2].
pub fn angle_between(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::PI);
    d.min(std::f32::consts::PI - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bar(w: usize, h: usize, y0: usize, y1: usize) -> Mask {
        let mut m = Mask::empty(w, h);
        for y in y0..y1 {
            for x in 5..w - 5 {
                m.px[y * w + x] = true;
            }
        }
        m
    }

    #[test]
    fn a_bar_thins_to_its_centreline_with_its_half_width() {
        let m = bar(60, 40, 17, 24);
        let t = thin(&m);
        let rows: Vec<usize> = (0..t.px.len())
            .filter(|&i| t.px[i])
            .map(|i| i / 60)
            .collect();
        assert!(rows.len() > 30);
        assert!(rows.iter().all(|&r| (19..=21).contains(&r)), "{rows:?}");
        let d = distance(&m, true);
        assert!((d[20 * 60 + 30] - 4.0).abs() < 0.5, "{}", d[20 * 60 + 30]);
        let (angle, elong) = principal_direction(&t, 30.0, 20.0, 8.0).unwrap();
        assert!(angle_between(angle, 0.0) < 0.05 && elong > 0.9);
        // A thinned diagonal bar has no branch; a T has one.
        let mut diag = Mask::empty(40, 40);
        for k in 5..35 {
            for j in 0..4 {
                diag.px[k * 40 + (k + j).min(39)] = true;
            }
        }
        let t = thin(&diag);
        assert!((0..1600).all(|i| !t.px[i] || crossings(&t, i) <= 2));
        let mut tee = Mask::empty(20, 20);
        for k in 2..18 {
            tee.px[5 * 20 + k] = true;
            tee.px[k.max(6) * 20 + 10] = true;
        }
        assert_eq!(
            (0..400)
                .filter(|&i| tee.px[i] && crossings(&tee, i) >= 3)
                .count(),
            1
        );
    }
}
