//! Classifying each record's `rdt_sequence`: what UDP lost, duplicated or reordered.
//!
//! The sequence number counts records modulo 2^32. For the newest sequence seen (the *head*) and
//! an arriving one `s`, the wrapping difference `d = s - head (mod 2^32)` decides (half-range
//! rule, as in RFC 1982 serial number arithmetic):
//!
//! - `d = 0`: a duplicate of the head;
//! - `1 <= d <= MAX_JUMP`: newer; `d - 1` records were skipped (lost, unless they turn up
//!   later);
//! - `2^32 - d <= MAX_JUMP`: older, `2^32 - d` behind the head;
//! - anything else: garbage (below).
//!
//! Only what the stream's rate makes plausible is counted: a record more than
//! [`SequenceTracker::MAX_JUMP`] sequences ahead of the head, or that far behind it, is garbage
//! (a forged or corrupted record): counted in `garbage`, not received, and the head stays. A
//! real stream cannot jump that far: `MAX_JUMP` is one second of records at the Net F/T's top
//! rate (7000 Hz), and a sensor silent for 25-150 ms has stopped the trial on the watchdog long
//! before. The first record anchors the stream. A forged record that arrives before the
//! stream's first would anchor it instead: the real records then read as garbage, no fresh
//! sample reaches the controller, and the warm-up fails (no records) or the watchdog stops the
//! feed. That fails safe; sequence numbers are no authentication (RDT has none).
//!
//! An older record within the last [`SequenceTracker::WINDOW`] sequences is checked against a
//! bitmap of those already seen: seen before is a duplicate; not seen is a late arrival that fills
//! a gap counted as lost (`recovered`). Older than the window, or older than the first record,
//! it is counted as reordered but cannot be told from a duplicate.

/// What one arriving sequence number means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SequenceClass {
    /// The first record since construction or [`SequenceTracker::reset`].
    First,
    /// The head + 1: nothing missing.
    Fresh,
    /// Newer than the head + 1: `lost` records were skipped.
    Gap {
        /// Records between the old head and this one.
        lost: u32,
    },
    /// Seen before (the head, or an older one within the window already received).
    Duplicate,
    /// Older than the head and not known to be a duplicate.
    Reordered {
        /// How far behind the head, in records.
        behind: u32,
    },
    /// More than [`SequenceTracker::MAX_JUMP`] sequences from the head: not a record of this
    /// stream (ignored, counted in `garbage`).
    Garbage,
}

/// Running counts of a [`SequenceTracker`].
///
/// Identities, for any input: `received + garbage` = records observed,
/// `received = 1 + advanced + duplicated + reordered` once anything was received, and
/// `head - first = advanced + lost (mod 2^32)`. Net loss is `lost - recovered`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SequenceCounters {
    /// Records observed whose sequence is plausible (all but the garbage).
    pub received: u64,
    /// Records whose sequence is implausibly far from the head ([`SequenceClass::Garbage`]).
    pub garbage: u64,
    /// Records that moved the head forward (fresh or after a gap).
    pub advanced: u64,
    /// Sequences skipped when the head moved forward.
    pub lost: u64,
    /// Records recognised as duplicates.
    pub duplicated: u64,
    /// Records older than the head not recognised as duplicates.
    pub reordered: u64,
    /// Of the reordered, those that filled a gap counted in `lost`.
    pub recovered: u64,
}

/// Tracks the RDT sequence of one stream.
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    /// First and newest sequence seen, once anything was received.
    span: Option<(u32, u32)>,
    /// Bit `k` set: sequence `head - k` was received (bit 0 is the head).
    seen: u64,
    /// Running counts.
    counters: SequenceCounters,
}

impl SequenceTracker {
    /// How many sequences back duplicates are recognised.
    pub const WINDOW: u32 = 64;

    /// Farthest a plausible record is from the head, ahead or behind, in sequences: one second
    /// of records at the Net F/T's top rate (7000 Hz).
    pub const MAX_JUMP: u32 = 7000;

    /// A tracker that has seen nothing.
    pub fn new() -> SequenceTracker {
        SequenceTracker::default()
    }

    /// Forgets the stream (call when a new stream is requested: the sensor restarts its count).
    pub fn reset(&mut self) {
        *self = SequenceTracker::default();
    }

    /// Classifies and records one arriving sequence number.
    pub fn observe(&mut self, sequence: u32) -> SequenceClass {
        let Some((first, head)) = self.span else {
            self.counters.received += 1;
            self.span = Some((sequence, sequence));
            self.seen = 1;
            return SequenceClass::First;
        };
        let ahead = sequence.wrapping_sub(head);
        let behind = head.wrapping_sub(sequence);
        if ahead > Self::MAX_JUMP && behind > Self::MAX_JUMP {
            self.counters.garbage += 1;
            return SequenceClass::Garbage;
        }
        self.counters.received += 1;
        if ahead == 0 {
            self.counters.duplicated += 1;
            return SequenceClass::Duplicate;
        }
        if ahead <= Self::MAX_JUMP {
            self.counters.advanced += 1;
            self.seen = if ahead >= Self::WINDOW {
                1
            } else {
                (self.seen << ahead) | 1
            };
            self.span = Some((first, sequence));
            let lost = ahead - 1;
            self.counters.lost += u64::from(lost);
            return if lost == 0 {
                SequenceClass::Fresh
            } else {
                SequenceClass::Gap { lost }
            };
        }
        let since_first = head.wrapping_sub(first);
        if behind < Self::WINDOW && behind <= since_first {
            let bit = 1_u64 << behind;
            if self.seen & bit != 0 {
                self.counters.duplicated += 1;
                return SequenceClass::Duplicate;
            }
            self.seen |= bit;
            self.counters.recovered += 1;
        }
        self.counters.reordered += 1;
        SequenceClass::Reordered { behind }
    }

    /// The running counts.
    pub fn counters(&self) -> SequenceCounters {
        self.counters
    }

    /// The first sequence of the stream, once anything was received.
    pub fn first(&self) -> Option<u32> {
        self.span.map(|(first, _)| first)
    }

    /// The newest sequence seen, once anything was received.
    pub fn head(&self) -> Option<u32> {
        self.span.map(|(_, head)| head)
    }
}
