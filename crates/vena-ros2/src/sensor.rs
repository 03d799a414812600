//! The force sensor over DDS: a best-effort subscription to `geometry_msgs/msg/WrenchStamped`.
//! Each read takes the newest message the [`WrenchScreen`] passes; the bias is the host's
//! software bias (the mean of the last 16 taken, as on the Net F/T). The stamps are screened on
//! the node's clock ([`Stamps`]).

use std::collections::VecDeque;

use rustdds::no_key::DataReader;
use vena_hal::{ForceSensor, HwError, SensorReading, SensorStatus, Wrench};
use vena_hw::driver::Mounting;

use crate::msg::{WrenchStamped, unix_now};
use crate::screen::{WrenchCounters, WrenchScreen};

const DEVICE: &str = "ROS 2 wrench topic";
/// Messages the bias is the mean of.
const RECENT: usize = 16;

/// Which clock the wrench stamps are on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stamps {
    /// The node's clock is `/clock` (`--use-sim-time`): the stamps are compared with the
    /// controller's clock, a [`crate::RosClock`]. Otherwise with the host's clock (UNIX time).
    pub use_sim_time: bool,
    /// The stamps have their own origin (`--relative-stamps`): [`WrenchScreen::relative`].
    pub relative: bool,
}

/// The sensor on a wrench topic.
pub struct DdsSensor {
    pub(crate) reader: DataReader<WrenchStamped>,
    screen: WrenchScreen,
    stamps: Stamps,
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
    /// The sensor on `reader`, taking messages at most `max_age` s old on the clock `stamps`
    /// says, mounted as `mounting`.
    pub fn new(
        reader: DataReader<WrenchStamped>,
        max_age: f64,
        stamps: Stamps,
        mounting: Mounting,
    ) -> Self {
        let screen = if stamps.relative {
            WrenchScreen::relative(max_age)
        } else {
            WrenchScreen::new(max_age)
        };
        Self {
            reader,
            screen,
            stamps,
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

    /// Why the messages of `topic` were not taken, for the user: how many were rejected and
    /// why, the offset of the stamps from the node's clock, and the flag that fixes it. `None`
    /// when none was rejected.
    pub fn rejections(&self, topic: &str) -> Option<String> {
        let c = self.screen.counters;
        if c.rejected() == 0 {
            return None;
        }
        let clock = if self.stamps.use_sim_time {
            "/clock (--use-sim-time)"
        } else {
            "this host's clock"
        };
        let mut why = format!(
            "{} of {} messages on {topic} were rejected ({} stale, {} out of order, {} NaN or \
             infinite)",
            c.rejected(),
            c.received,
            c.stale,
            c.out_of_order,
            c.non_finite
        );
        if let Some(offset) = self.screen.last_stale_offset {
            let (far, side) = if offset >= 0.0 {
                (offset, "behind")
            } else {
                (-offset, "ahead of")
            };
            why += &format!(
                "; their stamps are {far:.3} s {side} the node's clock, {clock}, and a stamp \
                 is taken only within {:.3} s of it",
                self.screen.max_age
            );
            let near = far < 1.0;
            let fix = match (self.stamps.relative, self.stamps.use_sim_time, near) {
                (true, _, _) => {
                    "the messages come late or in bursts: the link or the publisher is too slow \
                     for the watchdog"
                }
                (false, false, true) => {
                    "keep the publisher's clock in sync with this host's (chrony, PTP), or give \
                     --relative-stamps"
                }
                (false, false, false) => {
                    "a publisher on simulated time (use_sim_time, /clock): give --use-sim-time; \
                     stamps from another origin (the publisher's boot): give --relative-stamps"
                }
                (false, true, true) => {
                    "/clock comes too seldom or lags the stamps: publish it at every simulator \
                     step, at least once a watchdog"
                }
                (false, true, false) => {
                    "stamps not on /clock: leave out --use-sim-time, or give --relative-stamps"
                }
            };
            why += &format!(": {fix}");
        }
        Some(why)
    }
}

impl ForceSensor for DdsSensor {
    fn read(&mut self, now: f64) -> Result<Option<SensorReading>, HwError> {
        let mut newest = None;
        let mut batch = vena_hal::Batch::default();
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
            let node_now = if self.stamps.use_sim_time {
                now
            } else {
                unix_now()
            };
            if self
                .screen
                .check(msg.header.stamp.as_secs_f64(), &axes, node_now)
                .is_ok()
            {
                // The one it replaces is still checked by the supervisor (the batch).
                if let Some(older) = newest.replace(axes) {
                    self.screen.counters.superseded += 1;
                    batch.add(self.mounting.to_needle(older)[2] - self.bias[2], false, 0);
                }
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
            batch,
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
