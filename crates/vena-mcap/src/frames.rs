//! The robot in Foxglove's 3D panel: the URDF (`rigs/paper-robot.urdf`) as an attachment
//! (`robot.urdf`) and as the one message of `/robot_description` (`std_msgs/msg/String`, what
//! the panel's URDF layer reads from a topic), and the chain's frames at each sample on
//! `PREFIX/tf` (`foxglove.FrameTransforms`: base_link -> the five stages -> the feed ->
//! needle_tip, and ft_sensor), so the panel shows the robot and the needle moving.
//!
//! The stages' joints are the trial's planned pose, from its configuration (the record does
//! not keep the pose the stages reached yet): the site and yaw of its vein image
//! (`target_image`), else the workspace's centre and the config's yaw; its pitch; the needle's
//! hub at half the z travel (where `vena rig-sim` parks it). The feed joint is the sample's
//! axis position (the last one recorded, 0 before any). Each transform's timestamp is the
//! sample's log time.

use vena_control::RigConfig;
use vena_control::urdf::{FEED_JOINT, FrameTransform, STAGE_JOINTS, Urdf};
use vena_store::TrialConfig;

/// The attachment's name.
pub const URDF_ATTACHMENT: &str = "robot.urdf";

/// `PREFIX/tf`'s schema: Foxglove's `foxglove.FrameTransforms` (JSON).
pub const FRAME_TRANSFORMS: &str = r#"{
  "title": "foxglove.FrameTransforms",
  "description": "The robot's frames at one sample: each URDF joint's child frame in its parent.",
  "type": "object",
  "properties": {
    "transforms": {
      "type": "array",
      "description": "One per joint of the URDF",
      "items": {
        "title": "foxglove.FrameTransform",
        "type": "object",
        "properties": {
          "timestamp": {
            "type": "object",
            "title": "time",
            "description": "The sample's log time",
            "properties": {
              "sec": { "type": "integer", "minimum": 0 },
              "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 }
            }
          },
          "parent_frame_id": { "type": "string", "description": "The parent link" },
          "child_frame_id": { "type": "string", "description": "The child link" },
          "translation": {
            "title": "foxglove.Vector3",
            "type": "object",
            "description": "The child's origin in the parent, in m",
            "properties": {
              "x": { "type": "number" },
              "y": { "type": "number" },
              "z": { "type": "number" }
            }
          },
          "rotation": {
            "title": "foxglove.Quaternion",
            "type": "object",
            "description": "The child's rotation in the parent, a unit quaternion",
            "properties": {
              "x": { "type": "number" },
              "y": { "type": "number" },
              "z": { "type": "number" },
              "w": { "type": "number" }
            }
          }
        }
      }
    }
  }
}"#;

/// `/robot_description`'s schema: `std_msgs/msg/String` with the URDF.
pub const ROBOT_DESCRIPTION: &str = r#"{
  "title": "std_msgs/msg/String",
  "description": "The robot's URDF, as robot_state_publisher publishes it on /robot_description.",
  "type": "object",
  "properties": {
    "data": { "type": "string", "description": "The URDF (XML)" }
  },
  "required": ["data"]
}"#;

/// The stage joints of a trial's planned pose (m, rad), in the order of
/// `vena_hal::STAGE_AXES`.
pub fn planned_joints(config: &TrialConfig) -> [f64; 5] {
    let paper;
    let rig = match &config.rig {
        Some(rig) => rig,
        None => {
            paper = RigConfig::paper_robot();
            &paper
        }
    };
    let s = &rig.stages;
    let (x, y, yaw_deg) = match &config.target_image {
        Some(i) => (i.stage_x_mm, i.stage_y_mm, i.stage_yaw_deg),
        None => (
            s.x.travel_mm * 0.5,
            s.y.travel_mm * 0.5,
            config.yaw_deg.unwrap_or(0.0),
        ),
    };
    [
        x * 1e-3,
        y * 1e-3,
        s.z.travel_mm * 0.5e-3,
        yaw_deg.to_radians(),
        config.pitch_deg.unwrap_or(0.0).to_radians(),
    ]
}

/// The chain's frames with the stages at `stages` (m, rad) and the feed at `feed` (m).
pub fn transforms(urdf: &Urdf, stages: [f64; 5], feed: f64) -> Vec<FrameTransform> {
    urdf.transforms(
        |joint| match STAGE_JOINTS.iter().position(|j| *j == joint) {
            Some(i) => stages[i],
            None if joint == FEED_JOINT => feed,
            None => 0.0,
        },
    )
}

/// A `foxglove.FrameTransforms` message ([`FRAME_TRANSFORMS`]).
#[derive(Debug, serde::Serialize)]
pub struct FrameTransformsMessage<'a> {
    /// One per joint of the chain.
    pub transforms: Vec<Transform<'a>>,
}

/// A `foxglove.FrameTransform`: `child` in `parent`, at `timestamp`.
#[derive(Debug, serde::Serialize)]
pub struct Transform<'a> {
    /// When.
    pub timestamp: Time,
    /// The parent frame.
    pub parent_frame_id: &'a str,
    /// The child frame.
    pub child_frame_id: &'a str,
    /// The child's origin in the parent, in m.
    pub translation: Vector3,
    /// The child's orientation in the parent, a unit quaternion.
    pub rotation: Quaternion,
}

/// A time: whole s and the ns beyond.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Time {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds, 0..1e9.
    pub nsec: u64,
}

/// A vector, in m.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// A quaternion.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// One `foxglove.FrameTransforms` message of `transforms`, stamped `log_time` (ns).
pub fn message(transforms: &[FrameTransform], log_time: u64) -> FrameTransformsMessage<'_> {
    let timestamp = Time {
        sec: log_time / 1_000_000_000,
        nsec: log_time % 1_000_000_000,
    };
    FrameTransformsMessage {
        transforms: transforms
            .iter()
            .map(|t| {
                let [x, y, z] = t.translation;
                let [qx, qy, qz, qw] = t.rotation;
                Transform {
                    timestamp,
                    parent_frame_id: &t.parent,
                    child_frame_id: &t.child,
                    translation: Vector3 { x, y, z },
                    rotation: Quaternion {
                        x: qx,
                        y: qy,
                        z: qz,
                        w: qw,
                    },
                }
            })
            .collect(),
    }
}

/// A `std_msgs/msg/String` message: the URDF on `/robot_description`.
#[derive(Debug, serde::Serialize)]
pub struct StringMessage<'a> {
    /// The text.
    pub data: &'a str,
}
