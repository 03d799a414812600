//! The real-time loop's pace on the devices: a cycle starts as soon as the force sensor has a
//! record, or at its deadline (one cycle time after the last) without one.
//!
//! Waking on the datagram rather than on a fixed tick takes the wait for the next tick (up to one
//! cycle, half of one on average) out of the path from a force drop to the stop frame. The
//! deadline keeps the loop (the supervisor's watchdog, the axis's status) running when the
//! sensor is slow (20 Hz) or silent.

use std::time::Duration;

use vena_hal::{Clock, Devices, FeedAxis, ForceSensor};

use super::{LasAxis, NetFtSensor};

/// Why [`wait_for_record`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// The sensor has a datagram.
    Record,
    /// The deadline passed without one.
    Deadline,
}

/// Waits until `sensor` has a datagram or `clock` reads `deadline` (s). If the socket cannot be
/// polled, waits for the deadline.
pub fn wait_for_record(sensor: &NetFtSensor, clock: &mut dyn Clock, deadline: f64) -> Wake {
    loop {
        let left = (deadline - clock.now()).max(0.0);
        let left = Duration::try_from_secs_f64(left).unwrap_or(Duration::ZERO);
        match sensor.wait_for_records(left) {
            Ok(true) => return Wake::Record,
            Ok(false) if left.is_zero() => return Wake::Deadline,
            Ok(false) => {}
            Err(_) => {
                clock.sleep_until(deadline);
                return Wake::Deadline;
            }
        }
    }
}

/// The real devices of the rig: an ATI Net F/T on the needle hub and an Inspire LAS feed axis.
/// The runner's cycle starts on each of the sensor's datagrams ([`wait_for_record`]).
#[derive(Debug)]
pub struct DeviceRig {
    /// The force sensor.
    pub sensor: NetFtSensor,
    /// The feed axis.
    pub feed: LasAxis,
}

impl Devices for DeviceRig {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        &mut self.sensor
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        &mut self.feed
    }

    fn wait(&mut self, clock: &mut dyn Clock, deadline: f64) {
        wait_for_record(&self.sensor, clock, deadline);
    }
}
