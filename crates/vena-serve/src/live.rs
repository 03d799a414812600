//! The live view of a trial: the runner's telemetry, decimated for the display, fanned out to
//! every open page. The control loop only ever `try_send`s to its lossy observer channel
//! ([`vena_control::Observers::subscribe`]); a forwarder thread reads it and broadcasts. The
//! broadcast keeps the last [`BROADCAST_CAPACITY`] events: a client that falls further behind
//! skips what it missed (it never holds anyone up), and a new client first gets the trial's
//! events so far.

use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex, PoisonError};

use serde_json::json;
use tokio::sync::broadcast;
use vena_control::{CycleFrame, Message, TrialEvent};

/// Messages the display's observer channel holds (4 s of a 1 kHz loop): when the forwarder
/// falls that far behind, the runner drops for it, and counts.
pub const OBSERVER_CAPACITY: usize = 4096;

/// Events the broadcast keeps for clients that are behind.
pub const BROADCAST_CAPACITY: usize = 1024;

/// The display's sample period, in s of trial time (default: 0.01, so 100 samples/s at most
/// reach a page from any sensor rate; at 1 kHz, one sample in ten).
pub const DISPLAY_PERIOD_S: f64 = 0.01;

/// One Server-Sent Event: its kind (`sample`, `event`, `end`) and its JSON data.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveEvent {
    /// `sample`, `event` or `end`.
    pub kind: &'static str,
    /// The data, JSON.
    pub data: String,
}

impl LiveEvent {
    fn new(kind: &'static str, data: &serde_json::Value) -> Arc<LiveEvent> {
        // Numbers as the record keeps them (`vena_store::numbers`).
        let mut data = data.clone();
        vena_store::echo_json(&mut data);
        Arc::new(LiveEvent {
            kind,
            data: data.to_string(),
        })
    }

    /// The trial's end.
    pub fn end(data: &serde_json::Value) -> Arc<LiveEvent> {
        Self::new("end", data)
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
            "sample" => {}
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
                if let Some(data) = sample_json(&frame, &mut next_sample_t) {
                    hub.send(LiveEvent::new("sample", &data));
                }
            }
            Message::Event(e) => hub.send(LiveEvent::new("event", &event_json(&e))),
            Message::End { t, .. } => return Some(t),
        }
    }
    None
}

/// A frame's sample as the page plots it, if it carries one due for display.
fn sample_json(frame: &CycleFrame, next_t: &mut f64) -> Option<serde_json::Value> {
    let s = frame.sample?;
    if s.t < *next_t {
        return None;
    }
    *next_t = s.t + DISPLAY_PERIOD_S;
    let [fx, fy, fz] = s.wrench.force;
    Some(json!({
        "t_s": s.t,
        "fz_n": fz,
        "fx_n": fx,
        "fy_n": fy,
        "feed_mm": frame.feed.map(|f| f * 1e3),
        "depth_mm": frame.depth.map(|d| d * 1e3),
        "phase": frame.phase.as_str(),
    }))
}

/// A trial event as JSON: its kind, its time in s, and what it carries (in domain units).
pub fn event_json(e: &TrialEvent) -> serde_json::Value {
    match *e {
        TrialEvent::Phase { t, phase } => {
            json!({ "kind": "phase", "t_s": t, "phase": phase.as_str() })
        }
        TrialEvent::Contact(c) => {
            json!({ "kind": "contact", "t_s": c.t, "axis_mm": c.position * 1e3 })
        }
        TrialEvent::Detection { event, position } => json!({
            "kind": "detection",
            "t_s": event.t_s,
            "axis_mm": position * 1e3,
            "force_n": event.force_n,
            "peak_force_n": event.peak_force_n,
            "peak_t_s": event.peak_t_s,
            "drop_pct": event.drop_pct,
        }),
        TrialEvent::Stop { t, reason } => {
            json!({ "kind": "stop", "t_s": t, "reason": reason.name(), "detail": reason })
        }
        TrialEvent::Rest(r) => json!({ "kind": "rest", "t_s": r.t, "axis_mm": r.position * 1e3 }),
        TrialEvent::Abort { t, reason } => {
            json!({ "kind": "abort", "t_s": t, "reason": reason.name(), "detail": reason })
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;

    fn sample(i: usize) -> Arc<LiveEvent> {
        LiveEvent::new("sample", &json!({ "t_s": i }))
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
        hub.send(LiveEvent::new("event", &json!({ "kind": "contact" })));
        let sub = hub.subscribe();
        assert_eq!(sub.replay.len(), 1);
        assert!(sub.live.is_some());
        hub.send(LiveEvent::end(&json!({ "outcome": "success" })));
        let after = hub.subscribe();
        assert_eq!(
            after.replay.iter().map(|e| e.kind).collect::<Vec<_>>(),
            ["event", "end"]
        );
        assert!(after.live.is_none());
    }
}
