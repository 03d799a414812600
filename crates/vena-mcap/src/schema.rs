//! The `jsonschema` schemas of the channels: what Foxglove and Lichtblick read to list a
//! message's fields (and their units, in the descriptions) for plotting.

use std::io::{Seek, Write};

/// `/vena/wrench`: the force on the needle at one sample.
pub const WRENCH: &str = r#"{
  "title": "vena.Wrench",
  "description": "One sample of the force sensor on the needle's hub, in the sensor's frame (z along the needle). The axes other than fz_n are there when the trial recorded them (a live run).",
  "type": "object",
  "properties": {
    "t_s": { "type": "number", "description": "Time on the trial's clock, in s" },
    "fx_n": { "type": "number", "description": "Force across the needle, x, in N" },
    "fy_n": { "type": "number", "description": "Force across the needle, y, in N" },
    "fz_n": { "type": "number", "description": "Axial force along the needle, resistance positive, in N" },
    "tx_nmm": { "type": "number", "description": "Torque about x, in N mm" },
    "ty_nmm": { "type": "number", "description": "Torque about y, in N mm" },
    "tz_nmm": { "type": "number", "description": "Torque about the needle's axis, in N mm" }
  },
  "required": ["t_s", "fz_n"]
}"#;

/// `/vena/feed`: where the needle's tip is at one sample.
pub const FEED: &str = r#"{
  "title": "vena.Feed",
  "description": "Where the needle is at one sample, and the feed commanded; each field when the trial recorded it.",
  "type": "object",
  "properties": {
    "t_s": { "type": "number", "description": "Time on the trial's clock, in s" },
    "depth_mm": { "type": "number", "description": "Vertical depth of the tip below the skin's surface (negative above it), in mm" },
    "axis_mm": { "type": "number", "description": "The feed axis's position, in mm" },
    "command_mm_s": { "type": "number", "description": "Feed velocity commanded through the safety supervisor, in mm/s (0: stop; negative: withdraw)" }
  },
  "required": ["t_s"]
}"#;

/// `/vena/phase`: the controller's phase, from this time on.
pub const PHASE: &str = r#"{
  "title": "vena.Phase",
  "description": "The insertion controller's phase, from this time until the next message.",
  "type": "object",
  "properties": {
    "t_s": { "type": "number", "description": "Time on the trial's clock, in s" },
    "phase": { "type": "string", "description": "positioning, tare, approach, insertion, advance, stopping, hold, withdraw, done or aborted" }
  },
  "required": ["t_s", "phase"]
}"#;

/// `/vena/events`: one of the trial's events.
pub const EVENT: &str = r#"{
  "title": "vena.Event",
  "description": "One event of the trial, as `vena trials show` lists it (the record's event: docs/record.md).",
  "type": "object",
  "properties": {
    "t_s": { "type": "number", "description": "Time on the trial's clock, in s" },
    "kind": { "type": "string", "description": "contact, detection, stop, rest or abort" },
    "axis_mm": { "type": "number", "description": "contact, detection, rest: the feed axis's position, in mm" },
    "force_n": { "type": "number", "description": "detection: the force the detector compared, in N" },
    "peak_force_n": { "type": "number", "description": "detection: the peak the drop was measured from, in N" },
    "peak_t_s": { "type": "number", "description": "detection: when the peak was, in s" },
    "drop_pct": { "type": "number", "description": "detection: the drop from the peak, in percent" },
    "reason": { "type": "object", "description": "stop, abort: why, its `kind` (vessel_entered, force_limit ...) and details" }
  },
  "required": ["t_s", "kind"]
}"#;

/// `/vena/impedance`: one reading of the confirmation channel at the needle's tip.
pub const IMPEDANCE: &str = r#"{
  "title": "vena.Impedance",
  "description": "One reading of the second channel, the bio-impedance at the needle's tip (docs/detection.md), and what it says.",
  "type": "object",
  "properties": {
    "t_s": { "type": "number", "description": "When it was measured, on the trial's clock, in s" },
    "impedance_ohm": { "type": "number", "description": "The impedance's magnitude at the tip, in ohm (absent for an over-range reading: the tip in air, a lead off; or a flashback detector's level)" },
    "verdict": { "type": "string", "description": "blood, tissue or unknown" }
  },
  "required": ["t_s", "verdict"]
}"#;

/// The schema ids in a file being written.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ids {
    pub wrench: u16,
    pub feed: u16,
    pub phase: u16,
    pub event: u16,
    pub impedance: u16,
    pub frame_transforms: u16,
    pub robot_description: u16,
}

impl Ids {
    /// Adds the schemas to `writer`.
    pub(crate) fn add<W: Write + Seek>(
        writer: &mut mcap::Writer<W>,
    ) -> Result<Self, mcap::McapError> {
        let mut add =
            |name: &str, text: &str| writer.add_schema(name, "jsonschema", text.as_bytes());
        Ok(Self {
            wrench: add("vena.Wrench", WRENCH)?,
            feed: add("vena.Feed", FEED)?,
            phase: add("vena.Phase", PHASE)?,
            event: add("vena.Event", EVENT)?,
            impedance: add("vena.Impedance", IMPEDANCE)?,
            frame_transforms: add("foxglove.FrameTransforms", crate::frames::FRAME_TRANSFORMS)?,
            robot_description: add("std_msgs/msg/String", crate::frames::ROBOT_DESCRIPTION)?,
        })
    }
}
