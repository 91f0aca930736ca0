//! `delayref ros2 SCENARIO`: the scenario's DRC as a ROS 2 node over DDS
//! ([`delayref_ros2::RosNode`]; `docs/ros2.md`). Each topic is renamed
//! by its flag here, or in the scenario's `[ros2.topics]`; a flag wins.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use clap::Args;

use super::CliError;
use delayref::scenario::ros2::Ros2Settings;
use delayref::scenario::Scenario;
use delayref_ros2::{RosNode, RunFor};

/// The topics, their types and defaults, for `--help`: from
/// [`Ros2Settings::default`], the one source of the defaults.
pub fn topics_help() -> String {
    let d = Ros2Settings::default();
    let t = &d.topics;
    let rows = [
        (
            "in ",
            &t.joint_states,
            "sensor_msgs/msg/JointState",
            "--joint-states",
        ),
        (
            "in ",
            &t.wrench,
            "geometry_msgs/msg/WrenchStamped (a cell with [drc.sensor])",
            "--wrench",
        ),
        (
            "in ",
            &t.command,
            "std_msgs/msg/String: start, hold, resume",
            "--command-topic",
        ),
        (
            "out",
            &t.effort_commands,
            "std_msgs/msg/Float64MultiArray: a torque cell's torques",
            "--effort-commands",
        ),
        (
            "out",
            &t.position_commands,
            "std_msgs/msg/Float64MultiArray: a position_stream cell's targets",
            "--position-commands",
        ),
        (
            "out",
            &t.state,
            "delayref_msgs/msg/DrcState (ros/delayref_msgs/msg/DrcState.msg)",
            "--state",
        ),
    ];
    let mut s =
        String::from("Topics (default name, type, flag; or [ros2.topics] in the scenario):\n");
    for (dir, name, ty, flag) in rows {
        s.push_str(&format!("  {dir} {name:<40} {ty}  [{flag}]\n"));
    }
    s.push_str(&format!(
        "QoS: the inputs sensor-data (best effort, last 5), the outputs and commands reliable (last 10).\n\
         Services (std_srvs/srv/Trigger, ros2.services' mapping): /<node>/start, /<node>/hold, /<node>/resume.\n\
         The node starts held: call /<node>/start, or send 'start' on {} (ros2 topic pub --once {} std_msgs/msg/String \"{{data: start}}\").\n\
         It holds, and says why on {}, when an input is older than stale_after ({} s by default), malformed, not finite or has other joints.",
        t.command, t.command, t.state, d.stale_after
    ));
    s
}

/// Arguments of `delayref ros2`.
#[derive(Debug, Args)]
#[command(after_help = topics_help())]
pub struct Ros2Args {
    /// The scenario file (its force from [drc.sensor] or [drc.force_estimate]).
    pub scenario: PathBuf,
    /// Override a field by its dotted path (repeatable; as `run`'s).
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Remove a field or table by its dotted path (repeatable; as `run`'s).
    #[arg(long, value_name = "PATH")]
    pub unset: Vec<String>,
    /// Rename the joint state topic (ros2.topics.joint_states).
    #[arg(long, value_name = "TOPIC")]
    pub joint_states: Option<String>,
    /// Rename the wrench topic (ros2.topics.wrench).
    #[arg(long, value_name = "TOPIC")]
    pub wrench: Option<String>,
    /// Rename the torque command topic (ros2.topics.effort_commands).
    #[arg(long, value_name = "TOPIC")]
    pub effort_commands: Option<String>,
    /// Rename the joint target topic (ros2.topics.position_commands).
    #[arg(long, value_name = "TOPIC")]
    pub position_commands: Option<String>,
    /// Rename the state topic (ros2.topics.state).
    #[arg(long, value_name = "TOPIC")]
    pub state: Option<String>,
    /// Rename the operator's command topic (ros2.topics.command).
    #[arg(long, value_name = "TOPIC")]
    pub command_topic: Option<String>,
    /// The DDS domain (ros2.domain_id).
    #[arg(long, value_name = "ID")]
    pub domain_id: Option<u16>,
    /// Stop after this long, s (default: run until killed).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Record the session (every message taken and sent) to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Write the run's report (counts, holds, the node's work per tick) as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
}

/// The flags as `--set` edits of `[ros2]`, so that the scenario's one
/// check ([`Scenario::ros2`]) sees them.
fn renames(args: &Ros2Args) -> Vec<String> {
    let topics = [
        ("joint_states", &args.joint_states),
        ("wrench", &args.wrench),
        ("effort_commands", &args.effort_commands),
        ("position_commands", &args.position_commands),
        ("state", &args.state),
        ("command", &args.command_topic),
    ];
    let mut sets: Vec<String> = topics
        .iter()
        .filter_map(|(field, v)| {
            v.as_ref()
                .map(|v| format!("ros2.topics.{field}={}", toml_string(v)))
        })
        .collect();
    if let Some(d) = args.domain_id {
        sets.push(format!("ros2.domain_id={d}"));
    }
    sets
}

/// `v` as a TOML basic string.
fn toml_string(v: &str) -> String {
    toml::Value::String(v.to_string()).to_string()
}

pub(super) fn run(args: &Ros2Args, out: &mut dyn Write) -> Result<(), CliError> {
    let mut scenario = Scenario::load(&args.scenario)?;
    if scenario.spec.ros2.is_none() {
        scenario.spec.ros2 = Some(Ros2Settings::default());
    }
    let mut sets = args.set.clone();
    sets.extend(renames(args));
    super::apply_sets(&mut scenario, &args.unset, &sets)?;
    let settings = scenario.ros2()?;
    let mut node = RosNode::new(&scenario, settings)?;
    writeln!(
        out,
        "delayref ros2: node '{}' on domain {}, {} Hz, {} commands on {}; held until 'start' on {}",
        node.settings().node,
        node.settings().domain_id,
        (1.0 / node.core().period()).round(),
        match node.core().command_kind() {
            delayref::control::CommandKind::Torque => "torque",
            delayref::control::CommandKind::JointPosition => "joint position",
        },
        match node.core().command_kind() {
            delayref::control::CommandKind::Torque => &node.settings().topics.effort_commands,
            delayref::control::CommandKind::JointPosition =>
                &node.settings().topics.position_commands,
        },
        node.settings().topics.command
    )?;
    out.flush()?;
    if let Some(p) = &args.mcap {
        node.record(p)?;
    }
    let stop = AtomicBool::new(false);
    let duration = match args.duration {
        Some(d) if d.is_finite() && d > 0.0 => Some(Duration::from_secs_f64(d)),
        Some(d) => return Err(CliError::Ros2Duration(d)),
        None => None,
    };
    let report = node.run(RunFor {
        duration,
        stop: &stop,
    });
    if let Some(done) = node.finish_recording() {
        let r = done?;
        writeln!(
            out,
            "wrote {} ({} messages, {} dropped)",
            r.path.display(),
            r.messages,
            r.dropped
        )?;
    }
    let json = serde_json::to_string_pretty(&report)?;
    match &args.report {
        Some(p) => {
            std::fs::write(p, &json)?;
            writeln!(out, "wrote {}", p.display())?;
        }
        None => writeln!(out, "{json}")?,
    }
    Ok(())
}
