//! The node's own topics, under its prefix (default `/vena`), all `std_msgs/msg/...`:
//!
//! | topic | type | QoS | what |
//! |---|---|---|---|
//! | `/vena/state` | `String` | reliable, keep last 10 | one JSON document per 20 ms of trial and per phase change: `t_s`, `phase`, `force_n`, `position_mm`, `velocity_mm_s`, `command_mm_s` |
//! | `/vena/events` | `String` | reliable, keep last 10 | one JSON document per trial event, the record's [`vena_record::Event`]: `kind` (`phase`, `contact`, `detection`, `stop`, `rest`, `abort`, `end`), `t_s`, and its fields (`axis_mm`, `reason` ...) |
//! | `/vena/start` | `Empty` | reliable | starts a trial (when none is running) |
//! | `/vena/stop` | `Empty` | reliable | the operator's stop: the supervisor stops the feed |
//!
//! Times are in s from the trial's start.

use std::sync::mpsc::Receiver;
use std::thread::JoinHandle;

use rustdds::DomainParticipant;
use rustdds::no_key::{DataReader, DataWriter};
use vena_control::Message;
use vena_record::Event;

use crate::Ros2Error;
use crate::devices::{reader, writer};
use crate::msg::{Empty, StringMsg};
use crate::topics::{Topics, command_qos};

/// Trial time between two state messages, in s.
const STATE_PERIOD: f64 = 0.02;

/// One `/vena/state` message (50 Hz, and on each phase change), as JSON.
#[derive(serde::Serialize)]
struct StateMessage {
    /// Trial time, in s.
    t_s: f64,
    /// The controller's phase.
    phase: &'static str,
    /// The cycle's axial force, in N, if a fresh sample came.
    force_n: Option<f64>,
    /// The feed axis's position, in mm, if it answered.
    position_mm: Option<f64>,
    /// The feed axis's velocity, in mm/s, if it answered.
    velocity_mm_s: Option<f64>,
    /// The velocity commanded, in mm/s.
    command_mm_s: f64,
}

/// The node's state and event publishers and its start subscription.
pub struct NodeTopics {
    state: DataWriter<StringMsg>,
    events: DataWriter<StringMsg>,
    start: DataReader<Empty>,
}

impl std::fmt::Debug for NodeTopics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeTopics").finish_non_exhaustive()
    }
}

impl NodeTopics {
    /// The node's topics under `topics.node`.
    ///
    /// # Errors
    /// [`Ros2Error`]: a bad prefix, or DDS refused.
    pub fn open(participant: &DomainParticipant, topics: &Topics) -> Result<Self, Ros2Error> {
        let qos = command_qos();
        Ok(Self {
            state: writer(participant, &topics.node_topic("state"), &qos)?,
            events: writer(participant, &topics.node_topic("events"), &qos)?,
            start: reader(participant, &topics.node_topic("start"), &qos)?,
        })
    }

    /// Whether a start request came since the last call.
    pub fn take_start(&mut self) -> bool {
        let mut any = false;
        for _ in 0..64 {
            match self.start.take_next_sample() {
                Ok(Some(_)) => any = true,
                _ => break,
            }
        }
        any
    }
}

fn mm(m: f64) -> f64 {
    m * 1e3
}

/// Publishes a trial's messages from `rx` (an observer of the runner) on the node's state and
/// events topics, on its own thread, until the trial's end; gives the topics back then.
///
/// # Errors
/// The thread could not be started.
pub fn publish_trial(
    topics: NodeTopics,
    rx: Receiver<Message>,
) -> std::io::Result<JoinHandle<NodeTopics>> {
    std::thread::Builder::new()
        .name("ros2-telemetry".into())
        .spawn(move || {
            let send = |w: &DataWriter<StringMsg>, data: String| {
                // A state message lost is not the trial's business: the runner decides.
                let _ = w.write(StringMsg { data }, None);
            };
            let event = |e: &Event| serde_json::to_string(e).unwrap_or_default();
            let mut next_state = 0.0;
            let mut phase = None;
            for message in rx {
                match message {
                    Message::Event(e) => send(&topics.events, event(&Event::of(&e))),
                    Message::Cycle(f) => {
                        if f.t < next_state && phase == Some(f.phase) {
                            continue;
                        }
                        next_state = f.t + STATE_PERIOD;
                        phase = Some(f.phase);
                        send(
                            &topics.state,
                            serde_json::to_string(&StateMessage {
                                t_s: f.t,
                                phase: f.phase.as_str(),
                                force_n: f.sample.map(|s| s.wrench.force[2]),
                                position_mm: f.position.map(mm),
                                velocity_mm_s: f.velocity.map(mm),
                                command_mm_s: mm(f.command.velocity()),
                            })
                            .unwrap_or_default(),
                        );
                    }
                    Message::End { t, phase } => {
                        send(&topics.events, event(&Event::end(t, phase)));
                        break;
                    }
                }
            }
            topics
        })
}
