//! Least-squares line through streamed points, from running sums: O(1) per point, no storage.

/// The least-squares line y = a + b x through the points added so far.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LineFit {
    n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
}

impl LineFit {
    /// Adds the point (x, y).
    pub fn add(&mut self, x: f64, y: f64) {
        self.n += 1.0;
        self.sx += x;
        self.sy += y;
        self.sxx += x * x;
        self.sxy += x * y;
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n as usize
    }

    /// Whether no point was added.
    pub fn is_empty(&self) -> bool {
        self.n == 0.0
    }

    /// Mean of the y values, if any.
    pub fn mean_y(&self) -> Option<f64> {
        (self.n > 0.0).then(|| self.sy / self.n)
    }

    /// (intercept a, slope b), once two distinct x values were added.
    pub fn line(&self) -> Option<(f64, f64)> {
        if self.n < 2.0 {
            return None;
        }
        // Centred sums: the points sit far from x = 0 (depths of mm in m) with tiny spread.
        let mx = self.sx / self.n;
        let my = self.sy / self.n;
        let vxx = self.sxx / self.n - mx * mx;
        let vxy = self.sxy / self.n - mx * my;
        if !(vxx > 1e-12 * (mx * mx).max(f64::MIN_POSITIVE)) {
            return None;
        }
        let b = vxy / vxx;
        Some((my - b * mx, b))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_line_by_hand() {
        let mut f = LineFit::default();
        assert_eq!(f.line(), None);
        for (x, y) in [(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)] {
            f.add(x, y);
        }
        let (a, b) = f.line().unwrap();
        assert!(
            (a - 1.0).abs() < 1e-12 && (b - 2.0).abs() < 1e-12,
            "{a} {b}"
        );
        assert_eq!(f.len(), 3);
        assert_eq!(f.mean_y(), Some(3.0));
    }

    #[test]
    fn one_x_value_is_no_line() {
        let mut f = LineFit::default();
        f.add(2e-3, 1.0);
        f.add(2e-3, 2.0);
        assert_eq!(f.line(), None);
    }

    proptest! {
        #[test]
        fn recovers_any_line_at_millimetre_depths(
            a in -10.0f64..10.0,
            b in -1e4f64..1e4,
            x0 in 0.0f64..0.02,
            dx in 1e-6f64..1e-4,
            n in 3usize..500,
        ) {
            let mut f = LineFit::default();
            for i in 0..n {
                let x = x0 + dx * i as f64;
                f.add(x, a + b * x);
            }
            let (fa, fb) = f.line().unwrap();
            let scale = b.abs() * (x0 + dx * n as f64) + a.abs() + 1.0;
            prop_assert!((fb - b).abs() * dx * n as f64 <= 1e-6 * scale, "{} vs {}", fb, b);
            prop_assert!((fa + fb * x0 - a - b * x0).abs() <= 1e-6 * scale);
        }
    }
}
