//! Recorded trials as MCAP files, the format Foxglove and Lichtblick open.
//!
//! A trial becomes five channels of JSON messages (six with a confirmation channel), each with
//! a `jsonschema` schema ([`schema`]), so both viewers plot any field, and the robot's URDF:
//!
//! | topic | one message per | fields |
//! |---|---|---|
//! | `/vena/wrench` | sample | `t_s`, `fx_n`, `fy_n`, `fz_n`, `tx_nmm`, `ty_nmm`, `tz_nmm` |
//! | `/vena/feed` | sample with a depth or an axis position | `t_s`, `depth_mm`, `axis_mm`, `command_mm_s` |
//! | `/vena/phase` | change of the controller's phase | `t_s`, `phase` |
//! | `/vena/events` | event (contact, detection, stop, rest, abort) | the record's event: `kind`, `t_s` and its fields (`axis_mm`, `reason` ...) |
//! | `/vena/impedance` | reading of the confirmation channel (a trial with one) | `t_s`, `impedance_ohm`, `verdict` |
//! | `/vena/tf` | sample | `foxglove.FrameTransforms`: the robot's frames, the stages at the planned pose and the feed at the sample's axis position ([`frames`]) |
//! | `/robot_description` | file (one message, log time 0) | `std_msgs/msg/String`: the URDF, also attached as `robot.urdf` |
//!
//! A field is in a message when the store has it for that sample: a live trial (`vena run`)
//! records the whole wrench, the axis position and the velocity commanded; a cohort's attempt
//! the axial force, the depth and the axis position; an imported trace its columns. Each
//! message's `log_time` (and `publish_time`) is its `t_s`
//! on the trial's own clock, in ns. A trial whose clock starts before 0 (an imported trace) is
//! shifted so its first time is 0, and the shift is written in its metadata
//! (`log_time_offset_s`); the `t_s` fields keep the recorded values. A metadata record
//! `vena.trial` holds the trial as `vena trials show --json` prints it (the configuration and
//! the metrics as JSON text), less its events, which are messages.
//!
//! A file of several trials ([`write_trials`]) puts each trial on its own topics
//! (`/vena/trial/ID/wrench`, ...): every trial keeps its own clock, and a Plot panel overlays
//! them. The values are the store's, written by `serde_json` as `vena trials export --json`
//! writes them (the shortest text that reads back as the same number).
//!
//! The file is not compressed (the crate is built without zstd and lz4, which build C
//! libraries); its chunks are indexed, so a viewer seeks in it.

pub mod frames;
pub mod schema;

use std::collections::BTreeMap;
use std::io::{Cursor, Seek, Write};

use mcap::records::{MessageHeader, Metadata};
use vena_store::{RecordedSample, Store, StoreError, TrialSummary};

/// The name of the metadata record of each trial.
pub const TRIAL_METADATA: &str = "vena.trial";

/// What can go wrong exporting trials.
#[derive(Debug, thiserror::Error)]
pub enum McapExportError {
    /// Reading the store failed (or a trial is not in it).
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Writing the MCAP file failed.
    #[error("writing the MCAP file")]
    Mcap(#[from] mcap::McapError),
    /// The store holds no trial (`--all` of an empty store).
    #[error("the database holds no trial to export")]
    NoTrials,
    /// The built-in URDF does not parse (a broken build).
    #[error("the robot's URDF: {0}")]
    Urdf(String),
}

impl McapExportError {
    /// Whether the user's input is at fault: a trial id not in the store, a `--db` that is not
    /// a vena database, an empty store given to export.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Store(e) => e.is_bad_input(),
            Self::NoTrials => true,
            Self::Mcap(_) | Self::Urdf(_) => false,
        }
    }
}

/// One trial as an MCAP file, on the topics `/vena/wrench`, `/vena/feed`, `/vena/phase` and
/// `/vena/events`.
pub fn write_trial(store: &Store, id: i64) -> Result<Vec<u8>, McapExportError> {
    let mut file = Exporter::new(Cursor::new(Vec::new()))?;
    file.trial(store, id, "/vena")?;
    Ok(file.finish()?.into_inner())
}

/// Several trials as one MCAP file, each on its own topics (`/vena/trial/ID/wrench`, ...).
/// An empty list is [`McapExportError::NoTrials`].
pub fn write_trials(store: &Store, ids: &[i64]) -> Result<Vec<u8>, McapExportError> {
    if ids.is_empty() {
        return Err(McapExportError::NoTrials);
    }
    let mut file = Exporter::new(Cursor::new(Vec::new()))?;
    for &id in ids {
        file.trial(store, id, &format!("/vena/trial/{id}"))?;
    }
    Ok(file.finish()?.into_inner())
}

/// The topic of channel `name` under `prefix`.
pub fn topic(prefix: &str, name: &str) -> String {
    format!("{prefix}/{name}")
}

/// An MCAP file being written: the schemas and the robot once, channels per trial.
struct Exporter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: schema::Ids,
    /// The robot whose frames each sample gets.
    urdf: vena_control::urdf::Urdf,
}

/// A channel and the sequence number of its next message.
struct Channel {
    id: u16,
    sequence: u32,
}

impl<W: Write + Seek> Exporter<W> {
    fn new(w: W) -> Result<Self, McapExportError> {
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("vena ", env!("CARGO_PKG_VERSION")))
            .create(w)?;
        let schemas = schema::Ids::add(&mut writer)?;
        let mut file = Self {
            writer,
            schemas,
            urdf: vena_control::urdf::Urdf::paper_robot()
                .map_err(|e| McapExportError::Urdf(e.to_string()))?,
        };
        file.robot_description()?;
        Ok(file)
    }

    /// The URDF, as an attachment and on `/robot_description` at log time 0.
    fn robot_description(&mut self) -> Result<(), mcap::McapError> {
        let urdf = vena_control::urdf::PAPER_ROBOT_URDF;
        self.writer.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: frames::URDF_ATTACHMENT.into(),
            media_type: "application/xml".into(),
            data: std::borrow::Cow::Borrowed(urdf.as_bytes()),
        })?;
        let mut channel = self.channel(self.schemas.robot_description, "/robot_description")?;
        self.message(&mut channel, 0, &frames::StringMessage { data: urdf })
    }

    fn channel(&mut self, schema: u16, topic: &str) -> Result<Channel, mcap::McapError> {
        let id = self
            .writer
            .add_channel(schema, topic, "json", &BTreeMap::new())?;
        Ok(Channel { id, sequence: 0 })
    }

    fn message(
        &mut self,
        channel: &mut Channel,
        log_time: u64,
        message: &impl serde::Serialize,
    ) -> Result<(), mcap::McapError> {
        let header = MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time,
            publish_time: log_time,
        };
        channel.sequence = channel.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(
            &header,
            serde_json::to_string(message)
                .unwrap_or_default()
                .as_bytes(),
        )
    }

    /// Writes trial `id` on the topics under `prefix`, with its metadata record.
    fn trial(&mut self, store: &Store, id: i64, prefix: &str) -> Result<(), McapExportError> {
        let summary = store.show(id)?;
        let samples = store.samples(id)?;
        let clock = Clock::of(&samples, &summary);
        self.writer.write_metadata(&Metadata {
            name: TRIAL_METADATA.into(),
            metadata: metadata(&summary, prefix, clock.offset_s),
        })?;
        let s = self.schemas;
        let mut wrench = self.channel(s.wrench, &topic(prefix, "wrench"))?;
        let mut feed = self.channel(s.feed, &topic(prefix, "feed"))?;
        let mut phase = self.channel(s.phase, &topic(prefix, "phase"))?;
        let mut events_channel = self.channel(s.event, &topic(prefix, "events"))?;
        let mut tf = self.channel(s.frame_transforms, &topic(prefix, "tf"))?;
        let stages = frames::planned_joints(&summary.config);
        let mut feed_m = 0.0;
        let mut events = summary.events.iter().peekable();
        let mut last_phase: Option<&str> = None;
        for sample in &samples {
            // The events up to this sample come first, so the file is in time order.
            while let Some(e) = events.next_if(|e| e.t_s() <= sample.t_s) {
                self.message(&mut events_channel, clock.ns(e.t_s()), e)?;
            }
            let t = clock.ns(sample.t_s);
            let s = sample;
            let message = fields(
                s.t_s,
                &[
                    ("fx_n", s.fx_n),
                    ("fy_n", s.fy_n),
                    ("fz_n", Some(s.fz_n)),
                    ("tx_nmm", s.tx_nmm),
                    ("ty_nmm", s.ty_nmm),
                    ("tz_nmm", s.tz_nmm),
                ],
            );
            self.message(&mut wrench, t, &message)?;
            let position = [
                ("depth_mm", s.depth_mm),
                ("axis_mm", s.axis_mm),
                ("command_mm_s", s.command_mm_s),
            ];
            if position.iter().any(|(_, v)| v.is_some()) {
                self.message(&mut feed, t, &fields(s.t_s, &position))?;
            }
            feed_m = s.axis_mm.map_or(feed_m, |mm| mm * 1e-3);
            let robot = frames::transforms(&self.urdf, stages, feed_m);
            self.message(&mut tf, t, &frames::message(&robot, t))?;
            if let Some(p) = sample.phase.as_deref()
                && last_phase != Some(p)
            {
                self.message(
                    &mut phase,
                    t,
                    &PhaseMessage {
                        t_s: sample.t_s,
                        phase: p,
                    },
                )?;
                last_phase = Some(p);
            }
        }
        for e in events {
            self.message(&mut events_channel, clock.ns(e.t_s()), e)?;
        }
        self.impedance(store, id, prefix, clock)
    }

    /// The trial's readings of its confirmation channel on `PREFIX/impedance`, each as the
    /// record keeps it (no channel without a reading).
    fn impedance(
        &mut self,
        store: &Store,
        id: i64,
        prefix: &str,
        clock: Clock,
    ) -> Result<(), McapExportError> {
        let readings = store.readings(id)?;
        if readings.is_empty() {
            return Ok(());
        }
        let mut channel = self.channel(self.schemas.impedance, &topic(prefix, "impedance"))?;
        for r in &readings {
            self.message(&mut channel, clock.ns(r.t_s), r)?;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<W, mcap::McapError> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}

/// A message of `t_s` and the fields given that have a value.
fn fields(t_s: f64, values: &[(&str, Option<f64>)]) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    map.insert("t_s".into(), t_s.into());
    for (name, value) in values {
        if let Some(v) = value {
            map.insert((*name).into(), (*v).into());
        }
    }
    serde_json::Value::Object(map)
}

/// A trial's clock as log times: t_s plus the offset that makes its earliest time 0 when it
/// starts before 0.
#[derive(Clone, Copy, Debug)]
struct Clock {
    offset_s: f64,
}

impl Clock {
    fn of(samples: &[RecordedSample], summary: &TrialSummary) -> Self {
        let earliest = samples
            .iter()
            .map(|s| s.t_s)
            .chain(summary.events.iter().map(vena_store::Event::t_s))
            .fold(0.0_f64, f64::min);
        Self {
            offset_s: if earliest < 0.0 { -earliest } else { 0.0 },
        }
    }

    /// The log time, in ns, of `t_s` (the store's times are finite and within a day of 0).
    fn ns(self, t_s: f64) -> u64 {
        ((t_s + self.offset_s) * 1e9).round().max(0.0) as u64
    }
}

/// The trial's metadata record: each field of `trials show --json` but its events, text as
/// text and anything else (numbers, the configuration, the metrics) as JSON text; with the
/// topic prefix and the log-time offset.
fn metadata(summary: &TrialSummary, prefix: &str, offset_s: f64) -> BTreeMap<String, String> {
    let mut map = BTreeMap::new();
    if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(summary) {
        for (key, value) in fields {
            if key == "events" || value.is_null() {
                continue;
            }
            let text = match value {
                serde_json::Value::String(s) => s,
                other => other.to_string(),
            };
            map.insert(key, text);
        }
    }
    map.insert("topic_prefix".into(), prefix.into());
    map.insert("log_time_offset_s".into(), offset_s.to_string());
    map
}

/// A message of the phase channel: the phase entered, and when, in s.
#[derive(serde::Serialize)]
struct PhaseMessage<'a> {
    t_s: f64,
    phase: &'a str,
}
