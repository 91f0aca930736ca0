//! The ROS 2 messages delayref speaks (a run's MCAP record, [`crate::mcap`];
//! DDS peers), and their definitions in ROS's `.msg` syntax as MCAP
//! schemas carry them (encoding `ros2msg`: the type's own fields, then each
//! type it uses after a line of `=`s and `MSG: package/Type`).
//!
//! The structs are the messages' fields in their declared order, which is
//! their CDR layout (serde serialises fields in order): `string` as
//! `String`, `T[]` as `Vec<T>`, `float64` as `f64`. The definitions list
//! the fields of `sensor_msgs`, `geometry_msgs`, `std_msgs` and
//! `builtin_interfaces` (ROS 2 Jazzy) and nothing else; the DRC's own
//! message is the committed `ros/delayref_msgs/msg/DrcState.msg`.

use serde::{Deserialize, Serialize};

/// A message's ROS 2 type, `PACKAGE/msg/NAME`: how DDS names it
/// (`PACKAGE::msg::dds_::NAME_`) and the MCAP schema it is logged with
/// ([`schemas`]).
pub trait RosType {
    /// The package, e.g. `sensor_msgs`.
    const PACKAGE: &'static str;
    /// The type's name, e.g. `JointState`.
    const NAME: &'static str;
}

macro_rules! ros_type {
    ($($t:ty => $package:literal / $name:literal),* $(,)?) => {
        $(impl RosType for $t {
            const PACKAGE: &'static str = $package;
            const NAME: &'static str = $name;
        })*
    };
}

ros_type! {
    JointState => "sensor_msgs" / "JointState",
    PoseStamped => "geometry_msgs" / "PoseStamped",
    WrenchStamped => "geometry_msgs" / "WrenchStamped",
    Float64MultiArray => "std_msgs" / "Float64MultiArray",
    Text => "std_msgs" / "String",
    DrcState => "delayref_msgs" / "DrcState",
}

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, below 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// `t` seconds, to the nearest nanosecond (`t ≥ 0`, below 2³¹ s), and
    /// that count of nanoseconds (MCAP's log time).
    pub fn from_seconds(t: f64) -> (Self, u64) {
        let ns = (t * 1e9).round().max(0.0) as u64;
        let time = Self {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        };
        (time, ns)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The sample's time.
    pub stamp: Time,
    /// The frame its values are in (`world`, or empty for joint states).
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`: joints by name, in velocity order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp; no frame.
    pub header: Header,
    /// Joint names ([`Model::joint_names`](crate::Model::joint_names)).
    pub name: Vec<String>,
    /// `q`, rad or m.
    pub position: Vec<f64>,
    /// `q̇`, rad/s or m/s.
    pub velocity: Vec<f64>,
    /// The commanded torque, N·m or N.
    pub effort: Vec<f64>,
}

/// `geometry_msgs/msg/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// m.
    pub x: f64,
    /// m.
    pub y: f64,
    /// m.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion` (`w` last, as ROS orders it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame (`world`).
    pub header: Header,
    /// The pose of the tool frame in it.
    pub pose: Pose,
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

/// `geometry_msgs/msg/Wrench`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// N.
    pub force: Vector3,
    /// N·m.
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and frame (`world`: the wrench about the world origin).
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

/// `std_msgs/msg/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// The dimension's name.
    pub label: String,
    /// Its length.
    pub size: u32,
    /// Its stride.
    pub stride: u32,
}

/// `std_msgs/msg/MultiArrayLayout`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// The dimensions (none for a plain vector, as ros2_control's forward
    /// command controllers take it).
    pub dim: Vec<MultiArrayDimension>,
    /// Where the data start.
    pub data_offset: u32,
}

/// `std_msgs/msg/Float64MultiArray`: the command of ros2_control's
/// forward command controllers (efforts or positions, in their joints'
/// order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// The layout.
    pub layout: MultiArrayLayout,
    /// The values.
    pub data: Vec<f64>,
}

/// `std_msgs/msg/String`: the ROS 2 node's operator commands.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Text {
    /// The text.
    pub data: String,
}

/// `delayref_msgs/msg/DrcState` (`ros/delayref_msgs/msg/DrcState.msg`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DrcState {
    /// Stamp; no frame.
    pub header: Header,
    /// `t`, s.
    pub time: f64,
    /// `l`, s.
    pub path_variable: f64,
    /// `T`, s.
    pub delay: f64,
    /// `l̇ = 1 − Ṫ`.
    pub path_rate: f64,
    /// `Ṫ`.
    pub delay_rate: f64,
    /// The differential IK's residual, m + rad.
    pub ik_residual: f64,
    /// The recorded contacts.
    pub contacts: Vec<String>,
    /// Their normal forces, N.
    pub normal_force: Vec<f64>,
    /// Their depths, m.
    pub depth: Vec<f64>,
    /// The delayed reference's pose, world frame.
    pub reference_pose: Pose,
    /// Per contact, its law's delay rate `c(F)`, 1/s (empty in a recording).
    pub contact_delay_rate: Vec<f64>,
    /// Whether the path is held.
    pub held: bool,
    /// Why, in words (empty when it is not).
    pub hold_reason: String,
}

const TIME: &str = "int32 sec\nuint32 nanosec\n";
const HEADER: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const POINT: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION: &str = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n";
const POSE: &str = "Point position\nQuaternion orientation\n";
const VECTOR3: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const WRENCH: &str = "Vector3 force\nVector3 torque\n";

/// A schema: the type's fields, then its dependencies' (`MSG:` blocks).
fn schema(own: &str, uses: &[(&str, &str)]) -> String {
    let mut s = own.to_string();
    for (name, fields) in uses {
        s.push_str(&"=".repeat(80));
        s.push_str(&format!("\nMSG: {name}\n{fields}"));
    }
    s
}

/// The MCAP schema name (`package/msg/Type`) and `ros2msg` text of each
/// message written.
pub fn schemas() -> [(&'static str, String); 6] {
    let header = [
        ("std_msgs/Header", HEADER),
        ("builtin_interfaces/Time", TIME),
    ];
    [
        (
            "sensor_msgs/msg/JointState",
            schema(
                "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
                &header,
            ),
        ),
        (
            "geometry_msgs/msg/PoseStamped",
            schema(
                "std_msgs/Header header\nPose pose\n",
                &[
                    header[0],
                    header[1],
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", POINT),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ),
        ),
        (
            "geometry_msgs/msg/WrenchStamped",
            schema(
                "std_msgs/Header header\nWrench wrench\n",
                &[
                    header[0],
                    header[1],
                    ("geometry_msgs/Wrench", WRENCH),
                    ("geometry_msgs/Vector3", VECTOR3),
                ],
            ),
        ),
        (
            "std_msgs/msg/Float64MultiArray",
            schema(
                "std_msgs/MultiArrayLayout layout\nfloat64[] data\n",
                &[
                    (
                        "std_msgs/MultiArrayLayout",
                        "MultiArrayDimension[] dim\nuint32 data_offset\n",
                    ),
                    (
                        "std_msgs/MultiArrayDimension",
                        "string label\nuint32 size\nuint32 stride\n",
                    ),
                ],
            ),
        ),
        ("std_msgs/msg/String", "string data\n".to_string()),
        (
            "delayref_msgs/msg/DrcState",
            schema(
                include_str!("../ros/delayref_msgs/msg/DrcState.msg"),
                &[
                    header[0],
                    header[1],
                    ("geometry_msgs/Pose", POSE),
                    ("geometry_msgs/Point", POINT),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ),
        ),
    ]
}
