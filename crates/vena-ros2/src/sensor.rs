//! The force sensor over DDS: a best-effort subscription to `geometry_msgs/msg/WrenchStamped`.
//! Each read takes the newest message the [`WrenchScreen`] passes; the bias is the host's
//! software bias (the mean of the last 16 taken, as on the Net F/T).

use std::collections::VecDeque;

use rustdds::no_key::DataReader;
use vena_hal::{ForceSensor, HwError, SensorReading, SensorStatus, Wrench};
use vena_hw::driver::Mounting;

use crate::msg::{WrenchStamped, unix_now};
use crate::screen::{WrenchCounters, WrenchScreen};

const DEVICE: &str = "ROS 2 wrench topic";
/// Messages the bias is the mean of.
const RECENT: usize = 16;

/// The sensor on a wrench topic.
pub struct DdsSensor {
    pub(crate) reader: DataReader<WrenchStamped>,
    screen: WrenchScreen,
    mounting: Mounting,
    recent: VecDeque<[f64; 6]>,
    bias: [f64; 6],
    taken: u64,
}

impl std::fmt::Debug for DdsSensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DdsSensor")
            .field("screen", &self.screen)
            .field("mounting", &self.mounting)
            .field("taken", &self.taken)
            .finish_non_exhaustive()
    }
}

impl DdsSensor {
    /// The sensor on `reader`, taking messages at most `max_age` s old, mounted as `mounting`.
    pub fn new(reader: DataReader<WrenchStamped>, max_age: f64, mounting: Mounting) -> Self {
        Self {
            reader,
            screen: WrenchScreen::new(max_age),
            mounting,
            recent: VecDeque::with_capacity(RECENT),
            bias: [0.0; 6],
            taken: 0,
        }
    }

    /// What became of the messages so far.
    pub fn counters(&self) -> WrenchCounters {
        self.screen.counters
    }
}

impl ForceSensor for DdsSensor {
    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError> {
        let mut newest = None;
        let mut bounded = 0;
        // Bounded: a flood cannot hold the cycle (the rest waits for the next read).
        while bounded < 256 {
            bounded += 1;
            let sample = self
                .reader
                .take_next_sample()
                .map_err(|e| HwError::failed(DEVICE, "taking a wrench message", e.to_string()))?;
            let Some(sample) = sample else { break };
            let msg = sample.value();
            let axes = msg.axes();
            if self
                .screen
                .check(msg.header.stamp.as_secs_f64(), &axes, unix_now())
                .is_ok()
            {
                if newest.is_some() {
                    self.screen.counters.superseded += 1;
                }
                newest = Some(axes);
            }
        }
        let Some(axes) = newest else { return Ok(None) };
        let raw = self.mounting.to_needle(axes);
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(raw);
        self.taken += 1;
        let b = self.bias;
        let tared: [f64; 6] = std::array::from_fn(|i| raw[i] - b[i]);
        Ok(Some(SensorReading {
            t: now,
            sequence: self.taken,
            wrench: Wrench::from_axes(tared, false),
            status: SensorStatus::default(),
        }))
    }

    fn tare(&mut self, _now: f64) -> Result<(), HwError> {
        if self.recent.is_empty() {
            return Err(HwError::Timeout {
                device: DEVICE,
                detail: "no message to bias on".into(),
            });
        }
        let n = self.recent.len() as f64;
        self.bias = std::array::from_fn(|i| self.recent.iter().map(|r| r[i]).sum::<f64>() / n);
        Ok(())
    }
}
