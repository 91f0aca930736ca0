//! The MCAP writer behind [`super::write_run`]: the channels planned from
//! the record's kept columns, then one message per row on each.

use std::collections::BTreeMap;
use std::path::Path;

use ::mcap::records::{MessageHeader, Metadata};
use ::mcap::{Compression, WriteOptions, Writer};
use serde::Serialize;

use super::{topic_name, McapError, McapReport};
use crate::cell::RunOutput;
use crate::ros2_msgs::{self as messages, DrcState, Header, JointState, Point, Pose, PoseStamped};
use crate::ros2_msgs::{Quaternion, Time, Vector3, Wrench, WrenchStamped};
use crate::sim::{Recorder, Signal, SignalGroup};

/// How a row becomes a channel's message: the record's columns it reads.
enum Kind {
    /// `q`, `v`, `τ` columns.
    Joints([Vec<usize>; 3]),
    /// `x y z qx qy qz qw` columns.
    Pose(Vec<usize>),
    /// `fx fy fz mx my mz` columns.
    Wrench(Vec<usize>),
    /// `t l T Ṫ ik`, then the forces, the depths and the reference pose.
    State(Vec<usize>),
}

struct Channel {
    topic: String,
    schema: &'static str,
    kind: Kind,
}

/// The channels the record can fill, and those it cannot with the group
/// it lacks.
fn plan(run: &RunOutput) -> (Vec<Channel>, Vec<(String, SignalGroup)>) {
    let rec = &run.recorder;
    let (nv, nc) = (rec.nv(), rec.contact_names().len());
    let mut want: Vec<(String, &'static str, Vec<Signal>)> = Vec::new();
    let joints: Vec<Signal> = [Signal::Q, Signal::V, Signal::Tau]
        .iter()
        .flat_map(|s| (0..nv).map(s))
        .collect();
    want.push(("/joint_states".into(), "sensor_msgs/msg/JointState", joints));
    let pose = |p: fn(usize) -> Signal, o: fn(usize) -> Signal| -> Vec<Signal> {
        (0..3).map(p).chain((0..4).map(o)).collect()
    };
    let stamped = "geometry_msgs/msg/PoseStamped";
    want.push((
        "/delayref/tool_pose".into(),
        stamped,
        pose(Signal::Tool, Signal::ToolOrientation),
    ));
    want.push((
        "/delayref/reference_pose".into(),
        stamped,
        pose(Signal::Reference, Signal::ReferenceOrientation),
    ));
    want.push((
        "/delayref/planned_pose".into(),
        stamped,
        (0..7).map(Signal::Planned).collect(),
    ));
    for (k, name) in rec.contact_names().iter().enumerate() {
        want.push((
            format!("/delayref/contacts/{}/wrench", topic_name(name)),
            "geometry_msgs/msg/WrenchStamped",
            (0..6).map(|i| Signal::Wrench(k, i)).collect(),
        ));
    }
    let mut state = vec![
        Signal::Time,
        Signal::PathVariable,
        Signal::Delay,
        Signal::DelayRate,
        Signal::IkResidual,
    ];
    state.extend((0..nc).map(Signal::Force));
    state.extend((0..nc).map(Signal::Depth));
    state.extend(pose(Signal::Reference, Signal::ReferenceOrientation));
    want.push((
        "/delayref/state".into(),
        "delayref_msgs/msg/DrcState",
        state,
    ));

    let mut channels = Vec::new();
    let mut left_out = Vec::new();
    for (topic, schema, signals) in want {
        let Some(c) = columns_of(rec, &signals) else {
            let missing = signals
                .iter()
                .find(|s| rec.column_of(**s).is_none())
                .map_or(SignalGroup::Time, |s| SignalGroup::of(*s));
            left_out.push((topic, missing));
            continue;
        };
        let kind = match schema {
            "sensor_msgs/msg/JointState" => Kind::Joints([
                c[..nv].to_vec(),
                c[nv..2 * nv].to_vec(),
                c[2 * nv..].to_vec(),
            ]),
            "geometry_msgs/msg/PoseStamped" => Kind::Pose(c),
            "geometry_msgs/msg/WrenchStamped" => Kind::Wrench(c),
            _ => Kind::State(c),
        };
        channels.push(Channel {
            topic,
            schema,
            kind,
        });
    }
    (channels, left_out)
}

/// The record's columns of `signals`, if every one is kept.
fn columns_of(rec: &Recorder, signals: &[Signal]) -> Option<Vec<usize>> {
    signals.iter().map(|s| rec.column_of(*s)).collect()
}

/// A message as ROS 2 sends it: the CDR little-endian encapsulation
/// header (`00 01 00 00`), then the fields, aligned from after it.
pub(super) fn cdr<T: Serialize>(msg: &T) -> Result<Vec<u8>, cdr_encoding::Error> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg)?;
    let mut data = Vec::with_capacity(4 + body.len());
    data.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    data.extend_from_slice(&body);
    Ok(data)
}

/// Row `row`'s message on a channel of `kind`, encoded.
fn message(
    kind: &Kind,
    row: &[f64],
    stamp: Time,
    run: &RunOutput,
    joints: &[String],
) -> Result<Vec<u8>, cdr_encoding::Error> {
    let at = |c: &[usize]| -> Vec<f64> { c.iter().map(|&i| row[i]).collect() };
    let world = || Header {
        stamp,
        frame_id: "world".into(),
    };
    match kind {
        Kind::Joints([q, v, tau]) => cdr(&JointState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            name: joints.to_vec(),
            position: at(q),
            velocity: at(v),
            effort: at(tau),
        }),
        Kind::Pose(c) => {
            let p = at(c);
            cdr(&PoseStamped {
                header: world(),
                pose: Pose {
                    position: Point {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    orientation: Quaternion {
                        x: p[3],
                        y: p[4],
                        z: p[5],
                        w: p[6],
                    },
                },
            })
        }
        Kind::Wrench(c) => {
            let w = at(c);
            let v = |i: usize| Vector3 {
                x: w[i],
                y: w[i + 1],
                z: w[i + 2],
            };
            cdr(&WrenchStamped {
                header: world(),
                wrench: Wrench {
                    force: v(0),
                    torque: v(3),
                },
            })
        }
        Kind::State(c) => {
            let s = at(c);
            let nc = run.recorder.contact_names().len();
            let x = &s[5 + 2 * nc..];
            // The watchdog's hold, from its first trip on (it latches).
            let hold = run
                .summary
                .safety
                .as_ref()
                .and_then(|r| r.hold.as_ref())
                .filter(|h| s[0] >= h.t);
            cdr(&DrcState {
                header: Header {
                    stamp,
                    frame_id: String::new(),
                },
                time: s[0],
                path_variable: s[1],
                delay: s[2],
                path_rate: 1.0 - s[3],
                delay_rate: s[3],
                ik_residual: s[4],
                contacts: run.recorder.contact_names().to_vec(),
                normal_force: s[5..5 + nc].to_vec(),
                depth: s[5 + nc..5 + 2 * nc].to_vec(),
                reference_pose: Pose {
                    position: Point {
                        x: x[0],
                        y: x[1],
                        z: x[2],
                    },
                    orientation: Quaternion {
                        x: x[3],
                        y: x[4],
                        z: x[5],
                        w: x[6],
                    },
                },
                contact_delay_rate: Vec::new(),
                held: hold.is_some(),
                hold_reason: hold.map_or_else(String::new, |h| h.reason.clone()),
            })
        }
    }
}

/// The summary as the metadata record `summary`: each top-level key with
/// its value as JSON text.
fn summary(run: &RunOutput) -> Result<Metadata, serde_json::Error> {
    let value = serde_json::to_value(&run.summary)?;
    let metadata = match value {
        serde_json::Value::Object(map) => map
            .into_iter()
            .map(|(k, v)| (k, v.to_string()))
            .collect::<BTreeMap<_, _>>(),
        other => BTreeMap::from([("summary".to_string(), other.to_string())]),
    };
    Ok(Metadata {
        name: "summary".into(),
        metadata,
    })
}

pub(super) fn write(
    path: &Path,
    run: &RunOutput,
    joints: &[String],
) -> Result<McapReport, McapError> {
    let failed = |source| McapError::Write {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(|source| McapError::Create {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out: Writer<std::io::BufWriter<std::fs::File>> = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .profile("ros2")
        .library(concat!("delayref ", env!("CARGO_PKG_VERSION")))
        .create(std::io::BufWriter::new(file))
        .map_err(failed)?;
    let (channels, left_out) = plan(run);
    let schemas = messages::schemas();
    let mut ids = Vec::with_capacity(channels.len());
    for ch in &channels {
        let (name, text) = schemas
            .iter()
            .find(|(n, _)| *n == ch.schema)
            .expect("every channel's schema is in messages::schemas");
        let schema = out
            .add_schema(name, "ros2msg", text.as_bytes())
            .map_err(failed)?;
        ids.push(
            out.add_channel(schema, &ch.topic, "cdr", &BTreeMap::new())
                .map_err(failed)?,
        );
    }
    let rows = run.recorder.len();
    for k in 0..rows {
        let row = run.recorder.row(k);
        let (stamp, ns) = Time::from_seconds(row[0]);
        for (ch, &id) in channels.iter().zip(&ids) {
            let data =
                message(&ch.kind, row, stamp, run, joints).map_err(|source| McapError::Encode {
                    path: path.to_path_buf(),
                    topic: ch.topic.clone(),
                    source,
                })?;
            let header = MessageHeader {
                channel_id: id,
                sequence: k as u32,
                log_time: ns,
                publish_time: ns,
            };
            out.write_to_known_channel(&header, &data).map_err(failed)?;
        }
    }
    let meta = summary(run).map_err(|source| McapError::Summary {
        path: path.to_path_buf(),
        source,
    })?;
    out.write_metadata(&meta).map_err(failed)?;
    out.finish().map_err(failed)?;
    Ok(McapReport {
        channels: channels.into_iter().map(|c| (c.topic, rows)).collect(),
        left_out,
    })
}
