//! `[ros2]`: the ROS 2 node's topics and watchdog (`delayref ros2`, in the
//! `delayref-ros2` crate). Here, not there, because the scenario file is
//! read here; the library itself has no DDS. [`Ros2Settings::default`] is
//! the one source of the defaults, and [`Scenario::ros2`] the one check.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{Rule, Scenario, ScenarioError};
use crate::scenario::rule::Bound;

/// The node's topics (ROS 2 names, absolute). The defaults are
/// ros2_control's: the joint state broadcaster's, the force/torque sensor
/// broadcaster's and the forward command controllers'.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Topics {
    /// In, `sensor_msgs/msg/JointState`.
    pub joint_states: String,
    /// In, `geometry_msgs/msg/WrenchStamped` (a cell with `[drc.sensor]`).
    pub wrench: String,
    /// Out, `std_msgs/msg/Float64MultiArray`: a torque cell's torques.
    pub effort_commands: String,
    /// Out, the same type: a `position_stream` cell's joint targets.
    pub position_commands: String,
    /// Out, `delayref_msgs/msg/DrcState`.
    pub state: String,
    /// In, `std_msgs/msg/String`: `start`, `hold` or `resume` (the
    /// services' fallback).
    pub command: String,
}

impl Ros2Topics {
    /// Each topic with its field's name (`wrench`), in the table's order.
    pub fn named(&self) -> [(&'static str, &str); 6] {
        [
            ("joint_states", &self.joint_states),
            ("wrench", &self.wrench),
            ("effort_commands", &self.effort_commands),
            ("position_commands", &self.position_commands),
            ("state", &self.state),
            ("command", &self.command),
        ]
    }
}

impl Default for Ros2Topics {
    fn default() -> Self {
        Self {
            joint_states: "/joint_states".into(),
            wrench: "/force_torque_sensor_broadcaster/wrench".into(),
            effort_commands: "/forward_effort_controller/commands".into(),
            position_commands: "/forward_position_controller/commands".into(),
            state: "/delayref/state".into(),
            command: "/delayref/command".into(),
        }
    }
}

/// How the node's `std_srvs/srv/Trigger` services (`/<node>/start`,
/// `/hold`, `/resume`) map onto DDS: each ROS 2 middleware has its own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Ros2Services {
    /// rmw_cyclonedds's: a header of the client's id and sequence number
    /// before the request and the reply.
    #[default]
    Cyclone,
    /// RPC over DDS's enhanced mapping (the request's identity in the
    /// sample's metadata), as Fast DDS's rmw uses it.
    Enhanced,
    /// No services: only the String commands on `topics.command`.
    Off,
}

/// `[ros2]`: the node's name, topics and input watchdog.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Settings {
    /// The node's name (`delayref`); its services are `/<name>/start`,
    /// `/<name>/hold` and `/<name>/resume`.
    pub node: String,
    /// The DDS domain (ROS_DOMAIN_ID), 0–232.
    pub domain_id: u16,
    /// The topics.
    pub topics: Ros2Topics,
    /// The services' mapping onto DDS (the String commands on
    /// `topics.command` work with every middleware).
    pub services: Ros2Services,
    /// An input is stale when its latest message's stamp is older than
    /// this on the node's clock (ROS time), s: the node holds.
    pub stale_after: f64,
}

impl Default for Ros2Settings {
    fn default() -> Self {
        Self {
            node: "delayref".into(),
            domain_id: 0,
            topics: Ros2Topics::default(),
            services: Ros2Services::default(),
            // Ten periods of a 500 Hz broadcaster.
            stale_after: 0.02,
        }
    }
}

/// Whether `name` is an absolute ROS 2 topic name (rmw's rules): `/`,
/// then tokens of `[A-Za-z0-9_]` not starting with a digit, one `/`
/// between them, none at the end.
pub fn is_topic_name(name: &str) -> bool {
    let Some(rest) = name.strip_prefix('/') else {
        return false;
    };
    !rest.is_empty()
        && rest.split('/').all(|t| {
            !t.is_empty()
                && !t.starts_with(|c: char| c.is_ascii_digit())
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        })
}

/// Whether `name` is a ROS 2 node name: `[A-Za-z_][A-Za-z0-9_]*`.
pub fn is_node_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with(|c: char| c.is_ascii_digit())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Scenario {
    /// The scenario's `[ros2]` (its defaults where the file has none),
    /// checked: a bad value is refused naming its field (`ros2.topics.wrench`).
    pub fn ros2(&self) -> Result<Ros2Settings, ScenarioError> {
        let s = self.spec.ros2.clone().unwrap_or_default();
        if !is_node_name(&s.node) {
            return Err(self.field_error("ros2.node", Rule::RosName { name: s.node }));
        }
        if s.domain_id > 232 {
            return Err(self.field_error("ros2.domain_id", Rule::DomainId { id: s.domain_id }));
        }
        if !(s.stale_after.is_finite() && s.stale_after > 0.0) {
            return Err(self.field_error(
                "ros2.stale_after",
                Rule::range(s.stale_after, " s", Bound::Positive),
            ));
        }
        for (field, name) in s.topics.named() {
            if !is_topic_name(name) {
                return Err(self.field_error(
                    format!("ros2.topics.{field}"),
                    Rule::RosName { name: name.into() },
                ));
            }
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_names_follow_rmw() {
        for ok in ["/joint_states", "/a/b_c/D9", "/_x"] {
            assert!(is_topic_name(ok), "{ok}");
        }
        for bad in [
            "joint_states",
            "/",
            "/a//b",
            "/a/",
            "/9a",
            "/a-b",
            "/a b",
            "",
        ] {
            assert!(!is_topic_name(bad), "{bad}");
        }
        assert!(is_node_name("delayref_2") && !is_node_name("2x") && !is_node_name("a/b"));
    }
}
