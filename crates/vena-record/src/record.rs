//! The typed parts of a trial record. A record is written by serializing these and read by
//! deserializing them; one name per field everywhere (docs/record.md).
//!
//! - [`TrialConfig`]: how the trial was set up (`trials.config_json`);
//! - [`Event`]: something that happened once (`events.detail_json`, the SSE `event`, a
//!   `/vena/events` message, the MCAP `events` channel);
//! - [`TrialMetrics`]: how it went, the trial's summary (`trials.metrics_json`, the SSE `end`);
//! - [`LinkMetrics`]: on the devices, how the wire and the loop behaved (in the metrics).

use serde::{Deserialize, Serialize};
use vena_control::{RigConfig, StopReason, SuccessBy, TrialEvent, Verdict};

use crate::names::{EventKind, TrialOutcome};
use crate::stages::{PositioningRecord, StagePoseRecord};

/// How a trial was set up, in domain units. Every trial kind fills what it has: a `run` on the
/// simulated rig its seed, pose and feed; one on the devices their URLs (or topics); a cohort's
/// attempt its subject and attempt; an import its source. Absent fields are left out of the
/// JSON.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialConfig {
    /// The profile's name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// The seed: of the subject (`vena run`: 0 is the profile's nominal subject) or of the
    /// cohort.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// A cohort's subject (0-based).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub subject: Option<u64>,
    /// A cohort subject's attempt (1-based).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attempt: Option<u64>,
    /// The cohort's retries per subject.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub retries: Option<u64>,
    /// On the devices: the sensor's URL (or topic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
    /// On the devices: the feed's URL (or topic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feed: Option<String>,
    /// On the devices: the positioning stages' device (or topic), if the trial drove them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stages: Option<String>,
    /// The entry detector's name (`sudden-drop`, `paper`, ...; never an alias).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector: Option<String>,
    /// The controller's sensor rate, in Hz. Absent only in cohort attempts recorded before
    /// schema 4 (the profile's rate, not recorded then).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// The insertion's pitch, in deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_deg: Option<f64>,
    /// The needle's yaw to the vein, in deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<f64>,
    /// The bevel's roll, in deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll_deg: Option<f64>,
    /// The insertion speed, in mm/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mm_s: Option<f64>,
    /// The feed axis's response time given (`--response-s`), in s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response_s: Option<f64>,
    /// The advance after the entry's detection, (min, max), in mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub advance_mm: Option<[f64; 2]>,
    /// Whether the loop ran paced by the wall clock (always on the devices).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realtime: Option<bool>,
    /// The rig (`--rig FILE`, or the built-in paper robot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rig: Option<RigConfig>,
    /// The vein image the plan was set from (`vena run --target-image`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_image: Option<ImageSite>,
    /// An imported trace's file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

/// The vein image a trial was planned from, and the site chosen in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageSite {
    /// The image's path, as given.
    pub image: String,
    /// The image's SHA-256 (hex), to tell whether the file is still the one planned from.
    pub sha256: String,
    /// The image's scale, in mm per pixel.
    pub mm_per_px: f64,
    /// The site's rank among the image's sites (1: the best).
    pub site_rank: u64,
    /// The site as `vena target` reports it (`vena_vision::Site`, field for field).
    pub site: VeinSite,
    /// The stages' x, in mm.
    pub stage_x_mm: f64,
    /// The stages' y, in mm.
    pub stage_y_mm: f64,
    /// The stages' yaw, in deg.
    pub stage_yaw_deg: f64,
}

/// A puncture site found in a vein image, as `vena target` reports it: `vena_vision::Site`
/// field for field (the record does not link the vision; `vena_runtime::image_plan` copies it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VeinSite {
    /// Column, in px.
    pub x_px: f64,
    /// Row, in px (downwards).
    pub y_px: f64,
    /// Column, in mm from the image's left edge.
    pub x_mm: f64,
    /// Row, in mm from the image's top edge.
    pub y_mm: f64,
    /// The vein's direction over the needle's path, in deg from +x (columns) towards +y
    /// (rows), in [0, 180).
    pub direction_deg: f64,
    /// The vein's narrowest width along the stretch, in mm.
    pub width_mm: f64,
    /// The length of the straight stretch through the site, in mm.
    pub straight_mm: f64,
    /// The length of the unbranched centreline segment the site is on, in mm.
    pub segment_mm: f64,
    /// The largest distance of the stretch's centreline from the needle's line, in mm.
    pub deviation_mm: f64,
    /// The mean vein probability along the needle's line, in [0, 1].
    pub confidence: f64,
    /// Score, in [0, 1]: higher is better.
    pub score: f64,
}

/// Something that happened once in a trial, at `t_s` (s from the controller's start), in
/// domain units: one shape in the store, on SSE, on `/vena/events` and in MCAP.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    /// A phase was entered (live streams only: the record's samples carry their phase).
    Phase {
        /// When, in s.
        t_s: f64,
        /// The phase (`approach`, `insert`, ...).
        phase: String,
    },
    /// The needle touched the skin.
    Contact {
        /// When, in s.
        t_s: f64,
        /// The feed axis's position, in mm.
        axis_mm: f64,
    },
    /// The detector saw the vessel entry.
    Detection {
        /// The sample it fired on, in s.
        t_s: f64,
        /// The feed axis's position then, in mm (absent in records before schema 4).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        axis_mm: Option<f64>,
        /// The force it compared, in N.
        force_n: f64,
        /// The peak the drop was measured from, in N.
        peak_force_n: f64,
        /// When the peak was, in s.
        peak_t_s: f64,
        /// The drop from the peak, in percent.
        drop_pct: f64,
    },
    /// The feed was told to stop.
    Stop {
        /// When, in s.
        t_s: f64,
        /// Why, with its details (`{"kind": "vessel_entered"}`, `{"kind": "force_limit",
        /// "force_n": ...}` ...).
        reason: StopReason,
    },
    /// The needle came to rest after the stop.
    Rest {
        /// When, in s.
        t_s: f64,
        /// The feed axis's position, in mm.
        axis_mm: f64,
    },
    /// The supervisor tripped.
    Abort {
        /// When, in s.
        t_s: f64,
        /// Why, with its details.
        reason: StopReason,
    },
    /// The confirmation's verdict changed (its first reading, then each change).
    Confirmation {
        /// When the reading that changed it was measured, in s.
        t_s: f64,
        /// What it says: `blood`, `tissue` or `unknown`.
        verdict: Verdict,
        /// The tip's impedance it read, in ohm (absent for a flashback level or an
        /// over-range reading).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        impedance_ohm: Option<f64>,
    },
    /// The confirmation rejected the force detector's event (gated mode): the insertion
    /// resumed.
    Rejection {
        /// When the deciding reading was measured, in s.
        t_s: f64,
        /// The feed axis's position then, in mm.
        axis_mm: f64,
    },
    /// The stages' pose and state (live streams only: the record keeps the positioning in
    /// its metrics): the positioning's start (the pose planned) and end, their status while
    /// watched, the park.
    Stages {
        /// When, in s (the positioning, before the controller's start: 0).
        t_s: f64,
        /// `positioning`, `positioned`, `failed`, `watched` or `parked`.
        step: String,
        /// What the stage controller says: `idle`, `moving`, `hold`, `alarm`, `homing`.
        state: String,
        /// Its alarm code, in alarm.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        alarm_code: Option<u16>,
        /// Where the axes were.
        pose: StagePoseRecord,
    },
    /// A redirection began (the feed-forward's): withdrawn under the skin, pivoted toward the
    /// vessel, inserted again.
    Redirection {
        /// When it began (the stop commanded), in s.
        t_s: f64,
        /// Why: `pushed_aside` or `window_passed`.
        trigger: vena_control::RedirectTrigger,
        /// Which redirection of the skin puncture, from 1.
        number: u8,
        /// The feed axis's position when it began, in mm.
        axis_mm: f64,
        /// The feed axis's position the tip is withdrawn to, in mm.
        withdraw_to_mm: f64,
        /// The pivot about the skin puncture asked of the stages, in deg.
        yaw_delta_deg: f64,
    },
    /// The trial is over (live streams only: the record has its finish).
    End {
        /// When, in s.
        t_s: f64,
        /// The phase it ended in.
        phase: String,
    },
}

impl Event {
    /// The runner's last message: the trial ended at `t` (s) in `phase`.
    pub fn end(t: f64, phase: vena_control::Phase) -> Event {
        Event::End {
            t_s: t,
            phase: phase.as_str().to_owned(),
        }
    }

    /// The runner's event in the record's units.
    pub fn of(e: &TrialEvent) -> Event {
        match *e {
            TrialEvent::Phase { t, phase } => Event::Phase {
                t_s: t,
                phase: phase.as_str().to_owned(),
            },
            TrialEvent::Contact(c) => Event::Contact {
                t_s: c.t,
                axis_mm: c.position * 1e3,
            },
            TrialEvent::Detection { event, position } => Event::Detection {
                t_s: event.t_s,
                axis_mm: Some(position * 1e3),
                force_n: event.force_n,
                peak_force_n: event.peak_force_n,
                peak_t_s: event.peak_t_s,
                drop_pct: event.drop_pct,
            },
            TrialEvent::Stop { t, reason } => Event::Stop { t_s: t, reason },
            TrialEvent::Rest(r) => Event::Rest {
                t_s: r.t,
                axis_mm: r.position * 1e3,
            },
            TrialEvent::Abort { t, reason } => Event::Abort { t_s: t, reason },
            TrialEvent::Verdict(c) => Event::Confirmation {
                t_s: c.t,
                verdict: c.verdict,
                impedance_ohm: c.value.magnitude_ohm(),
            },
            TrialEvent::Rejection(r) => Event::Rejection {
                t_s: r.t,
                axis_mm: r.position * 1e3,
            },
            TrialEvent::Stages(r) => {
                let (step, state, alarm_code, pose) = crate::stages::report_fields(&r);
                Event::Stages {
                    t_s: r.t,
                    step,
                    state,
                    alarm_code,
                    pose,
                }
            }
            TrialEvent::Redirection(r) => Event::Redirection {
                t_s: r.t,
                trigger: r.trigger,
                number: r.number,
                axis_mm: r.from_position * 1e3,
                withdraw_to_mm: r.withdraw_to * 1e3,
                yaw_delta_deg: r.yaw_delta.to_degrees(),
            },
        }
    }

    /// When it happened, in s.
    pub fn t_s(&self) -> f64 {
        match *self {
            Event::Phase { t_s, .. }
            | Event::Contact { t_s, .. }
            | Event::Detection { t_s, .. }
            | Event::Stop { t_s, .. }
            | Event::Rest { t_s, .. }
            | Event::Abort { t_s, .. }
            | Event::Confirmation { t_s, .. }
            | Event::Rejection { t_s, .. }
            | Event::Stages { t_s, .. }
            | Event::Redirection { t_s, .. }
            | Event::End { t_s, .. } => t_s,
        }
    }

    /// The store's kind of this event; `None` for a phase and the end (not recorded as
    /// events).
    pub fn kind(&self) -> Option<EventKind> {
        match self {
            Event::Phase { .. } | Event::Stages { .. } | Event::End { .. } => None,
            Event::Contact { .. } => Some(EventKind::Contact),
            Event::Detection { .. } => Some(EventKind::Detection),
            Event::Stop { .. } => Some(EventKind::Stop),
            Event::Rest { .. } => Some(EventKind::Rest),
            Event::Abort { .. } => Some(EventKind::Abort),
            Event::Confirmation { .. } => Some(EventKind::Confirmation),
            Event::Rejection { .. } => Some(EventKind::Rejection),
            Event::Redirection { .. } => Some(EventKind::Redirection),
        }
    }
}

/// Where a trial's outcome was judged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutcomeFrom {
    /// The simulated rig's ground truth (in process).
    Simulation,
    /// The devices' ground truth at rest (`vena rig-sim`'s truth page).
    Devices,
    /// The controller alone (an entry seen is a success).
    Controller,
}

/// How a trial went: its summary, as the record keeps it, `vena run --json` prints it (with the
/// front-end's own keys beside it) and the console's `end` event sends it. Times in s from the
/// controller's start. The simulated rig's ground-truth measures are absent elsewhere.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialMetrics {
    /// How it ended (absent when the trial could not run).
    pub outcome: Option<TrialOutcome>,
    /// Why the feed stopped.
    pub stop_reason: Option<String>,
    /// Why the supervisor tripped, if it did (also after the entry's stop: see the outcome
    /// rule in docs/control.md).
    pub abort: Option<String>,
    /// The peak the detector saw (or the largest force before the stop), in N.
    pub peak_force_n: Option<f64>,
    /// When that peak was.
    pub peak_t_s: Option<f64>,
    /// Drop from that peak to the lowest force before rest, in percent.
    pub drop_pct: Option<f64>,
    /// Skin contact.
    pub contact_t_s: Option<f64>,
    /// The detection.
    pub detection_t_s: Option<f64>,
    /// The stop command.
    pub stop_t_s: Option<f64>,
    /// The needle at rest.
    pub rest_t_s: Option<f64>,
    /// Detection minus the wall's true rupture (the simulated rig only).
    pub detection_delay_s: Option<f64>,
    /// From the detection (or the stop) to rest (the simulated rig only).
    pub response_s: Option<f64>,
    /// Past the intended rest, in mm (the simulated rig only).
    pub overshoot_mm: Option<f64>,
    /// From the wall's true rupture to rest, in mm (the simulated rig only).
    pub past_rupture_mm: Option<f64>,
    /// The wall's true rupture (the simulated rig only).
    pub wall_rupture_t_s: Option<f64>,
    /// What a success came from: `detection` or `planned_advance` (no detection, or one
    /// before the wall's rupture: [`SuccessBy`]); absent for any other outcome.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub success_by: Option<SuccessBy>,
    /// Where the outcome was judged.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome_from: Option<OutcomeFrom>,
    /// What the tip was in at rest, when the devices tell (`lumen`, `wall`, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub medium_at_rest: Option<String>,
    /// The phase the controller ended in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<String>,
    /// The feed axis's position at rest, in mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_axis_mm: Option<f64>,
    /// Samples the controller logged (the record keeps every one: docs/record.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<u64>,
    /// With a confirmation channel: its verdict when the force detector fired (its latest
    /// reading then).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict_at_detection: Option<Verdict>,
    /// With a confirmation channel: its verdict where the needle came to rest (its first
    /// reading at or after the rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict_at_rest: Option<Verdict>,
    /// With a confirmation channel: the force events it rejected (gated; 0 otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejections: Option<u64>,
    /// When the needle was back at its start after a withdrawal (the withdraw's end, or the
    /// withdrawal after a stage fault), in s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub withdrawn_t_s: Option<f64>,
    /// The positioning stages: the pose planned and reached, the positioning's time, the
    /// stage errors, the park (absent on a rig without stages).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positioning: Option<PositioningRecord>,
    /// Why the trial could not run (then there is no outcome).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// On the devices: how the wire and the loop behaved (its keys beside the others).
    #[serde(flatten)]
    pub link: Option<LinkMetrics>,
}

impl TrialMetrics {
    /// Whether a success came from the planned advance, not from a detection of the entry: the
    /// detector did not fire (the stop at the end of the entry window left the tip in the
    /// lumen), or, where the ground truth tells, it fired before the wall's rupture (on an
    /// earlier layer's) and the advance to the planned centre carried the tip in.
    /// Recorded as `success_by` (by [`SuccessBy::of`]; a record without it is judged the same
    /// way from its times).
    pub fn success_from_planned_advance(&self) -> bool {
        self.outcome == Some(TrialOutcome::Success)
            && self
                .success_by
                .unwrap_or_else(|| SuccessBy::of(self.detection_t_s, self.detection_delay_s))
                == SuccessBy::PlannedAdvance
    }

    /// The metrics of a trial that could not run.
    pub fn failed(error: String) -> TrialMetrics {
        TrialMetrics {
            error: Some(error),
            ..TrialMetrics::empty()
        }
    }

    /// No measure at all.
    pub fn empty() -> TrialMetrics {
        TrialMetrics {
            outcome: None,
            stop_reason: None,
            abort: None,
            peak_force_n: None,
            peak_t_s: None,
            drop_pct: None,
            contact_t_s: None,
            detection_t_s: None,
            stop_t_s: None,
            rest_t_s: None,
            detection_delay_s: None,
            response_s: None,
            overshoot_mm: None,
            past_rupture_mm: None,
            wall_rupture_t_s: None,
            success_by: None,
            outcome_from: None,
            medium_at_rest: None,
            phase: None,
            rest_axis_mm: None,
            samples: None,
            verdict_at_detection: None,
            verdict_at_rest: None,
            rejections: None,
            withdrawn_t_s: None,
            positioning: None,
            error: None,
            link: None,
        }
    }
}

/// The wire's and the loop's counters of a trial on the devices, as its summary reports and its
/// record keeps them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinkMetrics {
    /// The sensor's record rate measured before the trial, in Hz.
    pub stream_rate_hz: Option<f64>,
    /// The supervisor's sensor watchdog, in s.
    pub watchdog_s: f64,
    /// From the last fresh sensor sample to the stop command, in s.
    pub sensor_gap_at_stop_s: Option<f64>,
    /// The axis's no-reply limit, in s.
    pub axis_no_reply_after_s: f64,
    /// From the last status reply of the axis to the stop command, in s.
    pub axis_gap_at_stop_s: Option<f64>,
    /// Sensor records received.
    pub records_received: u64,
    /// Sensor records lost.
    pub records_lost: u64,
    /// Datagrams that do not decode and records whose sequence is implausible (PROTOCOLS.md).
    pub records_garbage: u64,
    /// Sensor records received twice.
    pub records_duplicated: u64,
    /// Sensor records received out of order.
    pub records_reordered: u64,
    /// The actuator's fault code bits, if it reported one.
    pub feed_fault: Vec<String>,
    /// Cycles the loop ran.
    pub cycles: u64,
    /// Cycles that started late (more than two cycle times after the one before).
    pub late_cycles: u64,
    /// The longest time from one cycle's start to the next's, in ms.
    pub max_cycle_gap_ms: f64,
    /// The runner's final stop to the feed failed: why (null when it was sent).
    pub final_stop_error: Option<String>,
}
