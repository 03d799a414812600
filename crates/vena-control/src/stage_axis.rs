//! One positioning stage axis's dynamics in SI units (m or rad), from the rig configuration
//! ([`crate::RigConfig::stage_axes`]): what the simulated stages move by and what the stage
//! watch allows.

/// A stage axis: its travel, a trapezoidal velocity profile's limits, and how closely it
/// follows and settles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageAxisModel {
    /// Reachable positions, lowest first, in m (linear) or rad (rotary).
    pub range: [f64; 2],
    /// Fastest speed, in m/s or rad/s.
    pub max_speed: f64,
    /// Acceleration, in m/s² or rad/s².
    pub acceleration: f64,
    /// Deceleration, in m/s² or rad/s².
    pub deceleration: f64,
    /// Positioning accuracy, in m or rad: a settled axis is within it of its target, and a
    /// still one does not move by more.
    pub accuracy: f64,
    /// Largest lag behind the command at full speed, in m or rad.
    pub following_error: f64,
    /// From the end of the commanded motion to within accuracy, in s.
    pub settle: f64,
    /// Whether it turns (rad, shown in deg) rather than slides (m, shown in mm).
    pub rotary: bool,
}

impl StageAxisModel {
    /// The unit a user reads this axis in: `mm` or `deg`.
    pub fn unit(&self) -> &'static str {
        if self.rotary { "deg" } else { "mm" }
    }

    /// `v` (m or rad) in the user's unit (mm or deg).
    pub fn to_user(&self, v: f64) -> f64 {
        if self.rotary { v.to_degrees() } else { v * 1e3 }
    }

    /// The time of a trapezoidal (or triangular) move of `distance` (m or rad) from rest to
    /// rest, in s, before settling.
    pub fn move_time(&self, distance: f64) -> f64 {
        let d = distance.abs();
        let (v, a, b) = (self.max_speed, self.acceleration, self.deceleration);
        // Distance to reach full speed and to stop from it.
        let ramps = v * v / (2.0 * a) + v * v / (2.0 * b);
        if d >= ramps {
            v / a + v / b + (d - ramps) / v
        } else {
            // Triangular: the peak speed w with w²/2a + w²/2b = d.
            let w = (2.0 * d * a * b / (a + b)).sqrt();
            w / a + w / b
        }
    }

    /// Where a move of `distance` from rest is after `t` s of its profile (0 at the start,
    /// `distance` from [`StageAxisModel::move_time`] on), and its speed there: the command.
    pub fn profile(&self, distance: f64, t: f64) -> (f64, f64) {
        let sign = distance.signum();
        let d = distance.abs();
        let (a, b) = (self.acceleration, self.deceleration);
        let total = self.move_time(d);
        if t <= 0.0 {
            return (0.0, 0.0);
        }
        if t >= total {
            return (distance, 0.0);
        }
        let peak = self.max_speed.min((2.0 * d * a * b / (a + b)).sqrt());
        let t_acc = peak / a;
        let t_dec = peak / b;
        let cruise = total - t_acc - t_dec;
        let (s, v) = if t < t_acc {
            (0.5 * a * t * t, a * t)
        } else if t < t_acc + cruise {
            (0.5 * a * t_acc * t_acc + peak * (t - t_acc), peak)
        } else {
            let left = total - t;
            (d - 0.5 * b * left * left, b * left)
        };
        (sign * s, sign * v)
    }
}

#[cfg(test)]
mod tests {
    use crate::RigConfig;

    #[test]
    fn the_profile_is_continuous_and_ends_at_the_distance_in_the_move_time() {
        for axis in RigConfig::paper_robot().stage_axes() {
            for d in [1e-5, 1e-3, 0.03, -0.02, 0.5, -0.4] {
                let total = axis.move_time(d);
                let (end, v_end) = axis.profile(d, total);
                assert_eq!((end, v_end), (d, 0.0));
                let n = 2000;
                let mut last = 0.0;
                for i in 1..=n {
                    let t = total * f64::from(i) / f64::from(n);
                    let (s, v) = axis.profile(d, t);
                    assert!(v.abs() <= axis.max_speed * (1.0 + 1e-9), "{d} {t}: {v}");
                    // No jump larger than the fastest speed allows over one step.
                    assert!((s - last).abs() <= axis.max_speed * total / f64::from(n) * 1.0001);
                    last = s;
                }
            }
        }
        // x: 20 mm/s, 200 mm/s²: 30 mm takes 0.1 + 0.1 + (30 - 2) / 20 = 1.6 s.
        let x = RigConfig::paper_robot().stage_axes()[0];
        assert!((x.move_time(0.03) - 1.6).abs() < 1e-12);
    }
}
