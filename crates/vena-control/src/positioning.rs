//! The positioning (paper Fig. 4's first step): before the tare the stages move the needle to
//! the planned pose, and the runner checks the pose reached within each axis's accuracy; only
//! then is the sensor tared. A pose outside the travel, a move that does not settle in its
//! time, an alarm, a limit switch, a stage controller that fails or the operator's stop is an
//! abort with its own [`StopReason`], and the feed never moves. Once the needle is withdrawn
//! (the trial done, without an abort), the stages return to the rig's park position
//! ([`crate::RigConfig::park`]); after an abort they stay where they were held, for the
//! needle may still be in the arm.

use vena_hal::{
    Clock, Devices, FeedAxis, ForceSensor, Positioner, STAGE_AXES, StageAxisModel, StageJoints,
    StagePose,
};

use crate::rig_config::RigConfig;
use crate::safety::StopReason;
use crate::stage_watch::StageAxis;

/// What the runner positions, and where it parks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositioningConfig {
    /// The planned pose, in SI (m, rad).
    pub target: StageJoints,
    /// Where the stages go once the needle is out, in SI (the rig's park).
    pub park: StageJoints,
    /// The axes: their accuracy checks the pose and bounds their stillness.
    pub axes: [StageAxisModel; 5],
    /// Longest time between two stage statuses from the tare to the end of the withdraw, in s
    /// (the stage watch's limit).
    pub max_status_age: f64,
}

impl PositioningConfig {
    /// The positioning of `rig`'s stages to the planned `pose`, the needle's hub at the park's
    /// height (the plan's approach, the feed's travel to the skin, is measured from there),
    /// watched with `max_status_age` (s) between statuses.
    pub fn new(rig: &RigConfig, pose: &StagePose, max_status_age: f64) -> Self {
        let park = rig.park();
        Self {
            target: StageJoints::from_pose(pose, park.axes[2]),
            park,
            axes: rig.stage_axes(),
            max_status_age,
        }
    }
}

/// What the positioning did, and the park after the trial.
#[derive(Clone, Debug, PartialEq)]
pub struct Positioned {
    /// The pose it moved to, in SI.
    pub target: StageJoints,
    /// Where the stages settled, if they did.
    pub reached: Option<StageJoints>,
    /// From the command to settled, in s (the positioner's measure), if they settled.
    pub duration_s: Option<f64>,
    /// Why the trial stopped there, if it did (the pose not reached).
    pub stop: Option<StopReason>,
    /// The stage error, in words, if there was one (the positioning's, or the park's).
    pub error: Option<String>,
    /// Where the stages parked after the trial, if they did.
    pub parked: Option<StageJoints>,
}

impl Positioned {
    /// Each axis's error from the target, in SI, once settled.
    pub fn errors(&self) -> Option<[f64; 5]> {
        let r = self.reached?;
        Some(std::array::from_fn(|i| r.axes[i] - self.target.axes[i]))
    }
}

/// Moves `stages` to the configured pose and checks it within each axis's accuracy; a raised
/// `stop` holds them (the operator's stop). Its result says why it failed, if it did.
pub fn position(
    stages: &mut dyn Positioner,
    config: &PositioningConfig,
    stop: &dyn Fn() -> bool,
) -> Positioned {
    let mut done = Positioned {
        target: config.target,
        reached: None,
        duration_s: None,
        stop: None,
        error: None,
        parked: None,
    };
    match stages.move_to_unless(&config.target, stop) {
        Ok(m) => {
            done.reached = Some(m.reached);
            done.duration_s = Some(m.duration_s);
            // The positioner said settled; the runner checks it (NaN is not within).
            let off = (0..5)
                .map(|i| (i, (m.reached.axes[i] - config.target.axes[i]).abs()))
                .filter(|&(i, e)| !(e <= config.axes[i].accuracy))
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, e)) = off {
                let a = &config.axes[i];
                done.stop = Some(StopReason::PoseNotReached {
                    axis: StageAxis::ALL[i],
                    error: a.to_user(e),
                });
                done.error = Some(format!(
                    "stage {}: settled {:.4} {} from the target (accuracy {:.4})",
                    STAGE_AXES[i],
                    a.to_user(e),
                    a.unit(),
                    a.to_user(a.accuracy)
                ));
            }
        }
        Err(e) => {
            done.stop = Some(StopReason::of_stage_error(&e));
            done.error = Some(crate::error_chain(&e));
        }
    }
    done
}

/// Parks `stages` at the configured park position after the trial, keeping the result in
/// `done` (the error in words, if the park failed).
pub fn park(stages: &mut dyn Positioner, config: &PositioningConfig, done: &mut Positioned) {
    match stages.move_to(&config.park) {
        Ok(m) => done.parked = Some(m.reached),
        Err(e) => {
            let text = format!("parking: {}", crate::error_chain(&e));
            done.error = Some(match done.error.take() {
                Some(before) => format!("{before}; {text}"),
                None => text,
            });
        }
    }
}

/// Devices with positioning stages beside them: any rig's [`Devices`] and a [`Positioner`]
/// (the simulated stages, a Grbl controller, a ROS 2 arm).
pub struct Staged<'a> {
    /// The sensor, the feed and the confirmation channel.
    pub devices: &'a mut dyn Devices,
    /// The stages.
    pub stages: &'a mut dyn Positioner,
}

impl std::fmt::Debug for Staged<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Staged").finish_non_exhaustive()
    }
}

impl Devices for Staged<'_> {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        self.devices.sensor()
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        self.devices.feed()
    }

    fn wait(&mut self, clock: &mut dyn Clock, deadline: f64) {
        self.devices.wait(clock, deadline);
    }

    fn confirmation(&mut self) -> Option<&mut dyn vena_hal::confirmation::ConfirmationSensor> {
        self.devices.confirmation()
    }

    fn stages(&mut self) -> Option<&mut dyn Positioner> {
        Some(&mut *self.stages)
    }
}
