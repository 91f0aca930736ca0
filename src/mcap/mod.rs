//! A run as an MCAP file of ROS 2 messages (`run.mcap`), which Foxglove
//! and `ros2 bag` open.
//!
//! ## What it holds
//!
//! One message per recorded row of the [`crate::sim::Recorder`] (its rate is
//! `output.record_every`'s), on these channels, each a ROS 2 message in
//! CDR (little-endian, `message_encoding = "cdr"`) with its `ros2msg`
//! schema ([`crate::ros2_msgs`]):
//!
//! | topic | type | from the record's columns |
//! | --- | --- | --- |
//! | `/joint_states` | `sensor_msgs/msg/JointState` | `q<i>`, `v<i>`, `tau<i>` (effort: the commanded torque), the model's joint names in velocity order |
//! | `/delayref/tool_pose` | `geometry_msgs/msg/PoseStamped` | `x_*`, `x_q*` |
//! | `/delayref/reference_pose` | the same | `xd_*`, `xd_q*`: the delayed reference the inner loop tracks |
//! | `/delayref/planned_pose` | the same | `xp_*`: the plan's own, undelayed pose |
//! | `/delayref/contacts/<contact>/wrench` | `geometry_msgs/msg/WrenchStamped` | `fx_<contact>` … `mz_<contact>` |
//! | `/delayref/state` | `delayref_msgs/msg/DrcState` | `t`, `l`, `T`, `delay_rate` (and `1 − delay_rate`), `ik_residual`, `F_<contact>`, `depth_<contact>` |
//!
//! A channel whose columns the record did not keep (`output.signals`) is
//! left out, and [`McapReport::left_out`] says so. Poses and wrenches are
//! in the frame `world`; a wrench is about the world origin (Pinocchio's
//! convention for a world-frame force). A contact's name in its topic has
//! each character outside `[A-Za-z0-9_]` replaced by `_`.
//!
//! Every value is the record's `f64`, as `signals.csv` holds it. Stamps
//! (and the MCAP log and publish times) are `t` to the nearest
//! nanosecond; `DrcState.time` keeps `t` itself.
//!
//! The run's summary (`summary.json`) is the metadata record `summary`:
//! each top-level key with its value as JSON text.
//!
//! Chunks are zstd-compressed. Without the `mcap` feature,
//! [`write_run`] is [`McapError::NoMcapFeature`].
//!
//! `McapLog` (with the feature) writes a live log instead, one message at
//! a time: the ROS 2 node's session (`delayref ros2 --mcap`).

use std::path::{Path, PathBuf};

use crate::cell::RunOutput;

/// The file name `delayref run --mcap` writes in the run's folder.
pub const FILE: &str = "run.mcap";

/// Why a run could not be written as MCAP.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapError {
    /// delayref was built without its `mcap` feature.
    #[error("MCAP output needs delayref's `mcap` feature, which this build leaves out")]
    NoMcapFeature,
    /// The file could not be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[cfg(feature = "mcap")]
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        source: ::mcap::McapError,
    },
    /// A message could not be encoded as CDR.
    #[cfg(feature = "mcap")]
    #[error("{path}: a {topic} message could not be encoded as CDR: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The message's topic.
        topic: String,
        /// The encoder's error.
        source: cdr_encoding::Error,
    },
    /// The summary could not be written as JSON text.
    #[error("{path}: the summary could not be written as JSON: {source}")]
    Summary {
        /// The file.
        path: PathBuf,
        /// serde_json's error.
        source: serde_json::Error,
    },
}

/// What [`write_run`] wrote.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct McapReport {
    /// Each topic written, with its message count.
    pub channels: Vec<(String, usize)>,
    /// Each topic left out, with the record's signal group it lacks.
    pub left_out: Vec<(String, crate::sim::SignalGroup)>,
}

/// Writes `run` as MCAP to `path`, its joints named `joints` (velocity
/// order). See the module's documentation for the channels.
pub fn write_run(path: &Path, run: &RunOutput, joints: &[String]) -> Result<McapReport, McapError> {
    #[cfg(feature = "mcap")]
    {
        writer::write(path, run, joints)
    }
    #[cfg(not(feature = "mcap"))]
    {
        let _ = (path, run, joints);
        Err(McapError::NoMcapFeature)
    }
}

/// A contact's name as a ROS topic name's part: `[A-Za-z0-9_]` kept, any
/// other character `_`.
pub fn topic_name(contact: &str) -> String {
    contact
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(feature = "mcap")]
mod log;
#[cfg(feature = "mcap")]
mod writer;

#[cfg(feature = "mcap")]
pub use log::{LogChannel, McapLog};
