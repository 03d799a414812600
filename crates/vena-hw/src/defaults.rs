//! The defaults of vena's simulated devices (`vena rig-sim`), which a client assumes when it is
//! told nothing else: the sensor's calibration and the actuator's register map.

use crate::las::LasConfig;
use crate::netft::Calibration;

/// The calibration of the simulated sensor: 1,000,000 counts per N and per N·m.
pub fn sim_calibration() -> Calibration {
    Calibration {
        counts_per_force: 1_000_000.0,
        counts_per_torque: 1_000_000.0,
        force_unit: crate::netft::ForceUnit::Newton,
        torque_unit: crate::netft::TorqueUnit::NewtonMetre,
    }
}

/// The register map of the simulated actuator: the LAF defaults over the rig's 16 mm stroke at
/// 2000 counts in all (125 per mm, 8 µm), the 0..2000 range of the public clients. Its speed
/// register is taken in µm/s (the unit on the real device is unconfirmed).
pub fn sim_las_config() -> LasConfig {
    LasConfig {
        counts_per_mm: 125.0,
        stroke_mm: 16.0,
        ..LasConfig::default()
    }
}
