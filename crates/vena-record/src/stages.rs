//! What a record keeps of the positioning stages: the pose planned, the pose reached, the
//! positioning's time, the stage errors and the park (in the metrics, `positioning`), and the
//! stages' live reports (the `stages` event of the live streams), in domain units.

use serde::{Deserialize, Serialize};
use vena_control::{Positioned, StageJoints, StageMotion, StageReport};

/// A pose of the five stage axes, in domain units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StagePoseRecord {
    /// x, in mm from the workspace's origin.
    pub x_mm: f64,
    /// y, in mm.
    pub y_mm: f64,
    /// z (the needle's hub), in mm.
    pub z_mm: f64,
    /// Yaw, in deg.
    pub yaw_deg: f64,
    /// Pitch, in deg.
    pub pitch_deg: f64,
}

impl StagePoseRecord {
    /// A pose in SI (m, rad), in domain units.
    pub fn of(j: &StageJoints) -> StagePoseRecord {
        let [x, y, z, yaw, pitch] = j.axes;
        StagePoseRecord {
            x_mm: x * 1e3,
            y_mm: y * 1e3,
            z_mm: z * 1e3,
            yaw_deg: yaw.to_degrees(),
            pitch_deg: pitch.to_degrees(),
        }
    }
}

/// The positioning of a trial and the park after it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PositioningRecord {
    /// The planned pose.
    pub target: StagePoseRecord,
    /// Where the stages settled (absent: they did not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reached: Option<StagePoseRecord>,
    /// Each axis's error, the pose reached minus the planned one, in the same units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<StagePoseRecord>,
    /// From the move's command to settled, in s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positioning_s: Option<f64>,
    /// Where the stages parked after the trial (absent: they did not: an abort, a failed
    /// park).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parked: Option<StagePoseRecord>,
    /// The stage error, in words (the positioning's, the park's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_error: Option<String>,
}

impl PositioningRecord {
    /// The record of what the runner's positioning did.
    pub fn of(p: &Positioned) -> PositioningRecord {
        PositioningRecord {
            target: StagePoseRecord::of(&p.target),
            reached: p.reached.as_ref().map(StagePoseRecord::of),
            error: p
                .errors()
                .map(|axes| StagePoseRecord::of(&StageJoints { axes })),
            positioning_s: p.duration_s,
            parked: p.parked.as_ref().map(StagePoseRecord::of),
            stage_error: p.error.clone(),
        }
    }
}

/// The stage controller's state, as a live report names it.
pub fn motion_name(m: StageMotion) -> &'static str {
    match m {
        StageMotion::Idle => "idle",
        StageMotion::Moving => "moving",
        StageMotion::Hold => "hold",
        StageMotion::Alarm(_) => "alarm",
        StageMotion::Homing => "homing",
    }
}

/// The fields of the live `stages` event of a runner's report: its step, the controller's
/// state, its alarm code (if in alarm), the pose.
pub fn report_fields(r: &StageReport) -> (String, String, Option<u16>, StagePoseRecord) {
    let alarm = match r.motion {
        StageMotion::Alarm(code) => Some(code),
        _ => None,
    };
    (
        r.step.as_str().to_owned(),
        motion_name(r.motion).to_owned(),
        alarm,
        StagePoseRecord::of(&r.position),
    )
}
