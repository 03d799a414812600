//! The node's topics: ROS 2 names (`/ft_sensor/wrench`), their DDS names (`rt/ft_sensor/wrench`),
//! and the QoS of each kind (REP 2003: sensor data best effort, keep last; commands reliable).

use rustdds::policy::{Durability, History, Reliability};
use rustdds::{QosPolicies, QosPolicyBuilder};

use crate::Ros2Error;

/// The topics a lab remaps to its robot's (their ROS 2 names, absolute).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Topics {
    /// The force sensor's `geometry_msgs/msg/WrenchStamped` (default `/ft_sensor/wrench`).
    pub wrench: String,
    /// The feed joint's `sensor_msgs/msg/JointState` (default `/feed/joint_states`).
    pub feed_state: String,
    /// The velocity command, `std_msgs/msg/Float64MultiArray` (default
    /// `/feed_controller/commands`).
    pub feed_command: String,
    /// The feed joint's name in the joint state (default `feed`).
    pub feed_joint: String,
    /// Prefix of the node's own topics: `PREFIX/state`, `PREFIX/events`, `PREFIX/start`,
    /// `PREFIX/stop` (default `/vena`).
    pub node: String,
}

impl Default for Topics {
    fn default() -> Self {
        Self {
            wrench: "/ft_sensor/wrench".into(),
            feed_state: "/feed/joint_states".into(),
            feed_command: "/feed_controller/commands".into(),
            feed_joint: "feed".into(),
            node: "/vena".into(),
        }
    }
}

impl Topics {
    /// Checks every name: topics absolute ROS 2 names, the joint not empty.
    ///
    /// # Errors
    /// [`Ros2Error::TopicName`]: a name that ROS 2 would refuse.
    pub fn validate(&self) -> Result<(), Ros2Error> {
        for name in [
            &self.wrench,
            &self.feed_state,
            &self.feed_command,
            &self.node,
        ] {
            dds_topic(name)?;
        }
        if self.feed_joint.is_empty() {
            return Err(Ros2Error::TopicName {
                name: String::new(),
                why: "the feed joint's name is empty",
            });
        }
        Ok(())
    }

    /// One of the node's own topics, `PREFIX/leaf`.
    pub fn node_topic(&self, leaf: &str) -> String {
        format!("{}/{leaf}", self.node.trim_end_matches('/'))
    }
}

/// The DDS topic of a ROS 2 topic: `rt` and the absolute name.
///
/// # Errors
/// [`Ros2Error::TopicName`]: not absolute, an empty or numeric-leading token, or a character
/// outside `[A-Za-z0-9_/]`.
pub fn dds_topic(ros_name: &str) -> Result<String, Ros2Error> {
    let bad = |why| Ros2Error::TopicName {
        name: ros_name.to_owned(),
        why,
    };
    let Some(rest) = ros_name.strip_prefix('/') else {
        return Err(bad("must be absolute (start with /)"));
    };
    for token in rest.split('/') {
        if token.is_empty() {
            return Err(bad("has an empty token (// or a trailing /)"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad("a token starts with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad("only letters, digits, _ and / are allowed"));
        }
    }
    Ok(format!("rt{ros_name}"))
}

/// Sensor data (`rclcpp::SensorDataQoS`): best effort, keep last 5, volatile.
pub fn sensor_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 5 })
        .durability(Durability::Volatile)
        .build()
}

/// Commands and the node's state (ROS 2's default QoS): reliable, keep last 10, volatile.
pub fn command_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .history(History::KeepLast { depth: 10 })
        .durability(Durability::Volatile)
        .build()
}
