//! The positioning stages over ROS 2, as a [`Positioner`]: the five joints driven by a
//! ros2_control `joint_trajectory_controller` (`trajectory_msgs/msg/JointTrajectory` on its
//! `~/joint_trajectory` topic, default `/stage_controller/joint_trajectory`), their positions
//! read from `sensor_msgs/msg/JointState` (default `/joint_states`, what ros2_control's
//! `joint_state_broadcaster` publishes), each joint found by its name. Any stage set or arm
//! under ros2_control whose five joints are x, y, z (m, prismatic) and yaw, pitch (rad,
//! revolute) works; the names are configuration ([`StageTopics::joints`]).
//!
//! - [`open`] waits (bounded) for a joint state naming every joint and for the controller's
//!   subscription to the trajectory topic; a joint state that names some of the joints but not
//!   all is a clear error ([`Ros2Error::MissingJoint`]); one naming none of them is another
//!   publisher's, skipped.
//! - A move is one trajectory of one point: the target, at rest, reached at the slowest axis's
//!   trapezoidal time ([`StageAxisModel::move_time`]). It is done when, after that time and the
//!   axes' longest settle time, the newest joint state has every joint within its accuracy.
//!   No joint state for [`StagesConfig::lost_status_after_s`] during a move is lost status;
//!   not settled within [`StagesConfig::move_timeout_s`] is a timeout naming the farthest axis.
//! - [`Positioner::status`] takes what has arrived and never waits. JointState says nothing of
//!   alarms or limit switches: the status is `Moving` until the move's time and settle have
//!   passed, `Hold` after a hold, `Idle` otherwise, and has no limit pins.
//! - A hold is a trajectory without points, which a `joint_trajectory_controller` takes as
//!   "stop and hold where you are" (so does dropping the stages).

use std::time::{Duration, Instant};

use rustdds::no_key::{DataReader, DataWriter};
use rustdds::{DataWriterStatus, DomainParticipant, StatusEvented};
use vena_hal::{
    HwError, Positioner, STAGE_AXES, StageAxisModel, StageError, StageJoints, StageMotion,
    StageMove, StageStatus,
};

use crate::msg::{self, JointState, JointTrajectory, JointTrajectoryPoint};
use crate::topics::{command_qos, dds_topic, sensor_qos};
use crate::{Ros2Error, reader, writer};

const DEVICE: &str = "ROS 2 stage controller";
/// Between two looks at the joint states while a move runs or open waits.
const POLL: Duration = Duration::from_millis(2);

pub use vena_control::urdf::STAGE_JOINTS;

/// Where the stage controller is on ROS 2.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StageTopics {
    /// The controller's `trajectory_msgs/msg/JointTrajectory` topic (default
    /// `/stage_controller/joint_trajectory`).
    pub trajectory: String,
    /// The `sensor_msgs/msg/JointState` topic with the stage joints (default `/joint_states`).
    pub state: String,
    /// The joints of x, y, z (prismatic, m) and yaw, pitch (revolute, rad), in that order
    /// (default [`STAGE_JOINTS`]).
    pub joints: [String; 5],
}

impl Default for StageTopics {
    fn default() -> Self {
        Self {
            trajectory: "/stage_controller/joint_trajectory".into(),
            state: "/joint_states".into(),
            joints: STAGE_JOINTS.map(str::to_owned),
        }
    }
}

impl StageTopics {
    /// Checks the names: the topics absolute ROS 2 names, the joints five distinct non-empty
    /// names.
    ///
    /// # Errors
    /// [`Ros2Error::TopicName`], naming the first bad one.
    pub fn validate(&self) -> Result<(), Ros2Error> {
        dds_topic(&self.trajectory)?;
        dds_topic(&self.state)?;
        for (i, joint) in self.joints.iter().enumerate() {
            let bad = |why| Ros2Error::TopicName {
                name: joint.clone(),
                why,
            };
            if joint.is_empty() {
                return Err(bad("a stage joint's name is empty"));
            }
            if self.joints[..i].contains(joint) {
                return Err(bad("names two stage axes (each joint drives one)"));
            }
        }
        Ok(())
    }

    /// Where each joint is in `msg`: `Some` index for each, or the names it lacks.
    fn find(&self, msg: &JointState) -> Result<[usize; 5], Vec<&str>> {
        let found = self
            .joints
            .each_ref()
            .map(|j| msg.name.iter().position(|n| n == j));
        if found.iter().all(Option::is_some) {
            return Ok(found.map(|i| i.unwrap_or_default()));
        }
        Err(self
            .joints
            .iter()
            .zip(found)
            .filter(|(_, i)| i.is_none())
            .map(|(j, _)| j.as_str())
            .collect())
    }
}

/// How the stages are driven.
#[derive(Clone, Debug, PartialEq)]
pub struct StagesConfig {
    /// The topics and joints.
    pub topics: StageTopics,
    /// The axes' travel, speed, accuracy and settle time (the rig's,
    /// `vena_control::RigConfig::stage_axes`).
    pub axes: [StageAxisModel; 5],
    /// From [`open`] to a joint state with every joint and the controller subscribed, at
    /// most, in s (default 10: DDS discovery on a loaded host).
    pub connect_timeout_s: f64,
    /// A move not settled within this is a timeout, in s (default 30).
    pub move_timeout_s: f64,
    /// No joint state for this long during a move fails it, in s (default 0.25).
    pub lost_status_after_s: f64,
}

impl StagesConfig {
    /// The default topics and times for `axes`.
    pub fn new(axes: [StageAxisModel; 5]) -> Self {
        Self {
            topics: StageTopics::default(),
            axes,
            connect_timeout_s: 10.0,
            move_timeout_s: 30.0,
            lost_status_after_s: 0.25,
        }
    }
}

/// The newest stage position received, and when.
#[derive(Clone, Copy, Debug)]
struct Received {
    at: Instant,
    position: StageJoints,
}

/// The stages on ROS 2.
pub struct Ros2Stages {
    /// Kept: the reader and writer live on its threads.
    _participant: DomainParticipant,
    state: DataReader<JointState>,
    trajectory: DataWriter<JointTrajectory>,
    config: StagesConfig,
    newest: Option<Received>,
    /// Whether `newest` came since the last status.
    fresh: bool,
    /// The move under way: until when it moves (its time and the settle).
    moving_until: Option<Instant>,
    held: bool,
    /// Joint states without any of the stage joints (another publisher's).
    foreign: u64,
}

impl std::fmt::Debug for Ros2Stages {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Stages")
            .field("topics", &self.config.topics)
            .field("newest", &self.newest)
            .field("held", &self.held)
            .finish_non_exhaustive()
    }
}

/// Opens the stage controller on `participant`: subscribes to its joint states, publishes
/// its trajectories, and waits (at most [`StagesConfig::connect_timeout_s`]) for a joint state
/// with every stage joint and for the controller's subscription.
///
/// # Errors
/// [`Ros2Error::TopicName`]: a bad topic or joint name; [`Ros2Error::MissingJoint`]: the
/// joint states lack a stage joint; [`Ros2Error::Device`]: no joint state, or no subscriber
/// to the trajectory topic, in time; [`Ros2Error::Dds`]: DDS refused a reader or writer.
pub fn open(
    participant: &DomainParticipant,
    config: StagesConfig,
) -> Result<Ros2Stages, Ros2Error> {
    config.topics.validate()?;
    let t = &config.topics;
    let state = reader::<JointState>(participant, &t.state, &sensor_qos())?;
    let trajectory = writer::<JointTrajectory>(participant, &t.trajectory, &command_qos())?;
    let mut stages = Ros2Stages {
        _participant: participant.clone(),
        state,
        trajectory,
        config,
        newest: None,
        fresh: false,
        moving_until: None,
        held: false,
        foreign: 0,
    };
    let timeout = seconds(stages.config.connect_timeout_s);
    let start = Instant::now();
    let mut subscribed = false;
    for _ in 0..=(timeout.as_millis() / POLL.as_millis()).saturating_add(1) {
        stages.take().map_err(|e| match e {
            Taken::Missing(missing) => missing,
            Taken::Hw(e) => Ros2Error::Device(e),
        })?;
        while let Some(status) = stages.trajectory.try_recv_status() {
            if let DataWriterStatus::PublicationMatched { current, .. } = status {
                subscribed = current.count() > 0;
            }
        }
        if (subscribed && stages.newest.is_some()) || start.elapsed() >= timeout {
            break;
        }
        std::thread::sleep(POLL);
    }
    let waited = start.elapsed().as_secs_f64();
    let t = &stages.config.topics;
    if stages.newest.is_none() {
        let also = match stages.foreign {
            0 => String::new(),
            n => format!(" ({n} came without any of the joints {:?})", t.joints),
        };
        return Err(Ros2Error::Device(HwError::Timeout {
            device: DEVICE,
            detail: format!(
                "no sensor_msgs/msg/JointState with the stage joints on {} within {waited:.1} s{also}",
                t.state
            ),
        }));
    }
    if !subscribed {
        return Err(Ros2Error::Device(HwError::Timeout {
            device: DEVICE,
            detail: format!(
                "no joint_trajectory_controller subscribed to {} within {waited:.1} s",
                t.trajectory
            ),
        }));
    }
    Ok(stages)
}

/// A time of the configuration, within 0..1 h (NaN: 0).
fn seconds(s: f64) -> Duration {
    let s = if s.is_nan() { 0.0 } else { s };
    Duration::from_secs_f64(s.clamp(0.0, 3600.0))
}

/// What taking the joint states found wrong.
enum Taken {
    Missing(Ros2Error),
    Hw(HwError),
}

impl From<Taken> for HwError {
    fn from(t: Taken) -> Self {
        match t {
            Taken::Hw(e) => e,
            Taken::Missing(e) => HwError::Device {
                device: DEVICE,
                detail: e.to_string(),
            },
        }
    }
}

impl Ros2Stages {
    /// The topics and joints.
    pub fn topics(&self) -> &StageTopics {
        &self.config.topics
    }

    /// The newest position received.
    pub fn position(&self) -> Option<StageJoints> {
        self.newest.map(|r| r.position)
    }

    /// Takes the joint states that have arrived (at most 256): the newest with the stage
    /// joints is kept.
    fn take(&mut self) -> Result<(), Taken> {
        for _ in 0..256 {
            let sample = self.state.take_next_sample().map_err(|e| {
                Taken::Hw(HwError::failed(
                    DEVICE,
                    "taking a joint state",
                    e.to_string(),
                ))
            })?;
            let Some(sample) = sample else { break };
            let msg = sample.value();
            let t = &self.config.topics;
            let index = match t.find(msg) {
                Ok(index) => index,
                Err(missing) if missing.len() == 5 => {
                    self.foreign += 1;
                    continue;
                }
                Err(missing) => {
                    return Err(Taken::Missing(Ros2Error::MissingJoint {
                        topic: t.state.clone(),
                        joint: missing[0].to_owned(),
                        names: msg.name.clone(),
                    }));
                }
            };
            let mut axes = [0.0; 5];
            for (i, &k) in index.iter().enumerate() {
                match msg.position.get(k) {
                    Some(v) if v.is_finite() => axes[i] = *v,
                    other => {
                        return Err(Taken::Hw(HwError::Device {
                            device: DEVICE,
                            detail: format!(
                                "{}: joint {:?} has position {other:?} (of {} positions for {} \
                                 names)",
                                t.state,
                                t.joints[i],
                                msg.position.len(),
                                msg.name.len()
                            ),
                        }));
                    }
                }
            }
            self.newest = Some(Received {
                at: Instant::now(),
                position: StageJoints { axes },
            });
            self.fresh = true;
        }
        Ok(())
    }

    fn publish(&mut self, points: Vec<JointTrajectoryPoint>) -> Result<(), HwError> {
        let message = JointTrajectory {
            header: msg::Header::default(),
            joint_names: self.config.topics.joints.to_vec(),
            points,
        };
        self.trajectory.write(message, None).map_err(|e| {
            HwError::failed(
                DEVICE,
                format!("publishing on {}", self.config.topics.trajectory),
                e.to_string(),
            )
        })
    }

    fn motion(&self, now: Instant) -> StageMotion {
        if self.held {
            StageMotion::Hold
        } else if self.moving_until.is_some_and(|t| now < t) {
            StageMotion::Moving
        } else {
            StageMotion::Idle
        }
    }

    fn lost(&self, since: Instant) -> StageError {
        StageError::Hw(HwError::Timeout {
            device: DEVICE,
            detail: format!(
                "no JointState on {} for {:.3} s during a move (allowed {:.3} s)",
                self.config.topics.state,
                since.elapsed().as_secs_f64(),
                self.config.lost_status_after_s
            ),
        })
    }
}

impl Positioner for Ros2Stages {
    fn move_to(&mut self, target: &StageJoints) -> Result<StageMove, StageError> {
        let axes = self.config.axes;
        StageAxisModel::check_target(&axes, target)?;
        self.take().map_err(HwError::from)?;
        let lost_after = seconds(self.config.lost_status_after_s);
        let Some(here) = self.newest.filter(|r| r.at.elapsed() <= lost_after) else {
            let since = self.newest.map_or_else(Instant::now, |r| r.at);
            return Err(self.lost(since));
        };
        // The slowest axis's trapezoidal time (at least 10 ms: a controller refuses a point
        // at its start), then the longest settle.
        let time = (0..5)
            .map(|i| axes[i].move_time(target.axes[i] - here.position.axes[i]))
            .fold(0.01, f64::max);
        let settle = axes.iter().map(|a| a.settle).fold(0.0, f64::max);
        self.publish(vec![JointTrajectoryPoint {
            positions: target.axes.to_vec(),
            velocities: vec![0.0; 5],
            time_from_start: msg::Duration::from_secs_f64(time),
            ..JointTrajectoryPoint::default()
        }])?;
        let start = Instant::now();
        let done_after = start + seconds(time + settle);
        self.moving_until = Some(done_after);
        self.held = false;
        let timeout = seconds(self.config.move_timeout_s);
        let mut last_state = start;
        for _ in 0..=(timeout.as_millis() / POLL.as_millis()).saturating_add(1) {
            self.take().map_err(HwError::from)?;
            if let Some(r) = self.newest.filter(|r| r.at > last_state) {
                last_state = r.at;
                let settled =
                    (0..5).all(|i| (r.position.axes[i] - target.axes[i]).abs() <= axes[i].accuracy);
                if r.at >= done_after && settled {
                    self.moving_until = None;
                    return Ok(StageMove {
                        reached: r.position,
                        duration_s: start.elapsed().as_secs_f64(),
                    });
                }
            }
            if last_state.elapsed() > lost_after {
                return Err(self.lost(last_state));
            }
            if start.elapsed() >= timeout {
                break;
            }
            std::thread::sleep(POLL);
        }
        let reached = self.newest.map_or(here.position, |r| r.position);
        let (i, e) = (0..5)
            .map(|i| (i, (reached.axes[i] - target.axes[i]).abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        let a = &axes[i];
        Err(StageError::Timeout {
            axis: STAGE_AXES[i],
            timeout_s: timeout.as_secs_f64(),
            error: a.to_user(e),
            accuracy: a.to_user(a.accuracy),
            unit: a.unit(),
        })
    }

    fn status(&mut self, now: f64) -> Result<Option<StageStatus>, HwError> {
        self.take()?;
        if !std::mem::take(&mut self.fresh) {
            return Ok(None);
        }
        Ok(self.newest.map(|r| StageStatus {
            t: now,
            position: r.position,
            motion: self.motion(Instant::now()),
            limit_pins: 0,
        }))
    }

    fn hold(&mut self) -> Result<(), HwError> {
        self.held = true;
        self.moving_until = None;
        self.publish(Vec::new())
    }
}

impl Drop for Ros2Stages {
    /// A host that goes away leaves the stages held, not moving on.
    fn drop(&mut self) {
        let _ = self.publish(Vec::new());
    }
}
