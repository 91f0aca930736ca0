//! [`RosNode`]: a scenario's DRC as a ROS 2 node over DDS. It wires a
//! [`NodeCore`] to its topics ([`Ros2Settings`]) and runs it on a timer
//! at the scenario's control rate, not on message arrival, so that a
//! silent sensor is noticed. Each tick it takes every message waiting,
//! ticks the core, and publishes the command (when there is one) and the
//! state.
//!
//! The core's tick allocates nothing; this layer does: ros2-client takes
//! the messages it sends by value and decodes the ones it receives into
//! new ones.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use delayref::control::CommandKind;
use delayref::ros2_msgs::{
    DrcState, Float64MultiArray, Header, JointState, Point, Pose, Quaternion, Time, WrenchStamped,
};
use delayref::scenario::ros2::{Ros2Services, Ros2Settings};
use delayref::scenario::{Scenario, ScenarioError};
use nalgebra::{Rotation3, UnitQuaternion};
use ros2_client::{
    Context, ContextOptions, NodeName, NodeOptions, Publisher, Server, ServiceMapping,
    ServiceTypeName, Subscription,
};

use crate::core::{CoreError, Input, NodeCore, Operator};
use crate::{
    publisher, reliable, ros_name, sensor_data, subscription, Text, TopicError, TriggerRequest,
    TriggerResponse,
};

/// Why the node could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NodeError {
    /// The scenario, or its `[ros2]`.
    #[error(transparent)]
    Scenario(#[from] Box<ScenarioError>),
    /// The cell cannot run on a robot.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// DDS refused the participant.
    #[error("DDS: {0:?}")]
    Dds(ros2_client::CreateError),
    /// DDS refused the node.
    #[error("DDS: the node: {0:?}")]
    Node(ros2_client::NodeCreateError),
    /// Not a ROS 2 node name (`ros2.node`).
    #[error("node name: {0:?}")]
    NodeName(ros2_client::names::NameError),
    /// A topic.
    #[error("topic {topic}: {source}")]
    Topic {
        /// Its name.
        topic: String,
        /// What failed.
        source: TopicError,
    },
}

/// How long to run, and a flag that stops the node from another thread
/// (a signal handler, a test).
#[derive(Debug)]
pub struct RunFor<'a> {
    /// Stop after this long (None: until `stop`).
    pub duration: Option<Duration>,
    /// Set to stop.
    pub stop: &'a AtomicBool,
}

/// A hold as the node reported it: when, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HoldEvent {
    /// Node clock, s.
    pub t: f64,
    /// In words (empty: the hold ended).
    pub reason: String,
}

/// What a run did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NodeReport {
    /// The core's counts.
    pub counts: crate::core::NodeCounts,
    /// Every change of the hold, in order.
    pub holds: Vec<HoldEvent>,
    /// The node's own work from message in to command out, per tick
    /// (the messages waiting taken and decoded, the core's tick, the
    /// command encoded and sent), s: p50, p99 and the longest.
    pub command_p50: f64,
    /// p99, s.
    pub command_p99: f64,
    /// The longest, s.
    pub command_max: f64,
    /// The whole tick's work (the state sent too), s: p50.
    pub tick_p50: f64,
    /// p99, s.
    pub tick_p99: f64,
    /// Ticks whose work ended after the next deadline.
    pub missed: u64,
    /// Operator commands that were not `start`, `hold` or `resume`.
    pub unknown_commands: u64,
}

/// The `p` quantile of `sorted` (nearest rank; 0 when empty).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted
        .get(((sorted.len() as f64 - 1.0) * p).round() as usize)
        .copied()
        .unwrap_or(0.0)
}

/// ROS time now, as (s, ns) since the epoch.
fn ros_now() -> (i64, u32) {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    (d.as_secs() as i64, d.subsec_nanos())
}

/// ROS time now, ns since the epoch (MCAP's log time).
fn ns_now() -> u64 {
    let (s, n) = ros_now();
    ns_of(Time {
        sec: s as i32,
        nanosec: n,
    })
}

/// A stamp as ns since the epoch (0 before it).
fn ns_of(t: Time) -> u64 {
    (i64::from(t.sec).max(0) as u64) * 1_000_000_000 + u64::from(t.nanosec)
}

/// The node's clock: ROS time less its start.
#[derive(Clone, Copy, Debug)]
struct NodeClock {
    start: (i64, u32),
}

impl NodeClock {
    fn of(&self, sec: i64, nanosec: u32) -> f64 {
        (sec - self.start.0) as f64 + (f64::from(nanosec) - f64::from(self.start.1)) * 1e-9
    }
    fn stamp(&self, t: Time) -> f64 {
        self.of(i64::from(t.sec), t.nanosec)
    }
    fn now(&self) -> f64 {
        let (s, n) = ros_now();
        self.of(s, n)
    }
}

/// One message for the session's log: its log and publish times (ns,
/// ROS time) and the message.
enum Entry {
    Joints(u64, u64, JointState),
    Wrench(u64, u64, WrenchStamped),
    Text(u64, Text),
    Command(u64, Float64MultiArray),
    State(u64, DrcState),
}

/// What the session's log wrote.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Recording {
    /// The file.
    pub path: std::path::PathBuf,
    /// Messages written.
    pub messages: u64,
    /// Messages the log's queue had no room for (not written).
    pub dropped: u64,
}

/// The session's log: a writer thread with its queue, so that the tick
/// never waits on the file.
struct Log {
    tx: std::sync::mpsc::SyncSender<Entry>,
    thread: std::thread::JoinHandle<Result<u64, delayref::mcap::McapError>>,
    path: std::path::PathBuf,
    dropped: u64,
}

/// The most messages a tick takes from one topic: a broadcaster at 50
/// times the node's rate. The rest wait for the next tick (the sensor-data
/// inputs keep their last 5 anyway).
const TAKE_PER_TICK: usize = 50;

/// The queue's room: two seconds of a 1 kHz tick's messages.
const LOG_QUEUE: usize = 8192;

impl Log {
    fn start(
        path: &std::path::Path,
        t: &delayref::scenario::ros2::Ros2Topics,
        command_topic: &str,
        wrench: bool,
    ) -> Result<Self, delayref::mcap::McapError> {
        use delayref::mcap::McapLog;
        let mut log = McapLog::create(path)?;
        let joints = log.channel::<JointState>(&t.joint_states)?;
        let wrench = match wrench {
            true => Some(log.channel::<WrenchStamped>(&t.wrench)?),
            false => None,
        };
        let text = log.channel::<Text>(&t.command)?;
        let command = log.channel::<Float64MultiArray>(command_topic)?;
        let state = log.channel::<DrcState>(&t.state)?;
        let (tx, rx) = std::sync::mpsc::sync_channel::<Entry>(LOG_QUEUE);
        let thread = std::thread::spawn(move || {
            let mut n = 0u64;
            for e in rx {
                match (e, wrench) {
                    (Entry::Joints(l, p, m), _) => log.write(joints, l, p, &m)?,
                    (Entry::Wrench(l, p, m), Some(w)) => log.write(w, l, p, &m)?,
                    (Entry::Wrench(..), None) => continue,
                    (Entry::Text(l, m), _) => log.write(text, l, l, &m)?,
                    (Entry::Command(l, m), _) => log.write(command, l, l, &m)?,
                    (Entry::State(l, m), _) => log.write(state, l, l, &m)?,
                }
                n += 1;
            }
            let meta = std::collections::BTreeMap::from([("messages".to_string(), n.to_string())]);
            log.finish("session", meta)?;
            Ok(n)
        });
        Ok(Self {
            tx,
            thread,
            path: path.to_path_buf(),
            dropped: 0,
        })
    }

    fn push(&mut self, e: Entry) {
        if self.tx.try_send(e).is_err() {
            self.dropped += 1;
        }
    }
}

/// The node's topics.
struct Io {
    joint_states: Subscription<JointState>,
    wrench: Option<Subscription<WrenchStamped>>,
    command_in: Subscription<Text>,
    command_out: Publisher<Float64MultiArray>,
    state: Publisher<DrcState>,
    /// `/<node>/start`, `/hold` and `/resume`, unless `services = "off"`.
    services: Vec<(Operator, Trigger)>,
}

/// A `std_srvs/srv/Trigger` server.
type Trigger = Server<TriggerRequest, TriggerResponse>;

/// The node's Trigger services, `/<node>/<command>`.
fn services(
    node: &mut ros2_client::Node,
    settings: &Ros2Settings,
) -> Result<Vec<(Operator, Trigger)>, NodeError> {
    let mapping = match settings.services {
        Ros2Services::Off => return Ok(Vec::new()),
        Ros2Services::Cyclone => ServiceMapping::Cyclone,
        Ros2Services::Enhanced => ServiceMapping::Enhanced,
    };
    let mut out = Vec::with_capacity(3);
    for (op, word) in [
        (Operator::Start, "start"),
        (Operator::Hold, "hold"),
        (Operator::Resume, "resume"),
    ] {
        let name = format!("/{}/{word}", settings.node);
        let server = node
            .create_server(
                mapping,
                &ros_name(&name).map_err(topic_error(&name))?,
                &ServiceTypeName::new("std_srvs", "Trigger"),
                reliable(),
                reliable(),
            )
            .map_err(|e| topic_error(&name)(TopicError::Dds(e)))?;
        out.push((op, server));
    }
    Ok(out)
}

/// A scenario's DRC as a ROS 2 node: see the [module](self).
pub struct RosNode {
    core: NodeCore,
    settings: Ros2Settings,
    contacts: Vec<String>,
    io: Io,
    /// The session's log, when recording.
    log: Option<Log>,
    // Kept alive for the topics' sake.
    _node: ros2_client::Node,
    _context: Context,
}

fn topic_error(topic: &str) -> impl FnOnce(TopicError) -> NodeError + '_ {
    move |source| NodeError::Topic {
        topic: topic.to_string(),
        source,
    }
}

impl RosNode {
    /// The node for `scenario`, with its `[ros2]` settings as given
    /// (`settings`: the scenario's, from [`Scenario::ros2`], perhaps renamed
    /// on the command line).
    pub fn new(scenario: &Scenario, settings: Ros2Settings) -> Result<Self, NodeError> {
        let cell = scenario.build().map_err(Box::new)?;
        let core = NodeCore::from_cell(&cell, settings.stale_after)?;
        let context = Context::with_options(ContextOptions::new().domain_id(settings.domain_id))
            .map_err(NodeError::Dds)?;
        let name = NodeName::new("/", &settings.node).map_err(NodeError::NodeName)?;
        let mut node = context
            .new_node(name, NodeOptions::new())
            .map_err(NodeError::Node)?;
        let t = &settings.topics;
        let command_topic = match core.command_kind() {
            CommandKind::Torque => &t.effort_commands,
            CommandKind::JointPosition => &t.position_commands,
        };
        let io = Io {
            joint_states: subscription(&mut node, &t.joint_states, sensor_data())
                .map_err(topic_error(&t.joint_states))?,
            wrench: match core.uses_wrench() {
                true => Some(
                    subscription(&mut node, &t.wrench, sensor_data())
                        .map_err(topic_error(&t.wrench))?,
                ),
                false => None,
            },
            command_in: subscription(&mut node, &t.command, reliable())
                .map_err(topic_error(&t.command))?,
            command_out: publisher(&mut node, command_topic, reliable())
                .map_err(topic_error(command_topic))?,
            state: publisher(&mut node, &t.state, reliable()).map_err(topic_error(&t.state))?,
            services: services(&mut node, &settings)?,
        };
        Ok(Self {
            contacts: cell.contact_names().to_vec(),
            core,
            settings,
            io,
            log: None,
            _node: node,
            _context: context,
        })
    }

    /// Records the session to `path` as MCAP: every message taken (joint
    /// states and wrenches at their arrival, published at their stamps;
    /// the operator's commands) and sent (commands, states), in CDR with
    /// their ROS 2 schemas. A writer thread writes it, so that a tick
    /// never waits on the file; [`finish_recording`](Self::finish_recording)
    /// ends it.
    pub fn record(&mut self, path: &std::path::Path) -> Result<(), delayref::mcap::McapError> {
        let t = &self.settings.topics;
        let command = match self.core.command_kind() {
            CommandKind::Torque => &t.effort_commands,
            CommandKind::JointPosition => &t.position_commands,
        };
        self.log = Some(Log::start(path, t, command, self.core.uses_wrench())?);
        Ok(())
    }

    /// Ends the recording (None: there was none): what it wrote.
    pub fn finish_recording(&mut self) -> Option<Result<Recording, delayref::mcap::McapError>> {
        let log = self.log.take()?;
        let Log {
            tx,
            thread,
            path,
            dropped,
        } = log;
        drop(tx);
        Some(match thread.join() {
            Ok(Ok(messages)) => Ok(Recording {
                path,
                messages,
                dropped,
            }),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(delayref::mcap::McapError::Create {
                path,
                source: std::io::Error::other("the log's writer thread panicked"),
            }),
        })
    }

    /// The core (its controller, counts and hold).
    pub fn core(&self) -> &NodeCore {
        &self.core
    }

    /// The settings it runs with.
    pub fn settings(&self) -> &Ros2Settings {
        &self.settings
    }

    /// Takes the messages waiting into the core, at most [`TAKE_PER_TICK`]
    /// per topic (a tick's work stays bounded whatever arrives, and an
    /// error that repeats cannot hold the tick). Sets `stamp` to the stamp
    /// of the latest joint state accepted, and counts unknown commands.
    fn take(&mut self, clock: &NodeClock, stamp: &mut Time, unknown: &mut u64) {
        for _ in 0..TAKE_PER_TICK {
            match self.io.joint_states.take() {
                Ok(Some((m, _))) => {
                    let t = clock.stamp(m.header.stamp);
                    self.core.joint_state(&m, t);
                    if self.core.joint_state_stamp() == Some(t) {
                        *stamp = m.header.stamp;
                    }
                    if let Some(log) = &mut self.log {
                        log.push(Entry::Joints(ns_now(), ns_of(m.header.stamp), m));
                    }
                }
                Ok(None) => break,
                Err(_) => self.core.malformed(Input::JointStates),
            }
        }
        if let Some(w) = &self.io.wrench {
            for _ in 0..TAKE_PER_TICK {
                match w.take() {
                    Ok(Some((m, _))) => {
                        self.core.wrench(&m, clock.stamp(m.header.stamp));
                        if let Some(log) = &mut self.log {
                            log.push(Entry::Wrench(ns_now(), ns_of(m.header.stamp), m));
                        }
                    }
                    Ok(None) => break,
                    Err(_) => self.core.malformed(Input::Wrench),
                }
            }
        }
        for (op, server) in &self.io.services {
            for _ in 0..TAKE_PER_TICK {
                let Ok(Some((id, _))) = server.receive_request() else {
                    break;
                };
                let reply = self.core.operator(*op);
                let _ = server.send_response(
                    id,
                    TriggerResponse {
                        success: reply.success,
                        message: reply.message.into(),
                    },
                );
            }
        }
        for _ in 0..TAKE_PER_TICK {
            match self.io.command_in.take() {
                Ok(Some((m, _))) => {
                    match Operator::parse(&m.data) {
                        Some(c) => {
                            self.core.operator(c);
                        }
                        None => *unknown += 1,
                    }
                    if let Some(log) = &mut self.log {
                        log.push(Entry::Text(ns_now(), m));
                    }
                }
                Ok(None) => break,
                Err(_) => *unknown += 1,
            }
        }
    }

    /// The state message of the last tick, stamped `stamp`.
    fn state(&self, stamp: Time, hold_reason: &mut String) -> DrcState {
        let drc = self.core.controller();
        let s = drc.tick_signals();
        hold_reason.clear();
        let held = match self.core.hold_text() {
            Some(text) => {
                use std::fmt::Write;
                let _ = write!(hold_reason, "{text}");
                true
            }
            None => match drc.safety().watchdog.trip {
                Some((_, reason)) => {
                    use std::fmt::Write;
                    let _ = write!(hold_reason, "{reason}");
                    true
                }
                None if s.path_held => {
                    hold_reason.push_str("taring the wrist sensor");
                    true
                }
                None => false,
            },
        };
        // A path with no orientation leaves the rotation zero: identity.
        let rotation = match s.reference_rotation.determinant() > 0.5 {
            true => s.reference_rotation,
            false => nalgebra::Matrix3::identity(),
        };
        let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
        let mut q = *r.quaternion();
        if q.w < 0.0 {
            q = -q;
        }
        let p = s.reference_position;
        let delays = drc.contact_delays();
        DrcState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            time: self.core.controller_time().unwrap_or(0.0),
            path_variable: s.path_variable,
            delay: s.delay,
            path_rate: 1.0 - s.delay_rate,
            delay_rate: s.delay_rate,
            ik_residual: s.ik_residual,
            contacts: self.contacts.clone(),
            normal_force: delays.iter().map(|d| d.force).collect(),
            depth: Vec::new(),
            reference_pose: Pose {
                position: Point {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                },
                orientation: Quaternion {
                    x: q.i,
                    y: q.j,
                    z: q.k,
                    w: q.w,
                },
            },
            contact_delay_rate: delays.iter().map(|d| d.rate).collect(),
            held,
            hold_reason: hold_reason.clone(),
        }
    }

    /// Runs the node's timer until `run` says stop.
    pub fn run(&mut self, run: RunFor<'_>) -> NodeReport {
        let clock = NodeClock { start: ros_now() };
        let period = Duration::from_secs_f64(self.core.period());
        let begin = Instant::now();
        let mut work = Vec::with_capacity(1 << 16);
        let mut whole = Vec::with_capacity(1 << 16);
        let mut report = NodeReport {
            counts: Default::default(),
            holds: Vec::new(),
            command_p50: 0.0,
            command_p99: 0.0,
            command_max: 0.0,
            tick_p50: 0.0,
            tick_p99: 0.0,
            missed: 0,
            unknown_commands: 0,
        };
        let mut stamp = Time::default();
        let mut reason = String::with_capacity(256);
        let mut last_hold = String::new();
        for k in 1u32.. {
            if run.stop.load(Ordering::Relaxed)
                || run.duration.is_some_and(|d| begin.elapsed() >= d)
            {
                break;
            }
            let deadline = begin + period * k;
            if let Some(wait) = deadline.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            let woke = Instant::now();
            self.take(&clock, &mut stamp, &mut report.unknown_commands);
            let now = clock.now();
            if let Some(command) = self.core.tick(now) {
                let command = Float64MultiArray {
                    layout: Default::default(),
                    data: command.to_vec(),
                };
                if let Some(log) = &mut self.log {
                    log.push(Entry::Command(ns_now(), command.clone()));
                }
                let _ = self.io.command_out.publish(command);
            }
            let commanded = Instant::now();
            let state = self.state(stamp, &mut reason);
            if let Some(log) = &mut self.log {
                log.push(Entry::State(ns_now(), state.clone()));
            }
            let _ = self.io.state.publish(state);
            let done = Instant::now();
            if reason != last_hold {
                report.holds.push(HoldEvent {
                    t: now,
                    reason: reason.clone(),
                });
                last_hold.clone_from(&reason);
            }
            if work.len() < work.capacity() {
                work.push((commanded - woke).as_secs_f64());
                whole.push((done - woke).as_secs_f64());
            }
            if done > deadline + period {
                report.missed += 1;
            }
        }
        work.sort_by(f64::total_cmp);
        whole.sort_by(f64::total_cmp);
        report.command_p50 = percentile(&work, 0.5);
        report.command_p99 = percentile(&work, 0.99);
        report.command_max = work.last().copied().unwrap_or(0.0);
        report.tick_p50 = percentile(&whole, 0.5);
        report.tick_p99 = percentile(&whole, 0.99);
        report.counts = self.core.counts();
        report
    }
}
