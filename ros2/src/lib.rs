//! # delayref-ros2
//!
//! delayref on ROS 2's wire: the messages of [`delayref::ros2_msgs`] as
//! ROS 2 topics over DDS, through `ros2-client` (RustDDS, ROS 2 Jazzy's
//! naming: topic `/joint_states` is DDS topic `rt/joint_states`, type
//! `sensor_msgs/msg/JointState` is `sensor_msgs::msg::dds_::JointState_`,
//! CDR little-endian). Its own crate, so that the library does not depend
//! on DDS.
//!
//! # Files
//!
//! * this file: the transport: the messages' ROS types ([`RosMessage`]),
//!   the QoS profiles ([`sensor_data`], [`reliable`]) and typed publishers
//!   and subscriptions ([`publisher`], [`subscription`]);
//! * `core.rs`: [`NodeCore`], the node's own work without DDS: the inputs
//!   checked, the holds ([`NodeHold`]), the DRC's tick;
//! * `node.rs`: [`RosNode`], the core on its topics and timer
//!   (`delayref ros2 SCENARIO`).
//!
//! `tests/node_tests/preflight.rs` sends the node's message types each way between
//! RustDDS and Cyclone DDS (PyPI's `cyclonedds`, the DDS of
//! `rmw_cyclonedds`), so that a discovery failure is reported as such;
//! `tests/node_tests/wire.rs` runs the node against a Cyclone DDS peer that plays the
//! simulated robot (`peers/robot.py`). `docs/ros2.md` says how to run it.
#![warn(missing_docs)]

pub mod core;
pub mod node;

pub use crate::core::{NodeCore, NodeHold, Operator};
pub use node::{NodeError, NodeReport, RosNode, RunFor};

pub use delayref::ros2_msgs::Text;
use ros2_client::{
    names::NameError,
    qos::{Durability, History, Reliability, WhenFull},
    MessageTypeName, Name, Node, Publisher, QosProfile, Subscription,
};

/// `std_srvs/srv/Trigger`'s request: empty, so ROS 2 gives it one byte.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TriggerRequest {
    /// ROS 2's placeholder in an empty message.
    pub structure_needs_at_least_one_member: u8,
}

/// `std_srvs/srv/Trigger`'s response.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TriggerResponse {
    /// Whether the command was taken.
    pub success: bool,
    /// What it did, in words.
    pub message: String,
}

impl ros2_client::Message for TriggerRequest {}
impl ros2_client::Message for TriggerResponse {}

/// A message the node sends or takes: its ROS 2 type
/// ([`RosType`](delayref::ros2_msgs::RosType), the library's) and serde.
pub trait RosMessage:
    delayref::ros2_msgs::RosType + serde::Serialize + serde::de::DeserializeOwned + 'static
{
}

impl<M> RosMessage for M where
    M: delayref::ros2_msgs::RosType + serde::Serialize + serde::de::DeserializeOwned + 'static
{
}

/// ROS 2's sensor-data profile (`rmw_qos_profile_sensor_data`): best
/// effort, volatile, the last 5 kept. The node's inputs (joint states, the
/// wrench) take it, as ros2_control's broadcasters publish them.
pub fn sensor_data() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// ROS 2's default profile (`rmw_qos_profile_default`): reliable,
/// volatile, the last 10 kept. The node's commands and its state take it,
/// as ros2_control's forward command controllers subscribe.
pub fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// Why a topic could not be opened: its name, or DDS.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TopicError {
    /// Not a ROS 2 topic name (`/a/b`, `[A-Za-z0-9_]` between slashes).
    #[error("not a ROS 2 topic name: {0:?}")]
    Name(NameError),
    /// DDS refused the topic, writer or reader.
    #[error("DDS: {0:?}")]
    Dds(ros2_client::CreateError),
}

/// `name` (absolute, e.g. `/joint_states` or `/delayref/state`) as
/// ros2-client's namespace and base name.
pub(crate) fn ros_name(name: &str) -> Result<Name, TopicError> {
    let (namespace, base) = match name.rsplit_once('/') {
        Some(("", base)) => ("/", base),
        Some((ns, base)) => (ns, base),
        None => ("/", name),
    };
    Name::new(namespace, base).map_err(TopicError::Name)
}

/// The ROS 2 topic `name` of `M`'s type.
fn topic<M: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<rustdds::Topic, TopicError> {
    node.create_topic(
        &ros_name(name)?,
        MessageTypeName::new(M::PACKAGE, M::NAME),
        qos,
    )
    .map_err(TopicError::Dds)
}

/// A publisher of `M` on the ROS 2 topic `name` (absolute, e.g.
/// `/joint_states`).
pub fn publisher<M: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, TopicError> {
    let t = topic::<M>(node, name, &qos)?;
    node.create_publisher::<M>(&t, Some(qos))
        .map_err(TopicError::Dds)
}

/// A subscription to `M` on the ROS 2 topic `name`.
pub fn subscription<M: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: QosProfile,
) -> Result<Subscription<M>, TopicError> {
    let t = topic::<M>(node, name, &qos)?;
    node.create_subscription::<M>(&t, Some(qos))
        .map_err(TopicError::Dds)
}
