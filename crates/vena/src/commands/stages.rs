//! `vena stages`: moves the positioning stages to a pose and reports where they settled (a
//! ROS 2 joint_trajectory_controller, or a Grbl controller with --grbl).

use std::time::Duration;

use serde::Serialize;
use vena_hal::{Positioner, StageAxisModel, StageJoints, StageMove};
use vena_ros2::{StageTopics, StagesConfig};

use crate::cli::{StageWiring, StagesArgs};
use crate::error::bad;

/// A pose in the user's units.
#[derive(Debug, Serialize)]
struct Pose {
    x_mm: f64,
    y_mm: f64,
    z_mm: f64,
    yaw_deg: f64,
    pitch_deg: f64,
}

impl Pose {
    fn of(axes: [f64; 5]) -> Self {
        let [x, y, z, yaw, pitch] = axes;
        Self {
            x_mm: x * 1e3,
            y_mm: y * 1e3,
            z_mm: z * 1e3,
            yaw_deg: yaw.to_degrees(),
            pitch_deg: pitch.to_degrees(),
        }
    }
}

/// What `vena stages --json` prints.
#[derive(Debug, Serialize)]
struct Report {
    /// Where the stages settled.
    reached: Pose,
    /// Reached less the target, per axis.
    error: Pose,
    /// From the command to settled, in s.
    duration_s: f64,
}

/// The stage topics of the flags, checked.
pub fn stage_topics(w: &StageWiring) -> anyhow::Result<StageTopics> {
    let names: Vec<&str> = w.stage_joints.split(',').map(str::trim).collect();
    let Ok(joints) = <[&str; 5]>::try_from(names.as_slice()) else {
        return Err(bad(format!(
            "--stage-joints {:?}: must be five names, x,y,z,yaw,pitch (got {})",
            w.stage_joints,
            names.len()
        )));
    };
    let topics = StageTopics {
        trajectory: w.stage_trajectory_topic.clone(),
        state: w.stage_state_topic.clone(),
        joints: joints.map(str::to_owned),
    };
    topics.validate().map_err(|e| bad(e.to_string()))?;
    Ok(topics)
}

/// The pose of `--to`: x, y, z in mm, yaw, pitch in deg; in SI, within the axes' travel.
fn target(text: &str, axes: &[StageAxisModel; 5]) -> anyhow::Result<StageJoints> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let values = values.ok().filter(|v| v.len() == 5).ok_or_else(|| {
        bad(format!(
            "--to {text:?}: must be five numbers, x,y,z in mm and yaw,pitch in deg"
        ))
    })?;
    let target = StageJoints {
        axes: std::array::from_fn(|i| {
            if axes[i].rotary {
                values[i].to_radians()
            } else {
                values[i] * 1e-3
            }
        }),
    };
    StageAxisModel::check_target(axes, &target).map_err(|e| bad(format!("--to {text}: {e}")))?;
    Ok(target)
}

/// Runs `vena stages`.
pub fn run(args: &StagesArgs) -> anyhow::Result<()> {
    let rig = super::closed_loop::load_rig(args.rig.as_deref())?;
    let axes = rig.stage_axes();
    let target = target(&args.to, &axes)?;
    if !(args.timeout_s.is_finite() && (0.1..=3600.0).contains(&args.timeout_s)) {
        return Err(bad(format!(
            "--timeout-s {}: out of range, must be 0.1..3600",
            crate::output::exact(args.timeout_s)
        )));
    }
    let m = match &args.grbl {
        Some(path) => {
            let config = vena_hw::driver::GrblStagesConfig {
                move_timeout: Duration::from_secs_f64(args.timeout_s),
                ..Default::default()
            };
            let mut stages = vena_hw::driver::GrblStages::open(path, axes, config)?;
            move_to(&mut stages, &target)?
        }
        None => {
            let topics = stage_topics(&args.stage)?;
            if args.domain > 232 {
                return Err(bad(format!(
                    "--domain {} is out of range: must be 0..232",
                    args.domain
                )));
            }
            let network = match &args.dds_interface {
                Some(name) => vena_ros2::DdsNetwork::Interface(name.clone()),
                None => vena_ros2::DdsNetwork::Loopback,
            };
            let participant =
                vena_ros2::participant(args.domain, &network).map_err(super::ros2::ros2_error)?;
            vena_ros2::check_sockets(&network).map_err(super::ros2::ros2_error)?;
            let config = StagesConfig {
                topics,
                move_timeout_s: args.timeout_s,
                ..StagesConfig::new(axes)
            };
            let mut stages =
                vena_ros2::stages::open(&participant, config).map_err(super::ros2::ros2_error)?;
            move_to(&mut stages, &target)?
        }
    };
    let report = Report {
        reached: Pose::of(m.reached.axes),
        error: Pose::of(m.errors(&target)),
        duration_s: m.duration_s,
    };
    if args.json {
        outln!("{}", serde_json::to_string(&report)?)?;
    } else {
        let p = &report.reached;
        outln!(
            "stages: at x {:.3} y {:.3} z {:.3} mm, yaw {:.3} pitch {:.3} deg, settled in {:.3} s",
            p.x_mm,
            p.y_mm,
            p.z_mm,
            p.yaw_deg,
            p.pitch_deg,
            report.duration_s
        )?;
    }
    Ok(())
}

/// Moves `stages` to `target`: a move that does not end there is a runtime failure.
pub fn move_to(stages: &mut dyn Positioner, target: &StageJoints) -> anyhow::Result<StageMove> {
    stages
        .move_to(target)
        .map_err(|e| anyhow::anyhow!("the stages did not reach the pose: {e}"))
}
