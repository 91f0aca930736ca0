//! [`NodeCore`]: the node's own work, without DDS. It takes the decoded
//! messages (joint states, the wrench, the operator's commands), keeps the
//! latest valid ones, and at each tick of the node's timer either updates
//! the DRC or holds, with a typed reason ([`NodeHold`]). Every buffer is
//! allocated when it is built; a tick, and taking a message, allocate
//! nothing (`tests/no_alloc.rs`).
//!
//! # Clock
//!
//! Times are s on the node's clock: ROS time (the stamps' clock) less the
//! node's start. The controller's own clock starts at the operator's
//! `start` ([`Operator::Start`]), so that the path begins there.
//!
//! # Holding
//!
//! The node starts held ([`NodeHold::NotStarted`]), as a real cell should.
//! A hold latches until the operator resumes: a stale, missing, malformed
//! or mismatched input, an operator's hold, or a failed update. While held
//! the controller is not updated; its path is held where it was
//! ([`DrcController::hold_over`]), and the command is the holding one: a
//! torque cell's gravity torque at the last valid joint positions, a
//! streaming cell's last target (the measured positions before any). With
//! no valid joint state yet there is no holding command, and none is sent.
//! A hold of the DRC's own watchdog (`[drc.watchdog]`) is the DRC's, reported
//! the same way.

use delayref::control::{CommandKind, ControlInput, Controller, TorqueSample};
use delayref::drc::DrcController;
use delayref::model::Model;
use delayref::ros2_msgs::{JointState, WrenchStamped};
use delayref::sensor_processing::{Wrench, WrenchSample};
use delayref::Data;
use nalgebra::DVector;

/// An input the node reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// `sensor_msgs/msg/JointState`.
    JointStates,
    /// `geometry_msgs/msg/WrenchStamped`.
    Wrench,
    /// The operator's `std_msgs/msg/String`.
    Command,
}

impl std::fmt::Display for Input {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Input::JointStates => "joint state",
            Input::Wrench => "wrench",
            Input::Command => "command",
        })
    }
}

/// A JointState's field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointField {
    /// `position`.
    Position,
    /// `velocity`.
    Velocity,
    /// `effort` (the measured torques of a cell with `[drc.force_estimate]`).
    Effort,
}

impl std::fmt::Display for JointField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            JointField::Position => "position",
            JointField::Velocity => "velocity",
            JointField::Effort => "effort",
        })
    }
}

/// Why the node holds.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum NodeHold {
    /// Not started yet: the node starts held.
    NotStarted,
    /// The operator's hold.
    Operator,
    /// No valid joint state has arrived.
    NoJointState,
    /// The latest joint state's stamp is `age` s old.
    StaleJointState {
        /// s.
        age: f64,
    },
    /// A joint state whose names do not match the model's joints: the
    /// first model joint it lacks (by index), and how many of its names
    /// are not the model's.
    JointNames {
        /// The model's joint missing from the message, if one is.
        missing: Option<usize>,
        /// Names in the message that are no joint of the model.
        unknown: usize,
    },
    /// A joint state field with a length other than its names'.
    FieldLength {
        /// The field.
        field: JointField,
        /// Its length.
        got: usize,
        /// The names'.
        names: usize,
    },
    /// A value that is not finite.
    NotFinite {
        /// The input.
        input: Input,
        /// The model joint (a joint state) or wrench component (0–5).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A message that could not be decoded (malformed or truncated CDR).
    Malformed {
        /// The input.
        input: Input,
    },
    /// No wrench has arrived (a cell with `[drc.sensor]`).
    NoWrench,
    /// The latest wrench's stamp is `age` s old.
    StaleWrench {
        /// s.
        age: f64,
    },
    /// The controller's update failed (it wrote its safe command).
    ControlFailed,
}

/// A [`NodeHold`] in words, with the model's joint names.
pub struct HoldText<'a> {
    /// The reason.
    pub hold: NodeHold,
    /// The model's joints, velocity order.
    pub joints: &'a [String],
}

impl std::fmt::Display for HoldText<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let joint = |i: usize| self.joints.get(i).map_or("?", |s| s.as_str());
        match self.hold {
            NodeHold::NotStarted => write!(f, "not started: waiting for 'start'"),
            NodeHold::Operator => write!(f, "held by the operator: waiting for 'resume'"),
            NodeHold::NoJointState => write!(f, "no joint state has arrived"),
            NodeHold::StaleJointState { age } => {
                write!(f, "the joint state is stale ({:.1} ms old)", age * 1e3)
            }
            NodeHold::JointNames { missing, unknown } => {
                write!(f, "the joint state's names do not match the model's")?;
                if let Some(i) = missing {
                    write!(f, ": it has no '{}'", joint(i))?;
                }
                if unknown > 0 {
                    write!(f, "; {unknown} name(s) are no joint of the model")?;
                }
                write!(f, " (the model's: {})", self.joints.join(", "))
            }
            NodeHold::FieldLength { field, got, names } => write!(
                f,
                "the joint state's {field} has {got} values for {names} names"
            ),
            NodeHold::NotFinite {
                input: Input::Wrench,
                index,
                value,
            } => write!(
                f,
                "the wrench's {} is {value}",
                ["fx", "fy", "fz", "tx", "ty", "tz"]
                    .get(index)
                    .unwrap_or(&"?")
            ),
            NodeHold::NotFinite {
                input,
                index,
                value,
            } => write!(f, "the {input}'s value for '{}' is {value}", joint(index)),
            NodeHold::Malformed { input } => {
                write!(
                    f,
                    "a {input} message could not be decoded (malformed or truncated CDR)"
                )
            }
            NodeHold::NoWrench => write!(f, "no wrench has arrived"),
            NodeHold::StaleWrench { age } => {
                write!(f, "the wrench is stale ({:.1} ms old)", age * 1e3)
            }
            NodeHold::ControlFailed => write!(f, "the controller's update failed"),
        }
    }
}

/// The operator's commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Operator {
    /// Start the path (from held, not started).
    Start,
    /// Hold.
    Hold,
    /// Clear a hold (the inputs are checked again at the next tick).
    Resume,
}

impl Operator {
    /// `start`, `hold` or `resume` (surrounding blanks ignored).
    pub fn parse(text: &str) -> Option<Self> {
        match text.trim() {
            "start" => Some(Self::Start),
            "hold" => Some(Self::Hold),
            "resume" => Some(Self::Resume),
            _ => None,
        }
    }
}

/// What an operator's command did (a Trigger service's answer).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OperatorReply {
    /// Whether it was taken.
    pub success: bool,
    /// What it did, in words.
    pub message: &'static str,
}

/// What the node counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct NodeCounts {
    /// Ticks.
    pub ticks: u64,
    /// Ticks that updated the controller.
    pub updates: u64,
    /// Ticks held.
    pub held: u64,
    /// Joint states taken (valid or not).
    pub joint_states: u64,
    /// Wrenches taken.
    pub wrenches: u64,
    /// Inputs refused: mismatched, non-finite or malformed.
    pub refused: u64,
    /// Holds raised (each latch, not each tick).
    pub holds: u64,
}

/// Why the node cannot run a cell.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CoreError {
    /// The cell's force comes from the simulator's exact contacts, which a
    /// robot does not have.
    #[error("the scenario's DRC takes exact contact forces, which only the simulator has: give it [drc.sensor] (a wrist sensor's wrench) or [drc.force_estimate] (the joint torques)")]
    NoForceSource,
}

/// The node's own work: see the [module](self).
#[derive(Clone, Debug)]
pub struct NodeCore {
    drc: DrcController,
    model: Model,
    data: Data,
    joints: Vec<String>,
    kind: CommandKind,
    wrench_in: bool,
    torque_in: bool,
    stale_after: f64,
    period: f64,
    z: Vec<f64>,
    z_rate: Vec<f64>,
    command: DVector<f64>,
    has_command: bool,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    joints_stamp: Option<f64>,
    wrench: Option<(Wrench, f64)>,
    /// Where each model joint is in the last message's names.
    map: Vec<usize>,
    started: Option<f64>,
    last: Option<f64>,
    hold: Option<NodeHold>,
    counts: NodeCounts,
}

impl NodeCore {
    /// The node's work for `drc` (a scenario's controller, with its model
    /// and joint names in velocity order), holding an input stale after
    /// `stale_after` s; `period` is the node's tick, s.
    pub fn new(
        drc: DrcController,
        model: &Model,
        joints: Vec<String>,
        stale_after: f64,
        period: f64,
    ) -> Result<Self, CoreError> {
        let wrench_in = drc.force_chain().is_some();
        let torque_in = drc.force_observer().is_some();
        if !wrench_in && !torque_in {
            return Err(CoreError::NoForceSource);
        }
        let (n, states) = (model.nv(), drc.state_len());
        Ok(Self {
            kind: drc.command_kind(),
            drc,
            data: Data::new(model),
            model: model.clone(),
            joints,
            wrench_in,
            torque_in,
            stale_after,
            period,
            z: vec![0.0; states],
            z_rate: vec![0.0; states],
            command: DVector::zeros(n),
            has_command: false,
            q: vec![0.0; n],
            v: vec![0.0; n],
            tau: vec![0.0; n],
            joints_stamp: None,
            wrench: None,
            map: vec![0; n],
            started: None,
            last: None,
            hold: Some(NodeHold::NotStarted),
            counts: NodeCounts::default(),
        })
    }

    /// The node's work for a built `cell` (its controller, model and
    /// control period), holding an input stale after `stale_after` s.
    pub fn from_cell(cell: &delayref::cell::Cell, stale_after: f64) -> Result<Self, CoreError> {
        let period = cell.simulator().control_period();
        let joints = cell
            .model()
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        Self::new(
            cell.controller().clone(),
            cell.model(),
            joints,
            stale_after,
            period,
        )
    }

    /// Holds for `why`, unless already held (the first reason stays).
    fn raise(&mut self, why: NodeHold) {
        if self.hold.is_none() {
            self.hold = Some(why);
            self.counts.holds += 1;
        }
    }

    /// Refuses an input for `why`: it is counted, and the node holds.
    fn refuse(&mut self, why: NodeHold) {
        self.counts.refused += 1;
        self.raise(why);
    }

    /// The model joints' places in `names`, into `map`: the first model
    /// joint missing, and how many names are not the model's.
    fn match_names(&mut self, names: &[String]) -> Result<(), NodeHold> {
        let fits = names.len() == self.joints.len()
            && self
                .map
                .iter()
                .zip(&self.joints)
                .all(|(&k, j)| names.get(k) == Some(j));
        if fits {
            return Ok(());
        }
        let mut missing = None;
        for (i, j) in self.joints.iter().enumerate() {
            match names.iter().position(|n| n == j) {
                Some(k) => self.map[i] = k,
                None => {
                    missing.get_or_insert(i);
                }
            }
        }
        let unknown = names.iter().filter(|n| !self.joints.contains(n)).count();
        if missing.is_some() || unknown > 0 {
            return Err(NodeHold::JointNames { missing, unknown });
        }
        Ok(())
    }

    /// Checks one field's length and values, by the model's joints.
    fn check_field(&self, field: JointField, values: &[f64], names: usize) -> Result<(), NodeHold> {
        if values.len() != names {
            return Err(NodeHold::FieldLength {
                field,
                got: values.len(),
                names,
            });
        }
        for (i, &k) in self.map.iter().enumerate() {
            if !values[k].is_finite() {
                return Err(NodeHold::NotFinite {
                    input: Input::JointStates,
                    index: i,
                    value: values[k],
                });
            }
        }
        Ok(())
    }

    /// Takes a joint state stamped `stamp` (node clock). A valid one
    /// becomes the latest; one with names other than the model's joints,
    /// fields of other lengths or a value not finite is refused, and the
    /// node holds.
    pub fn joint_state(&mut self, m: &JointState, stamp: f64) {
        self.counts.joint_states += 1;
        let checked = self.match_names(&m.name).and_then(|()| {
            let n = m.name.len();
            self.check_field(JointField::Position, &m.position, n)?;
            self.check_field(JointField::Velocity, &m.velocity, n)?;
            if self.torque_in {
                self.check_field(JointField::Effort, &m.effort, n)?;
            }
            if stamp.is_finite() {
                Ok(())
            } else {
                Err(NodeHold::StaleJointState { age: f64::INFINITY })
            }
        });
        if let Err(why) = checked {
            return self.refuse(why);
        }
        // Out of order (best effort): the newer one stays.
        if self.joints_stamp.is_some_and(|s| stamp < s) {
            return;
        }
        for (i, &k) in self.map.iter().enumerate() {
            self.q[i] = m.position[k];
            self.v[i] = m.velocity[k];
            if self.torque_in {
                self.tau[i] = m.effort[k];
            }
        }
        self.joints_stamp = Some(stamp);
    }

    /// Takes a wrench stamped `stamp` (node clock), in the sensor's frame
    /// (`[drc.sensor]`'s); one with a value not finite is refused.
    pub fn wrench(&mut self, m: &WrenchStamped, stamp: f64) {
        self.counts.wrenches += 1;
        let w = &m.wrench;
        let a = [
            w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
        ];
        if let Some(index) = a.iter().position(|x| !x.is_finite()) {
            return self.refuse(NodeHold::NotFinite {
                input: Input::Wrench,
                index,
                value: a[index],
            });
        }
        if !stamp.is_finite() {
            return self.refuse(NodeHold::StaleWrench { age: f64::INFINITY });
        }
        self.wrench = Some((Wrench::from_array(a), stamp));
    }

    /// A message on `input` that could not be decoded: refused, and the
    /// node holds.
    pub fn malformed(&mut self, input: Input) {
        self.refuse(NodeHold::Malformed { input });
    }

    /// The operator's command. `start` starts a node not started yet
    /// (later, it resumes); `resume` clears a hold (not before `start`);
    /// `hold` holds. Says what it did, as a Trigger service answers.
    pub fn operator(&mut self, command: Operator) -> OperatorReply {
        let (success, message) = match command {
            Operator::Hold => {
                if self.hold.is_none() {
                    self.counts.holds += 1;
                }
                self.hold = Some(NodeHold::Operator);
                (true, "held")
            }
            Operator::Start if self.started.is_none() => {
                self.hold = None;
                (true, "started")
            }
            Operator::Start | Operator::Resume if self.started.is_some() => {
                self.hold = None;
                (true, "resumed")
            }
            _ => (false, "not started: send start first"),
        };
        OperatorReply { success, message }
    }

    /// The inputs' state at `now`: the first reason they give to hold.
    fn inputs_fault(&self, now: f64) -> Option<NodeHold> {
        let Some(stamp) = self.joints_stamp else {
            return Some(NodeHold::NoJointState);
        };
        if now - stamp > self.stale_after {
            return Some(NodeHold::StaleJointState { age: now - stamp });
        }
        if self.wrench_in {
            match self.wrench {
                None => return Some(NodeHold::NoWrench),
                Some((_, t)) if now - t > self.stale_after => {
                    return Some(NodeHold::StaleWrench { age: now - t })
                }
                Some(_) => {}
            }
        }
        None
    }

    /// One tick of the node's timer at `now`: updates the controller, or
    /// holds. Returns the command to send, if there is one.
    pub fn tick(&mut self, now: f64) -> Option<&[f64]> {
        self.counts.ticks += 1;
        if self.hold.is_none() {
            if let Some(why) = self.inputs_fault(now) {
                self.raise(why);
            }
        }
        if self.hold.is_some() {
            self.counts.held += 1;
            return self.hold_command(now);
        }
        let t0 = *self.started.get_or_insert(now);
        let t = now - t0;
        match self.last {
            None => {
                self.drc.reset();
                self.drc.initial_state(&self.q, &mut self.z);
            }
            Some(last) => {
                let dt = t - last;
                for (z, r) in self.z.iter_mut().zip(&self.z_rate) {
                    *z += dt * r;
                }
            }
        }
        self.last = Some(t);
        let wrench = self
            .wrench
            .filter(|_| self.wrench_in)
            .map(|(wrench, stamp)| WrenchSample {
                wrench,
                time: stamp - t0,
            });
        let joint_torque = match (self.torque_in, self.joints_stamp) {
            (true, Some(stamp)) => Some(TorqueSample {
                tau: &self.tau,
                time: stamp - t0,
            }),
            _ => None,
        };
        let input = ControlInput {
            t,
            q: &self.q,
            v: &self.v,
            contacts: &[],
            wrench,
            joint_torque,
        };
        if self
            .drc
            .update(&input, &self.z, &mut self.command, &mut self.z_rate)
            .is_err()
        {
            self.z_rate.fill(0.0);
            self.raise(NodeHold::ControlFailed);
        }
        self.counts.updates += 1;
        self.has_command = true;
        Some(self.command.as_slice())
    }

    /// The holding command at `now`, the path held meanwhile.
    fn hold_command(&mut self, now: f64) -> Option<&[f64]> {
        if let (Some(t0), Some(last)) = (self.started, self.last) {
            let t = now - t0;
            self.drc.hold_over(t - last, &mut self.z);
            self.last = Some(t);
        }
        self.joints_stamp?;
        match self.kind {
            CommandKind::Torque => {
                let g = delayref::dynamics::gravity_torques(&self.model, &mut self.data, &self.q)
                    .ok()?;
                self.command.copy_from(g);
            }
            CommandKind::JointPosition => {
                if !self.has_command {
                    self.command.copy_from_slice(&self.q);
                    self.has_command = true;
                }
            }
        }
        Some(self.command.as_slice())
    }

    /// The last command the tick gave (zeros before any).
    pub fn last_command(&self) -> &[f64] {
        self.command.as_slice()
    }

    /// Why the node holds, if it does (its own holds, not the DRC's).
    pub fn hold(&self) -> Option<NodeHold> {
        self.hold
    }

    /// The hold in words.
    pub fn hold_text(&self) -> Option<HoldText<'_>> {
        self.hold.map(|hold| HoldText {
            hold,
            joints: &self.joints,
        })
    }

    /// The controller.
    pub fn controller(&self) -> &DrcController {
        &self.drc
    }

    /// The controller's clock at the last update or hold, s (None before
    /// the start).
    pub fn controller_time(&self) -> Option<f64> {
        self.last
    }

    /// The model's joint names, velocity order: the commands' order.
    pub fn joint_names(&self) -> &[String] {
        &self.joints
    }

    /// What the commands are.
    pub fn command_kind(&self) -> CommandKind {
        self.kind
    }

    /// Whether the cell reads the wrench.
    pub fn uses_wrench(&self) -> bool {
        self.wrench_in
    }

    /// The latest valid joint state's stamp, node clock.
    pub fn joint_state_stamp(&self) -> Option<f64> {
        self.joints_stamp
    }

    /// The counts.
    pub fn counts(&self) -> NodeCounts {
        self.counts
    }

    /// The node's tick, s.
    pub fn period(&self) -> f64 {
        self.period
    }
}
