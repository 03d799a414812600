//! A noise-scaled, depth-gated sudden-drop detector (`sudden-drop`, vena's `default`).
//!
//! It keeps the paper's physical criterion, a drop of more than 20% of the peak when the cutting
//! force vanishes at vessel entry (paper sections 2.2, 4.2), but fires on the *first* sample that
//! shows it, so the delay is one sample period instead of the paper's 0.2 s, and replaces the
//! paper's time confirmation by three guards that address the failure modes directly.
//!
//! # Method
//!
//! For each accepted sample `(t, f, d)`:
//!
//! 1. Noise: `sigma` is a robust running estimate of the sensor noise from sample-to-sample
//!    differences `D = f - f_prev`: with `a` a running mean of `|D|` (plain over the first 64
//!    differences, then exponential with weight 1/64), each update winsorised at
//!    `max(4 a, 1/80 N)` so a drop or a spike cannot inflate it (no trend is removed: the sensor
//!    is unloaded while it learns, and a trend fitted to two or three samples is noise itself),
//!    `sigma = max(noise_floor_n, sqrt(pi / 2) a / sqrt(2))` (for Gaussian noise
//!    `E|D| = sqrt(2/pi) sd(D)` and `sd(D) = sqrt(2) sigma`). It learns only from samples below
//!    half of `min_peak_force_n`: the unloaded sensor's noise, before contact.
//! 2. Depth gate: a sample with a depth counts only below the skin zone, `d >= skin_zone_m`
//!    (the skin ruptures within it; no vein lies there), and, with a planned vessel depth `d_v`,
//!    when `d_v - depth_gate_before_m <= d <= d_v + depth_gate_after_m`. Without a planned depth
//!    the skin zone still applies; a sample without depth is always in the gate.
//! 3. Peak: `P = max f` over the samples inside the gate, at `t_P`. Samples outside the gate
//!    (the skin's rupture, for instance) neither set the peak nor fire.
//! 4. Sudden drop: `R` = the maximum force of the in-gate samples of the last `sudden_window_s`
//!    (always including the previous in-gate sample, whatever the spacing).
//! 5. Arm when `P >= max(min_peak_force_n, noise_sigmas sigma)`: the peak must be a force, not an
//!    excursion of noise; fire when armed and `R - f > max(drop_fraction P, noise_sigmas sigma)`.
//!
//! Since `R <= P`, the drop from the peak is then also more than `drop_fraction`, as in the paper;
//! measuring it from `R` is what makes it *sudden*: a force that relaxes slowly (robot paused,
//! tissue creep) never fires. The arming rule keeps the detector disarmed on pre-contact noise
//! around zero, where relative drops are meaningless; `noise_sigmas sigma` keeps it quiet when
//! the noise is large compared with the peak (a miss is then preferred to a false stop).
//!
//! # Depth gate
//!
//! The gate uses the same depth convention as [`ForceSample::depth_m`]. Its default is one-sided:
//! it opens 2 mm before the planned depth of the vessel's upper wall and never closes, so an
//! estimate off by +-1 mm still leaves a 1 mm margin before the vessel, a deeper vessel is still
//! detected, and overshoot is left to the safety supervisor's depth limit. The skin's early drop
//! (paper section 5: at small pitch and low speed) happens far shallower and is ignored. Without
//! a depth, a skin drop of more than 20% from a peak above `min_peak_force_n` fires this detector
//! just as it fires the paper's rule: the gate is the protection, so give it the planned depth.
//!
//! # Delay
//!
//! On a step drop the detector fires on the first sample after the rupture: one period at 20 Hz
//! (0.05 s) and 1 ms at 1 kHz, plus whatever the force takes to fall by the threshold.

use crate::registry::{ConfigError, check_range};
use crate::window::WindowMax;
use crate::{EntryDetector, EntryEvent, ForceSample, SENSOR_RESOLUTION_N, accepts};

/// `sqrt(pi / 2) / sqrt(2) = sqrt(pi) / 2`: from the mean absolute difference to sigma.
const MEAN_ABS_DIFF_TO_SIGMA: f64 = 0.886_226_925_452_758;

/// Smallest weight of a new difference in the noise averages (about 64 samples of memory); the
/// first 64 differences are plainly averaged so the estimate is usable after a few samples.
const NOISE_GAIN: f64 = 1.0 / 64.0;

/// Winsorising limit of a difference, in mean absolute deviations.
const NOISE_CLIP: f64 = 4.0;

/// Parameters of the sudden-drop detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SuddenDropConfig {
    /// Drop threshold as a fraction of the peak; the drop must be more than this
    /// (default: 0.20, paper conclusion).
    pub drop_fraction: f64,
    /// Peak force below which the detector stays disarmed, in N (default: 0.10; the in vivo peak
    /// was 0.2326 +- 0.0452 N, paper section 4.2). A peak must also exceed `noise_sigmas` sigma.
    pub min_peak_force_n: f64,
    /// Smallest drop that fires and smallest peak that arms, in estimated noise standard
    /// deviations (default: 8.0).
    pub noise_sigmas: f64,
    /// Floor of the noise estimate, in N (default: 0.0036, the quantisation noise of the sensor's
    /// 1/80 N resolution, `(1/80) / sqrt(12)`).
    pub noise_floor_n: f64,
    /// Time within which the force must fall by the threshold, in s (default: 0.02); the previous
    /// in-gate sample always counts, however far back. A rupture drops the force within one
    /// sample; a vessel sliding away from the tip unloads it over tens of ms and must not fire.
    pub sudden_window_s: f64,
    /// Planned depth of the vessel's upper wall, in m, in the samples' depth convention
    /// (default: none, no depth gate).
    pub planned_depth_m: Option<f64>,
    /// How far before the planned depth the gate opens, in m (default: 2.0e-3).
    pub depth_gate_before_m: f64,
    /// How far past the planned depth the gate stays open, in m (default: infinity, never closes).
    pub depth_gate_after_m: f64,
    /// Skin zone: samples shallower than this depth are outside the gate whatever the plan, in m
    /// (default: 0.15e-3). The skin ruptures there (its deflection before rupture is a few tenths
    /// of a mm along the needle), and no vein lies that close to the surface.
    pub skin_zone_m: f64,
}

impl Default for SuddenDropConfig {
    fn default() -> Self {
        Self {
            drop_fraction: 0.20,
            min_peak_force_n: 0.10,
            noise_sigmas: 8.0,
            noise_floor_n: SENSOR_RESOLUTION_N / 12f64.sqrt(),
            sudden_window_s: 0.02,
            planned_depth_m: None,
            depth_gate_before_m: 2.0e-3,
            depth_gate_after_m: f64::INFINITY,
            skin_zone_m: 0.15e-3,
        }
    }
}

impl SuddenDropConfig {
    /// Checks every field against its allowed range.
    ///
    /// # Errors
    /// [`ConfigError::OutOfRange`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let finite_pos = |x: f64| x.is_finite() && x > 0.0;
        let finite_nonneg = |x: f64| x.is_finite() && x >= 0.0;
        check_range(
            "drop_fraction",
            self.drop_fraction,
            self.drop_fraction > 0.0 && self.drop_fraction < 1.0,
            "in (0, 1)",
        )?;
        check_range(
            "min_peak_force_n",
            self.min_peak_force_n,
            finite_pos(self.min_peak_force_n),
            "finite and > 0",
        )?;
        check_range(
            "noise_sigmas",
            self.noise_sigmas,
            finite_nonneg(self.noise_sigmas),
            "finite and >= 0",
        )?;
        check_range(
            "noise_floor_n",
            self.noise_floor_n,
            finite_nonneg(self.noise_floor_n),
            "finite and >= 0",
        )?;
        check_range(
            "sudden_window_s",
            self.sudden_window_s,
            finite_nonneg(self.sudden_window_s),
            "finite and >= 0",
        )?;
        if let Some(d) = self.planned_depth_m {
            check_range("planned_depth_m", d, d.is_finite(), "finite")?;
        }
        check_range(
            "depth_gate_before_m",
            self.depth_gate_before_m,
            self.depth_gate_before_m >= 0.0,
            ">= 0 (may be infinite)",
        )?;
        check_range(
            "depth_gate_after_m",
            self.depth_gate_after_m,
            self.depth_gate_after_m >= 0.0,
            ">= 0 (may be infinite)",
        )?;
        check_range(
            "skin_zone_m",
            self.skin_zone_m,
            self.skin_zone_m.is_finite() && self.skin_zone_m >= 0.0,
            "finite, >= 0",
        )
    }

    fn gate_open(&self, depth_m: Option<f64>) -> bool {
        match (self.planned_depth_m, depth_m) {
            (_, Some(d)) if d < self.skin_zone_m => false,
            (Some(planned), Some(d)) => {
                d >= planned - self.depth_gate_before_m && d <= planned + self.depth_gate_after_m
            }
            _ => true,
        }
    }
}

/// Robust running estimate of the force noise from sample-to-sample differences.
#[derive(Clone, Copy, Debug)]
struct NoiseEstimate {
    previous_n: Option<f64>,
    differences: u32,
    mean_abs_dev_n: f64,
}

impl NoiseEstimate {
    fn new(floor_n: f64) -> Self {
        Self {
            previous_n: None,
            differences: 0,
            mean_abs_dev_n: floor_n / MEAN_ABS_DIFF_TO_SIGMA,
        }
    }

    fn push(&mut self, force_n: f64) {
        if let Some(prev) = self.previous_n {
            // Never clip below one sensor resolution, so a zero start can still learn.
            let limit = (NOISE_CLIP * self.mean_abs_dev_n).max(SENSOR_RESOLUTION_N);
            let dev = (force_n - prev).clamp(-limit, limit);
            self.differences = self.differences.saturating_add(1);
            let gain = (1.0 / f64::from(self.differences)).max(NOISE_GAIN);
            self.mean_abs_dev_n += gain * (dev.abs() - self.mean_abs_dev_n);
        }
        self.previous_n = Some(force_n);
    }

    fn sigma_n(&self, floor_n: f64) -> f64 {
        (MEAN_ABS_DIFF_TO_SIGMA * self.mean_abs_dev_n).max(floor_n)
    }
}

/// The noise-scaled, depth-gated sudden-drop detector; see the [module docs](self).
#[derive(Clone, Debug)]
pub struct SuddenDropDetector {
    config: SuddenDropConfig,
    noise: NoiseEstimate,
    recent: WindowMax,
    last_t_s: f64,
    peak_force_n: f64,
    peak_t_s: f64,
    fired: bool,
}

impl Default for SuddenDropDetector {
    fn default() -> Self {
        Self::from_valid(SuddenDropConfig::default())
    }
}

impl SuddenDropDetector {
    /// Registry name.
    pub const NAME: &'static str = "sudden-drop";

    /// A detector with the given parameters.
    ///
    /// # Errors
    /// [`ConfigError`] when a parameter is out of range.
    pub fn new(config: SuddenDropConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_valid(config))
    }

    fn from_valid(config: SuddenDropConfig) -> Self {
        Self {
            config,
            noise: NoiseEstimate::new(config.noise_floor_n),
            recent: WindowMax::new(),
            last_t_s: f64::NEG_INFINITY,
            peak_force_n: f64::NEG_INFINITY,
            peak_t_s: 0.0,
            fired: false,
        }
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &SuddenDropConfig {
        &self.config
    }

    /// The current noise estimate, in N.
    #[must_use]
    pub fn noise_sigma_n(&self) -> f64 {
        self.noise.sigma_n(self.config.noise_floor_n)
    }
}

impl EntryDetector for SuddenDropDetector {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        if self.fired || !accepts(s, self.last_t_s) {
            return None;
        }
        self.last_t_s = s.t_s;
        let f = s.force_n;
        let sigma = self.noise.sigma_n(self.config.noise_floor_n);
        // The noise is the unloaded sensor's: learn it from samples below half the arming force
        // only, so neither the contact step nor the insertion's own structure inflates it when
        // few unloaded samples precede contact (1 mm of approach at 10 mm/s: 2 samples at 20 Hz).
        if f.abs() < 0.5 * self.config.min_peak_force_n {
            self.noise.push(f);
        }
        if !self.config.gate_open(s.finite_depth_m()) {
            return None;
        }

        self.recent.expire(s.t_s - self.config.sudden_window_s);
        let noise_drop_n = self.config.noise_sigmas * sigma;
        let armed = self.peak_force_n >= self.config.min_peak_force_n.max(noise_drop_n);
        if let (true, Some((recent_max_n, _))) = (armed, self.recent.max()) {
            let needed = (self.config.drop_fraction * self.peak_force_n).max(noise_drop_n);
            if recent_max_n - f > needed {
                self.fired = true;
                return Some(EntryEvent::new(s.t_s, f, self.peak_force_n, self.peak_t_s));
            }
        }
        self.recent.push(s.t_s, f);
        if f >= self.peak_force_n {
            self.peak_force_n = f;
            self.peak_t_s = s.t_s;
        }
        None
    }

    fn reset(&mut self) {
        *self = Self::from_valid(self.config);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_estimate_recovers_an_alternating_signal() {
        // f = +-s alternately: D = +-2s, |D| = 2s, so sigma = 0.886 * 2s = 1.77 s (not Gaussian,
        // but it shows the scale).
        let mut n = NoiseEstimate::new(0.0);
        for i in 0..2000_u32 {
            n.push(if i.is_multiple_of(2) { 0.01 } else { -0.01 });
        }
        assert!(
            (n.sigma_n(0.0) - 0.01772).abs() < 5e-4,
            "{}",
            n.sigma_n(0.0)
        );
    }

    #[test]
    fn noise_estimate_ignores_a_single_step() {
        let mut n = NoiseEstimate::new(0.003);
        for i in 0..200_u32 {
            n.push(if i.is_multiple_of(2) { 0.2 } else { 0.203 });
        }
        let before = n.sigma_n(0.0);
        n.push(0.05);
        let after = n.sigma_n(0.0);
        assert!(after < 1.2 * before, "{before} -> {after}");
    }

    #[test]
    fn gate_is_one_sided_by_default() {
        let c = SuddenDropConfig {
            planned_depth_m: Some(5e-3),
            ..SuddenDropConfig::default()
        };
        assert!(!c.gate_open(Some(2.9e-3)));
        assert!(c.gate_open(Some(3.1e-3)));
        assert!(c.gate_open(Some(50e-3)));
        assert!(c.gate_open(None));
    }

    #[test]
    fn rejects_a_non_finite_planned_depth() {
        let c = SuddenDropConfig {
            planned_depth_m: Some(f64::NAN),
            ..SuddenDropConfig::default()
        };
        assert!(matches!(
            SuddenDropDetector::new(c),
            Err(ConfigError::OutOfRange {
                field: "planned_depth_m",
                ..
            })
        ));
    }
}
