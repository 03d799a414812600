//! The trial recorder: a lossless observer of the runner ([`Observers::subscribe_records`]) on
//! its own thread, so the store's batched writes (SQLite flushes every 100 ms) never run in the
//! control loop. A recorder that fails raises the operator stop at once; one that falls behind
//! (its channel full) makes the runner raise it: the supervisor stops the feed, and the trial
//! is kept as far as it was recorded.

use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use vena_control::Outcome;
use vena_control::{Message, Observers, StopSignal};
use vena_store::{
    Event, RecordedReading, RecordedSample, Store, StoreError, TrialMeta, TrialMetrics,
    TrialOutcome, TrialWriter,
};

/// Messages the recorder's channel holds: 10 s of a 1 kHz loop with its events.
pub const CAPACITY: usize = 16_384;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The store failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The recorder's thread ended without a result (it panicked).
    #[error("the recorder's thread ended unexpectedly")]
    Gone,
}

/// What the trial's end hands the recorder: the outcome and the summary to keep.
#[derive(Debug)]
struct Finish {
    outcome: Option<TrialOutcome>,
    summary: TrialMetrics,
}

/// A recorder running on its own thread.
#[derive(Debug)]
pub struct Recorder {
    id: Option<i64>,
    finish: SyncSender<Finish>,
    thread: Option<JoinHandle<Result<(), StoreError>>>,
}

impl Recorder {
    /// Opens the trial `meta` in `store` (an error here comes before anything moves) and
    /// subscribes to `observers`; a failure later raises `stop`.
    pub fn start(
        store: Store,
        meta: TrialMeta,
        observers: &mut Observers,
        stop: StopSignal,
    ) -> Result<Recorder, RecorderError> {
        let rx = observers.subscribe_records(Some(CAPACITY));
        let (begun_tx, begun_rx) = sync_channel(1);
        let (finish, finish_rx) = sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("vena-recorder".into())
            .spawn(move || {
                let writer = match store.begin_trial(&meta) {
                    Ok(w) => {
                        let _ = begun_tx.send(Ok(w.id()));
                        w
                    }
                    Err(e) => {
                        let _ = begun_tx.send(Err(e));
                        return Ok(());
                    }
                };
                record(writer, &rx, &finish_rx, &stop)
            })
            .map_err(|_| RecorderError::Gone)?;
        match begun_rx.recv() {
            Ok(Ok(id)) => Ok(Recorder {
                id: Some(id),
                finish,
                thread: Some(thread),
            }),
            Ok(Err(e)) => Err(e.into()),
            Err(_) => Err(RecorderError::Gone),
        }
    }

    /// Queues the trial `meta` on `queue`'s writer and subscribes to `observers`: with room for
    /// `capacity` messages, or unbounded when `None` (a simulated trial: the writer may be busy
    /// with an earlier trial's until this one ends, and a full channel would stop the feed; an
    /// unbounded channel grows as the messages come instead of reserving all a trial could
    /// publish up front). Blocks while the queue is full.
    pub fn queue(
        queue: &RecordQueue,
        meta: TrialMeta,
        observers: &mut Observers,
        stop: StopSignal,
        capacity: Option<usize>,
    ) -> Result<Recorder, RecorderError> {
        let rx = observers.subscribe_records(capacity);
        let (finish, finish_rx) = sync_channel(1);
        queue
            .jobs
            .send(Job {
                meta,
                rx,
                finish: finish_rx,
                stop,
            })
            .map_err(|_| RecorderError::Gone)?;
        Ok(Recorder {
            id: None,
            finish,
            thread: None,
        })
    }

    /// The trial's id in the store (none when queued: the writer opens it later).
    pub fn id(&self) -> Option<i64> {
        self.id
    }

    /// Records the outcome and summary once the runner is done, and waits for the thread; the
    /// first error it met, if any (then the feed was stopped when it happened). A queued
    /// trial's errors are its queue's ([`RecordQueue::close`]).
    pub fn finish(
        self,
        outcome: Option<Outcome>,
        summary: TrialMetrics,
    ) -> Result<(), RecorderError> {
        let _ = self.finish.send(Finish {
            outcome: outcome.map(trial_outcome),
            summary,
        });
        if let Some(thread) = self.thread {
            thread.join().map_err(|_| RecorderError::Gone)??;
        }
        Ok(())
    }
}

/// One trial for a [`RecordQueue`]'s writer.
#[derive(Debug)]
struct Job {
    meta: TrialMeta,
    rx: Receiver<Message>,
    finish: Receiver<Finish>,
    stop: StopSignal,
}

/// The queue's writer thread: the number of trials it wrote, or the store's error.
type Writer = JoinHandle<Result<usize, StoreError>>;

/// Trials queued for one writer thread that owns the store, recorded one after the other from
/// the runner's messages as they come (`vena cohort`: thousands of attempts run in parallel,
/// one SQLite connection writes them, each attempt's samples in the writer's batches).
#[derive(Clone, Debug)]
pub struct RecordQueue {
    jobs: SyncSender<Job>,
    done: std::sync::Arc<std::sync::Mutex<Option<Writer>>>,
}

impl RecordQueue {
    /// Trials queued at most (each holds its trial's messages), beyond which
    /// [`Recorder::queue`] waits.
    pub const DEPTH: usize = 4;

    /// Starts the writer on `store`.
    pub fn start(store: Store) -> Result<RecordQueue, RecorderError> {
        let (jobs, rx) = sync_channel::<Job>(Self::DEPTH);
        let thread = std::thread::Builder::new()
            .name("vena-record-queue".into())
            .spawn(move || {
                let mut recorded = 0;
                let mut failed: Option<StoreError> = None;
                for job in rx {
                    if failed.is_some() {
                        // Take the trial's messages (its runner must not stop), keep nothing.
                        while !matches!(job.rx.recv(), Ok(Message::End { .. }) | Err(_)) {}
                        continue;
                    }
                    let result = store
                        .begin_trial(&job.meta)
                        .and_then(|w| record(w, &job.rx, &job.finish, &job.stop));
                    match result {
                        Ok(()) => recorded += 1,
                        Err(e) => failed = Some(e),
                    }
                }
                failed.map_or(Ok(recorded), Err)
            })
            .map_err(|_| RecorderError::Gone)?;
        Ok(RecordQueue {
            jobs,
            done: std::sync::Arc::new(std::sync::Mutex::new(Some(thread))),
        })
    }

    /// Waits for the trials queued (every clone of the queue must be dropped first): how
    /// many were recorded, or the first error.
    pub fn close(self) -> Result<usize, RecorderError> {
        let RecordQueue { jobs, done } = self;
        drop(jobs);
        let thread = done
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take()
            .ok_or(RecorderError::Gone)?;
        Ok(thread.join().map_err(|_| RecorderError::Gone)??)
    }
}

/// The recorder's loop: samples and events until the trial's end, then its outcome.
fn record(
    mut writer: TrialWriter<'_>,
    rx: &Receiver<Message>,
    finish: &Receiver<Finish>,
    stop: &StopSignal,
) -> Result<(), StoreError> {
    let w = &mut writer;
    let mut failed: Option<StoreError> = None;
    let mut approach = Approach::default();
    loop {
        let message = match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(m) => Some(m),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if failed.is_some() {
            if matches!(message, Some(Message::End { .. })) {
                break;
            }
            continue;
        }
        let result = match message {
            Some(Message::End { .. }) => break,
            Some(Message::Cycle(frame)) => {
                approach.on_frame(w, &frame);
                let reading = frame.confirmation.map_or(Ok(()), |c| {
                    w.reading(RecordedReading {
                        t_s: c.t,
                        impedance_ohm: c.value.magnitude_ohm(),
                        verdict: c.verdict,
                    })
                });
                reading.and_then(|()| match frame.sample {
                    Some(s) => w.push(RecordedSample {
                        t_s: s.t,
                        depth_mm: frame.depth.map(|d| d * 1e3),
                        fz_n: s.wrench.force[2],
                        phase: Some(s.phase.as_str().into()),
                        fx_n: Some(s.wrench.force[0]),
                        fy_n: Some(s.wrench.force[1]),
                        tx_nmm: Some(s.wrench.torque[0] * 1e3),
                        ty_nmm: Some(s.wrench.torque[1] * 1e3),
                        tz_nmm: Some(s.wrench.torque[2] * 1e3),
                        axis_mm: frame.position.map(|p| p * 1e3),
                        command_mm_s: Some(frame.command.velocity() * 1e3),
                    }),
                    None => w.tick(),
                })
            }
            Some(Message::Event(e)) => w.event(&Event::of(&e)),
            None => w.tick(),
        };
        if let Err(e) = result {
            // Stop the feed at once (operator stop); say so at the end.
            stop.request();
            failed = Some(e);
        }
    }
    if let Some(e) = failed {
        return Err(e);
    }
    w.flush()?;
    match finish.recv() {
        Ok(f) => writer.finish(f.outcome, Some(&f.summary)),
        Err(_) => Ok(()), // the front-end went away: the trial stays `interrupted`
    }
}

/// The samples recorded before the skin's contact, whose depth (negative: above the skin) is
/// known only once the contact is: their axis positions, until the first frame that gives the
/// feed past contact and the depth (depth = feed x sin(pitch), so the contact's position and the
/// pitch's sine follow), then their depths are set, as `trace.csv` has them.
#[derive(Debug, Default)]
struct Approach {
    /// (seq, axis position in m) of the samples recorded without a depth.
    samples: Vec<(i64, f64)>,
    /// Whether the depths were set (after that, every frame carries its depth).
    done: bool,
}

impl Approach {
    fn on_frame(&mut self, w: &mut TrialWriter<'_>, frame: &vena_control::CycleFrame) {
        if self.done {
            return;
        }
        match (frame.depth, frame.feed, frame.position) {
            (None, _, Some(position)) if frame.sample.is_some() => {
                self.samples.push((w.next_seq(), position));
            }
            (Some(depth), Some(feed), Some(position)) if feed.abs() > 1e-9 => {
                let sin_pitch = depth / feed;
                let contact = position - feed;
                w.set_depths(
                    self.samples
                        .drain(..)
                        .map(|(seq, p)| (seq, (p - contact) * sin_pitch * 1e3)),
                );
                self.done = true;
            }
            _ => {}
        }
    }
}

/// The store's name for a closed-loop outcome. One exhaustive match: an outcome added to
/// vena-control is a compile error here, not a name the store cannot read back.
pub fn trial_outcome(outcome: Outcome) -> TrialOutcome {
    match outcome {
        Outcome::Success => TrialOutcome::Success,
        Outcome::FalseStop => TrialOutcome::FalseStop,
        Outcome::BackWall => TrialOutcome::BackWall,
        Outcome::Miss => TrialOutcome::Miss,
        Outcome::Overforce => TrialOutcome::Overforce,
        Outcome::Fault => TrialOutcome::Fault,
        Outcome::Unconfirmed => TrialOutcome::Unconfirmed,
    }
}
