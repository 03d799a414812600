//! The rig's configuration: what the robot can reach and how fast each axis moves, as one TOML
//! file in domain units (`rigs/paper-robot.toml` is the built-in default, the paper's robot;
//! `--rig FILE` names another). The robot's limits ([`RobotLimits`]), the feed axis's dynamics
//! ([`AxisModel`]) and the margins of the real devices' links ([`Margins`]) all come from it,
//! and it is recorded with every trial. Unknown keys and impossible values are refused, the key
//! named.

use serde::{Deserialize, Serialize};

use crate::axis::AxisModel;
use crate::camera::{CameraCalibration, MAX_RESIDUAL_MM};
use crate::robot::RobotLimits;
use crate::settings::Margins;
use vena_hal::{StageAxisModel, StageJoints};

/// The built-in rig's TOML text: the paper's robot.
pub const PAPER_ROBOT_TOML: &str = include_str!("../../../rigs/paper-robot.toml");

/// A rig: its stages, its feed axis and its link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// The rig's name (the built-in: `paper-robot`).
    pub name: String,
    /// The positioning stages.
    pub stages: Stages,
    /// The needle's feed axis.
    pub feed: FeedAxisConfig,
    /// What the link to the real devices adds.
    pub link: LinkConfig,
    /// The camera's image-to-stage transform, once `vena calibrate-camera` fitted it (default:
    /// none; the image's centre is then put over the workspace's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraCalibration>,
}

/// The five positioning axes: three linear stages and the end effector's two rotations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stages {
    /// Along the workspace's x.
    pub x: LinearAxis,
    /// Along its y.
    pub y: LinearAxis,
    /// Along its z (height).
    pub z: LinearAxis,
    /// The needle's yaw in the skin plane.
    pub yaw: RotaryAxis,
    /// The needle's pitch to the skin.
    pub pitch: RotaryAxis,
    /// Where the stages go once the needle is out after a trial (default: over the
    /// workspace's centre, the needle's hub at half the z travel, yaw 0 (or the nearest in its
    /// range), pitch the lowest of its range). Also the height a trial is positioned at.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub park: Option<ParkPose>,
}

/// The stages' park position, in domain units (`[stages.park]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParkPose {
    /// x, in mm, within its travel.
    pub x_mm: f64,
    /// y, in mm, within its travel.
    pub y_mm: f64,
    /// z (the needle's hub), in mm, within its travel.
    pub z_mm: f64,
    /// Yaw, in deg, within its range.
    pub yaw_deg: f64,
    /// Pitch, in deg, within its range.
    pub pitch_deg: f64,
}

/// A linear stage, travelling 0..`travel_mm` from the workspace's origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearAxis {
    /// Travel, in mm (paper robot: x 70, y 80, z 40).
    pub travel_mm: f64,
    /// Fastest speed, in mm/s.
    pub max_speed_mm_s: f64,
    /// Acceleration, in mm/s².
    pub acceleration_mm_s2: f64,
    /// Deceleration, in mm/s².
    pub deceleration_mm_s2: f64,
    /// Positioning accuracy (repeatability), in mm (paper robot: 0.006).
    pub accuracy_mm: f64,
    /// Largest lag of the position behind the command while moving at full speed, in mm
    /// (default 0.05).
    #[serde(default = "default_following_error_mm")]
    pub following_error_mm: f64,
    /// From the end of the commanded motion to within accuracy, in ms (default 50).
    #[serde(default = "default_settle_ms")]
    pub settle_ms: f64,
}

/// A rotary axis, turning over `range_deg`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotaryAxis {
    /// Range, in deg, lowest first (paper robot: yaw -45..45, pitch 0..30).
    pub range_deg: [f64; 2],
    /// Fastest speed, in deg/s.
    pub max_speed_deg_s: f64,
    /// Acceleration, in deg/s².
    pub acceleration_deg_s2: f64,
    /// Deceleration, in deg/s².
    pub deceleration_deg_s2: f64,
    /// Positioning accuracy (repeatability), in deg (paper robot: 0.06).
    pub accuracy_deg: f64,
    /// Largest lag of the angle behind the command while turning at full speed, in deg
    /// (default 0.5).
    #[serde(default = "default_following_error_deg")]
    pub following_error_deg: f64,
    /// From the end of the commanded motion to within accuracy, in ms (default 50).
    #[serde(default = "default_settle_ms")]
    pub settle_ms: f64,
}

fn default_following_error_mm() -> f64 {
    0.05
}

fn default_following_error_deg() -> f64 {
    0.5
}

fn default_settle_ms() -> f64 {
    50.0
}

/// The feed axis (the paper's robot: an Inspire LASF16).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedAxisConfig {
    /// Stroke, in mm (LASF16: 16).
    pub stroke_mm: f64,
    /// Fastest speed, in mm/s (LASF16: 30).
    pub max_speed_mm_s: f64,
    /// Acceleration, in mm/s² (default 500).
    pub acceleration_mm_s2: f64,
    /// Deceleration when stopping, in mm/s² (default 500): the supervisor's depth limit relies
    /// on it.
    pub deceleration_mm_s2: f64,
    /// Accuracy, in mm (LASF16: 0.03).
    pub accuracy_mm: f64,
    /// From a velocity command to its start, in ms (default 2).
    pub command_latency_ms: f64,
    /// From a stop command to the start of deceleration, in ms (default 2).
    pub stop_latency_ms: f64,
}

/// What the link to the real devices adds to the supervisor's limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// Added to every stop over the LAS's serial line, in ms (default 3), before the driver's
    /// reply timeout (a status may be one reply old).
    pub las_latency_ms: f64,
    /// Added to every stop over ROS 2, in ms (default 6: DDS and the robot controller's
    /// update).
    pub ros2_latency_ms: f64,
    /// Shortest sensor watchdog over a network and a host's scheduler, in ms (default 25).
    pub min_watchdog_ms: f64,
}

/// Why a rig configuration was refused: always the user's input.
#[derive(Debug, thiserror::Error)]
pub enum RigConfigError {
    /// The file cannot be read.
    #[error("cannot read the rig file {path}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Not TOML, a key unknown or missing, or a value of the wrong type (the message names the
    /// key and its line).
    #[error("rig file {origin}: {message}")]
    Parse {
        /// The file (or `built-in`).
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A value outside its range.
    #[error("rig file {origin}: {key} = {value} is out of range: must be {allowed}")]
    Invalid {
        /// The file (or `built-in`).
        origin: String,
        /// The key, as in the file (`feed.stroke_mm`).
        key: String,
        /// The value given.
        value: f64,
        /// The range allowed.
        allowed: String,
    },
}

impl RigConfigError {
    /// Whether the user's input is at fault: always (a rig file is input).
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

impl Default for RigConfig {
    /// The paper's robot ([`RigConfig::paper_robot`]).
    fn default() -> Self {
        Self::paper_robot()
    }
}

impl RigConfig {
    /// The paper's robot, the built-in rig (`rigs/paper-robot.toml`).
    ///
    /// # Panics
    /// Never: the built-in file is checked by the tests.
    pub fn paper_robot() -> Self {
        #[allow(clippy::expect_used)] // the built-in file is tested; a broken one is a build bug
        static PAPER: std::sync::LazyLock<RigConfig> = std::sync::LazyLock::new(|| {
            RigConfig::parse(PAPER_ROBOT_TOML, "built-in").expect("the built-in rig is valid")
        });
        PAPER.clone()
    }

    /// Reads and checks the rig file at `path`.
    ///
    /// # Errors
    /// [`RigConfigError`]: the file cannot be read, is not a rig, or holds an impossible value.
    pub fn load(path: &std::path::Path) -> Result<Self, RigConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses and checks a rig's TOML `text`, from `origin` (a file, for the errors).
    ///
    /// # Errors
    /// [`RigConfigError::Parse`] or [`RigConfigError::Invalid`], naming the key.
    pub fn parse(text: &str, origin: &str) -> Result<Self, RigConfigError> {
        let rig: RigConfig = toml::from_str(text).map_err(|e| RigConfigError::Parse {
            origin: origin.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        rig.validate(origin)?;
        Ok(rig)
    }

    /// Checks every value against its range, naming the first key out of it.
    ///
    /// # Errors
    /// [`RigConfigError::Invalid`].
    pub fn validate(&self, origin: &str) -> Result<(), RigConfigError> {
        let check = |key: &str, value: f64, lo: f64, hi: f64, lo_open: bool| {
            let ok =
                value.is_finite() && value <= hi && if lo_open { value > lo } else { value >= lo };
            if ok {
                Ok(())
            } else {
                Err(RigConfigError::Invalid {
                    origin: origin.to_owned(),
                    key: key.to_owned(),
                    value,
                    allowed: if lo_open {
                        format!("more than {lo} and at most {hi}")
                    } else {
                        format!("{lo}..{hi}")
                    },
                })
            }
        };
        let positive = |key: &str, value: f64, hi: f64| check(key, value, 0.0, hi, true);
        for (name, a) in [
            ("x", &self.stages.x),
            ("y", &self.stages.y),
            ("z", &self.stages.z),
        ] {
            let key = |k: &str| format!("stages.{name}.{k}");
            positive(&key("travel_mm"), a.travel_mm, 10_000.0)?;
            positive(&key("max_speed_mm_s"), a.max_speed_mm_s, 10_000.0)?;
            positive(&key("acceleration_mm_s2"), a.acceleration_mm_s2, 1e6)?;
            positive(&key("deceleration_mm_s2"), a.deceleration_mm_s2, 1e6)?;
            positive(&key("accuracy_mm"), a.accuracy_mm, 10.0)?;
            check(
                &key("following_error_mm"),
                a.following_error_mm,
                0.0,
                100.0,
                false,
            )?;
            check(&key("settle_ms"), a.settle_ms, 0.0, 10_000.0, false)?;
        }
        for (name, a, lo, hi) in [
            ("yaw", &self.stages.yaw, -180.0, 180.0),
            ("pitch", &self.stages.pitch, 0.0, 90.0),
        ] {
            let key = |k: &str| format!("stages.{name}.{k}");
            check(&key("range_deg[0]"), a.range_deg[0], lo, hi, false)?;
            check(
                &key("range_deg[1]"),
                a.range_deg[1],
                a.range_deg[0],
                hi,
                true,
            )?;
            positive(&key("max_speed_deg_s"), a.max_speed_deg_s, 10_000.0)?;
            positive(&key("acceleration_deg_s2"), a.acceleration_deg_s2, 1e6)?;
            positive(&key("deceleration_deg_s2"), a.deceleration_deg_s2, 1e6)?;
            positive(&key("accuracy_deg"), a.accuracy_deg, 10.0)?;
            check(
                &key("following_error_deg"),
                a.following_error_deg,
                0.0,
                90.0,
                false,
            )?;
            check(&key("settle_ms"), a.settle_ms, 0.0, 10_000.0, false)?;
        }
        if let Some(p) = &self.stages.park {
            let s = &self.stages;
            check("stages.park.x_mm", p.x_mm, 0.0, s.x.travel_mm, false)?;
            check("stages.park.y_mm", p.y_mm, 0.0, s.y.travel_mm, false)?;
            check("stages.park.z_mm", p.z_mm, 0.0, s.z.travel_mm, false)?;
            let [lo, hi] = s.yaw.range_deg;
            check("stages.park.yaw_deg", p.yaw_deg, lo, hi, false)?;
            let [lo, hi] = s.pitch.range_deg;
            check("stages.park.pitch_deg", p.pitch_deg, lo, hi, false)?;
        }
        let f = &self.feed;
        positive("feed.stroke_mm", f.stroke_mm, 1_000.0)?;
        positive("feed.max_speed_mm_s", f.max_speed_mm_s, 1_000.0)?;
        positive("feed.acceleration_mm_s2", f.acceleration_mm_s2, 1e6)?;
        positive("feed.deceleration_mm_s2", f.deceleration_mm_s2, 1e6)?;
        positive("feed.accuracy_mm", f.accuracy_mm, 1.0)?;
        check(
            "feed.command_latency_ms",
            f.command_latency_ms,
            0.0,
            1_000.0,
            false,
        )?;
        check(
            "feed.stop_latency_ms",
            f.stop_latency_ms,
            0.0,
            1_000.0,
            false,
        )?;
        let l = &self.link;
        check("link.las_latency_ms", l.las_latency_ms, 0.0, 1_000.0, false)?;
        check(
            "link.ros2_latency_ms",
            l.ros2_latency_ms,
            0.0,
            1_000.0,
            false,
        )?;
        check(
            "link.min_watchdog_ms",
            l.min_watchdog_ms,
            0.0,
            1_000.0,
            false,
        )?;
        if let Some(c) = &self.camera {
            for (k, v) in c.image_to_stage_mm.iter().flatten().enumerate() {
                check(
                    &format!("camera.image_to_stage_mm[{}][{}]", k / 3, k % 3),
                    *v,
                    -1e6,
                    1e6,
                    false,
                )?;
            }
            check(
                "camera.residual_mm",
                c.residual_mm,
                0.0,
                MAX_RESIDUAL_MM,
                false,
            )?;
            check("camera.marks", f64::from(c.marks), 3.0, 1e4, false)?;
        }
        Ok(())
    }

    /// The robot's reach and resolution, in SI units.
    pub fn limits(&self) -> RobotLimits {
        let s = &self.stages;
        RobotLimits {
            workspace: [
                s.x.travel_mm * 1e-3,
                s.y.travel_mm * 1e-3,
                s.z.travel_mm * 1e-3,
            ],
            repeatability: s.x.accuracy_mm.max(s.y.accuracy_mm).max(s.z.accuracy_mm) * 1e-3,
            yaw: s.yaw.range_deg.map(f64::to_radians),
            pitch: s.pitch.range_deg.map(f64::to_radians),
            angular_repeatability: s.yaw.accuracy_deg.max(s.pitch.accuracy_deg).to_radians(),
            feed_stroke: self.feed.stroke_mm * 1e-3,
            feed_accuracy: self.feed.accuracy_mm * 1e-3,
        }
    }

    /// The five stage axes' dynamics, in SI units (m, rad), in the order of
    /// [`vena_hal::STAGE_AXES`].
    pub fn stage_axes(&self) -> [StageAxisModel; 5] {
        let s = &self.stages;
        let linear = |a: &LinearAxis| StageAxisModel {
            range: [0.0, a.travel_mm * 1e-3],
            max_speed: a.max_speed_mm_s * 1e-3,
            acceleration: a.acceleration_mm_s2 * 1e-3,
            deceleration: a.deceleration_mm_s2 * 1e-3,
            accuracy: a.accuracy_mm * 1e-3,
            following_error: a.following_error_mm * 1e-3,
            settle: a.settle_ms * 1e-3,
            rotary: false,
        };
        let rotary = |a: &RotaryAxis| StageAxisModel {
            range: a.range_deg.map(f64::to_radians),
            max_speed: a.max_speed_deg_s.to_radians(),
            acceleration: a.acceleration_deg_s2.to_radians(),
            deceleration: a.deceleration_deg_s2.to_radians(),
            accuracy: a.accuracy_deg.to_radians(),
            following_error: a.following_error_deg.to_radians(),
            settle: a.settle_ms * 1e-3,
            rotary: true,
        };
        [
            linear(&s.x),
            linear(&s.y),
            linear(&s.z),
            rotary(&s.yaw),
            rotary(&s.pitch),
        ]
    }

    /// Where the stages park, in SI units (m, rad): `[stages.park]`, or by default over the
    /// workspace's centre, the needle's hub at half the z travel, yaw 0 (clamped to its
    /// range), pitch the lowest of its range.
    pub fn park(&self) -> StageJoints {
        let s = &self.stages;
        match &s.park {
            Some(p) => StageJoints::new(
                p.x_mm * 1e-3,
                p.y_mm * 1e-3,
                p.z_mm * 1e-3,
                p.yaw_deg.to_radians(),
                p.pitch_deg.to_radians(),
            ),
            None => StageJoints::new(
                s.x.travel_mm * 0.5e-3,
                s.y.travel_mm * 0.5e-3,
                s.z.travel_mm * 0.5e-3,
                0.0_f64
                    .clamp(s.yaw.range_deg[0], s.yaw.range_deg[1])
                    .to_radians(),
                s.pitch.range_deg[0].to_radians(),
            ),
        }
    }

    /// The feed axis's dynamics, in SI units.
    pub fn axis(&self) -> AxisModel {
        let f = &self.feed;
        AxisModel {
            stroke: f.stroke_mm * 1e-3,
            max_speed: f.max_speed_mm_s * 1e-3,
            acceleration: f.acceleration_mm_s2 * 1e-3,
            deceleration: f.deceleration_mm_s2 * 1e-3,
            command_latency: f.command_latency_ms * 1e-3,
            stop_latency: f.stop_latency_ms * 1e-3,
        }
    }

    /// The margins of the feed behind the LAS's serial line, whose driver waits up to
    /// `reply_timeout` (s) for a status (so a position may be one reply old).
    pub fn las_margins(&self, reply_timeout: f64) -> Margins {
        self.over_link(self.link.las_latency_ms * 1e-3 + reply_timeout)
    }

    /// The margins of a feed over ROS 2 (the stop crosses DDS and acts at the robot
    /// controller's next update; the joint state may be one message old).
    pub fn ros2_margins(&self) -> Margins {
        self.over_link(self.link.ros2_latency_ms * 1e-3)
    }

    fn over_link(&self, link_latency: f64) -> Margins {
        let axis = self.axis();
        Margins {
            min_watchdog: self.link.min_watchdog_ms * 1e-3,
            stop_latency: axis.stop_latency + link_latency,
            deceleration: axis.deceleration,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;

    #[test]
    fn the_built_in_rig_is_the_papers_robot() {
        let rig = RigConfig::paper_robot();
        assert_eq!(rig.name, "paper-robot");
        let l = rig.limits();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(l.workspace[0], 70e-3) && close(l.workspace[1], 80e-3));
        assert!(close(l.workspace[2], 40e-3));
        assert!(close(l.repeatability, 0.006e-3));
        assert!(close(l.pitch[1], 30f64.to_radians()) && close(l.yaw[0], -45f64.to_radians()));
        assert!(close(l.angular_repeatability, 0.06f64.to_radians()));
        assert!(close(l.feed_stroke, 16e-3) && close(l.feed_accuracy, 0.03e-3));
        let a = rig.axis();
        assert!(close(a.max_speed, 0.03) && close(a.acceleration, 0.5));
        assert!(close(a.deceleration, 0.5) && close(a.stop_latency, 0.002));
        // The LAS's margins as the devices had them: 3 ms on the line plus the reply timeout.
        let m = rig.las_margins(0.01);
        assert!(close(m.stop_latency, 0.002 + 0.003 + 0.01) && close(m.min_watchdog, 0.025));
        let m = rig.ros2_margins();
        assert!(close(m.stop_latency, 0.002 + 0.006) && close(m.deceleration, 0.5));
    }

    #[test]
    fn a_rig_file_round_trips() {
        let rig = RigConfig::paper_robot();
        let text = toml::to_string(&rig).unwrap();
        assert_eq!(RigConfig::parse(&text, "again").unwrap(), rig);
    }

    #[test]
    fn unknown_keys_and_impossible_values_are_refused_with_the_key_named() {
        let unknown = PAPER_ROBOT_TOML.replace("[feed]", "[feed]\nstrok_mm = 3");
        let e = RigConfig::parse(&unknown, "mine.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mine.toml") && e.contains("strok_mm"), "{e}");
        let missing = PAPER_ROBOT_TOML.replace("stroke_mm = 16", "");
        let e = RigConfig::parse(&missing, "mine.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("stroke_mm"), "{e}");
        for (from, to, key) in [
            ("stroke_mm = 16", "stroke_mm = -16", "feed.stroke_mm"),
            (
                "deceleration_mm_s2 = 500",
                "deceleration_mm_s2 = 0",
                "feed.deceleration_mm_s2",
            ),
            (
                "range_deg = [0, 30]",
                "range_deg = [0, 95]",
                "stages.pitch.range_deg[1]",
            ),
            (
                "range_deg = [-45, 45]",
                "range_deg = [45, -45]",
                "stages.yaw.range_deg[1]",
            ),
            ("travel_mm = 80", "travel_mm = nan", "stages.y.travel_mm"),
            (
                "min_watchdog_ms = 25",
                "min_watchdog_ms = -1",
                "link.min_watchdog_ms",
            ),
        ] {
            assert!(PAPER_ROBOT_TOML.contains(from), "{from}");
            let e =
                RigConfig::parse(&PAPER_ROBOT_TOML.replacen(from, to, 1), "mine.toml").unwrap_err();
            assert!(e.is_bad_input());
            let e = e.to_string();
            assert!(e.contains(key) && e.contains("must be"), "{to}: {e}");
        }
        let e = RigConfig::load(std::path::Path::new("/no/such/rig.toml")).unwrap_err();
        assert!(e.to_string().contains("/no/such/rig.toml"), "{e}");
    }
}
