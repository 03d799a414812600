//! The one range of each insertion quantity, in the unit a user writes it in (deg, mm/s, Hz).
//!
//! A profile's values are checked against these ranges, and the errors name the TOML key
//! (`insertion.pitch_deg`); the CLI checks its flags against the same ranges before anything
//! runs, and its errors name the flag (`--pitch`). Both state the range.

use std::fmt;

use vena_model::ModelError;

/// A closed range of a quantity, with its unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    /// Smallest value allowed.
    pub lo: f64,
    /// Largest value allowed.
    pub hi: f64,
    /// The unit of `lo` and `hi`.
    pub unit: &'static str,
}

impl Limit {
    /// Whether `value` is finite and within the range.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite() && value >= self.lo && value <= self.hi
    }

    /// Checks `value`, naming it `name` (a TOML key) in the error.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] with the range.
    pub fn check(&self, name: &str, value: f64) -> Result<(), ModelError> {
        if self.contains(value) {
            Ok(())
        } else {
            Err(ModelError::invalid(name, value, self.to_string()))
        }
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}..{} {}", self.lo, self.hi, self.unit)
    }
}

/// Pitch, the insertion angle to the skin, in deg. Below 1 deg the needle would enter the skin
/// metres from a vein a few mm deep; at 90 deg it is vertical and the force law's angles
/// degenerate. (The robot of `vena run` takes less: its own range.)
pub const PITCH_DEG: Limit = Limit {
    lo: 1.0,
    hi: 89.0,
    unit: "deg",
};

/// Yaw, the angle between the needle's projection and the vein's axis, in deg.
pub const YAW_DEG: Limit = Limit {
    lo: -89.0,
    hi: 89.0,
    unit: "deg",
};

/// Roll of the bevel about the needle, in deg.
pub const ROLL_DEG: Limit = Limit {
    lo: -360.0,
    hi: 360.0,
    unit: "deg",
};

/// Feed speed, in mm/s: up to the feed axis's top speed (Inspire LASF16, 30 mm/s).
pub const SPEED_MM_S: Limit = Limit {
    lo: 0.1,
    hi: 30.0,
    unit: "mm/s",
};

/// Sensor sample rate, in Hz: up to the ATI Net F/T's fastest stream.
pub const RATE_HZ: Limit = Limit {
    lo: 1.0,
    hi: 7000.0,
    unit: "Hz",
};
