//! The feed axis's dynamics as the controller assumes them (and the simulated rig has them):
//! the margins of the supervisor's depth limit come from these numbers.

/// The feed axis's dynamics, in SI units: a rig's ([`crate::RigConfig::axis`]); the default
/// is the paper's robot's LASF16 (`rigs/paper-robot.toml`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisModel {
    /// Stroke, in m (default: 16 mm).
    pub stroke: f64,
    /// Fastest speed, in m/s (default: 0.03).
    pub max_speed: f64,
    /// Acceleration, in m/s^2 (default: 0.5).
    pub acceleration: f64,
    /// Deceleration (slowing down, stopping), in m/s^2 (default: 0.5).
    pub deceleration: f64,
    /// Delay from a velocity command to its start, in s (default: 0.002: one serial frame and the
    /// drive's cycle).
    pub command_latency: f64,
    /// Delay from a stop command to the start of deceleration, in s (default: 0.002).
    pub stop_latency: f64,
}

impl Default for AxisModel {
    /// The paper's robot's feed axis ([`crate::RigConfig::paper_robot`]).
    fn default() -> Self {
        crate::RigConfig::paper_robot().axis()
    }
}

impl AxisModel {
    /// Time from a stop command at `speed` (m/s) to rest, in s.
    pub fn response_time(&self, speed: f64) -> f64 {
        self.stop_latency + speed.abs() / self.deceleration
    }

    /// The same axis with its stop latency set so that a stop at `speed` takes `response` s to
    /// come to rest (at least the deceleration time).
    pub fn with_response(mut self, response: f64, speed: f64) -> Self {
        self.stop_latency = (response - speed.abs() / self.deceleration).max(0.0);
        self
    }
}
