//! The second channel of entry over ROS 2: the tip's impedance as `std_msgs/msg/Float64` (ohm)
//! on [`TIP_IMPEDANCE_TOPIC`], or a flashback detector's level as `std_msgs/msg/Bool` on
//! [`BLOOD_CONFIRMED_TOPIC`], each a [`ConfirmationSensor`] (best effort, keep last 5, as the
//! wrench; a reliable publisher matches it too).
//!
//! **Age.** Neither message has a header, so no stamp can be screened as the wrench's is
//! ([`crate::WrenchScreen`]). A message is dated when a read takes it, on the controller's
//! clock, and the channel's watchdog ([`ConfirmationWatchdog`]) runs on those dates: a
//! publisher that stops, or sends only refused values, is a dropout once the watchdog passes.
//! What the dating cannot see is a message delayed in transit or held back by its publisher;
//! on loopback and a lab's wired network that is well under a control cycle. A publisher must
//! therefore publish at a steady rate, at least once per watchdog (a level too, not only on a
//! change). Stamped types (a `Header` and the value) would allow the wrench's screen; none is
//! standard in `std_msgs`, so the plain ones are taken.
//!
//! Values: a finite impedance >= 0 is a reading; `+inf` (how drivers publish an open circuit)
//! is [`ConfirmationValue::OverRange`]; NaN, `-inf` and negative values are refused and
//! counted, never used.

use rustdds::DomainParticipant;
use rustdds::no_key::DataReader;
use vena_hal::HwError;
use vena_hal::confirmation::{
    ConfirmationError, ConfirmationKind, ConfirmationReading, ConfirmationSensor,
    ConfirmationValue, ConfirmationWatchdog,
};

use crate::msg::{Bool, Float64, RosMessage};
use crate::{Ros2Error, devices::reader, sensor_qos};

/// The tip's impedance topic by default: `std_msgs/msg/Float64`, in ohm.
pub const TIP_IMPEDANCE_TOPIC: &str = "/vena/tip_impedance_ohm";
/// The flashback detector's topic by default: `std_msgs/msg/Bool`, true when blood is seen.
pub const BLOOD_CONFIRMED_TOPIC: &str = "/vena/blood_confirmed";

/// What became of the messages so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConfirmationCounters {
    /// Messages received.
    pub received: u64,
    /// Taken as readings.
    pub accepted: u64,
    /// Refused: NaN, `-inf` or a negative impedance.
    pub refused: u64,
    /// Accepted, but a newer one came before the read.
    pub superseded: u64,
}

/// A message type the channel takes, and what its value means.
pub trait ConfirmationMessage: RosMessage {
    /// What the channel measures.
    const KIND: ConfirmationKind;
    /// The device's name in errors.
    const DEVICE: &'static str;
    /// The reading's value, or why it is refused.
    ///
    /// # Errors
    /// [`ConfirmationError::Refused`]: a value no device can mean.
    fn value(&self) -> Result<ConfirmationValue, ConfirmationError>;
}

impl ConfirmationMessage for Float64 {
    const KIND: ConfirmationKind = ConfirmationKind::TipImpedance;
    const DEVICE: &'static str = "ROS 2 tip impedance topic";

    fn value(&self) -> Result<ConfirmationValue, ConfirmationError> {
        if self.data == f64::INFINITY {
            return Ok(ConfirmationValue::OverRange);
        }
        ConfirmationValue::TipImpedance {
            magnitude_ohm: self.data,
            phase_rad: 0.0,
        }
        .checked(Self::DEVICE)
    }
}

impl ConfirmationMessage for Bool {
    const KIND: ConfirmationKind = ConfirmationKind::BloodLevel;
    const DEVICE: &'static str = "ROS 2 blood confirmed topic";

    fn value(&self) -> Result<ConfirmationValue, ConfirmationError> {
        Ok(ConfirmationValue::Blood(self.data))
    }
}

/// The channel on one topic.
pub struct DdsConfirmation<M: ConfirmationMessage> {
    reader: DataReader<M>,
    watchdog: ConfirmationWatchdog,
    counters: ConfirmationCounters,
}

impl<M: ConfirmationMessage> std::fmt::Debug for DdsConfirmation<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DdsConfirmation")
            .field("device", &M::DEVICE)
            .field("watchdog", &self.watchdog)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl<M: ConfirmationMessage> DdsConfirmation<M> {
    /// Subscribes to `topic` on `participant`, with a watchdog of `watchdog_s` s.
    ///
    /// # Errors
    /// [`Ros2Error`]: a topic name ROS 2 would refuse, or DDS refused the reader.
    pub fn open(
        participant: &DomainParticipant,
        topic: &str,
        watchdog_s: f64,
    ) -> Result<Self, Ros2Error> {
        Ok(Self {
            reader: reader::<M>(participant, topic, &sensor_qos())?,
            watchdog: ConfirmationWatchdog::new(watchdog_s),
            counters: ConfirmationCounters::default(),
        })
    }

    /// The counts so far.
    pub fn counters(&self) -> ConfirmationCounters {
        self.counters
    }
}

impl<M: ConfirmationMessage> ConfirmationSensor for DdsConfirmation<M> {
    fn kind(&self) -> ConfirmationKind {
        M::KIND
    }

    fn read(&mut self, now: f64) -> Result<Option<ConfirmationReading>, ConfirmationError> {
        let mut newest = None;
        // Bounded: a flood cannot hold the cycle (the rest waits for the next read).
        for _ in 0..256 {
            let sample = self
                .reader
                .take_next_sample()
                .map_err(|e| HwError::failed(M::DEVICE, "taking a message", e.to_string()))?;
            let Some(sample) = sample else { break };
            self.counters.received += 1;
            match sample.value().value() {
                Ok(value) => {
                    self.counters.accepted += 1;
                    if newest.replace(value).is_some() {
                        self.counters.superseded += 1;
                    }
                }
                Err(_) => self.counters.refused += 1,
            }
        }
        let Some(value) = newest else {
            self.watchdog.check(M::DEVICE, now)?;
            return Ok(None);
        };
        self.watchdog.fed(now);
        Ok(Some(ConfirmationReading {
            t: now,
            sequence: self.counters.accepted,
            value,
        }))
    }
}

/// The tip's impedance on a `std_msgs/msg/Float64` topic.
pub type DdsTipImpedance = DdsConfirmation<Float64>;
/// A flashback detector on a `std_msgs/msg/Bool` topic.
pub type DdsBloodLevel = DdsConfirmation<Bool>;
