//! vena as a ROS 2 node, in pure Rust on DDS (RustDDS): no ROS installation to build, test or
//! run it. The robot's force sensor (`geometry_msgs/msg/WrenchStamped`) and feed joint
//! (`sensor_msgs/msg/JointState` in, `std_msgs/msg/Float64MultiArray` velocity out) become
//! [`vena_hal::Devices`] ([`Ros2Devices`]), so the node runs the one trial runner and its
//! supervisor (`vena_control::run_trial`) as `vena run` does on the devices. The node publishes
//! the trial's state and events and takes start and stop requests ([`node`]).
//!
//! The positioning stages are a ros2_control `joint_trajectory_controller` ([`stages`]:
//! `trajectory_msgs/msg/JointTrajectory` out, `sensor_msgs/msg/JointState` in, a
//! [`vena_hal::Positioner`]); the node shows the robot on `/tf` and `/robot_description`
//! ([`tf`]).
//!
//! The second channel of entry, the tip's impedance (`std_msgs/msg/Float64`) or a flashback
//! detector's level (`std_msgs/msg/Bool`), is read by [`confirmation`] (not used by the
//! controller yet).
//!
//! DDS talks on loopback only unless told otherwise ([`DdsNetwork`]), and listens only on the
//! address it talks from ([`sockets`] checks it).

pub mod clock;
pub mod confirmation;
pub mod devices;
pub mod feed;
pub mod msg;
pub mod network;
pub mod node;
pub mod screen;
pub mod sensor;
pub mod sockets;
pub mod stages;
pub mod tf;
pub mod topics;

pub use clock::RosClock;
pub use devices::{NodeConfig, Ros2Devices, reader, writer};
pub use feed::{DdsFeed, FeedConfig, JointCounters};
pub use network::{DdsNetwork, check_sockets, participant};
pub use node::{NodeTopics, publish_trial};
pub use screen::{Rejection, WrenchCounters, WrenchScreen};
pub use sensor::{DdsSensor, Stamps};
pub use stages::{Ros2Stages, StageTopics, StagesConfig};
pub use topics::{Topics, command_qos, dds_topic, sensor_qos};

/// What went wrong setting up the node.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// A topic or joint name ROS 2 would refuse.
    #[error("topic {name:?} {why}")]
    TopicName {
        /// The name given.
        name: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// No interface of that name with an IPv4 address.
    #[error("--dds-interface {0}: no such interface with an IPv4 address")]
    Interface(String),
    /// `--use-sim-time`, and no `/clock` message came.
    #[error(
        "--use-sim-time: no /clock message within {0} s (the node's clock follows the \
         simulator's rosgraph_msgs/msg/Clock on /clock: is it publishing?)"
    )]
    NoClock(f64),
    /// DDS refused (a port taken, a reader or writer not made).
    #[error("DDS: {0}")]
    Dds(String),
    /// The joint states name some of the stage joints but not this one.
    #[error(
        "{topic}: the sensor_msgs/msg/JointState has no joint {joint:?} (it names {names:?}); \
         name the stage joints as the robot does (--stage-joints)"
    )]
    MissingJoint {
        /// The joint-state topic.
        topic: String,
        /// The joint missing.
        joint: String,
        /// The names the message gave.
        names: Vec<String>,
    },
    /// A device on ROS 2 did not answer, or answered wrong.
    #[error(transparent)]
    Device(#[from] vena_hal::HwError),
}

impl Ros2Error {
    /// Whether the user's input is at fault (a name), rather than DDS.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            Ros2Error::TopicName { .. } | Ros2Error::Interface(_) | Ros2Error::MissingJoint { .. }
        )
    }
}
