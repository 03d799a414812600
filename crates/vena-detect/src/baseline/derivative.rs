//! A threshold on the force's time derivative (`derivative`): the simplest puncture cue, a
//! force that falls faster than a set rate (see the [baselines](super) for the citation).
//!
//! # Method
//!
//! With the force `f_k` at `t_k`, the derivative is the slope over the last `window_s`:
//! `D_k = (f_k - f_j) / (t_k - t_j)`, `j` the latest earlier sample with `t_k - t_j >= window_s`
//! (the oldest kept when fewer are stored; the ring holds [`RING`] samples, enough for
//! `window_s` at 10 kHz). A fixed time window keeps the slope's noise, and so the threshold, the
//! same at any sample rate. Once in contact (a force at or above `contact_force_n` seen before
//! this sample), it fires on the first sample with `D_k <= -slope_threshold_n_s`.

use super::{Contact, check_positive};
use crate::registry::ConfigError;
use crate::{EntryDetector, EntryEvent, ForceSample, SENSOR_RESOLUTION_N, accepts};

/// Samples the ring keeps.
pub const RING: usize = 1024;

/// Parameters of the derivative threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DerivativeConfig {
    /// Force that counts as contact, in N (default: 0.05, four sensor resolutions, as the
    /// paper's rule).
    pub contact_force_n: f64,
    /// Time over which the slope is taken, in s (default: 0.02; chosen on the training traces).
    pub window_s: f64,
    /// Fires when the force falls faster than this, in N/s (default: 2.0; chosen on the
    /// training traces).
    pub slope_threshold_n_s: f64,
}

impl Default for DerivativeConfig {
    fn default() -> Self {
        Self {
            contact_force_n: 4.0 * SENSOR_RESOLUTION_N,
            window_s: 0.02,
            slope_threshold_n_s: 2.0,
        }
    }
}

impl DerivativeConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::OutOfRange`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("contact_force_n", self.contact_force_n)?;
        check_positive("window_s", self.window_s)?;
        check_positive("slope_threshold_n_s", self.slope_threshold_n_s)
    }
}

/// The derivative-threshold detector.
#[derive(Clone, Debug)]
pub struct DerivativeDetector {
    config: DerivativeConfig,
    contact: Contact,
    t_s: Box<[f64; RING]>,
    force_n: Box<[f64; RING]>,
    /// Samples stored (at most `RING`); the newest is at `(next + RING - 1) % RING`.
    len: usize,
    next: usize,
    last_t_s: f64,
    fired: bool,
}

impl DerivativeDetector {
    /// The registry name.
    pub const NAME: &'static str = "derivative";

    /// A detector with `config`.
    ///
    /// # Errors
    /// [`ConfigError`] when a field is out of range.
    pub fn new(config: DerivativeConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            contact: Contact::new(config.contact_force_n),
            t_s: Box::new([0.0; RING]),
            force_n: Box::new([0.0; RING]),
            len: 0,
            next: 0,
            last_t_s: f64::NEG_INFINITY,
            fired: false,
        })
    }

    /// The slope from the stored sample at least `window_s` before `t_s` to `(t_s, f)`, in N/s.
    fn slope(&self, t_s: f64, f: f64) -> Option<f64> {
        // Newest to oldest: the first one far enough back, else the oldest.
        let mut found = None;
        for back in 1..=self.len {
            let i = (self.next + RING - back) % RING;
            found = Some(i);
            if t_s - self.t_s[i] >= self.config.window_s {
                break;
            }
        }
        found.map(|i| (f - self.force_n[i]) / (t_s - self.t_s[i]))
    }
}

impl EntryDetector for DerivativeDetector {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        if self.fired || !accepts(s, self.last_t_s) {
            return None;
        }
        self.last_t_s = s.t_s;
        let in_contact = self.contact.was_in_contact(s.force_n);
        if in_contact
            && self
                .slope(s.t_s, s.force_n)
                .is_some_and(|d| d <= -self.config.slope_threshold_n_s)
        {
            self.fired = true;
            return Some(self.contact.event(s.t_s, s.force_n));
        }
        self.contact.track_peak(s.t_s, s.force_n);
        self.t_s[self.next] = s.t_s;
        self.force_n[self.next] = s.force_n;
        self.next = (self.next + 1) % RING;
        self.len = (self.len + 1).min(RING);
        None
    }

    fn reset(&mut self) {
        self.contact = Contact::new(self.config.contact_force_n);
        self.len = 0;
        self.next = 0;
        self.last_t_s = f64::NEG_INFINITY;
        self.fired = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(window_s: f64, slope: f64) -> DerivativeDetector {
        DerivativeDetector::new(DerivativeConfig {
            window_s,
            slope_threshold_n_s: slope,
            ..DerivativeConfig::default()
        })
        .unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_slope_is_taken_over_the_window() {
        // 1 kHz ramp at 0.2 N/s to 0.3 N, then a fall of 0.1 N over 40 ms (2.5 N/s).
        let mut d = det(0.05, 1.0);
        let mut fired = None;
        for k in 0..2000 {
            let t = f64::from(k) * 1e-3;
            let f = if t < 1.5 {
                0.2 * t
            } else {
                (0.3 - 2.5 * (t - 1.5)).max(0.2)
            };
            if let Some(e) = d.update(&ForceSample::new(t, f)) {
                fired = Some(e);
                break;
            }
        }
        let e = fired.unwrap_or_else(|| panic!("no event"));
        // x s into the fall, the 50 ms slope is (0.3 - 2.5 x - 0.2 (1.45 + x)) / 0.05, which
        // reaches -1 N/s at x = 0.06 / 2.7 = 22.2 ms (a sample later if float rounding makes
        // the window 51 ms).
        assert!((e.t_s - 1.5222).abs() < 1.5e-3, "{}", e.t_s);
        assert!((e.peak_force_n - 0.3).abs() < 1e-9);
    }

    #[test]
    fn a_slow_relaxation_never_fires() {
        let mut d = det(0.05, 1.0);
        for k in 0..400 {
            let t = f64::from(k) * 0.05;
            let f = if t < 5.0 {
                0.1 * t
            } else {
                0.5 - 0.5 * (t - 5.0)
            };
            assert_eq!(d.update(&ForceSample::new(t, f)), None, "at {t}");
        }
    }

    #[test]
    fn before_contact_it_is_silent() {
        let mut d = det(0.05, 1.0);
        for (t, f) in [(0.0, 0.04), (0.05, -0.04), (0.1, 0.04), (0.15, -0.04)] {
            assert_eq!(d.update(&ForceSample::new(t, f)), None);
        }
    }
}
