//! Which wrench messages the controller may use. A message is rejected, and counted, when it is
//! *stale* (its stamp older than the sensor's watchdog: it cannot be a fresh sample), from the
//! *future* by as much (a clock that is not this host's), *out of order* (stamped at or before
//! the last one taken), or *non-finite* (NaN or infinity on any axis). Pure: the DDS reader
//! feeds it, the tests call it directly.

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
    last_stamp: Option<f64>,
    /// The counts so far.
    pub counters: WrenchCounters,
}

impl WrenchScreen {
    /// A screen that takes stamps at most `max_age` s old.
    pub fn new(max_age: f64) -> Self {
        Self {
            max_age,
            last_stamp: None,
            counters: WrenchCounters::default(),
        }
    }

    /// Checks a message stamped `stamp` (s since the epoch) with these six `axes`, received at
    /// `now` (s since the epoch), and counts it.
    pub fn check(&mut self, stamp: f64, axes: &[f64; 6], now: f64) -> Result<(), Rejection> {
        self.counters.received += 1;
        let verdict = if !axes.iter().all(|a| a.is_finite()) || !stamp.is_finite() {
            Err(Rejection::NonFinite)
        } else if (now - stamp).abs() > self.max_age {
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
    }
}
