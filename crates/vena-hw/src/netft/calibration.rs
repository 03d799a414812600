//! Counts to SI: the sensor's counts-per-unit and the units it reports in.

use std::fmt;
use std::str::FromStr;
use vena_hal::Wrench;

/// One standard pound-force, in N (0.45359237 kg × 9.80665 m/s²).
const POUND_FORCE_N: f64 = 4.448_221_615_260_5;
/// One kilogram-force, in N.
const KILOGRAM_FORCE_N: f64 = 9.806_65;
/// One inch, in m.
const INCH_M: f64 = 0.0254;
/// One foot, in m.
const FOOT_M: f64 = 0.3048;

/// What is wrong with a calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// The force unit is none of those the sensor reports in.
    #[error("unknown force unit {0:?} (known: N, kN, lbf, klbf, kgf, gf)")]
    UnknownForceUnit(String),
    /// The torque unit is none of those the sensor reports in.
    #[error("unknown torque unit {0:?} (known: N-m, N-mm, kN-m, lbf-in, lbf-ft, kgf-cm)")]
    UnknownTorqueUnit(String),
    /// Counts per unit must be finite and positive.
    #[error("counts per {quantity} unit must be finite and positive, got {value}")]
    CountsPerUnit {
        /// `"force"` or `"torque"`.
        quantity: &'static str,
        /// The value given.
        value: f64,
    },
}

/// A force unit of the sensor's configuration (`scfgfu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ForceUnit {
    /// Newton.
    Newton,
    /// Kilonewton.
    Kilonewton,
    /// Pound-force.
    PoundForce,
    /// Kilopound-force (1000 lbf).
    KilopoundForce,
    /// Kilogram-force.
    KilogramForce,
    /// Gram-force.
    GramForce,
}

impl ForceUnit {
    /// Every unit.
    pub const ALL: [ForceUnit; 6] = [
        ForceUnit::Newton,
        ForceUnit::Kilonewton,
        ForceUnit::PoundForce,
        ForceUnit::KilopoundForce,
        ForceUnit::KilogramForce,
        ForceUnit::GramForce,
    ];

    /// One of this unit, in N.
    pub const fn in_newtons(self) -> f64 {
        match self {
            ForceUnit::Newton => 1.0,
            ForceUnit::Kilonewton => 1e3,
            ForceUnit::PoundForce => POUND_FORCE_N,
            ForceUnit::KilopoundForce => 1e3 * POUND_FORCE_N,
            ForceUnit::KilogramForce => KILOGRAM_FORCE_N,
            ForceUnit::GramForce => 1e-3 * KILOGRAM_FORCE_N,
        }
    }

    /// The spelling the sensor uses.
    pub const fn symbol(self) -> &'static str {
        match self {
            ForceUnit::Newton => "N",
            ForceUnit::Kilonewton => "kN",
            ForceUnit::PoundForce => "lbf",
            ForceUnit::KilopoundForce => "klbf",
            ForceUnit::KilogramForce => "kgf",
            ForceUnit::GramForce => "gf",
        }
    }

    /// Parses a unit, tolerant of case, spaces and separators (`"N"`, `"lbf"`, `"kgf"`, `"g"`).
    pub fn parse(text: &str) -> Result<ForceUnit, CalibrationError> {
        let unit = match normalise(text).as_str() {
            "n" | "newton" | "newtons" => ForceUnit::Newton,
            "kn" => ForceUnit::Kilonewton,
            "lbf" | "lb" | "lbs" => ForceUnit::PoundForce,
            "klbf" | "klb" | "kip" => ForceUnit::KilopoundForce,
            "kgf" | "kg" => ForceUnit::KilogramForce,
            "gf" | "g" => ForceUnit::GramForce,
            _ => return Err(CalibrationError::UnknownForceUnit(clip(text))),
        };
        Ok(unit)
    }
}

impl FromStr for ForceUnit {
    type Err = CalibrationError;

    fn from_str(text: &str) -> Result<ForceUnit, CalibrationError> {
        ForceUnit::parse(text)
    }
}

impl fmt::Display for ForceUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// A torque unit of the sensor's configuration (`scfgtu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TorqueUnit {
    /// Newton-metre.
    NewtonMetre,
    /// Newton-millimetre.
    NewtonMillimetre,
    /// Kilonewton-metre.
    KilonewtonMetre,
    /// Pound-force inch.
    PoundForceInch,
    /// Pound-force foot.
    PoundForceFoot,
    /// Kilogram-force centimetre.
    KilogramForceCentimetre,
}

impl TorqueUnit {
    /// Every unit.
    pub const ALL: [TorqueUnit; 6] = [
        TorqueUnit::NewtonMetre,
        TorqueUnit::NewtonMillimetre,
        TorqueUnit::KilonewtonMetre,
        TorqueUnit::PoundForceInch,
        TorqueUnit::PoundForceFoot,
        TorqueUnit::KilogramForceCentimetre,
    ];

    /// One of this unit, in N·m.
    pub const fn in_newton_metres(self) -> f64 {
        match self {
            TorqueUnit::NewtonMetre => 1.0,
            TorqueUnit::NewtonMillimetre => 1e-3,
            TorqueUnit::KilonewtonMetre => 1e3,
            TorqueUnit::PoundForceInch => POUND_FORCE_N * INCH_M,
            TorqueUnit::PoundForceFoot => POUND_FORCE_N * FOOT_M,
            TorqueUnit::KilogramForceCentimetre => KILOGRAM_FORCE_N * 0.01,
        }
    }

    /// The spelling the sensor uses.
    pub const fn symbol(self) -> &'static str {
        match self {
            TorqueUnit::NewtonMetre => "N-m",
            TorqueUnit::NewtonMillimetre => "N-mm",
            TorqueUnit::KilonewtonMetre => "kN-m",
            TorqueUnit::PoundForceInch => "lbf-in",
            TorqueUnit::PoundForceFoot => "lbf-ft",
            TorqueUnit::KilogramForceCentimetre => "kgf-cm",
        }
    }

    /// Parses a unit, tolerant of case, spaces and separators (`"N-m"`, `"Nm"`, `"N·mm"`,
    /// `"in-lbf"`).
    pub fn parse(text: &str) -> Result<TorqueUnit, CalibrationError> {
        let unit = match normalise(text).as_str() {
            "nm" => TorqueUnit::NewtonMetre,
            "nmm" => TorqueUnit::NewtonMillimetre,
            "knm" => TorqueUnit::KilonewtonMetre,
            "lbfin" | "inlbf" | "lbin" | "inlb" => TorqueUnit::PoundForceInch,
            "lbfft" | "ftlbf" | "lbft" | "ftlb" => TorqueUnit::PoundForceFoot,
            "kgfcm" | "kgcm" => TorqueUnit::KilogramForceCentimetre,
            _ => return Err(CalibrationError::UnknownTorqueUnit(clip(text))),
        };
        Ok(unit)
    }
}

impl FromStr for TorqueUnit {
    type Err = CalibrationError;

    fn from_str(text: &str) -> Result<TorqueUnit, CalibrationError> {
        TorqueUnit::parse(text)
    }
}

impl fmt::Display for TorqueUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// Lower case, without the separators people and firmware put between unit symbols.
fn normalise(text: &str) -> String {
    text.chars()
        .filter(|c| {
            !matches!(
                c,
                ' ' | '\t' | '\r' | '\n' | '-' | '·' | '*' | '.' | '_' | '⋅'
            )
        })
        .flat_map(char::to_lowercase)
        .collect()
}

/// At most 64 characters of untrusted text, for an error message.
pub(crate) fn clip(text: &str) -> String {
    text.chars().take(64).collect()
}

/// The sensor's active calibration, as `netftapi2.xml` states it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Counts per unit of force (`cfgcpf`), in counts per [`Calibration::force_unit`]; finite
    /// and positive (typically 1 000 000; the simulated sensor's: 1 000 000 per N).
    pub counts_per_force: f64,
    /// Counts per unit of torque (`cfgcpt`), in counts per [`Calibration::torque_unit`]; finite
    /// and positive (typically 1 000 000 or 1000; the simulated sensor's: 1 000 000 per N·m).
    pub counts_per_torque: f64,
    /// Force unit of the counts (`scfgfu`, spelled e.g. `N`, `lbf`; the simulated sensor's: N).
    pub force_unit: ForceUnit,
    /// Torque unit of the counts (`scfgtu`, spelled e.g. `Nm`, `N-m`, `lbf-in`; the simulated
    /// sensor's: N·m).
    pub torque_unit: TorqueUnit,
}

impl Calibration {
    /// Validates the calibration into the factors that turn counts into SI: counts per unit
    /// must be finite and positive.
    ///
    /// `N per count = unit_in_N / counts_per_force`, `N·m per count = unit_in_N·m /
    /// counts_per_torque`.
    pub fn scale(&self) -> Result<WrenchScale, CalibrationError> {
        let positive = |quantity: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                Err(CalibrationError::CountsPerUnit { quantity, value })
            }
        };
        let counts_per_force = positive("force", self.counts_per_force)?;
        let counts_per_torque = positive("torque", self.counts_per_torque)?;
        Ok(WrenchScale {
            counts_per_force,
            counts_per_torque,
            force_unit: self.force_unit,
            torque_unit: self.torque_unit,
        })
    }
}

/// A validated calibration: counts to newtons and newton-metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchScale {
    /// Counts per force unit (finite, positive).
    counts_per_force: f64,
    /// Counts per torque unit (finite, positive).
    counts_per_torque: f64,
    /// Force unit of the counts.
    force_unit: ForceUnit,
    /// Torque unit of the counts.
    torque_unit: TorqueUnit,
}

impl WrenchScale {
    /// Force in N of `count` force counts.
    pub fn force_n(&self, count: i32) -> f64 {
        f64::from(count) / self.counts_per_force * self.force_unit.in_newtons()
    }

    /// Torque in N·m of `count` torque counts.
    pub fn torque_nm(&self, count: i32) -> f64 {
        f64::from(count) / self.counts_per_torque * self.torque_unit.in_newton_metres()
    }

    /// Force counts of `force_n` newtons, rounded and saturated to the i32 range (for the
    /// simulated sensor).
    pub fn force_counts(&self, force_n: f64) -> i32 {
        to_count(force_n / self.force_unit.in_newtons() * self.counts_per_force)
    }

    /// Torque counts of `torque_nm` newton-metres, rounded and saturated to the i32 range.
    pub fn torque_counts(&self, torque_nm: f64) -> i32 {
        to_count(torque_nm / self.torque_unit.in_newton_metres() * self.counts_per_torque)
    }

    /// The wrench of six counts Fx Fy Fz Tx Ty Tz.
    pub fn wrench(&self, counts: &[i32; 6]) -> Wrench {
        Wrench {
            force: [
                self.force_n(counts[0]),
                self.force_n(counts[1]),
                self.force_n(counts[2]),
            ],
            torque: [
                self.torque_nm(counts[3]),
                self.torque_nm(counts[4]),
                self.torque_nm(counts[5]),
            ],
            saturated: false,
        }
    }

    /// The six counts of a wrench (inverse of [`WrenchScale::wrench`] up to rounding).
    pub fn counts(&self, wrench: &Wrench) -> [i32; 6] {
        [
            self.force_counts(wrench.force[0]),
            self.force_counts(wrench.force[1]),
            self.force_counts(wrench.force[2]),
            self.torque_counts(wrench.torque[0]),
            self.torque_counts(wrench.torque[1]),
            self.torque_counts(wrench.torque[2]),
        ]
    }

    /// Force unit of the counts.
    pub fn force_unit(&self) -> ForceUnit {
        self.force_unit
    }

    /// Torque unit of the counts.
    pub fn torque_unit(&self) -> TorqueUnit {
        self.torque_unit
    }
}

/// `value` rounded to an i32, saturating (NaN gives 0).
fn to_count(value: f64) -> i32 {
    // `as` from f64 saturates and maps NaN to 0: the defined behaviour wanted here.
    value.round() as i32
}
