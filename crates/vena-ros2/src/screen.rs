//! Which wrench messages the controller may use. A message is rejected, and counted, when it is
//! *stale* (its stamp older than the sensor's watchdog: it cannot be a fresh sample), from the
//! *future* by as much (a clock that is not the node's), *out of order* (stamped at or before
//! the last one taken), or *non-finite* (NaN or infinity on any axis). Pure: the DDS reader
//! feeds it, the tests call it directly.
//!
//! The stamps are compared with the node's clock: the host's (ROS 2's default) or `/clock`
//! (`--use-sim-time`). A publisher whose stamps have another origin (its boot, its start:
//! `--relative-stamps`) is screened on the offset between its stamps and the node's clock,
//! taken as the smallest seen (the least delayed message): a message then counts as stale when
//! it comes later than the watchdog after the least delayed one.

/// What became of each message received.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WrenchCounters {
    /// Messages received.
    pub received: u64,
    /// Taken by the controller (fresh, in order, finite).
    pub accepted: u64,
    /// Stamped longer ago than the watchdog, or as far ahead.
    pub stale: u64,
    /// Stamped at or before the last accepted one.
    pub out_of_order: u64,
    /// A NaN or infinite axis.
    pub non_finite: u64,
    /// Accepted, but a newer one came before the controller read (best effort, keep last).
    pub superseded: u64,
}

impl WrenchCounters {
    /// Messages rejected, for any reason.
    pub fn rejected(&self) -> u64 {
        self.stale + self.out_of_order + self.non_finite
    }
}

/// Why a message was not taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rejection {
    /// Too old (or from too far ahead).
    Stale,
    /// Not newer than the last one taken.
    OutOfOrder,
    /// NaN or infinity.
    NonFinite,
}

/// The screen of one stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchScreen {
    /// Oldest stamp taken, as an age, in s (the supervisor's watchdog).
    pub max_age: f64,
    /// Stamps of another origin than the node's clock (`--relative-stamps`).
    pub relative: bool,
    /// The smallest `now - stamp` seen, in s (relative stamps).
    offset: Option<f64>,
    last_stamp: Option<f64>,
    /// `now - stamp` of the last message rejected as stale, in s (positive: behind the node's
    /// clock).
    pub last_stale_offset: Option<f64>,
    /// The counts so far.
    pub counters: WrenchCounters,
}

impl WrenchScreen {
    /// A screen that takes stamps at most `max_age` s old.
    pub fn new(max_age: f64) -> Self {
        Self {
            max_age,
            relative: false,
            offset: None,
            last_stamp: None,
            last_stale_offset: None,
            counters: WrenchCounters::default(),
        }
    }

    /// A screen of stamps with their own origin, taking those at most `max_age` s later than
    /// the least delayed one.
    pub fn relative(max_age: f64) -> Self {
        Self {
            relative: true,
            ..Self::new(max_age)
        }
    }

    /// Checks a message stamped `stamp` (s, ROS time) with these six `axes`, received at `now`
    /// (s on the node's clock), and counts it.
    pub fn check(&mut self, stamp: f64, axes: &[f64; 6], now: f64) -> Result<(), Rejection> {
        self.counters.received += 1;
        let finite = axes.iter().all(|a| a.is_finite()) && stamp.is_finite() && now.is_finite();
        if finite && self.relative {
            let seen = now - stamp;
            self.offset = Some(self.offset.map_or(seen, |o| o.min(seen)));
        }
        let age = now - stamp - self.offset.unwrap_or(0.0);
        let verdict = if !finite {
            Err(Rejection::NonFinite)
        } else if age.abs() > self.max_age {
            self.last_stale_offset = Some(now - stamp);
            Err(Rejection::Stale)
        } else if self.last_stamp.is_some_and(|last| stamp <= last) {
            Err(Rejection::OutOfOrder)
        } else {
            Ok(())
        };
        match verdict {
            Ok(()) => {
                self.last_stamp = Some(stamp);
                self.counters.accepted += 1;
            }
            Err(Rejection::Stale) => self.counters.stale += 1,
            Err(Rejection::OutOfOrder) => self.counters.out_of_order += 1,
            Err(Rejection::NonFinite) => self.counters.non_finite += 1,
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: f64 = 1.8e9;
    const AXES: [f64; 6] = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

    #[test]
    fn fresh_in_order_finite_messages_pass() {
        let mut s = WrenchScreen::new(0.01);
        assert_eq!(s.check(NOW - 0.001, &AXES, NOW), Ok(()));
        assert_eq!(s.check(NOW, &AXES, NOW), Ok(()));
        assert_eq!(s.counters.accepted, 2);
        assert_eq!(s.counters.rejected(), 0);
    }

    #[test]
    fn stale_future_reordered_and_non_finite_messages_are_rejected_and_counted() {
        let mut s = WrenchScreen::new(0.01);
        assert_eq!(s.check(NOW - 0.5, &AXES, NOW), Err(Rejection::Stale));
        assert_eq!(s.check(NOW + 0.5, &AXES, NOW), Err(Rejection::Stale));
        assert_eq!(s.check(NOW, &AXES, NOW), Ok(()));
        assert_eq!(s.check(NOW - 0.002, &AXES, NOW), Err(Rejection::OutOfOrder));
        assert_eq!(s.check(NOW, &AXES, NOW), Err(Rejection::OutOfOrder));
        let mut nan = AXES;
        nan[4] = f64::NAN;
        assert_eq!(s.check(NOW + 0.001, &nan, NOW), Err(Rejection::NonFinite));
        let mut inf = AXES;
        inf[2] = f64::INFINITY;
        assert_eq!(s.check(NOW + 0.001, &inf, NOW), Err(Rejection::NonFinite));
        // The rejected ones did not move the last stamp: the next fresh one passes.
        assert_eq!(s.check(NOW + 0.001, &AXES, NOW), Ok(()));
        let c = s.counters;
        assert_eq!((c.received, c.accepted), (8, 2));
        assert_eq!((c.stale, c.out_of_order, c.non_finite), (2, 2, 2));
        assert_eq!(s.last_stale_offset, Some(-0.5));
    }

    #[test]
    fn stamps_from_another_origin_are_stale_unless_relative() {
        // A publisher stamping from its start: 12 s in, on a host at NOW.
        let mut wall = WrenchScreen::new(0.01);
        assert_eq!(wall.check(12.0, &AXES, NOW), Err(Rejection::Stale));
        assert_eq!(wall.last_stale_offset, Some(NOW - 12.0));
        let mut rel = WrenchScreen::relative(0.01);
        // The first fixes the offset; one 2 ms less delayed lowers it.
        assert_eq!(rel.check(12.0, &AXES, NOW + 0.003), Ok(()));
        assert_eq!(rel.check(12.001, &AXES, NOW + 0.002), Ok(()));
        assert_eq!(rel.check(12.002, &AXES, NOW + 0.003), Ok(()));
        // One 20 ms late on the least delayed is stale, as is a NaN stamp.
        assert_eq!(rel.check(12.003, &AXES, NOW + 0.024), Err(Rejection::Stale));
        assert_eq!(rel.check(f64::NAN, &AXES, NOW), Err(Rejection::NonFinite));
        assert_eq!(rel.check(12.004, &AXES, NOW + 0.005), Ok(()));
        assert_eq!(rel.counters.accepted, 4);
    }
}
