//! The second channel in the controller: the verdict of a confirmation sensor
//! ([`vena_hal::confirmation`]: an impedance meter at the tip, a flashback detector) beside the
//! force detector's, and how it may gate the stop.
//!
//! Every reading becomes a [`Verdict`]. An impedance reading says blood when its apparent
//! conductivity passes the threshold ([`BloodConfirmation`]), tissue otherwise; an over-range
//! reading (the tip in air, a lead off) says nothing ([`Verdict::Unknown`]). A flashback
//! detector's high level says blood, its low level nothing (blood may not be in the hub yet).
//!
//! Two modes ([`ConfirmMode`]):
//!
//! - [`ConfirmMode::Record`]: the verdicts are recorded and judge the outcome on the devices
//!   (`success` only when both channels agree; `false_stop` when the confirmation says tissue;
//!   `unconfirmed` when only the force says so, the confirmation saying nothing), the stops
//!   are the force's alone;
//! - [`ConfirmMode::Gate`]: the force's event stops the feed at the end of the planned advance
//!   (the force falls when the vessel's outer wall ruptures, with the tip still in the wall:
//!   the channel reads tissue then, so the advance that takes the tip through the wall comes
//!   before the confirmation); a reading of blood in the advance ends it the least entry
//!   advance past that reading, if that comes before the planned centre. At rest, the first
//!   reading taken after the rest decides. Blood: the entry's stop stands. Anything else: the
//!   event is rejected, the detector re-armed and the insertion resumes, now stopping on the
//!   first reading that says blood (with the least entry advance, then confirmed again at
//!   rest), past the entry window up to 0.5 mm short of the depth limit
//!   ([`crate::controller::RESUMED_LIMIT_MARGIN`]) or until the force passes the rejected
//!   event's peak. The depth limit, the force limit and the channel's watchdog stay the
//!   supervisor's: a gated trial whose channel falls silent is aborted
//!   ([`crate::StopReason::ConfirmationTimeout`]).

use vena_detect::confirmation::{BloodConfirmation, DEFAULT_THRESHOLD_S_M};
use vena_hal::confirmation::{ConfirmationReading, ConfirmationValue};

/// What one confirmation reading says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The tip is in blood.
    Blood,
    /// The tip is in tissue: an impedance reading below blood's conductivity.
    Tissue,
    /// No blood seen, no tissue measured: a flashback detector's low level (blood may not have
    /// reached the hub yet), an over-range impedance (the tip in air, a lead off).
    Unknown,
}

impl Verdict {
    /// Name as in records.
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Blood => "blood",
            Verdict::Tissue => "tissue",
            Verdict::Unknown => "unknown",
        }
    }
}

/// What the controller does with the channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfirmMode {
    /// Record the verdicts beside the force's; the force alone stops.
    Record,
    /// Stop on the force, go on with the planned advance only once blood is confirmed.
    Gate,
}

/// The channel's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConfirmSettings {
    /// What the controller does with it (default: [`ConfirmMode::Record`]).
    pub mode: ConfirmMode,
    /// The decision on an impedance reading (default: the cell constant of the simulated
    /// 0.55 mm bare tip, `1 / (4 a)` = 909 1/m, and [`DEFAULT_THRESHOLD_S_M`]).
    pub decision: BloodConfirmation,
    /// The longest silence of the channel the supervisor allows in [`ConfirmMode::Gate`], in s
    /// (default: [`vena_hal::confirmation::DEFAULT_CONFIRMATION_WATCHDOG_S`], 0.1 s).
    pub watchdog: f64,
}

/// The cell constant of a bare tip of radius 0.275 mm (a 0.55 mm, 24 G needle), `1 / (4 a)`,
/// in 1/m: the simulated meter's probe.
pub const DEFAULT_CELL_CONSTANT_PER_M: f64 = 1.0 / (4.0 * 0.275e-3);

impl Default for ConfirmSettings {
    fn default() -> Self {
        Self {
            mode: ConfirmMode::Record,
            decision: BloodConfirmation::new(DEFAULT_CELL_CONSTANT_PER_M, DEFAULT_THRESHOLD_S_M)
                .unwrap_or_else(|_| unreachable!("the default constants are finite and > 0")),
            watchdog: vena_hal::confirmation::DEFAULT_CONFIRMATION_WATCHDOG_S,
        }
    }
}

impl ConfirmSettings {
    /// The verdict of `value`.
    pub fn verdict(&self, value: &ConfirmationValue) -> Verdict {
        match *value {
            ConfirmationValue::TipImpedance { magnitude_ohm, .. }
                if self.decision.is_blood(magnitude_ohm) =>
            {
                Verdict::Blood
            }
            ConfirmationValue::TipImpedance { .. } => Verdict::Tissue,
            ConfirmationValue::Blood(true) => Verdict::Blood,
            ConfirmationValue::Blood(false) | ConfirmationValue::OverRange => Verdict::Unknown,
        }
    }
}

/// One confirmation reading as the controller logged it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoggedConfirmation {
    /// When it was measured, in s.
    pub t: f64,
    /// What was measured.
    pub value: ConfirmationValue,
    /// What it says.
    pub verdict: Verdict,
}

impl LoggedConfirmation {
    /// `reading` judged by `settings`.
    pub fn of(reading: &ConfirmationReading, settings: &ConfirmSettings) -> Self {
        Self {
            t: reading.t,
            value: reading.value,
            verdict: settings.verdict(&reading.value),
        }
    }
}

/// A force event the confirmation rejected (gated mode): the tip read tissue at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rejection {
    /// When the deciding reading was measured, in s.
    pub t: f64,
    /// The feed axis's position then, in m.
    pub position: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_kind_of_reading_has_its_verdict() {
        let s = ConfirmSettings::default();
        let k = DEFAULT_CELL_CONSTANT_PER_M;
        let z = |ohm: f64| ConfirmationValue::TipImpedance {
            magnitude_ohm: ohm,
            phase_rad: 0.0,
        };
        // Blood (0.68 S/m) and the vein wall (0.362 S/m), the nearest tissue.
        assert_eq!(s.verdict(&z(k / 0.68)), Verdict::Blood);
        assert_eq!(s.verdict(&z(k / 0.362)), Verdict::Tissue);
        assert_eq!(s.verdict(&z(0.0)), Verdict::Tissue);
        assert_eq!(s.verdict(&ConfirmationValue::OverRange), Verdict::Unknown);
        assert_eq!(s.verdict(&ConfirmationValue::Blood(true)), Verdict::Blood);
        assert_eq!(
            s.verdict(&ConfirmationValue::Blood(false)),
            Verdict::Unknown
        );
        assert_eq!(Verdict::Blood.as_str(), "blood");
    }
}
