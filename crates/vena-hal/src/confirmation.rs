//! The optional second sensor: a channel that confirms, independently of the force, that the
//! needle's tip is in blood. Two kinds of device give it:
//!
//! - an impedance meter at the tip ([`ConfirmationValue::TipImpedance`]): the tip's bare metal
//!   against a skin electrode, at 100 kHz, blood reading about half the wall's impedance
//!   (`vena_sim::impedance`; the decision is `vena_detect::confirmation`'s);
//! - a flashback detector ([`ConfirmationValue::Blood`]): a digital level, high when blood is
//!   seen in the hub.
//!
//! A device implements [`ConfirmationSensor`]; its driver keeps a [`ConfirmationWatchdog`], so a
//! channel that falls silent is an error of its own ([`ConfirmationError::Dropout`]), apart from
//! the force sensor's. A rig that has one gives it to the trial's loop
//! ([`crate::Devices::confirmation`]); the controller records its verdicts and may gate the stop
//! on them (`vena_control::confirm`).
//!
//! Units: SI (ohm, rad, s); times on the controller's clock.

use crate::HwError;

/// What a confirmation device measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfirmationKind {
    /// The impedance at the needle's tip.
    TipImpedance,
    /// A digital "blood confirmed" level (a flashback detector).
    BloodLevel,
}

/// One value of a confirmation device.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfirmationValue {
    /// The impedance at the tip.
    TipImpedance {
        /// Its magnitude `|Z|`, in ohm (finite, >= 0).
        magnitude_ohm: f64,
        /// Its phase, in rad (0 when the device gives none).
        phase_rad: f64,
    },
    /// The impedance is beyond the instrument's range: the tip in air (an open circuit), or a
    /// lead off. Never blood.
    OverRange,
    /// A flashback detector's level: `true` when blood is seen.
    Blood(bool),
}

impl ConfirmationValue {
    /// The tip impedance's magnitude, in ohm (none for a level or an over-range reading).
    pub fn magnitude_ohm(&self) -> Option<f64> {
        match *self {
            ConfirmationValue::TipImpedance { magnitude_ohm, .. } => Some(magnitude_ohm),
            _ => None,
        }
    }

    /// Checks a value as a device reports it: a magnitude finite and >= 0, a phase finite
    /// within ±π.
    ///
    /// # Errors
    /// [`ConfirmationError::Refused`] naming `device` and the value.
    pub fn checked(self, device: &'static str) -> Result<Self, ConfirmationError> {
        if let ConfirmationValue::TipImpedance {
            magnitude_ohm,
            phase_rad,
        } = self
        {
            if !(magnitude_ohm.is_finite() && magnitude_ohm >= 0.0) {
                return Err(ConfirmationError::Refused {
                    device,
                    detail: format!("impedance {magnitude_ohm} ohm: must be finite and >= 0"),
                });
            }
            if !(phase_rad.is_finite() && phase_rad.abs() <= std::f64::consts::PI) {
                return Err(ConfirmationError::Refused {
                    device,
                    detail: format!("phase {phase_rad} rad: must be finite, within ±π"),
                });
            }
        }
        Ok(self)
    }
}

/// One reading of a confirmation device.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfirmationReading {
    /// When it was measured, on the controller's clock, in s (a polled device: when the
    /// request was sent; a pushed one: when it arrived).
    pub t: f64,
    /// Readings taken so far, this one included (from 1, strictly increasing).
    pub sequence: u64,
    /// What was measured.
    pub value: ConfirmationValue,
}

/// A confirmation device (an impedance meter, a flashback detector).
pub trait ConfirmationSensor {
    /// What it measures.
    fn kind(&self) -> ConfirmationKind;
    /// The newest reading taken since the last call, if any (never blocks).
    ///
    /// # Errors
    /// [`ConfirmationError`]: the device fell silent past its watchdog, said something that is
    /// not a reading, or its link failed.
    fn read(&mut self, now: f64) -> Result<Option<ConfirmationReading>, ConfirmationError>;
}

/// A confirmation device failed.
#[derive(Debug, thiserror::Error)]
pub enum ConfirmationError {
    /// No reading for longer than the channel's watchdog.
    #[error("{device}: no reading for {silent_s:.3} s (its watchdog: {watchdog_s:.3} s)")]
    Dropout {
        /// Which device.
        device: &'static str,
        /// Since the last reading (or since the first read, before any), in s.
        silent_s: f64,
        /// The watchdog, in s.
        watchdog_s: f64,
    },
    /// The device sent something that is not a valid reading (refused, not used).
    #[error("{device}: refused a reading: {detail}")]
    Refused {
        /// Which device.
        device: &'static str,
        /// What was wrong with it.
        detail: String,
    },
    /// The link to the device failed.
    #[error(transparent)]
    Hw(#[from] HwError),
}

/// The watchdog of a confirmation channel by default, in s: 0.1 s, ten readings of an
/// impedance meter at 100 Hz; at 10 mm/s the needle advances 1 mm in it.
pub const DEFAULT_CONFIRMATION_WATCHDOG_S: f64 = 0.1;

/// The silence a channel may keep: a reading must come within `timeout_s` of the last one (of
/// the first check, before any).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfirmationWatchdog {
    /// The longest silence, in s (default [`DEFAULT_CONFIRMATION_WATCHDOG_S`]).
    pub timeout_s: f64,
    last_t: Option<f64>,
}

impl Default for ConfirmationWatchdog {
    fn default() -> Self {
        Self::new(DEFAULT_CONFIRMATION_WATCHDOG_S)
    }
}

impl ConfirmationWatchdog {
    /// A watchdog of `timeout_s` s.
    pub fn new(timeout_s: f64) -> Self {
        Self {
            timeout_s,
            last_t: None,
        }
    }

    /// A reading came at `t` (s).
    pub fn fed(&mut self, t: f64) {
        self.last_t = Some(self.last_t.map_or(t, |last| last.max(t)));
    }

    /// Checks the silence at `now` (s); the first check starts the count when nothing came.
    ///
    /// # Errors
    /// [`ConfirmationError::Dropout`] naming `device`, once the silence is longer than the
    /// timeout (and at every check after, until a reading comes). A NaN `now` is a dropout.
    pub fn check(&mut self, device: &'static str, now: f64) -> Result<(), ConfirmationError> {
        let since = *self.last_t.get_or_insert(now);
        let silent_s = now - since;
        if silent_s > self.timeout_s || silent_s.is_nan() {
            Err(ConfirmationError::Dropout {
                device,
                silent_s,
                watchdog_s: self.timeout_s,
            })
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watchdog_trips_past_its_timeout_and_clears_on_a_reading() {
        let mut w = ConfirmationWatchdog::new(0.1);
        // Nothing yet: the count starts at the first check.
        assert!(w.check("meter", 5.0).is_ok());
        assert!(w.check("meter", 5.1).is_ok());
        let Err(ConfirmationError::Dropout { silent_s, .. }) = w.check("meter", 5.1001) else {
            panic!("no dropout past the timeout");
        };
        assert!((silent_s - 0.1001).abs() < 1e-9);
        w.fed(5.2);
        assert!(w.check("meter", 5.25).is_ok());
        // A reading dated before the newest does not move it back.
        w.fed(5.0);
        assert!(w.check("meter", 5.3).is_ok());
        assert!(w.check("meter", 5.31).is_err());
        assert!(w.check("meter", f64::NAN).is_err());
        let e = w.check("meter", 6.0).unwrap_err().to_string();
        assert_eq!(e, "meter: no reading for 0.800 s (its watchdog: 0.100 s)");
    }

    #[test]
    fn impossible_values_are_refused_naming_the_device() {
        let ok = ConfirmationValue::TipImpedance {
            magnitude_ohm: 1336.9,
            phase_rad: -0.1,
        };
        assert_eq!(ok.checked("meter").ok(), Some(ok));
        assert_eq!(ok.magnitude_ohm(), Some(1336.9));
        assert_eq!(ConfirmationValue::Blood(true).magnitude_ohm(), None);
        for (m, p) in [
            (-1.0, 0.0),
            (f64::NAN, 0.0),
            (f64::INFINITY, 0.0),
            (1.0, 4.0),
        ] {
            let bad = ConfirmationValue::TipImpedance {
                magnitude_ohm: m,
                phase_rad: p,
            };
            let e = bad.checked("meter").unwrap_err().to_string();
            assert!(e.starts_with("meter: refused a reading: "), "{e}");
        }
        assert!(ConfirmationValue::OverRange.checked("m").is_ok());
        assert!(ConfirmationValue::Blood(false).checked("m").is_ok());
    }
}
