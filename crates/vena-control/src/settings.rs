//! The one place that turns a trial's settings and the rig's margins into the controller's
//! configuration: the simulated rig, the devices and every front-end build it here, so a margin
//! (the watchdog, the stop latency, the contact force, the withdraw speed) is written once.

use vena_detect::DetectorKind;

use crate::axis::AxisModel;
use crate::confirm::{ConfirmMode, ConfirmSettings};
use crate::controller::ControllerConfig;
use crate::robot::Plan;
use crate::safety::SafetyLimits;

/// Axial force that marks skin contact, in N: three counts of the paper's sensor (1/80 N each).
pub const CONTACT_FORCE: f64 = 0.04;

/// Withdrawal speed after the hold, in m/s (10 mm/s, the paper's insertion speed).
pub const WITHDRAW_SPEED: f64 = 10e-3;

/// What a trial asks of the controller, the same on every rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialSettings {
    /// The entry detector (default: the recommended one).
    pub detector: DetectorKind,
    /// Hold after entry, in s (default: 0.5).
    pub hold: f64,
    /// Withdraw after the hold (default: true).
    pub withdraw: bool,
    /// Feed after the detection before stopping, in m, (least, most); aimed at the planned vein
    /// centre in between (default: (0.3, 3) mm; (0, 0): the paper's robot).
    pub entry_advance: (f64, f64),
    /// Feed past the planned vein centre where no entry means no vessel, in m (default: 0.5 mm).
    pub entry_window: f64,
    /// Feed past the planned vein centre that the supervisor never allows, in m (default: 2 mm).
    pub depth_margin: f64,
    /// Sensor watchdog, in sample periods (default: 3), at least the rig's
    /// [`Margins::min_watchdog`].
    pub watchdog_periods: f64,
    /// Largest axial force, in N (default: 1.5).
    pub max_force: f64,
    /// Longest trial, in s (default: 30).
    pub timeout: f64,
    /// Control cycle, in s (default: 0.001; on the devices the deadline of a cycle that no
    /// sensor record starts).
    pub cycle: f64,
    /// The confirmation channel, when the rig has one (default: none).
    pub confirmation: Option<ConfirmSettings>,
}

impl Default for TrialSettings {
    fn default() -> Self {
        Self {
            detector: DetectorKind::DEFAULT,
            hold: 0.5,
            withdraw: true,
            entry_advance: (0.3e-3, 3e-3),
            entry_window: 0.5e-3,
            depth_margin: 2e-3,
            watchdog_periods: 3.0,
            max_force: 1.5,
            timeout: 30.0,
            cycle: 1e-3,
            confirmation: None,
        }
    }
}

/// What the rig adds to the supervisor's limits: its link and its axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Shortest sensor watchdog, in s (0 on the simulated rig; over a network and a host's
    /// scheduler the rig's `link.min_watchdog_ms`, 25 ms on the paper's robot).
    pub min_watchdog: f64,
    /// From a stop command to the axis decelerating, in s, the link included.
    pub stop_latency: f64,
    /// Deceleration of the axis when stopping, in m/s^2.
    pub deceleration: f64,
}

impl Margins {
    /// The simulated rig's axis, in process: its own stop latency and deceleration. (The real
    /// devices' margins are the rig's: [`crate::RigConfig::las_margins`],
    /// [`crate::RigConfig::ros2_margins`].)
    pub fn simulated(axis: &AxisModel) -> Self {
        Self {
            min_watchdog: 0.0,
            stop_latency: axis.stop_latency,
            deceleration: axis.deceleration,
        }
    }
}

impl TrialSettings {
    /// The controller's configuration for `plan` at `speed` (m/s), the needle `approach` (m) of
    /// axis travel above the skin, the sensor at `rate_hz`, on a rig with `margins`.
    pub fn controller_config(
        &self,
        plan: Plan,
        speed: f64,
        approach: f64,
        rate_hz: f64,
        margins: &Margins,
    ) -> ControllerConfig {
        let periods = self.watchdog_periods.max(margins.min_watchdog * rate_hz);
        let mut safety = SafetyLimits::for_rate(rate_hz, periods);
        safety.max_force = self.max_force;
        safety.stop_latency = margins.stop_latency;
        safety.deceleration = margins.deceleration;
        safety.confirmation_watchdog = self
            .confirmation
            .filter(|c| c.mode == ConfirmMode::Gate)
            .map(|c| c.watchdog);
        ControllerConfig {
            plan,
            speed,
            approach,
            // At least three samples' travel past the planned contact before giving up on it.
            contact_margin: (2e-3f64).max(3.0 * speed / rate_hz),
            contact_force: CONTACT_FORCE,
            entry_advance: self.entry_advance,
            entry_window: self.entry_window,
            depth_margin: self.depth_margin,
            hold: self.hold,
            withdraw_speed: WITHDRAW_SPEED,
            withdraw: self.withdraw,
            detector: self.detector,
            safety,
            cycle: self.cycle,
            confirmation: self.confirmation,
            feed_forward: None,
        }
    }
}
