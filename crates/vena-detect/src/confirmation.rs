//! Blood or tissue from the impedance at the needle tip: the second, independent confirmation
//! of vessel entry (`vena_control::confirm` records it beside the force and may gate the stop on
//! it; `vena_lab::confirmation` replays it offline).
//!
//! A reading `|Z|` in ohm becomes an apparent conductivity `sigma = K / |Z|` with the probe's
//! cell constant `K` (1/m; `1 / (4 a)` for a bare tip of radius `a`, measured in saline of known
//! conductivity on a real probe). The tip is in blood when `sigma > threshold_s_m`. The default
//! threshold, [`DEFAULT_THRESHOLD_S_M`], is the geometric mean of blood's conductivity and the
//! vein wall's at 100 kHz (0.68 and 0.362 S/m: see `vena_sim::impedance`), the nearest tissue
//! to blood, so a reading halfway between the two on a log scale decides. The electrodes'
//! series resistance is not subtracted: it makes blood look less conductive, so it can delay a
//! confirmation, never make one up.

use crate::registry::{ConfigError, check_range};

/// `sqrt(0.68 * 0.362)` S/m: between blood and the vein wall at 100 kHz.
pub const DEFAULT_THRESHOLD_S_M: f64 = 0.496_145_140_054_802_9;

/// The blood-or-tissue decision on one impedance reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BloodConfirmation {
    cell_constant_per_m: f64,
    threshold_s_m: f64,
}

impl BloodConfirmation {
    /// A decision with the probe's cell constant (1/m) and the threshold (S/m).
    ///
    /// # Errors
    /// [`ConfigError`] when either is not finite and > 0.
    pub fn new(cell_constant_per_m: f64, threshold_s_m: f64) -> Result<Self, ConfigError> {
        for (field, v) in [
            ("cell_constant_per_m", cell_constant_per_m),
            ("threshold_s_m", threshold_s_m),
        ] {
            check_range(field, v, v > 0.0 && v.is_finite(), "finite and > 0")?;
        }
        Ok(Self {
            cell_constant_per_m,
            threshold_s_m,
        })
    }

    /// The probe's cell constant, in 1/m.
    #[must_use]
    pub fn cell_constant_per_m(&self) -> f64 {
        self.cell_constant_per_m
    }

    /// The threshold, in S/m.
    #[must_use]
    pub fn threshold_s_m(&self) -> f64 {
        self.threshold_s_m
    }

    /// The apparent conductivity of a reading, in S/m (none for a reading that is not finite
    /// and > 0).
    #[must_use]
    pub fn apparent_conductivity_s_m(&self, impedance_ohm: f64) -> Option<f64> {
        (impedance_ohm > 0.0 && impedance_ohm.is_finite())
            .then(|| self.cell_constant_per_m / impedance_ohm)
    }

    /// Whether the reading says blood (an invalid reading never does).
    #[must_use]
    pub fn is_blood(&self, impedance_ohm: f64) -> bool {
        self.apparent_conductivity_s_m(impedance_ohm)
            .is_some_and(|s| s > self.threshold_s_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_separates_blood_from_the_wall() {
        assert!((DEFAULT_THRESHOLD_S_M - (0.68f64 * 0.362).sqrt()).abs() < 1e-15);
        let k = 1.0 / (4.0 * 0.275e-3);
        let c = BloodConfirmation::new(k, DEFAULT_THRESHOLD_S_M).unwrap_or_else(|e| panic!("{e}"));
        // Blood with 150 ohm in series, the wall without any: still told apart.
        assert!(c.is_blood(k / 0.68 + 150.0));
        assert!(!c.is_blood(k / 0.362));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(!c.is_blood(bad));
        }
        assert!(BloodConfirmation::new(0.0, 0.5).is_err());
        assert!(BloodConfirmation::new(1.0, f64::NAN).is_err());
    }
}
