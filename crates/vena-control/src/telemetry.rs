//! What the runner tells its observers each cycle, and how: every observer has its own bounded
//! channel, and the runner only ever tries to send. A slow or absent observer never delays a
//! cycle; what it could not take is counted. An observer that must see everything (the trial's
//! recorder) subscribes *lossless*: when its channel is full or it has gone, the runner raises
//! the operator stop, and the supervisor stops the feed.
//!
//! Times are in s from the trial's start (the controller's start, after any warm-up).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, TrySendError, channel, sync_channel};

use vena_detect::EntryEvent;
use vena_hal::{AxisCommand, StageJoints, StageMotion, Wrench};

use crate::confirm::{LoggedConfirmation, Rejection};
use crate::controller::{AxisMark, Phase};
use crate::feed_forward::Redirection;
use crate::safety::StopReason;

/// One control cycle, as the runner saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CycleFrame {
    /// When the cycle ran, in s.
    pub t: f64,
    /// The fresh sensor sample the cycle read, if any.
    pub sample: Option<FrameSample>,
    /// The feed axis's position, in m, if it answered.
    pub position: Option<f64>,
    /// The feed axis's velocity, in m/s, if it answered.
    pub velocity: Option<f64>,
    /// Feed past skin contact, in m, once the skin was touched.
    pub feed: Option<f64>,
    /// The tip's vertical depth below the skin (feed times the pitch's sine), in m, once the
    /// skin was touched.
    pub depth: Option<f64>,
    /// The command sent, through the supervisor.
    pub command: AxisCommand,
    /// The controller's phase after the cycle.
    pub phase: Phase,
    /// The confirmation reading the cycle read, with its verdict, if any (times in s from the
    /// trial's start).
    pub confirmation: Option<LoggedConfirmation>,
}

impl CycleFrame {
    /// Whether the cycle read something a record keeps: a fresh sensor sample or a
    /// confirmation reading.
    pub fn has_reading(&self) -> bool {
        self.sample.is_some() || self.confirmation.is_some()
    }
}

/// A fresh sensor sample in a [`CycleFrame`], as the controller logged it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSample {
    /// When it was sampled, in s.
    pub t: f64,
    /// The wrench, tared, in the needle's frame.
    pub wrench: Wrench,
    /// The phase it was logged in.
    pub phase: Phase,
}

/// Something that happened once in a trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrialEvent {
    /// A phase was entered.
    Phase {
        /// When, in s.
        t: f64,
        /// The phase.
        phase: Phase,
    },
    /// The needle touched the skin.
    Contact(AxisMark),
    /// The detector saw the vessel entry (its peak is in the event).
    Detection {
        /// The detector's event.
        event: EntryEvent,
        /// The feed axis's position then, in m.
        position: f64,
    },
    /// The feed was told to stop.
    Stop {
        /// When, in s.
        t: f64,
        /// Why.
        reason: StopReason,
    },
    /// The axis came to rest after the stop.
    Rest(AxisMark),
    /// The supervisor tripped.
    Abort {
        /// When, in s.
        t: f64,
        /// Why.
        reason: StopReason,
    },
    /// The confirmation's verdict changed (its first reading, then each change): the reading
    /// that changed it.
    Verdict(LoggedConfirmation),
    /// The confirmation rejected the force's event (gated mode): the insertion resumes.
    Rejection(Rejection),
    /// A redirection began (the feed-forward's): the needle is withdrawn under the skin,
    /// pivoted toward the vessel and inserted again.
    Redirection(Redirection),
    /// The stages: the positioning's start and end, their status while watched (on each
    /// change of state, and at most every [`STAGE_REPORT_PERIOD_S`] otherwise), the park.
    Stages(StageReport),
}

/// Between two reports of the stages' status while they are watched, at least, in s (unless
/// their state changes).
pub const STAGE_REPORT_PERIOD_S: f64 = 0.1;

/// What the stages did, or said, and where they were.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageReport {
    /// When, in s (the positioning, before the controller's start: 0).
    pub t: f64,
    /// Which step of the trial.
    pub step: StageStep,
    /// Where the axes were (at the positioning's start: the target).
    pub position: StageJoints,
    /// What the controller said it was doing.
    pub motion: StageMotion,
}

/// The steps of a trial the stages report in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageStep {
    /// Moving to the planned pose (the position is the target).
    Positioning,
    /// At the planned pose, checked (the position is the one reached).
    Positioned,
    /// The positioning failed (the position is the target).
    Failed,
    /// Watched from the tare to the end of the withdraw.
    Watched,
    /// Back at the park position after the trial.
    Parked,
}

impl StageStep {
    /// Name as in the live stream.
    pub fn as_str(&self) -> &'static str {
        match self {
            StageStep::Positioning => "positioning",
            StageStep::Positioned => "positioned",
            StageStep::Failed => "failed",
            StageStep::Watched => "watched",
            StageStep::Parked => "parked",
        }
    }
}

/// What an observer receives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    /// The trial's events of a cycle come before its frame.
    Event(TrialEvent),
    /// One cycle.
    Cycle(CycleFrame),
    /// The trial is over (the last message).
    End {
        /// When, in s.
        t: f64,
        /// The phase it ended in.
        phase: Phase,
    },
}

/// A stop that anyone may raise: a front-end's Stop button, Ctrl-C, a failed recorder. The
/// runner turns it into the supervisor's operator stop at the next cycle; never a bypass.
#[derive(Clone, Debug, Default)]
pub struct StopSignal(Arc<AtomicBool>);

impl StopSignal {
    /// A signal not raised.
    pub fn new() -> Self {
        Self::default()
    }

    /// Raises the stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether the stop was raised.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// An observer's end of its channel: bounded (room allocated up front), or unbounded
/// (growing as messages come).
#[derive(Debug)]
enum Tx {
    Bounded(SyncSender<Message>),
    Unbounded(Sender<Message>),
}

/// Why an observer did not take a message.
#[derive(Debug)]
enum Refused {
    /// Its channel is full.
    Full,
    /// It has gone.
    Gone,
}

impl Tx {
    fn try_send(&self, message: Message) -> Result<(), Refused> {
        match self {
            Tx::Bounded(tx) => tx.try_send(message).map_err(|e| match e {
                TrySendError::Full(_) => Refused::Full,
                TrySendError::Disconnected(_) => Refused::Gone,
            }),
            Tx::Unbounded(tx) => tx.send(message).map_err(|_| Refused::Gone),
        }
    }
}

#[derive(Debug)]
struct Slot {
    tx: Tx,
    lossless: bool,
    /// Only the frames that carry a reading ([`CycleFrame::has_reading`]), every event and
    /// the end (a recorder).
    readings_only: bool,
    open: bool,
    dropped: u64,
}

/// The observers of a trial.
#[derive(Debug, Default)]
pub struct Observers {
    slots: Vec<Slot>,
}

impl Observers {
    /// No observers.
    pub fn new() -> Self {
        Self::default()
    }

    /// An observer that may miss messages (a display): at most `capacity` waiting; when it is
    /// full, new messages are dropped and counted.
    pub fn subscribe(&mut self, capacity: usize) -> Receiver<Message> {
        self.add(capacity, false)
    }

    /// An observer that must see every message (a recorder): when its `capacity` is full or it
    /// has gone, the runner stops the trial (an operator stop).
    pub fn subscribe_lossless(&mut self, capacity: usize) -> Receiver<Message> {
        self.add(capacity, true)
    }

    /// An observer that must see every message, with no bound: its channel grows as the
    /// messages come, so it allocates while the trial runs. For a simulated trial, whose loop
    /// outruns the observer (a cohort's recorder, whose writer may still be busy with an
    /// earlier attempt); never for the devices' real-time loop, which subscribes bounded
    /// ([`Observers::subscribe_lossless`]). When it has gone, the runner stops the trial.
    pub fn subscribe_unbounded(&mut self) -> Receiver<Message> {
        let (tx, rx) = channel();
        self.push(Tx::Unbounded(tx), true, false);
        rx
    }

    /// A recorder: lossless (as [`Observers::subscribe_lossless`] with `Some(capacity)`, as
    /// [`Observers::subscribe_unbounded`] with `None`), and given only the frames that carry a
    /// reading ([`CycleFrame::has_reading`]) with every event and the end. A simulated loop
    /// cycles at 1 kHz whatever the sensor's rate: at 20 Hz, 49 frames in 50 hold nothing a
    /// record keeps, and are not sent.
    pub fn subscribe_records(&mut self, capacity: Option<usize>) -> Receiver<Message> {
        match capacity {
            Some(n) => {
                let (tx, rx) = sync_channel(n.max(1));
                self.push(Tx::Bounded(tx), true, true);
                rx
            }
            None => {
                let (tx, rx) = channel();
                self.push(Tx::Unbounded(tx), true, true);
                rx
            }
        }
    }

    fn add(&mut self, capacity: usize, lossless: bool) -> Receiver<Message> {
        let (tx, rx) = sync_channel(capacity.max(1));
        self.push(Tx::Bounded(tx), lossless, false);
        rx
    }

    fn push(&mut self, tx: Tx, lossless: bool, readings_only: bool) {
        self.slots.push(Slot {
            tx,
            lossless,
            readings_only,
            open: true,
            dropped: 0,
        });
    }

    /// Offers `message` to every observer without waiting; false when a lossless observer
    /// could not take it.
    pub fn publish(&mut self, message: Message) -> bool {
        let mut ok = true;
        let bare = matches!(message, Message::Cycle(f) if !f.has_reading());
        for slot in self
            .slots
            .iter_mut()
            .filter(|s| s.open && !(bare && s.readings_only))
        {
            match slot.tx.try_send(message) {
                Ok(()) => {}
                Err(Refused::Full) => {
                    slot.dropped += 1;
                    ok &= !slot.lossless;
                }
                Err(Refused::Gone) => {
                    slot.open = false;
                    slot.dropped += 1;
                    ok &= !slot.lossless;
                }
            }
        }
        ok
    }

    /// Messages dropped so far, over all observers.
    pub fn dropped(&self) -> u64 {
        self.slots.iter().map(|s| s.dropped).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn end() -> Message {
        Message::End {
            t: 0.0,
            phase: Phase::Done,
        }
    }

    #[test]
    fn a_full_lossy_observer_drops_and_counts_but_never_fails() {
        let mut o = Observers::new();
        let rx = o.subscribe(2);
        for _ in 0..5 {
            assert!(o.publish(end()));
        }
        assert_eq!(o.dropped(), 3);
        assert_eq!(rx.try_iter().count(), 2);
    }

    #[test]
    fn a_full_or_gone_lossless_observer_fails_the_publish() {
        let mut o = Observers::new();
        let rx = o.subscribe_lossless(1);
        assert!(o.publish(end()));
        assert!(!o.publish(end()));
        drop(rx);
        assert!(!o.publish(end()));
        assert_eq!(o.dropped(), 2);
    }

    #[test]
    fn an_unbounded_observer_takes_every_message_and_fails_only_when_gone() {
        let mut o = Observers::new();
        let rx = o.subscribe_unbounded();
        for _ in 0..10_000 {
            assert!(o.publish(end()));
        }
        assert_eq!(o.dropped(), 0);
        assert_eq!(rx.try_iter().count(), 10_000);
        drop(rx);
        assert!(!o.publish(end()));
        assert_eq!(o.dropped(), 1);
    }

    fn frame(sample: bool) -> Message {
        Message::Cycle(CycleFrame {
            t: 0.0,
            sample: sample.then_some(FrameSample {
                t: 0.0,
                wrench: Wrench::default(),
                phase: Phase::Approach,
            }),
            position: Some(0.0),
            velocity: Some(0.0),
            feed: None,
            depth: None,
            command: AxisCommand::Stop,
            phase: Phase::Approach,
            confirmation: None,
        })
    }

    #[test]
    fn a_recorder_gets_the_frames_with_a_reading_and_everything_else() {
        let mut o = Observers::new();
        let records = o.subscribe_records(None);
        let display = o.subscribe(100);
        for i in 0..50 {
            assert!(o.publish(frame(i % 10 == 0)));
        }
        assert!(o.publish(end()));
        let got: Vec<Message> = records.try_iter().collect();
        assert_eq!(got.len(), 6, "5 frames with a sample, then the end");
        assert!(
            got[..5]
                .iter()
                .all(|m| matches!(m, Message::Cycle(f) if f.sample.is_some()))
        );
        assert_eq!(got[5], end());
        assert_eq!(
            display.try_iter().count(),
            51,
            "the display gets every frame"
        );
    }

    #[test]
    fn a_bounded_recorder_is_lossless() {
        let mut o = Observers::new();
        let rx = o.subscribe_records(Some(2));
        assert!(o.publish(frame(true)));
        assert!(
            o.publish(frame(false)),
            "a frame without a reading is not sent"
        );
        assert!(o.publish(frame(true)));
        assert!(
            !o.publish(frame(true)),
            "full: the runner must stop the trial"
        );
        assert_eq!(rx.try_iter().count(), 2);
    }

    #[test]
    fn the_stop_signal_is_shared() {
        let s = StopSignal::new();
        let t = s.clone();
        assert!(!s.requested());
        t.request();
        assert!(s.requested());
    }
}
