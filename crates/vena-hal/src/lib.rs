//! The hardware abstraction of vena: the device traits and types every rig implements and the
//! controller drives, in the ros2_control shape. Each control cycle the runner *reads* the
//! devices, *updates* the safety supervisor and the controller's state machine, and *writes*
//! one command. The simulated rig (vena-rig) and the real drivers (vena-hw) implement the same
//! traits, so the controller cannot tell them apart. Nothing here knows the simulator: a
//! simulated rig keeps its own ground truth, which its owner reads after the trial.
//!
//! Units: SI. Times are on the controller's clock ([`Clock`]), in s.

mod clock;
pub mod confirmation;
pub mod stage;

pub use clock::{Clock, ManualClock, MonotonicClock};
pub use stage::{
    Positioner, STAGE_AXES, StageAxisModel, StageError, StageJoints, StageMotion, StageMove,
    StageStatus,
};

/// One six-axis force-torque sample in the sensor frame (z along the needle; the axial
/// resistance positive), the one wrench type of vena.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Wrench {
    /// Forces [fx, fy, fz], in N (fz: axial resistance, positive).
    pub force: [f64; 3],
    /// Torques [tx, ty, tz] about the sensor origin, in N m.
    pub torque: [f64; 3],
    /// Whether an axis hit its range.
    pub saturated: bool,
}

impl Wrench {
    /// The six axes Fx Fy Fz (N) Tx Ty Tz (N m).
    pub fn axes(&self) -> [f64; 6] {
        let [fx, fy, fz] = self.force;
        let [tx, ty, tz] = self.torque;
        [fx, fy, fz, tx, ty, tz]
    }

    /// A wrench of the six axes Fx Fy Fz (N) Tx Ty Tz (N m).
    pub fn from_axes(axes: [f64; 6], saturated: bool) -> Self {
        let [fx, fy, fz, tx, ty, tz] = axes;
        Self {
            force: [fx, fy, fz],
            torque: [tx, ty, tz],
            saturated,
        }
    }
}

/// A device failed to answer or reported an error.
#[derive(Debug, thiserror::Error)]
pub enum HwError {
    /// The device did not answer in time.
    #[error("{device}: no answer ({detail})")]
    Timeout {
        /// Which device.
        device: &'static str,
        /// What was waited for.
        detail: String,
    },
    /// The device reported or caused an error.
    #[error("{device}: {detail}")]
    Device {
        /// Which device.
        device: &'static str,
        /// What it said.
        detail: String,
    },
    /// A call to the device failed (a socket, a serial line, a parser), with its cause.
    #[error("{device}: {detail}")]
    Failed {
        /// Which device.
        device: &'static str,
        /// What was being done.
        detail: String,
        /// The cause.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl HwError {
    /// A failure of `device` while doing `detail`, keeping its cause.
    pub fn failed(
        device: &'static str,
        detail: impl Into<String>,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        HwError::Failed {
            device,
            detail: detail.into(),
            source: source.into(),
        }
    }
}

/// The sensor's own status word, decoded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SensorStatus {
    /// Raw status bits (ATI Net F/T: bit 31 is the summary error bit); 0 when healthy.
    pub bits: u32,
    /// Whether any axis is at or past its range.
    pub saturated: bool,
}

impl SensorStatus {
    /// Whether the device reports an error.
    pub fn error(&self) -> bool {
        self.bits != 0
    }
}

/// The records a reading stands for besides its own: those the device sent since the last
/// reading and that a reading of the newest would hide (a sensor at 7 kHz read by a 1 kHz
/// loop), so that the supervisor checks every record. Default: none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Batch {
    /// Records folded in, besides the reading's own.
    pub records: u32,
    /// Their axial force of largest magnitude, tared, in N (NaN if any was NaN).
    pub peak_axial_n: f64,
    /// Whether any of them had an axis at or past its range.
    pub saturated: bool,
    /// Their status bits, or-ed (0: all healthy).
    pub status_bits: u32,
}

impl Batch {
    /// Folds in one record: its axial force (N), saturation and status bits.
    pub fn add(&mut self, axial_n: f64, saturated: bool, status_bits: u32) {
        self.peak_axial_n = if self.records == 0 {
            axial_n
        } else {
            worse(self.peak_axial_n, axial_n)
        };
        self.records += 1;
        self.saturated |= saturated;
        self.status_bits |= status_bits;
    }

    /// Folds in a reading that will not be returned, with its own batch.
    pub fn absorb(&mut self, older: &SensorReading) {
        self.add(
            older.axial_n(),
            older.status.saturated || older.wrench.saturated,
            older.status.bits,
        );
        if older.batch.records > 0 {
            self.add(
                older.batch.peak_axial_n,
                older.batch.saturated,
                older.batch.status_bits,
            );
            self.records += older.batch.records - 1;
        }
    }
}

/// The force of larger magnitude; NaN if either is.
fn worse(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if b.abs() > a.abs() {
        b
    } else {
        a
    }
}

/// One force-torque sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorReading {
    /// When it was sampled, in s.
    pub t: f64,
    /// Sequence number of the sample (strictly increasing for fresh samples).
    pub sequence: u64,
    /// The wrench in the sensor frame (tared).
    pub wrench: Wrench,
    /// The device's status.
    pub status: SensorStatus,
    /// The records since the last reading that this one hides (default: none).
    pub batch: Batch,
}

impl SensorReading {
    /// The axial force of largest magnitude over this record and its batch, in N (NaN if any
    /// was NaN): what the force limit checks.
    pub fn peak_axial_n(&self) -> f64 {
        if self.batch.records == 0 {
            self.axial_n()
        } else {
            worse(self.axial_n(), self.batch.peak_axial_n)
        }
    }

    /// Whether this record or any of its batch saturated.
    pub fn any_saturated(&self) -> bool {
        self.status.saturated || self.wrench.saturated || self.batch.saturated
    }

    /// The status bits of this record and of its batch, or-ed.
    pub fn any_status_bits(&self) -> u32 {
        self.status.bits | self.batch.status_bits
    }

    /// Axial resistance, positive against the feed, in N.
    pub fn axial_n(&self) -> f64 {
        self.wrench.force[2]
    }

    /// Magnitude of the lateral force, in N.
    pub fn lateral_n(&self) -> f64 {
        self.wrench.force[0].hypot(self.wrench.force[1])
    }
}

/// A six-axis force sensor on the needle hub.
pub trait ForceSensor {
    /// The newest sample taken since the last call, if any (never blocks).
    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError>;
    /// Zeroes the sensor on its present load (software bias), the needle in the air.
    fn tare(&mut self, now: f64) -> Result<(), HwError>;
    /// Records the device has sent so far, lost ones included, if it numbers them (the
    /// stream's rate is measured on it; default: `None`, the fresh readings are counted).
    fn records_sent(&self) -> Option<u64> {
        None
    }
}

/// The state of the needle's feed axis.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisState {
    /// Position along the needle from the axis's home, in m.
    pub position: f64,
    /// Velocity, in m/s (positive: inserting).
    pub velocity: f64,
    /// A fault the axis reports (over-current, stall, lost position ...), if any.
    pub fault: Option<AxisFault>,
}

/// A fault of the feed axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AxisFault {
    /// The drive reports a fault.
    Drive,
    /// The axis does not answer.
    NoReply,
}

/// What the controller tells the feed axis each cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum AxisCommand {
    /// Move at this velocity, in m/s (negative: withdraw).
    Velocity(f64),
    /// Stop as fast as the axis can and hold position.
    #[default]
    Stop,
}

impl AxisCommand {
    /// The velocity asked for (0 for a stop).
    pub fn velocity(&self) -> f64 {
        match *self {
            AxisCommand::Velocity(v) => v,
            AxisCommand::Stop => 0.0,
        }
    }
}

/// The needle's linear feed axis (the paper's Inspire LASF16).
pub trait FeedAxis {
    /// The axis's present state.
    fn read(&mut self, now: f64) -> Result<AxisState, HwError>;
    /// Sends this cycle's command.
    fn write(&mut self, now: f64, command: AxisCommand) -> Result<(), HwError>;
    /// Whether the axis has reported its state at least once (a real axis answers its first
    /// status request some time after it is opened; default: true).
    fn has_status(&self) -> bool {
        true
    }
    /// When the axis last replied, on the controller's clock, in s, if it tells (default:
    /// `None`).
    fn last_status_t(&self) -> Option<f64> {
        None
    }
}

/// The devices a trial drives each cycle, and how the loop waits for the next one.
pub trait Devices {
    /// The force sensor.
    fn sensor(&mut self) -> &mut dyn ForceSensor;
    /// The feed axis.
    fn feed(&mut self) -> &mut dyn FeedAxis;
    /// Waits for the next cycle: until `deadline` on `clock` (s), or earlier when the sensor
    /// has a fresh sample (a real sensor's datagram). Default: until the deadline.
    fn wait(&mut self, clock: &mut dyn Clock, deadline: f64) {
        clock.sleep_until(deadline);
    }
    /// The confirmation sensor, if the rig has one ([`confirmation`]; default: none).
    fn confirmation(&mut self) -> Option<&mut dyn confirmation::ConfirmationSensor> {
        None
    }
    /// The positioning stages, if the rig drives them ([`Positioner`]; default: none, the
    /// needle is where the feed starts).
    fn stages(&mut self) -> Option<&mut dyn Positioner> {
        None
    }

    /// Pivots the needle about its skin puncture by `yaw_delta` (rad) with the positioning
    /// stages, the feed at rest and the tip under the skin (a redirection), returning once done:
    /// true when it pivoted, false when the rig cannot (default: false, no redirection).
    fn pivot(&mut self, _now: f64, _yaw_delta: f64) -> Result<bool, HwError> {
        Ok(false)
    }
}

/// Where the positioning stages put the needle: the entry point on the skin and the angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StagePose {
    /// Puncture site on the skin (x, y), in m, in the robot's frame.
    pub site: [f64; 2],
    /// Yaw, in rad.
    pub yaw: f64,
    /// Pitch, in rad.
    pub pitch: f64,
}
