//! The robot shown on ROS 2, as `robot_state_publisher` shows one: the URDF on
//! `/robot_description` (`std_msgs/msg/String`, reliable, transient local: a viewer that joins
//! later still gets it) once, and each joint's child frame in its parent on `/tf`
//! (`tf2_msgs/msg/TFMessage`, reliable, keep last 100, as tf2 publishes it) at
//! [`RobotView::PERIOD_S`]: base -> the five stages -> the feed -> the needle tip, and the
//! sensor frame (`ft_sensor`), stamped with the host's clock.
//!
//! The joint values are the robot's own: the stage joints from their `JointState` topic (by
//! name, [`StageTopics`]) and the feed from the feed joint's; until a joint state gives one, the
//! stages stand at the pose given (the trial's plan) and the feed at 0.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use rustdds::policy::{Durability, History, Reliability};
use rustdds::{DomainParticipant, QosPolicies, QosPolicyBuilder};
use vena_control::urdf::{FEED_JOINT, STAGE_JOINTS, Urdf};
use vena_hal::StageJoints;

use crate::msg::{
    Header, JointState, Quaternion, StringMsg, TFMessage, Time, Transform, TransformStamped,
    Vector3,
};
use crate::stages::StageTopics;
use crate::topics::sensor_qos;
use crate::{Ros2Error, reader, writer};

/// What the view shows and where the joint values come from.
#[derive(Clone, Debug)]
pub struct ViewConfig {
    /// The robot's URDF (default: the paper's robot).
    pub urdf: String,
    /// The stage joints' state topic and names.
    pub stages: StageTopics,
    /// The feed joint's `sensor_msgs/msg/JointState` topic.
    pub feed_state: String,
    /// The feed joint's name in it.
    pub feed_joint: String,
    /// Where the stages stand until their joint state comes (m, rad).
    pub pose: StageJoints,
}

/// `/robot_description`'s QoS: reliable, keep last 1, transient local.
pub fn description_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .history(History::KeepLast { depth: 1 })
        .durability(Durability::TransientLocal)
        .build()
}

/// `/tf`'s QoS (tf2's): reliable, keep last 100, volatile.
pub fn tf_qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .history(History::KeepLast { depth: 100 })
        .durability(Durability::Volatile)
        .build()
}

/// The transforms of `urdf` at the joint values `value(name)`, as `/tf` carries them.
pub fn tf_message(urdf: &Urdf, stamp: Time, value: impl Fn(&str) -> f64) -> TFMessage {
    TFMessage {
        transforms: urdf
            .transforms(value)
            .into_iter()
            .map(|t| TransformStamped {
                header: Header {
                    stamp,
                    frame_id: t.parent,
                },
                child_frame_id: t.child,
                transform: Transform {
                    translation: Vector3::from_array(t.translation),
                    rotation: Quaternion {
                        x: t.rotation[0],
                        y: t.rotation[1],
                        z: t.rotation[2],
                        w: t.rotation[3],
                    },
                },
            })
            .collect(),
    }
}

/// The publisher of `/tf` and `/robot_description`, on its own thread; dropping it stops it.
#[derive(Debug)]
pub struct RobotView {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl RobotView {
    /// Between two `/tf` messages, in s (20 Hz).
    pub const PERIOD_S: f64 = 0.05;

    /// Publishes the URDF and starts the `/tf` thread.
    ///
    /// # Errors
    /// [`Ros2Error`]: the URDF does not parse ([`Ros2Error::Dds`] naming it), a bad topic, or
    /// DDS refused.
    pub fn start(participant: &DomainParticipant, config: ViewConfig) -> Result<Self, Ros2Error> {
        config.stages.validate()?;
        let urdf = Urdf::parse(&config.urdf)
            .map_err(|e| Ros2Error::Dds(format!("the robot description: {e}")))?;
        let description =
            writer::<StringMsg>(participant, "/robot_description", &description_qos())?;
        description
            .write(
                StringMsg {
                    data: config.urdf.clone(),
                },
                None,
            )
            .map_err(|e| Ros2Error::Dds(format!("publishing /robot_description: {e}")))?;
        let tf = writer::<TFMessage>(participant, "/tf", &tf_qos())?;
        let mut stages = reader::<JointState>(participant, &config.stages.state, &sensor_qos())?;
        // The same topic twice (a robot publishing every joint on /joint_states): one reader.
        let mut feed = if config.feed_state == config.stages.state {
            None
        } else {
            Some(reader::<JointState>(
                participant,
                &config.feed_state,
                &sensor_qos(),
            )?)
        };
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("ros2-tf".into())
            .spawn(move || {
                // The writer of /robot_description lives as long as the view: a late viewer
                // gets the URDF from it.
                let _description = description;
                let mut values = Values::new(&config);
                while !flag.load(Ordering::Relaxed) {
                    values.take(&mut stages);
                    if let Some(f) = feed.as_mut() {
                        values.take(f);
                    }
                    let message = tf_message(&urdf, Time::now(), |name| values.get(name));
                    // A lost /tf message is the next one's to make good.
                    let _ = tf.write(message, None);
                    std::thread::sleep(Duration::from_secs_f64(Self::PERIOD_S));
                }
            })
            .map_err(|e| Ros2Error::Dds(format!("the /tf thread: {e}")))?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for RobotView {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The URDF's joint values: the newest from the joint states, else the defaults.
struct Values {
    /// (the robot's joint name, the URDF's joint name, value)
    joints: Vec<(String, &'static str, f64)>,
}

impl Values {
    fn new(config: &ViewConfig) -> Self {
        let mut joints: Vec<(String, &'static str, f64)> = (0..5)
            .map(|i| {
                (
                    config.stages.joints[i].clone(),
                    STAGE_JOINTS[i],
                    config.pose.axes[i],
                )
            })
            .collect();
        joints.push((config.feed_joint.clone(), FEED_JOINT, 0.0));
        Self { joints }
    }

    /// Takes what `reader` has (at most 256 messages): each known joint's finite position.
    fn take(&mut self, reader: &mut rustdds::no_key::DataReader<JointState>) {
        for _ in 0..256 {
            let Ok(Some(sample)) = reader.take_next_sample() else {
                break;
            };
            let msg = sample.value();
            for (name, position) in msg.name.iter().zip(&msg.position) {
                if let Some(j) = self.joints.iter_mut().find(|j| j.0 == *name)
                    && position.is_finite()
                {
                    j.2 = *position;
                }
            }
        }
    }

    fn get(&self, urdf_joint: &str) -> f64 {
        self.joints
            .iter()
            .find(|j| j.1 == urdf_joint)
            .map_or(0.0, |j| j.2)
    }
}
