//! The actuator's ID, scale and register map: from "move to 6.5 mm" to a request, and back.

use super::{LasRequest, LasValues};

/// What is wrong with a configuration or a requested motion.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LasConfigError {
    /// Counts per mm and the stroke must be finite and positive, and the full stroke must fit
    /// the actuator's 16-bit signed position.
    #[error(
        "LAS scale is invalid: {counts_per_mm} counts/mm over a {stroke_mm} mm stroke \
         (both finite and positive, at most {} counts in all)",
        i16::MAX
    )]
    Scale {
        /// Counts per mm configured.
        counts_per_mm: f64,
        /// Stroke configured, in mm.
        stroke_mm: f64,
    },
    /// The speed scale must be finite and positive.
    #[error(
        "LAS speed scale {speed_raw_per_mm_s} per mm/s is invalid: must be finite and positive"
    )]
    SpeedScale {
        /// Speed-register value per mm/s configured.
        speed_raw_per_mm_s: f64,
    },
    /// The target is outside the stroke (or not a number).
    #[error("LAS target {position_mm} mm is outside the stroke 0..={stroke_mm} mm")]
    OutOfStroke {
        /// Target asked for, in mm.
        position_mm: f64,
        /// Stroke, in mm.
        stroke_mm: f64,
    },
    /// The target in counts is outside `0..=full stroke`.
    #[error("LAS target {counts} counts is outside the stroke 0..={max_counts} counts")]
    CountsOutOfStroke {
        /// Target asked for, in counts.
        counts: i16,
        /// Full stroke, in counts.
        max_counts: i16,
    },
}

/// The control modes of the control-mode register (as the LAF clients use them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LasControlMode {
    /// 0: positioning (move to the target position at the target speed).
    Positioning,
    /// 1: servo.
    Servo,
    /// 2: speed.
    Speed,
    /// 3: force control (LASF).
    Force,
    /// 4: open-loop voltage.
    Voltage,
}

impl LasControlMode {
    /// The register value.
    pub const fn code(self) -> u16 {
        match self {
            LasControlMode::Positioning => 0,
            LasControlMode::Servo => 1,
            LasControlMode::Speed => 2,
            LasControlMode::Force => 3,
            LasControlMode::Voltage => 4,
        }
    }

    /// The mode of a register value, if it is one.
    pub const fn from_code(code: u16) -> Option<LasControlMode> {
        match code {
            0 => Some(LasControlMode::Positioning),
            1 => Some(LasControlMode::Servo),
            2 => Some(LasControlMode::Speed),
            3 => Some(LasControlMode::Force),
            4 => Some(LasControlMode::Voltage),
            _ => None,
        }
    }
}

/// What a request asks the actuator to do, under a register map (the simulated actuator's view).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LasCommand {
    /// Send the status block.
    ReadStatus,
    /// Send `count` registers from `register` on.
    ReadRegisters {
        /// First register.
        register: u16,
        /// Number of registers.
        count: u8,
    },
    /// Move to `counts` (absolute).
    MoveTo {
        /// Target, in counts.
        counts: i16,
    },
    /// Set the target speed (raw register value; unit unconfirmed).
    SetSpeed {
        /// Register value.
        raw: u16,
    },
    /// Set the control mode (raw register value; see [`LasControlMode::from_code`]).
    SetControlMode {
        /// Register value.
        code: u16,
    },
    /// Emergency stop.
    EmergencyStop,
    /// Pause the motion.
    Pause,
    /// Clear the fault code.
    ClearFault,
    /// A write to a register this map does not interpret.
    WriteOther {
        /// Register.
        register: u16,
        /// Value written.
        value: u16,
    },
}

/// One actuator on the serial bus: ID, scale, and the register map of its firmware.
///
/// Defaults follow the LAF/LASF register map of the public clients (see `PROTOCOLS.md`); the
/// scale and the emergency-stop register are assumptions to check at commissioning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LasConfig {
    /// Bus ID of the actuator (default: 1, the factory ID; 0xFF broadcasts).
    pub id: u8,
    /// Position counts per mm of rod travel (default: 200, i.e. 2000 counts over the 10 mm
    /// stroke: ASSUMED, measure it).
    pub counts_per_mm: f64,
    /// Usable stroke, in mm (default: 10); targets outside `0..=stroke_mm` are refused.
    pub stroke_mm: f64,
    /// Speed-register value per mm/s (default: 1000, i.e. the register in µm/s: ASSUMED, no
    /// source states the unit; measure it). The speed register acts in speed mode only.
    pub speed_raw_per_mm_s: f64,
    /// Target position register (default: 0x29).
    pub position_register: u16,
    /// Target speed register (default: 0x28).
    pub speed_register: u16,
    /// Control mode register (default: 0x25; see [`LasControlMode`]).
    pub control_mode_register: u16,
    /// Clear-fault register, written 1 (default: 0x18).
    pub clear_fault_register: u16,
    /// Emergency-stop register, written 1 (default: 0x19: INFERRED from the BLA map, where it
    /// sits between clear-fault and pause; confirm on the device).
    pub emergency_stop_register: u16,
    /// Pause register, written 1 (default: 0x1A).
    pub pause_register: u16,
}

impl Default for LasConfig {
    fn default() -> LasConfig {
        LasConfig {
            id: 1,
            counts_per_mm: 200.0,
            stroke_mm: 10.0,
            speed_raw_per_mm_s: 1000.0,
            position_register: 0x29,
            speed_register: 0x28,
            control_mode_register: 0x25,
            clear_fault_register: 0x18,
            emergency_stop_register: 0x19,
            pause_register: 0x1A,
        }
    }
}

impl LasConfig {
    /// The BLA (brushless) series map: stop 0x09, clear fault 0x08, pause 0x0A, mode 0x20, speed
    /// 0x23, position 0x24, and 16384 counts = 10 mm, as its vendor API states.
    pub fn bla() -> LasConfig {
        LasConfig {
            counts_per_mm: 1638.4,
            stroke_mm: 10.0,
            position_register: 0x24,
            speed_register: 0x23,
            control_mode_register: 0x20,
            clear_fault_register: 0x08,
            emergency_stop_register: 0x09,
            pause_register: 0x0A,
            ..LasConfig::default()
        }
    }

    /// Checks the scale.
    pub fn validate(&self) -> Result<(), LasConfigError> {
        let full = self.counts_per_mm * self.stroke_mm;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.speed_raw_per_mm_s) {
            return Err(LasConfigError::SpeedScale {
                speed_raw_per_mm_s: self.speed_raw_per_mm_s,
            });
        }
        if positive(self.counts_per_mm)
            && positive(self.stroke_mm)
            && full.round() <= f64::from(i16::MAX)
        {
            Ok(())
        } else {
            Err(LasConfigError::Scale {
                counts_per_mm: self.counts_per_mm,
                stroke_mm: self.stroke_mm,
            })
        }
    }

    /// The full stroke, in counts.
    pub fn max_counts(&self) -> Result<i16, LasConfigError> {
        self.validate()?;
        // Validated: the rounded product lies in 0..=i16::MAX, so the cast is exact.
        Ok((self.counts_per_mm * self.stroke_mm).round() as i16)
    }

    /// A position in mm as counts, refused outside the stroke.
    pub fn position_counts(&self, position_mm: f64) -> Result<i16, LasConfigError> {
        let max_counts = self.max_counts()?;
        if !(position_mm >= 0.0 && position_mm <= self.stroke_mm) {
            return Err(LasConfigError::OutOfStroke {
                position_mm,
                stroke_mm: self.stroke_mm,
            });
        }
        // In range and finite: the product lies in 0..=i16::MAX.
        let counts = (position_mm * self.counts_per_mm).round() as i16;
        Ok(counts.min(max_counts))
    }

    /// A position in counts as mm.
    pub fn position_mm(&self, counts: i16) -> f64 {
        f64::from(counts) / self.counts_per_mm
    }

    /// Absolute move to `position_mm` (in positioning mode).
    pub fn move_to(&self, position_mm: f64) -> Result<LasRequest, LasConfigError> {
        let counts = self.position_counts(position_mm)?;
        Ok(self.write(self.position_register, counts_word(counts)))
    }

    /// Absolute move to `counts`, refused outside `0..=full stroke`.
    pub fn move_to_counts(&self, counts: i16) -> Result<LasRequest, LasConfigError> {
        let max_counts = self.max_counts()?;
        if !(0..=max_counts).contains(&counts) {
            return Err(LasConfigError::CountsOutOfStroke { counts, max_counts });
        }
        Ok(self.write(self.position_register, counts_word(counts)))
    }

    /// Select a control mode.
    pub fn set_control_mode(&self, mode: LasControlMode) -> LasRequest {
        self.write(self.control_mode_register, mode.code())
    }

    /// Set the target speed (raw register value: its unit is not confirmed).
    pub fn set_speed(&self, raw: u16) -> LasRequest {
        self.write(self.speed_register, raw)
    }

    /// A speed, in m/s, as the speed register's value (its magnitude, at least 1, saturating).
    pub fn speed_raw(&self, speed: f64) -> u16 {
        let raw = speed.abs() * 1e3 * self.speed_raw_per_mm_s;
        if raw.is_nan() {
            return 1;
        }
        // Clamped to 1..=u16::MAX: the cast is exact.
        raw.round().clamp(1.0, f64::from(u16::MAX)) as u16
    }

    /// The speed register's value as a speed, in m/s.
    pub fn speed_of_raw(&self, raw: u16) -> f64 {
        f64::from(raw) / self.speed_raw_per_mm_s * 1e-3
    }

    /// Emergency stop.
    pub fn emergency_stop(&self) -> LasRequest {
        self.write(self.emergency_stop_register, 1)
    }

    /// Pause the current motion.
    pub fn pause(&self) -> LasRequest {
        self.write(self.pause_register, 1)
    }

    /// Clear the fault code.
    pub fn clear_fault(&self) -> LasRequest {
        self.write(self.clear_fault_register, 1)
    }

    /// Read the status block (target and actual position, current, force, temperature, fault).
    pub fn read_status(&self) -> LasRequest {
        LasRequest::ReadStatus { id: self.id }
    }

    /// What `request` asks for under this map, one command per register written.
    pub fn commands(&self, request: &LasRequest) -> Vec<LasCommand> {
        match request {
            LasRequest::ReadStatus { .. } => vec![LasCommand::ReadStatus],
            LasRequest::ReadRegisters {
                register, count, ..
            } => {
                vec![LasCommand::ReadRegisters {
                    register: *register,
                    count: *count,
                }]
            }
            LasRequest::WriteRegisters { .. } => request
                .register_writes()
                .map(|(register, value)| self.command_of_write(register, value))
                .collect(),
        }
    }

    /// What writing `value` to `register` asks for under this map.
    pub fn command_of_write(&self, register: u16, value: u16) -> LasCommand {
        let triggered = value != 0;
        if register == self.position_register {
            LasCommand::MoveTo {
                counts: i16::from_le_bytes(value.to_le_bytes()),
            }
        } else if register == self.speed_register {
            LasCommand::SetSpeed { raw: value }
        } else if register == self.control_mode_register {
            LasCommand::SetControlMode { code: value }
        } else if register == self.emergency_stop_register && triggered {
            LasCommand::EmergencyStop
        } else if register == self.pause_register && triggered {
            LasCommand::Pause
        } else if register == self.clear_fault_register && triggered {
            LasCommand::ClearFault
        } else {
            LasCommand::WriteOther { register, value }
        }
    }

    fn write(&self, register: u16, value: u16) -> LasRequest {
        let mut values = LasValues::new();
        values.push(value);
        LasRequest::WriteRegisters {
            id: self.id,
            register,
            values,
        }
    }
}

/// A signed position as the 16-bit word on the wire (two's complement).
fn counts_word(counts: i16) -> u16 {
    u16::from_le_bytes(counts.to_le_bytes())
}
