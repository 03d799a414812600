//! The feed axis over DDS: its state from `sensor_msgs/msg/JointState` (the feed joint's
//! position in m, velocity in m/s), its command to `std_msgs/msg/Float64MultiArray` (one
//! velocity in m/s, ros2_control's velocity `forward_command_controller`). A stop is velocity
//! 0, sent again and again (the runner writes it each cycle until the joint reports rest).
//! A joint that stops reporting for [`FeedConfig::no_reply_after`] is an axis that does not
//! answer ([`AxisFault::NoReply`]): the supervisor stops the trial.

use rustdds::no_key::{DataReader, DataWriter};
use vena_hal::{AxisCommand, AxisFault, AxisState, FeedAxis, HwError};

use crate::msg::{Float64MultiArray, JointState};

const DEVICE: &str = "ROS 2 feed joint";

/// The feed's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedConfig {
    /// Longest time without a joint state before the axis counts as silent, in s (default:
    /// 0.1).
    pub no_reply_after: f64,
    /// An unchanged command is sent again after this long, in s (default: 0.01: a reliable
    /// topic is not flooded at the controller's 1 kHz).
    pub repeat_after: f64,
}

impl Default for FeedConfig {
    fn default() -> Self {
        Self {
            no_reply_after: 0.1,
            repeat_after: 0.01,
        }
    }
}

/// What became of the joint states received.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JointCounters {
    /// Joint states received.
    pub received: u64,
    /// Without the feed joint (or its position).
    pub without_joint: u64,
    /// A NaN or infinite position or velocity.
    pub non_finite: u64,
    /// Commands published.
    pub commands_sent: u64,
}

/// The feed axis on a joint-state topic and a command topic.
pub struct DdsFeed {
    state: DataReader<JointState>,
    command: DataWriter<Float64MultiArray>,
    joint: String,
    config: FeedConfig,
    axis: AxisState,
    /// When the last joint state came, on the controller's clock, in s.
    last_reply: Option<f64>,
    /// The last position and its stamp (s since the epoch), for a velocity when none is sent.
    last_position: Option<(f64, f64)>,
    last_sent: Option<(f64, f64)>,
    counters: JointCounters,
}

impl std::fmt::Debug for DdsFeed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DdsFeed")
            .field("joint", &self.joint)
            .field("axis", &self.axis)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl DdsFeed {
    /// The feed joint `joint` on these topics.
    pub fn new(
        state: DataReader<JointState>,
        command: DataWriter<Float64MultiArray>,
        joint: &str,
        config: FeedConfig,
    ) -> Self {
        Self {
            state,
            command,
            joint: joint.to_owned(),
            config,
            axis: AxisState::default(),
            last_reply: None,
            last_position: None,
            last_sent: None,
            counters: JointCounters::default(),
        }
    }

    /// What became of the joint states so far.
    pub fn counters(&self) -> JointCounters {
        self.counters
    }

    /// Takes one joint state: the feed joint's position and velocity, if it is there and finite.
    fn take(&mut self, msg: &JointState) -> Option<(f64, f64)> {
        self.counters.received += 1;
        let Some(i) = msg.name.iter().position(|n| *n == self.joint) else {
            self.counters.without_joint += 1;
            return None;
        };
        let Some(&position) = msg.position.get(i) else {
            self.counters.without_joint += 1;
            return None;
        };
        let stamp = msg.header.stamp.as_secs_f64();
        let velocity = match msg.velocity.get(i) {
            Some(&v) => v,
            // No velocity sent: the change of position over the stamps.
            None => match self.last_position {
                Some((p, t)) if stamp > t => (position - p) / (stamp - t),
                _ => 0.0,
            },
        };
        if !(position.is_finite() && velocity.is_finite()) {
            self.counters.non_finite += 1;
            return None;
        }
        self.last_position = Some((position, stamp));
        Some((position, velocity))
    }
}

impl FeedAxis for DdsFeed {
    fn read(&mut self, now: f64) -> Result<AxisState, HwError> {
        for _ in 0..256 {
            let sample = self
                .state
                .take_next_sample()
                .map_err(|e| HwError::failed(DEVICE, "taking a joint state", e.to_string()))?;
            let Some(sample) = sample else { break };
            if let Some((position, velocity)) = self.take(sample.value()) {
                self.axis.position = position;
                self.axis.velocity = velocity;
                self.axis.fault = None;
                self.last_reply = Some(now);
            }
        }
        if self
            .last_reply
            .is_some_and(|t| now - t > self.config.no_reply_after)
        {
            self.axis.fault = Some(AxisFault::NoReply);
        }
        Ok(self.axis)
    }

    fn write(&mut self, now: f64, command: AxisCommand) -> Result<(), HwError> {
        let v = command.velocity();
        let due = match self.last_sent {
            Some((sent_v, t)) => sent_v != v || now - t >= self.config.repeat_after,
            None => true,
        };
        if !due {
            return Ok(());
        }
        let msg = Float64MultiArray {
            data: vec![v],
            ..Float64MultiArray::default()
        };
        self.command
            .write(msg, None)
            .map_err(|e| HwError::failed(DEVICE, "publishing the command", e.to_string()))?;
        self.last_sent = Some((v, now));
        self.counters.commands_sent += 1;
        Ok(())
    }

    fn has_status(&self) -> bool {
        self.last_reply.is_some()
    }

    fn last_status_t(&self) -> Option<f64> {
        self.last_reply
    }
}
