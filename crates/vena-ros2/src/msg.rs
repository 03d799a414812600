//! The ROS 2 messages vena speaks, as plain structs in the field order of their `.msg` files:
//! serde with RustDDS's CDR adapter (little-endian, XCDR1, as ROS 2's rmw layers write them)
//! puts them on the wire byte for byte as a ROS 2 node does. Each carries its DDS type name
//! ([`RosMessage::TYPE_NAME`]): the ROS 2 name with `msg::dds_::` and a trailing underscore.

use serde::{Deserialize, Serialize};

/// A ROS 2 message type: its name on DDS.
pub trait RosMessage: Serialize + for<'de> Deserialize<'de> + 'static {
    /// The DDS type name (`geometry_msgs::msg::dds_::WrenchStamped_`).
    const TYPE_NAME: &'static str;
}

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the UNIX epoch (ROS time).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Time {
    /// The time of `seconds` since the epoch (negative or past 2038: clamped).
    pub fn from_secs_f64(seconds: f64) -> Time {
        let sec = seconds.floor();
        let nanosec = ((seconds - sec) * 1e9).round().clamp(0.0, 999_999_999.0) as u32;
        Time {
            sec: sec.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32,
            nanosec,
        }
    }

    /// Seconds since the epoch.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The system clock now (ROS 2's default clock).
    pub fn now() -> Time {
        Time::from_secs_f64(unix_now())
    }
}

/// The system clock, in s since the UNIX epoch (0 before it).
pub fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Vector3 {
    /// The vector of three components.
    pub fn from_array([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }

    /// The three components.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
}

/// `geometry_msgs/msg/Wrench`: force in N, torque in N m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, in N.
    pub force: Vector3,
    /// Torque, in N m.
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: the force sensor's message.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

impl RosMessage for WrenchStamped {
    const TYPE_NAME: &'static str = "geometry_msgs::msg::dds_::WrenchStamped_";
}

impl WrenchStamped {
    /// The six axes Fx Fy Fz (N) Tx Ty Tz (N m).
    pub fn axes(&self) -> [f64; 6] {
        let [fx, fy, fz] = self.wrench.force.to_array();
        let [tx, ty, tz] = self.wrench.torque.to_array();
        [fx, fy, fz, tx, ty, tz]
    }
}

/// `sensor_msgs/msg/JointState`: the feed joint's position (m, a prismatic joint) and velocity
/// (m/s) among the others, by name.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// The joints' names.
    pub name: Vec<String>,
    /// Positions, in the order of `name` (m for prismatic joints).
    pub position: Vec<f64>,
    /// Velocities (may be empty).
    pub velocity: Vec<f64>,
    /// Efforts (may be empty).
    pub effort: Vec<f64>,
}

impl RosMessage for JointState {
    const TYPE_NAME: &'static str = "sensor_msgs::msg::dds_::JointState_";
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// The dimension's label.
    pub label: String,
    /// Its size.
    pub size: u32,
    /// Its stride.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions (empty for a flat array).
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`: the feed command, one velocity in m/s (ros2_control's
/// velocity `forward_command_controller` takes one value per joint).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// The layout (empty: a flat array).
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

impl RosMessage for Float64MultiArray {
    const TYPE_NAME: &'static str = "std_msgs::msg::dds_::Float64MultiArray_";
}

/// `std_msgs/msg/Float64`: the tip's impedance, in ohm (the confirmation channel; no header:
/// dated on arrival, `crate::confirmation`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    /// The value.
    pub data: f64,
}

impl RosMessage for Float64 {
    const TYPE_NAME: &'static str = "std_msgs::msg::dds_::Float64_";
}

/// `std_msgs/msg/Bool`: a flashback detector's "blood confirmed" level.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Bool {
    /// The level.
    pub data: bool,
}

impl RosMessage for Bool {
    const TYPE_NAME: &'static str = "std_msgs::msg::dds_::Bool_";
}

/// `std_msgs/msg/String`: the node's trial state and events, one JSON document each.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl RosMessage for StringMsg {
    const TYPE_NAME: &'static str = "std_msgs::msg::dds_::String_";
}

/// `std_msgs/msg/Empty`: the start and stop requests (IDL gives an empty struct one byte).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Empty {
    /// Always 0.
    pub structure_needs_at_least_one_member: u8,
}

impl RosMessage for Empty {
    const TYPE_NAME: &'static str = "std_msgs::msg::dds_::Empty_";
}

/// `rosgraph_msgs/msg/Clock`: a simulator's time on `/clock` (ROS time under `use_sim_time`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClockMsg {
    /// The simulated time.
    pub clock: Time,
}

impl RosMessage for ClockMsg {
    const TYPE_NAME: &'static str = "rosgraph_msgs::msg::dds_::Clock_";
}

/// `builtin_interfaces/msg/Duration`: a span of ROS time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Duration {
    /// The span of `seconds` (negative: 0; past 2^31 s: clamped).
    pub fn from_secs_f64(seconds: f64) -> Duration {
        let t = Time::from_secs_f64(seconds.max(0.0));
        Duration {
            sec: t.sec,
            nanosec: t.nanosec,
        }
    }

    /// In s.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`: where the joints are to be at `time_from_start`
/// (positions in m or rad, in the order of the trajectory's `joint_names`; the other arrays
/// may be empty).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    /// Positions, m (prismatic) or rad (revolute).
    pub positions: Vec<f64>,
    /// Velocities (empty: the controller's interpolation decides).
    pub velocities: Vec<f64>,
    /// Accelerations (may be empty).
    pub accelerations: Vec<f64>,
    /// Efforts (may be empty).
    pub effort: Vec<f64>,
    /// When the point is to be reached, from the trajectory's start.
    pub time_from_start: Duration,
}

/// `trajectory_msgs/msg/JointTrajectory`: what a ros2_control `joint_trajectory_controller`
/// takes on its `~/joint_trajectory` topic. A stamp of 0 starts it on arrival; a trajectory
/// without points cancels the one under way and holds the joints where they are.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Stamp (0: now) and frame.
    pub header: Header,
    /// The joints, by name.
    pub joint_names: Vec<String>,
    /// The waypoints, in time order.
    pub points: Vec<JointTrajectoryPoint>,
}

impl RosMessage for JointTrajectory {
    const TYPE_NAME: &'static str = "trajectory_msgs::msg::dds_::JointTrajectory_";
}

/// `geometry_msgs/msg/Quaternion`: a rotation, (x, y, z, w), unit length.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w (1 for no rotation).
    pub w: f64,
}

impl Default for Quaternion {
    /// No rotation.
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Transform`: a child frame's pose in its parent's, translation in m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// The child's origin in the parent's frame, in m.
    pub translation: Vector3,
    /// The child's axes in the parent's frame.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: one edge of the `/tf` tree.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp, and the parent frame as `frame_id`.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`: what `/tf` carries.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms, one per joint.
    pub transforms: Vec<TransformStamped>,
}

impl RosMessage for TFMessage {
    const TYPE_NAME: &'static str = "tf2_msgs::msg::dds_::TFMessage_";
}

/// `message` as it goes on the wire: CDR, little-endian, without the 4-byte encapsulation
/// header (which RustDDS adds).
///
/// # Errors
/// A message serde cannot write as CDR (none of this module's).
pub fn encode<M: RosMessage>(message: &M) -> Result<Vec<u8>, String> {
    use rustdds::no_key::SerializerAdapter;
    rustdds::CDRSerializerAdapter::<M>::to_bytes(message)
        .map(|b| b.to_vec())
        .map_err(|e| e.to_string())
}

/// A message from its CDR bytes (little-endian, no encapsulation header), as the readers take
/// them: truncated or garbage bytes are an error, never a panic.
///
/// # Errors
/// What the CDR decoder says is wrong with the bytes.
pub fn decode<M: RosMessage>(bytes: &[u8]) -> Result<M, String> {
    use rustdds::no_key::DeserializerAdapter;
    rustdds::CDRDeserializerAdapter::<M>::from_bytes(
        bytes,
        rustdds::RepresentationIdentifier::CDR_LE,
    )
    .map_err(|e| e.to_string())
}
