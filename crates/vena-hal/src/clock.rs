//! The controller's clock, injectable (DESIGN: "time comes from an injectable clock"): the
//! monotonic clock of the host for the devices, a manual one for simulated trials, which then
//! run faster than real time and are replayable exactly.

use std::time::{Duration, Instant};

/// A clock in s since its origin.
pub trait Clock {
    /// The time now, in s.
    fn now(&self) -> f64;
    /// Waits until the clock reads `t` (s); returns at once if it is past.
    fn sleep_until(&mut self, t: f64);
}

/// The host's monotonic clock, from its creation.
#[derive(Debug, Clone, Copy)]
pub struct MonotonicClock {
    origin: Instant,
}

impl MonotonicClock {
    /// A clock reading 0 now.
    pub fn new() -> Self {
        Self {
            origin: Instant::now(),
        }
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now(&self) -> f64 {
        self.origin.elapsed().as_secs_f64()
    }

    fn sleep_until(&mut self, t: f64) {
        let left = t - self.now();
        if left > 0.0 && left.is_finite() {
            std::thread::sleep(Duration::from_secs_f64(left));
        }
    }
}

/// A clock that reads what it was last set to: [`Clock::sleep_until`] jumps to the time asked
/// for, so a simulated trial runs as fast as the machine does. Paced ([`ManualClock::paced`]),
/// it also waits for the wall clock to reach that time: a simulated trial in real time whose
/// times, and so results, are those of the unpaced one.
#[derive(Debug, Clone, Copy)]
pub struct ManualClock {
    t: f64,
    pace: Option<Instant>,
}

impl ManualClock {
    /// A clock at 0 s that never waits.
    pub fn new() -> Self {
        Self { t: 0.0, pace: None }
    }

    /// A clock at 0 s that waits for the wall clock, from now, to reach each time it is set to.
    pub fn paced() -> Self {
        Self {
            t: 0.0,
            pace: Some(Instant::now()),
        }
    }

    /// Sets the time, in s (also backwards: the caller owns this clock).
    pub fn set(&mut self, t: f64) {
        self.t = t;
    }
}

impl Default for ManualClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for ManualClock {
    fn now(&self) -> f64 {
        self.t
    }

    fn sleep_until(&mut self, t: f64) {
        if let Some(origin) = self.pace {
            let left = t - origin.elapsed().as_secs_f64();
            if left > 0.0 && left.is_finite() {
                std::thread::sleep(Duration::from_secs_f64(left));
            }
        }
        if t > self.t {
            self.t = t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manual_clock_jumps_and_never_goes_back_by_sleeping() {
        let mut c = ManualClock::new();
        assert_eq!(c.now(), 0.0);
        c.sleep_until(0.25);
        assert_eq!(c.now(), 0.25);
        c.sleep_until(0.1);
        assert_eq!(c.now(), 0.25);
        c.set(0.0);
        assert_eq!(c.now(), 0.0);
    }

    #[test]
    fn paced_clock_waits_for_the_wall_clock() {
        let mut c = ManualClock::paced();
        let start = Instant::now();
        c.sleep_until(0.02);
        assert!(start.elapsed() >= Duration::from_millis(20));
        assert_eq!(c.now(), 0.02);
    }

    #[test]
    fn monotonic_clock_sleeps_until_the_time() {
        let mut c = MonotonicClock::new();
        c.sleep_until(0.01);
        assert!(c.now() >= 0.01);
        let before = c.now();
        c.sleep_until(0.0); // past: returns at once
        assert!(c.now() - before < 0.01);
    }
}
