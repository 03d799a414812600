//! Two-sided CUSUM (Page 1954, "Continuous inspection schemes", Biometrika 41:100-115) of the
//! force increments (`cusum`).
//!
//! # The statistic
//!
//! [`Cusum`] is the tabular two-sided CUSUM of a series `x_k` with in-control mean `mu0`,
//! reference value (allowance) `k` and decision interval `h` (Montgomery, *Introduction to
//! Statistical Quality Control*, section 9.1):
//!
//! `C+_k = max(0, x_k - (mu0 + k) + C+_{k-1})`, `C-_k = max(0, (mu0 - k) - x_k + C-_{k-1})`,
//! `C+_0 = C-_0 = 0`; an upward shift is signalled when `C+_k > h`, a downward one when
//! `C-_k > h`. It is tested on Montgomery's Example 9.1 (Table 9.2).
//!
//! # As an entry detector
//!
//! The series is the force increment in units of the sensor noise, `x_k = (f_k - f_{k-1}) /
//! increment_sd_n`, with `mu0 = 0`: while the needle loads tissue the increments are positive (the
//! upper side alarms: that is the loading, not an entry), and a rupture is a run of large negative
//! increments, the lower side's alarm. Once in contact (a force at or above `contact_force_n`
//! seen before this sample) the detector fires on the first sample with `C-_k > h`. Before
//! contact both sides are held at 0.

use super::{Contact, check_positive};
use crate::registry::{ConfigError, check_range};
use crate::{EntryDetector, EntryEvent, ForceSample, SENSOR_RESOLUTION_N, accepts};

/// The two-sided tabular CUSUM statistic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cusum {
    /// In-control mean.
    pub mu0: f64,
    /// Reference value (allowance), in the units of the series.
    pub k: f64,
    /// Decision interval, in the units of the series.
    pub h: f64,
    /// `C+`.
    pub upper: f64,
    /// `C-`.
    pub lower: f64,
}

/// Which side of a [`Cusum`] signalled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shift {
    /// `C+ > h`.
    Up,
    /// `C- > h`.
    Down,
}

impl Cusum {
    /// A fresh statistic (both sides 0).
    #[must_use]
    pub const fn new(mu0: f64, k: f64, h: f64) -> Self {
        Self {
            mu0,
            k,
            h,
            upper: 0.0,
            lower: 0.0,
        }
    }

    /// Adds `x`; returns the side(s) above `h` (down first when both are).
    pub fn push(&mut self, x: f64) -> Option<Shift> {
        self.upper = (x - (self.mu0 + self.k) + self.upper).max(0.0);
        self.lower = ((self.mu0 - self.k) - x + self.lower).max(0.0);
        if self.lower > self.h {
            Some(Shift::Down)
        } else if self.upper > self.h {
            Some(Shift::Up)
        } else {
            None
        }
    }

    /// Both sides back to 0.
    pub fn clear(&mut self) {
        self.upper = 0.0;
        self.lower = 0.0;
    }
}

/// Parameters of the CUSUM entry detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CusumConfig {
    /// Force that counts as contact, in N (default: 0.05, as the paper's rule).
    pub contact_force_n: f64,
    /// Scale of a force increment's noise, in N (default: 1/80 N, the sensor's resolution).
    pub increment_sd_n: f64,
    /// Allowance `k`, in units of `increment_sd_n` (default: 1; chosen on the training traces).
    pub k: f64,
    /// Decision interval `h`, in units of `increment_sd_n` (default: 8; chosen on the training
    /// traces).
    pub h: f64,
}

impl Default for CusumConfig {
    fn default() -> Self {
        Self {
            contact_force_n: 4.0 * SENSOR_RESOLUTION_N,
            increment_sd_n: SENSOR_RESOLUTION_N,
            k: 1.0,
            h: 8.0,
        }
    }
}

impl CusumConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::OutOfRange`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("contact_force_n", self.contact_force_n)?;
        check_positive("increment_sd_n", self.increment_sd_n)?;
        check_range(
            "k",
            self.k,
            self.k >= 0.0 && self.k.is_finite(),
            "finite and >= 0",
        )?;
        check_positive("h", self.h)
    }
}

/// The CUSUM entry detector.
#[derive(Clone, Copy, Debug)]
pub struct CusumDetector {
    config: CusumConfig,
    cusum: Cusum,
    contact: Contact,
    last_force_n: Option<f64>,
    last_t_s: f64,
    fired: bool,
}

impl CusumDetector {
    /// The registry name.
    pub const NAME: &'static str = "cusum";

    /// A detector with `config`.
    ///
    /// # Errors
    /// [`ConfigError`] when a field is out of range.
    pub fn new(config: CusumConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_valid(config))
    }

    const fn from_valid(config: CusumConfig) -> Self {
        Self {
            config,
            cusum: Cusum::new(0.0, config.k, config.h),
            contact: Contact::new(config.contact_force_n),
            last_force_n: None,
            last_t_s: f64::NEG_INFINITY,
            fired: false,
        }
    }
}

impl EntryDetector for CusumDetector {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        if self.fired || !accepts(s, self.last_t_s) {
            return None;
        }
        self.last_t_s = s.t_s;
        let previous = self.last_force_n.replace(s.force_n);
        let in_contact = self.contact.was_in_contact(s.force_n);
        match previous {
            Some(p) if in_contact => {
                let x = (s.force_n - p) / self.config.increment_sd_n;
                if self.cusum.push(x) == Some(Shift::Down) {
                    self.fired = true;
                    return Some(self.contact.event(s.t_s, s.force_n));
                }
            }
            _ => self.cusum.clear(),
        }
        self.contact.track_peak(s.t_s, s.force_n);
        None
    }

    fn reset(&mut self) {
        *self = Self::from_valid(self.config);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Montgomery, Introduction to Statistical Quality Control, Example 9.1: 30 observations,
    /// the first 20 from N(10, 1), the last 10 from N(11, 1); `mu0` = 10, `k` = 0.5, `h` = 5.
    const MONTGOMERY_9_1: [f64; 30] = [
        9.45, 7.99, 9.29, 11.66, 12.16, 10.18, 8.04, 11.46, 9.20, 10.34, 9.03, 11.47, 10.51, 9.40,
        10.08, 9.37, 10.62, 10.31, 8.52, 10.84, 10.90, 9.33, 12.29, 11.50, 10.60, 11.08, 10.38,
        11.62, 11.31, 10.52,
    ];

    #[test]
    fn reproduces_montgomerys_table_9_2() {
        // Table 9.2's C+ and C- columns, rounded to 2 decimals as printed there.
        let upper = [
            0.0, 0.0, 0.0, 1.16, 2.82, 2.50, 0.04, 1.00, 0.0, 0.0, 0.0, 0.97, 0.98, 0.0, 0.0, 0.0,
            0.12, 0.0, 0.0, 0.34, 0.74, 0.0, 1.79, 2.79, 2.89, 3.47, 3.35, 4.47, 5.28, 5.30,
        ];
        let lower = [
            0.05, 1.56, 1.77, 0.0, 0.0, 0.0, 1.46, 0.0, 0.30, 0.0, 0.47, 0.0, 0.0, 0.10, 0.0, 0.13,
            0.0, 0.0, 0.98, 0.0, 0.0, 0.17, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        ];
        let mut c = Cusum::new(10.0, 0.5, 5.0);
        let mut first_alarm = None;
        for (i, &x) in MONTGOMERY_9_1.iter().enumerate() {
            let signal = c.push(x);
            assert!(
                (c.upper - upper[i]).abs() < 0.006,
                "C+ at {}: {}",
                i + 1,
                c.upper
            );
            assert!(
                (c.lower - lower[i]).abs() < 0.006,
                "C- at {}: {}",
                i + 1,
                c.lower
            );
            if signal.is_some() && first_alarm.is_none() {
                first_alarm = Some((i + 1, signal));
            }
        }
        // The upper side signals first at observation 29 (C+ = 5.28 > 5).
        assert_eq!(first_alarm, Some((29, Some(Shift::Up))));
    }

    #[test]
    fn the_lower_side_fires_on_a_drop_after_contact() {
        let mut d = CusumDetector::new(CusumConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        // 20 Hz: a ramp at 0.15 N/s, a 40% drop at 3 s.
        let mut fired = None;
        for k in 0..100 {
            let t = f64::from(k) * 0.05;
            let f = if t < 3.0 { 0.15 * t } else { 0.27 };
            if let Some(e) = d.update(&ForceSample::new(t, f)) {
                fired = Some(e);
                break;
            }
        }
        let e = fired.unwrap_or_else(|| panic!("no event"));
        assert!((e.t_s - 3.0).abs() < 1e-9);
        assert!((e.peak_force_n - 0.4425).abs() < 1e-9);
    }
}
