//! ROS time for the node (`--use-sim-time`): the time of the last `rosgraph_msgs/msg/Clock` on
//! `/clock`, as a ROS 2 node with `use_sim_time` reads it. The trial's controller runs on it,
//! so its watchdogs and the wrench stamp screen are on the simulator's time. The node waits for
//! the first `/clock` before a trial ([`RosClock::wait_for_clock`]).
//!
//! A medical robot's loop must not wait on a clock that stopped: when no `/clock` message has
//! advanced it for [`RosClock::STALL`] of the host's time (the simulator stopped or paused, or
//! never started), the clock runs on at the host's rate from its last value, never backwards,
//! so the watchdogs and the warm-up's limit still expire. The stalls are counted
//! ([`RosClock::stalled`]).

use std::cell::{Cell, RefCell};
use std::time::Instant;

use rustdds::DomainParticipant;
use rustdds::no_key::DataReader;
use rustdds::policy::{Durability, History, Reliability};
use vena_hal::Clock;

use crate::Ros2Error;
use crate::devices::reader;
use crate::msg::ClockMsg;

/// The node's clock on `/clock`.
pub struct RosClock {
    reader: RefCell<DataReader<ClockMsg>>,
    /// The newest `/clock` time, in s, and when it came (the host's time).
    latest: Cell<Option<(f64, Instant)>>,
    /// What `now` returned last, in s (the clock never runs backwards).
    last_now: Cell<f64>,
    /// When the clock was made (before any `/clock`, it runs from 0 at the host's rate).
    made: Instant,
    received: Cell<u64>,
    stalled: Cell<u64>,
    in_stall: Cell<bool>,
}

impl std::fmt::Debug for RosClock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosClock")
            .field("latest", &self.latest.get().map(|l| l.0))
            .field("received", &self.received.get())
            .field("stalled", &self.stalled.get())
            .finish_non_exhaustive()
    }
}

impl RosClock {
    /// Longest the host waits for `/clock` to advance before the clock runs on by itself, in s
    /// of the host's time (a simulator publishes `/clock` at every step, 1 kHz in Gazebo).
    pub const STALL: f64 = 0.1;

    /// The clock on `/clock` (best effort, keep last 1: rclcpp's `ClockQoS`).
    ///
    /// # Errors
    /// [`Ros2Error::Dds`]: DDS refused the subscription.
    pub fn subscribe(participant: &DomainParticipant) -> Result<Self, Ros2Error> {
        let qos = rustdds::QosPolicyBuilder::new()
            .reliability(Reliability::BestEffort)
            .history(History::KeepLast { depth: 1 })
            .durability(Durability::Volatile)
            .build();
        Ok(Self {
            reader: RefCell::new(reader::<ClockMsg>(participant, "/clock", &qos)?),
            latest: Cell::new(None),
            last_now: Cell::new(0.0),
            made: Instant::now(),
            received: Cell::new(0),
            stalled: Cell::new(0),
            in_stall: Cell::new(false),
        })
    }

    /// Waits, at most `limit` of the host's time, for the first `/clock` message: until it
    /// comes the clock has no time to give (a trial started before it would see its clock jump
    /// from 0 to the simulator's time).
    ///
    /// # Errors
    /// [`Ros2Error::NoClock`]: none came.
    pub fn wait_for_clock(&self, limit: std::time::Duration) -> Result<(), Ros2Error> {
        let start = Instant::now();
        loop {
            self.take();
            if self.latest.get().is_some() {
                return Ok(());
            }
            if start.elapsed() >= limit {
                return Err(Ros2Error::NoClock(limit.as_secs_f64()));
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    /// `/clock` messages taken.
    pub fn received(&self) -> u64 {
        self.received.get()
    }

    /// Times `/clock` stood still for longer than [`RosClock::STALL`].
    pub fn stalled(&self) -> u64 {
        self.stalled.get()
    }

    /// Takes the `/clock` messages that came (at most 64 a call).
    fn take(&self) {
        let mut reader = self.reader.borrow_mut();
        for _ in 0..64 {
            let Ok(Some(sample)) = reader.take_next_sample() else {
                break;
            };
            let t = sample.value().clock.as_secs_f64();
            self.received.set(self.received.get() + 1);
            let advanced = self.latest.get().is_none_or(|(last, _)| t > last);
            if t.is_finite() && advanced {
                self.latest.set(Some((t, Instant::now())));
            }
        }
    }
}

impl Clock for RosClock {
    fn now(&self) -> f64 {
        self.take();
        let (base, since) = match self.latest.get() {
            Some((t, at)) => (t, at.elapsed().as_secs_f64()),
            None => (0.0, self.made.elapsed().as_secs_f64()),
        };
        let stalled = since > Self::STALL;
        if stalled && !self.in_stall.get() {
            self.stalled.set(self.stalled.get() + 1);
        }
        self.in_stall.set(stalled);
        let t = if stalled { base + since } else { base };
        let t = t.max(self.last_now.get());
        self.last_now.set(t);
        t
    }

    fn sleep_until(&mut self, t: f64) {
        // Bounded: the clock runs on by itself after a stall.
        while t.is_finite() && self.now() < t {
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
    }
}
