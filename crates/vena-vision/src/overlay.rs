//! The overlay to check before the robot moves: the image in grey, the vein's outline in
//! green, the best site in red and the others in yellow, each with the needle's line along the
//! vein (the needle's travel each way from the site), and each rejected candidate as a
//! magenta cross with the letters of the rules it broke ([`crate::site::Rule::letter`]:
//! S short, K bent, W narrow, B junction, E arm's edge, F image border, C confidence).

use crate::site::Rejected;
use crate::{Gray, Mask, Site, VisionError};

const OUTLINE: [u8; 3] = [0, 230, 0];
const BEST: [u8; 3] = [255, 30, 30];
const OTHER: [u8; 3] = [255, 220, 0];
const REJECTED: [u8; 3] = [255, 0, 255];

/// 5 x 7 glyphs of the rules' letters, a row a byte (bit 4 the leftmost column).
fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c {
        'S' => [0x0f, 0x10, 0x10, 0x0e, 0x01, 0x01, 0x1e],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0a],
        'B' => [0x1e, 0x11, 0x11, 0x1e, 0x11, 0x11, 0x1e],
        'E' => [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f],
        'F' => [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x10],
        'C' => [0x0e, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0e],
        _ => return None,
    })
}

/// An RGB picture, 8 bits a channel.
#[derive(Clone, Debug)]
pub struct Rgb {
    /// Width, in px.
    pub width: usize,
    /// Height, in px.
    pub height: usize,
    /// Red, green, blue of each pixel, row after row.
    pub px: Vec<u8>,
}

impl Rgb {
    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let i = 3 * (y as usize * self.width + x as usize);
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), c: [u8; 3]) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()) * 2.0).ceil().max(1.0) as usize;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
                self.set(x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }

    fn circle(&mut self, (cx, cy): (f64, f64), r: f64, c: [u8; 3]) {
        let steps = (r * 8.0).ceil() as usize;
        for s in 0..steps {
            let a = std::f64::consts::TAU * s as f64 / steps as f64;
            self.set(
                (cx + r * a.cos()).round() as i64,
                (cy + r * a.sin()).round() as i64,
                c,
            );
        }
    }

    fn text(&mut self, (x, y): (i64, i64), text: &str, c: [u8; 3]) {
        for (k, ch) in text.chars().enumerate() {
            let Some(rows) = glyph(ch) else { continue };
            for (dy, row) in rows.iter().enumerate() {
                for dx in 0..5 {
                    if row & (0x10 >> dx) != 0 {
                        self.set(x + 6 * k as i64 + dx, y + dy as i64, c);
                    }
                }
            }
        }
    }

    /// As a PNG.
    ///
    /// # Errors
    /// Only if encoding fails.
    pub fn to_png(&self) -> Result<Vec<u8>, VisionError> {
        crate::image::encode_png(self.width, self.height, png::ColorType::Rgb, &self.px)
    }
}

/// Draws the overlay; `travel_px` is the needle's travel in px.
pub fn overlay(
    gray: &Gray,
    mask: &Mask,
    sites: &[Site],
    rejected: &[Rejected],
    travel_px: f64,
) -> Rgb {
    let (w, h) = (gray.width, gray.height);
    let mut out = Rgb {
        width: w,
        height: h,
        px: gray
            .px
            .iter()
            .flat_map(|&v| {
                let g = (v.clamp(0.0, 1.0) * 255.0) as u8;
                [g, g, g]
            })
            .collect(),
    };
    for y in 0..h {
        for x in 0..w {
            let at = |x: usize, y: usize| mask.px[y * w + x];
            let edge = at(x, y)
                && (x == 0
                    || y == 0
                    || x + 1 == w
                    || y + 1 == h
                    || !at(x - 1, y)
                    || !at(x + 1, y)
                    || !at(x, y - 1)
                    || !at(x, y + 1));
            if edge {
                out.set(x as i64, y as i64, OUTLINE);
            }
        }
    }
    for r in rejected {
        let (x, y) = (r.x_px, r.y_px);
        out.line((x - 3.0, y - 3.0), (x + 3.0, y + 3.0), REJECTED);
        out.line((x - 3.0, y + 3.0), (x + 3.0, y - 3.0), REJECTED);
        let letters: String = r.reasons.iter().map(|q| q.rule.letter()).collect();
        out.text((x as i64 + 6, y as i64 - 3), &letters, REJECTED);
    }
    for (k, s) in sites.iter().enumerate().rev() {
        let c = if k == 0 { BEST } else { OTHER };
        let a = s.direction_deg.to_radians();
        let (dx, dy) = (a.cos() * travel_px, a.sin() * travel_px);
        out.line((s.x_px - dx, s.y_px - dy), (s.x_px + dx, s.y_px + dy), c);
        out.circle((s.x_px, s.y_px), if k == 0 { 7.0 } else { 5.0 }, c);
    }
    out
}
