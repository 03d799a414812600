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
