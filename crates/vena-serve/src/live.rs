//! The live view of a trial: the runner's telemetry, decimated for the display, fanned out to
//! every open page. The control loop only ever `try_send`s to its lossy observer channel
//! ([`vena_control::Observers::subscribe`]); a forwarder thread reads it and broadcasts. The
//! broadcast keeps the last [`BROADCAST_CAPACITY`] events: a client that falls further behind
//! skips what it missed (it never holds anyone up), and a new client first gets the trial's
//! events so far.

use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex, PoisonError};

use serde::Serialize;
use tokio::sync::broadcast;
use vena_control::{CycleFrame, Message};
use vena_store::{Event, TrialMetrics};

/// Messages the display's observer channel holds (4 s of a 1 kHz loop): when the forwarder
/// falls that far behind, the runner drops for it, and counts.
pub const OBSERVER_CAPACITY: usize = 4096;

/// Events the broadcast keeps for clients that are behind.
pub const BROADCAST_CAPACITY: usize = 1024;

/// The display's sample period, in s of trial time (default: 0.01, so 100 samples/s at most
/// reach a page from any sensor rate; at 1 kHz, one sample in ten).
pub const DISPLAY_PERIOD_S: f64 = 0.01;

/// One Server-Sent Event: its kind (`sample`, `reading`, `event`, `end`) and its JSON data.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveEvent {
    /// `sample`, `reading` (the confirmation channel's), `event` or `end`.
    pub kind: &'static str,
    /// The data, JSON.
    pub data: String,
}

impl LiveEvent {
    /// The trial's end.
    pub fn end(end: &LiveEnd) -> Arc<LiveEvent> {
        Self::of("end", end)
    }

    fn of(kind: &'static str, data: &impl Serialize) -> Arc<LiveEvent> {
        // Numbers as the record keeps them (`vena_store::numbers`).
        Arc::new(LiveEvent {
            kind,
            data: vena_store::echoed(data)
                .map(|v| v.to_string())
                .unwrap_or_default(),
        })
    }
}

/// The data of a trial's `end`: its summary as the record keeps it, and how the console saw it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveEnd {
    /// The trial's id.
    pub id: i64,
    /// The summary (the record's `metrics`), its keys beside these.
    #[serde(flatten)]
    pub metrics: TrialMetrics,
    /// Whether the trial is recorded whole.
    pub recorded: bool,
    /// Why it is not, if it is not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_error: Option<String>,
    /// The wall-clock time the trial took, in s (a trial of the console only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_s: Option<f64>,
    /// The trial's own time at its end, in s (a trial of the console only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trial_s: Option<f64>,
}

/// A sample as the page plots it (decimated: [`DISPLAY_PERIOD_S`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveSample {
    /// When, in s.
    pub t_s: f64,
    /// Axial force, in N.
    pub fz_n: f64,
    /// Force across the needle, x, in N.
    pub fx_n: f64,
    /// Force across the needle, y, in N.
    pub fy_n: f64,
    /// Feed past skin contact, in mm, once the skin was touched.
    pub feed_mm: Option<f64>,
    /// The tip's vertical depth, in mm, once the skin was touched.
    pub depth_mm: Option<f64>,
    /// The controller's phase.
    pub phase: &'static str,
}

/// A reading of the confirmation channel as the page shows it (each one: the channel reads at
/// most 100 times a second, the display's rate): SSE kind `reading`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveReading {
    /// When it was measured, in s.
    pub t_s: f64,
    /// The tip's impedance, in ohm (none for an over-range reading or a flashback level).
    pub impedance_ohm: Option<f64>,
    /// What it says: blood, tissue or unknown.
    pub verdict: vena_control::Verdict,
}

impl LiveReading {
    fn of(c: &vena_control::LoggedConfirmation) -> Self {
        Self {
            t_s: c.t,
            impedance_ohm: c.value.magnitude_ohm(),
            verdict: c.verdict,
        }
    }
}

#[derive(Debug, Default)]
struct Replay {
    events: Vec<Arc<LiveEvent>>,
    ended: bool,
}

/// The fan-out of one trial's live events.
#[derive(Debug)]
pub struct Hub {
    tx: broadcast::Sender<Arc<LiveEvent>>,
    replay: Mutex<Replay>,
}

impl Default for Hub {
    fn default() -> Self {
        Self {
            tx: broadcast::channel(BROADCAST_CAPACITY).0,
            replay: Mutex::default(),
        }
    }
}

/// What a new client of a [`Hub`] gets: the trial's events so far (with its end, if it
/// ended), then the live ones.
#[derive(Debug)]
pub struct Subscription {
    /// The trial's `event`s so far, and its `end` if it ended.
    pub replay: Vec<Arc<LiveEvent>>,
    /// The live events, if the trial goes on.
    pub live: Option<broadcast::Receiver<Arc<LiveEvent>>>,
}

impl Hub {
    /// Sends `event` to every client, never waiting; trial events and the end are kept for
    /// later clients.
    pub fn send(&self, event: Arc<LiveEvent>) {
        let mut replay = self.replay.lock().unwrap_or_else(PoisonError::into_inner);
        match event.kind {
            "sample" | "reading" => {}
            "end" => {
                replay.ended = true;
                replay.events.push(Arc::clone(&event));
            }
            _ => replay.events.push(Arc::clone(&event)),
        }
        // No receiver is not an error: nobody is watching.
        let _ = self.tx.send(event);
    }

    /// The clients watching live.
    pub fn clients(&self) -> usize {
        self.tx.receiver_count()
    }

    /// A new client.
    pub fn subscribe(&self) -> Subscription {
        let replay = self.replay.lock().unwrap_or_else(PoisonError::into_inner);
        Subscription {
            replay: replay.events.clone(),
            live: (!replay.ended).then(|| self.tx.subscribe()),
        }
    }
}

/// Reads the display's observer channel until the trial's end, and sends its events and one
/// sample per [`DISPLAY_PERIOD_S`] of trial time to `hub`; the end's time in s, if it came.
pub fn forward(rx: &Receiver<Message>, hub: &Hub) -> Option<f64> {
    let mut next_sample_t = f64::NEG_INFINITY;
    while let Ok(message) = rx.recv() {
        match message {
            Message::Cycle(frame) => {
                if let Some(data) = sample(&frame, &mut next_sample_t) {
                    hub.send(LiveEvent::of("sample", &data));
                }
                if let Some(c) = frame.confirmation {
                    hub.send(LiveEvent::of("reading", &LiveReading::of(&c)));
                }
            }
            Message::Event(e) => hub.send(LiveEvent::of("event", &Event::of(&e))),
            Message::End { t, .. } => return Some(t),
        }
    }
    None
}

/// A frame's sample as the page plots it, if it carries one due for display.
fn sample(frame: &CycleFrame, next_t: &mut f64) -> Option<LiveSample> {
    let s = frame.sample?;
    if s.t < *next_t {
        return None;
    }
    *next_t = s.t + DISPLAY_PERIOD_S;
    let [fx, fy, fz] = s.wrench.force;
    Some(LiveSample {
        t_s: s.t,
        fz_n: fz,
        fx_n: fx,
        fy_n: fy,
        feed_mm: frame.feed.map(|f| f * 1e3),
        depth_mm: frame.depth.map(|d| d * 1e3),
        phase: frame.phase.as_str(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;
    use serde_json::json;

    fn sample(i: usize) -> Arc<LiveEvent> {
        LiveEvent::of("sample", &json!({ "t_s": i }))
    }

    #[test]
    fn a_client_that_never_reads_lags_and_holds_nobody_up() {
        let hub = Hub::default();
        let stalled = hub.subscribe();
        let mut reader = hub.subscribe().live.unwrap();
        for i in 0..10 * BROADCAST_CAPACITY {
            hub.send(sample(i));
            assert_eq!(reader.try_recv().unwrap().data, sample(i).data);
        }
        let mut stalled = stalled.live.unwrap();
        assert!(matches!(
            stalled.try_recv(),
            Err(broadcast::error::TryRecvError::Lagged(_))
        ));
        // After the lag, it goes on with the newest events kept.
        assert!(stalled.try_recv().is_ok());
    }

    #[test]
    fn a_late_client_gets_the_events_so_far_and_the_end() {
        let hub = Hub::default();
        hub.send(sample(0));
        hub.send(LiveEvent::of(
            "event",
            &Event::Contact {
                t_s: 0.1,
                axis_mm: 2.0,
            },
        ));
        let sub = hub.subscribe();
        assert_eq!(sub.replay.len(), 1);
        assert!(sub.live.is_some());
        hub.send(LiveEvent::end(&LiveEnd {
            id: 1,
            metrics: TrialMetrics::empty(),
            recorded: true,
            record_error: None,
            wall_s: None,
            trial_s: None,
        }));
        let after = hub.subscribe();
        assert_eq!(
            after.replay.iter().map(|e| e.kind).collect::<Vec<_>>(),
            ["event", "end"]
        );
        assert!(after.live.is_none());
    }
}
