//! The ROS 2 robot as vena's [`Devices`]: the sensor and the feed over DDS, a cycle on each
//! wrench message (the wait polls the wrench reader, so no tick stands between a force drop
//! and the stop), and the node's stop topic as the operator's stop.

use rustdds::mio1::{Events, Interest, Poll, Token};
use rustdds::no_key::DataReader;
use rustdds::{DomainParticipant, TopicKind};
use vena_control::StopSignal;
use vena_hal::{Clock, Devices, FeedAxis, ForceSensor};
use vena_hw::driver::Mounting;

use crate::feed::{DdsFeed, FeedConfig};
use crate::msg::{Empty, Float64MultiArray, JointState, RosMessage, WrenchStamped};
use crate::sensor::{DdsSensor, Stamps};
use crate::topics::{Topics, command_qos, dds_topic, sensor_qos};
use crate::{DdsNetwork, Ros2Error};

const WRENCH: Token = Token(0);
const STOP: Token = Token(1);

/// How the node is wired to the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeConfig {
    /// The DDS domain (ROS_DOMAIN_ID; default 0).
    pub domain: u16,
    /// The network DDS may use (default: loopback only).
    pub network: DdsNetwork,
    /// The topics and the feed joint.
    pub topics: Topics,
    /// How the sensor is mounted (`--axial`).
    pub mounting: Mounting,
    /// Oldest wrench stamp taken, in s (the supervisor's watchdog).
    pub max_age: f64,
    /// The clock of the wrench stamps (default: the host's, absolute).
    pub stamps: Stamps,
    /// The feed's settings.
    pub feed: FeedConfig,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            domain: 0,
            network: DdsNetwork::Loopback,
            topics: Topics::default(),
            mounting: Mounting::default(),
            max_age: 0.01,
            stamps: Stamps::default(),
            feed: FeedConfig::default(),
        }
    }
}

/// The DDS topic of the ROS 2 topic `name`, for messages `M`.
fn topic<M: RosMessage>(
    participant: &DomainParticipant,
    name: &str,
    qos: &rustdds::QosPolicies,
) -> Result<rustdds::Topic, Ros2Error> {
    participant
        .create_topic(dds_topic(name)?, M::TYPE_NAME.into(), qos, TopicKind::NoKey)
        .map_err(|e| Ros2Error::Dds(format!("the topic {name}: {e}")))
}

/// A subscription on the ROS 2 topic `name`.
pub fn reader<M: RosMessage>(
    participant: &DomainParticipant,
    name: &str,
    qos: &rustdds::QosPolicies,
) -> Result<DataReader<M>, Ros2Error> {
    let topic = topic::<M>(participant, name, qos)?;
    participant
        .create_subscriber(qos)
        .and_then(|s| s.create_datareader_no_key_cdr::<M>(&topic, Some(qos.clone())))
        .map_err(|e| Ros2Error::Dds(format!("subscribing to {name}: {e}")))
}

/// A publisher on the ROS 2 topic `name`.
pub fn writer<M: RosMessage>(
    participant: &DomainParticipant,
    name: &str,
    qos: &rustdds::QosPolicies,
) -> Result<rustdds::no_key::DataWriter<M>, Ros2Error> {
    let topic = topic::<M>(participant, name, qos)?;
    participant
        .create_publisher(qos)
        .and_then(|p| p.create_datawriter_no_key_cdr::<M>(&topic, Some(qos.clone())))
        .map_err(|e| Ros2Error::Dds(format!("publishing on {name}: {e}")))
}

/// The robot over DDS.
pub struct Ros2Devices {
    /// The force sensor.
    pub sensor: DdsSensor,
    /// The feed axis.
    pub feed: DdsFeed,
    stop_topic: DataReader<Empty>,
    stop: StopSignal,
    poll: Poll,
    events: Events,
}

impl std::fmt::Debug for Ros2Devices {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Devices")
            .field("sensor", &self.sensor)
            .field("feed", &self.feed)
            .finish_non_exhaustive()
    }
}

impl Ros2Devices {
    /// Subscribes to the robot's topics on `participant`; a message on the node's stop topic
    /// raises `stop`.
    ///
    /// # Errors
    /// [`Ros2Error`]: a bad topic name, or DDS refused a reader or writer.
    pub fn open(
        participant: &DomainParticipant,
        config: &NodeConfig,
        stop: StopSignal,
    ) -> Result<Self, Ros2Error> {
        let t = &config.topics;
        t.validate()?;
        let mut wrench = reader::<WrenchStamped>(participant, &t.wrench, &sensor_qos())?;
        let state = reader::<JointState>(participant, &t.feed_state, &sensor_qos())?;
        let command = writer::<Float64MultiArray>(participant, &t.feed_command, &command_qos())?;
        let mut stop_topic = reader::<Empty>(participant, &t.node_topic("stop"), &command_qos())?;
        let poll = Poll::new().map_err(|e| Ros2Error::Dds(format!("a poll: {e}")))?;
        let register = |e: std::io::Error| Ros2Error::Dds(format!("polling a reader: {e}"));
        poll.registry()
            .register(&mut wrench, WRENCH, Interest::READABLE)
            .map_err(register)?;
        poll.registry()
            .register(&mut stop_topic, STOP, Interest::READABLE)
            .map_err(register)?;
        Ok(Self {
            sensor: DdsSensor::new(wrench, config.max_age, config.stamps, config.mounting),
            feed: DdsFeed::new(state, command, &t.feed_joint, config.feed),
            stop_topic,
            stop,
            poll,
            events: Events::with_capacity(8),
        })
    }

    /// Takes the stop topic's messages; raises the stop if there was one.
    fn take_stop(&mut self) {
        let mut any = false;
        for _ in 0..64 {
            match self.stop_topic.take_next_sample() {
                Ok(Some(_)) => any = true,
                _ => break,
            }
        }
        if any {
            self.stop.request();
        }
    }
}

impl Devices for Ros2Devices {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        &mut self.sensor
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        &mut self.feed
    }

    fn wait(&mut self, clock: &mut dyn Clock, deadline: f64) {
        let left = deadline - clock.now();
        if left > 0.0 {
            let timeout = std::time::Duration::from_secs_f64(left);
            if self.poll.poll(&mut self.events, Some(timeout)).is_err() {
                clock.sleep_until(deadline);
            }
        }
        self.take_stop();
    }
}
