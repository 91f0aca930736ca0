//! The controller interface and the inner (position) loops.
//!
//! A [`Controller`] turns one sample of the robot state and the measured
//! contacts into joint torques, once per control tick, into a caller-owned
//! buffer. It may carry continuous internal states (DRC carries its delay
//! `T`): it reports their rates and the caller integrates them, so the same
//! controller runs inside the simulator's integrator or on a real arm (see
//! [`Controller::update`]).
//!
//! # Measured contacts from a wrist force/torque sensor
//!
//! A [`ContactMeasurement`] needs the contact's normal force; the point,
//! normal and full force are for information and recording. With a wrist
//! sensor measuring the wrench `(f_s, n_s)` that the environment applies to
//! the tool, expressed in the world frame and taken at the sensor origin:
//! for a single point contact with known surface normal `n` (unit, pointing
//! from the surface into the tool), `normal_force = n · f_s` (clamped at 0),
//! `force = f_s`, and the point follows from `n_s = (p − p_s) × f_s` when
//! the tool geometry is known. Several simultaneous contacts cannot be
//! separated from one wrench without a model of where they are; give each
//! its own sensor or assign the whole wrench to one contact.

mod computed_torque;
mod config;
mod diff_ik;
mod ik;
mod operational_space;
mod position_stream;
mod task_pd;
mod tracker;

pub use computed_torque::{JointComputedTorque, JointCtGains};
pub use config::InnerLoopConfig;
pub use ik::{inverse_kinematics, IkOptions, IkSolution};
pub use operational_space::{OperationalSpace, OperationalSpaceGains};
pub use position_stream::{PositionStream, PositionStreamSettings, StreamLimitHits};
pub use task_pd::{TaskPd, TaskPdGains};
pub use tracker::PathTracker;

use nalgebra::{DVector, Matrix3, Matrix6xX, Vector3, Vector6};

use crate::dynamics::DynamicsError;
use crate::model::{FrameId, Model};
use crate::sensor_processing::WrenchSample;
use crate::spatial::Se3;
use crate::Data;

/// One measured (or simulated) contact, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactMeasurement {
    /// Index of the contact in the list the controller was built for.
    pub contact: usize,
    /// Normal force magnitude, N (≥ 0 for a unilateral contact).
    pub normal_force: f64,
    /// Unit normal, from the environment into the robot (the direction of the normal force on the robot).
    pub normal: Vector3<f64>,
    /// Contact point on the robot, m.
    pub point: Vector3<f64>,
    /// Total contact force on the robot (normal plus friction), N.
    pub force: Vector3<f64>,
}

/// One control-tick input: time and robot state (joint order, SI).
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// Time, s.
    pub t: f64,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities.
    pub v: &'a [f64],
    /// Contacts in touch now (absent ones may be omitted or have zero force).
    pub contacts: &'a [ContactMeasurement],
    /// The wrist force/torque sensor's latest reading, for a controller
    /// configured with a force sensor (which then uses it in place of
    /// `contacts`; [`crate::drc::ForceSensing`]); `None`: no reading.
    pub wrench: Option<WrenchSample>,
    /// The measured joint torques' latest reading, for a controller that
    /// estimates the contact force from them ([`crate::drc::ForceEstimation`]);
    /// `None`: no reading.
    pub joint_torque: Option<TorqueSample<'a>>,
}

/// One reading of the joint torques as a controller receives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueSample<'a> {
    /// Per joint, N·m (N), velocity order: what the arm's torque sensors
    /// (or its motor currents times their torque constants) report.
    pub tau: &'a [f64],
    /// When they were taken, s, on the controller's clock
    /// (`ControlInput::t`): a reading older than the watchdog's
    /// `stale_after` holds the path.
    pub time: f64,
}

/// What a controller's command buffer holds ([`Controller::command_kind`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandKind {
    /// Joint torques, N·m (N for prismatic joints): a torque-controlled arm.
    #[default]
    Torque,
    /// Joint position targets, rad (m): a position-controlled arm whose own
    /// servo is the inner loop (UR servoJ, KUKA RSI, ABB EGM).
    JointPosition,
}

/// A controller failure. The controller still writes its safe command
/// (documented per controller) into the torque buffer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControlError {
    /// An input (sensor value) is NaN or infinite.
    #[error("control input {what}[{index}] is not finite ({value})")]
    NonFiniteInput {
        /// `"q"`, `"v"`, `"t"`, `"contact force"` or `"state"`.
        what: &'static str,
        /// Index within it.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A buffer of the wrong size.
    #[error(transparent)]
    Dimension(#[from] DynamicsError),
    /// A contact index beyond the configured contacts.
    #[error("contact index {index} is out of range ({count} contacts configured)")]
    UnknownContact {
        /// The index.
        index: usize,
        /// How many contacts the controller knows.
        count: usize,
    },
    /// A gain or setting of an inner loop out of its range; `name` is its
    /// field (`kp`, `ik_damping`), as the loop's settings and `[inner]` name it.
    #[error("{name} = {value} must be {rule}")]
    Gain {
        /// The field.
        name: &'static str,
        /// The entry at fault, of a per-axis gain (`None`: a scalar
        /// setting).
        index: Option<usize>,
        /// The value at fault (the first, of a per-axis gain).
        value: f64,
        /// Its range, in words.
        rule: &'static str,
    },
    /// A frame index the model does not have.
    #[error("frame index {index} is out of range ({count} frames)")]
    UnknownFrame {
        /// The index.
        index: usize,
        /// How many frames the model has.
        count: usize,
    },
    /// The wrist sensor's processing refused a reading or its tare.
    #[error("force sensor: {0}")]
    Sensor(#[from] crate::sensor_processing::SensorError),
    /// The joint-torque force estimate refused a sample (the lengths, or a
    /// frame; a torque that is not finite holds the path instead).
    #[error("force estimate: {0}")]
    Estimate(#[from] crate::force_estimate::ObserverError),
    /// A matrix the controller factorises at run time is not positive
    /// definite at this state (the mass matrix, a damped-IK matrix): a
    /// state or model problem, not a configuration one.
    #[error("{what} is not positive definite at this state")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
    },
}

/// The first of `gains` (field name, values) with a value that is not
/// finite and non-negative, as [`ControlError::Gain`]; then `positive`'s
/// fields must also be non-zero.
pub(crate) fn check_gains(
    gains: &[(&'static str, &[f64])],
    positive: &[(&'static str, f64)],
) -> Result<(), ControlError> {
    for (name, values) in gains {
        if let Some((i, &value)) = values
            .iter()
            .enumerate()
            .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
        {
            return Err(ControlError::Gain {
                name,
                index: Some(i),
                value,
                rule: "finite and non-negative",
            });
        }
    }
    for &(name, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return Err(ControlError::Gain {
                name,
                index: None,
                value,
                rule: "finite and positive",
            });
        }
    }
    Ok(())
}

/// A torque controller, updated once per control tick.
///
/// `update` writes its command (`τ` in joint order, or joint-position
/// targets when [`command_kind`](Self::command_kind) says so) into `tau` and the rates of its
/// continuous internal states into `state_rate`; the caller owns both
/// buffers and the state, and integrates `state += dt · state_rate` (on
/// hardware, once per tick; in the simulator, with its integrator).
pub trait Controller {
    /// Number of continuous internal states.
    fn state_len(&self) -> usize {
        0
    }
    /// Writes the initial internal state for a run starting at joint positions `q`.
    fn initial_state(&self, _q: &[f64], _state: &mut [f64]) {}
    /// One tick. On error the safe command is still written to `tau`.
    fn update(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError>;
    /// What the command buffer holds (torques unless the controller streams
    /// joint positions to a servo).
    fn command_kind(&self) -> CommandKind {
        CommandKind::Torque
    }
    /// Signals of the last update for recorders: the row the simulator's
    /// recorder and the loop runner write for any controller, so that a
    /// run of a plain tracker and of the DRC have the same columns. The
    /// reference and the tool are every controller's; the path variable,
    /// the delay and the hold are the DRC's, and a controller without them
    /// leaves them at NaN or zero ([`ControllerSignals`]). The DRC's own
    /// state (where `T` sits, its stages) is on the DRC
    /// ([`DrcController::delay_state`](crate::drc::DrcController::delay_state)),
    /// not here.
    fn signals(&self) -> ControllerSignals {
        ControllerSignals::default()
    }
    /// Visits, in a fixed order, every continuous state the controller
    /// keeps itself between ticks instead of in `state` (a discrete filter
    /// on a sensor signal, updated in [`update`](Self::update)): the
    /// sampled stability analysis reads and perturbs them through `f`.
    /// None by default.
    fn visit_state(&mut self, _f: &mut dyn FnMut(&mut f64)) {}
}

/// What a controller exposes to recorders after an update. Its default
/// is zero throughout, with identity rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerSignals {
    /// Path variable `l`, s (NaN when not applicable).
    pub path_variable: f64,
    /// Delay `T`, s.
    pub delay: f64,
    /// Total delay rate `Σ c(F)`, 1/s.
    pub delay_rate: f64,
    /// Reference tool position `x_d`, m.
    pub reference_position: Vector3<f64>,
    /// Reference tool velocity `ẋ_d`, m/s.
    pub reference_velocity: Vector3<f64>,
    /// Reference tool orientation `world_from_tool` (zero when not set).
    pub reference_rotation: Matrix3<f64>,
    /// The plan's own reference, undelayed: the path at the plan's clock
    /// `t − t₀ − H` (the hold's time `H` taken off), position, m (what
    /// `x_d` would be with no contact force).
    pub planned_position: Vector3<f64>,
    /// Its orientation `world_from_tool`.
    pub planned_rotation: Matrix3<f64>,
    /// Measured tool position, m.
    pub tool_position: Vector3<f64>,
    /// Measured tool orientation `world_from_tool`.
    pub tool_rotation: Matrix3<f64>,
    /// Residual of the inner loop's differential IK, if it has one (m + rad).
    pub ik_residual: f64,
    /// The normal force the delay laws saw, summed over the contacts, N:
    /// the measured contacts', the force sensor's after its processing,
    /// or the joint-torque estimate's.
    pub law_force: f64,
    /// The path is held (the watchdog tripped, or the sensor's tare is
    /// taking its readings).
    pub path_held: bool,
    /// How long the path has been held, s: the on-time clock of the
    /// directional delay is `t − t₀ − held_time`.
    pub held_time: f64,
    /// The hole search's offset of the reference across the insertion
    /// axis, m (zero without a search).
    pub search_offset: Vector3<f64>,
}

impl Default for ControllerSignals {
    fn default() -> Self {
        Self {
            path_variable: 0.0,
            delay: 0.0,
            delay_rate: 0.0,
            reference_position: Vector3::zeros(),
            reference_velocity: Vector3::zeros(),
            reference_rotation: Matrix3::identity(),
            planned_position: Vector3::zeros(),
            planned_rotation: Matrix3::identity(),
            tool_position: Vector3::zeros(),
            tool_rotation: Matrix3::identity(),
            ik_residual: 0.0,
            law_force: 0.0,
            path_held: false,
            held_time: 0.0,
            search_offset: Vector3::zeros(),
        }
    }
}

/// The task-space reference an inner loop tracks, as functions of time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskReference {
    /// Position, m (world).
    pub position: Vector3<f64>,
    /// Orientation `world_from_tool`.
    pub rotation: Matrix3<f64>,
    /// Linear velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// Linear acceleration, m/s².
    pub acceleration: Vector3<f64>,
    /// Angular acceleration, rad/s².
    pub angular_acceleration: Vector3<f64>,
}

impl TaskReference {
    /// The reference twist `ξ_d = (ẋ_d, ω_d)`, rows vx vy vz wx wy wz.
    pub fn twist(&self) -> Vector6<f64> {
        let (v, w) = (self.velocity, self.angular_velocity);
        Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    /// Its rate `ξ̇_d = (ẍ_d, ω̇_d)`, same rows.
    pub fn twist_rate(&self) -> Vector6<f64> {
        let (a, w) = (self.acceleration, self.angular_acceleration);
        Vector6::new(a.x, a.y, a.z, w.x, w.y, w.z)
    }
}

/// What an inner loop is given each tick.
#[derive(Clone, Copy, Debug)]
pub struct InnerInput<'a> {
    /// The reference to track.
    pub reference: &'a TaskReference,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities.
    pub v: &'a [f64],
    /// The inner loop's own continuous states (see [`InnerLoop::state_len`]).
    pub state: &'a [f64],
}

/// An inner position loop: tracks a [`TaskReference`] with joint torques.
///
/// Like a [`Controller`], it may carry continuous states (the joint-space
/// computed torque carries its IK solution `q_d`), whose rates it writes
/// and whose integration its owner arranges.
pub trait InnerLoop: Send + Sync + std::fmt::Debug + dyn_clone::DynClone {
    /// Number of continuous internal states.
    fn state_len(&self) -> usize {
        0
    }
    /// Initial internal state for a run starting at `q`.
    fn initial_state(&self, _q: &[f64], _state: &mut [f64]) {}
    /// The tool frame's world placement after the last call.
    fn tool_placement(&self) -> Se3;
    /// The tool point's current world position after the last call (m).
    fn tool_position(&self) -> Vector3<f64> {
        self.tool_placement().translation
    }
    /// Residual of a differential IK, if the loop has one (m + rad).
    fn ik_residual(&self) -> f64 {
        0.0
    }
    /// `true` if [`torque`](Self::torque) leaves `M(q)` in
    /// [`Data::mass_matrix`](crate::Data::mass_matrix) and `h(q, q̇)` in
    /// [`Data::nle`](crate::Data::nle) for the measured state, so that a
    /// torque limiter after it need not compute them again.
    fn leaves_mass_matrix_and_bias(&self) -> bool {
        false
    }
    /// Computes, ahead of [`torque`](Self::torque), what the command takes
    /// from the measured state `(q, v)` alone, so that a stage before the
    /// command can read it: the DRC's joint-torque force estimate
    /// ([`crate::force_estimate`]) takes `M` and `h` from here, and needs no
    /// dynamics of its own. Returns `true` if it left `M(q)` in
    /// [`Data::mass_matrix`](crate::Data::mass_matrix), `h(q, q̇)` in
    /// [`Data::nle`](crate::Data::nle) and the placements of `q` in `data`;
    /// the next [`torque`](Self::torque) at the same `(q, v)` then uses what
    /// it computed, bit for bit the same command as without it. `false`
    /// (the default): nothing computed ahead.
    fn prepare(
        &mut self,
        _model: &Model,
        _data: &mut Data,
        _q: &[f64],
        _v: &[f64],
    ) -> Result<bool, ControlError> {
        Ok(false)
    }
    /// After a [`prepare`](Self::prepare) that returned `true`: the frame
    /// the loop tracks and the world-aligned Jacobian of its origin (6 × nv,
    /// rows `vx vy vz wx wy wz`) at the prepared `q`, bit for bit what
    /// [`crate::dynamics::frame_jacobian`] gives there, so that the force
    /// estimate need not build it again. `None` (the default): the loop
    /// keeps no Jacobian of the measured state.
    fn prepared_jacobian(&self) -> Option<(FrameId, &Matrix6xX<f64>)> {
        None
    }
    /// What the command buffer of [`torque`](Self::torque) holds: joint
    /// torques (every loop but [`PositionStream`]) or joint-position targets.
    fn command(&self) -> CommandKind {
        CommandKind::Torque
    }
    /// A streaming loop's shaping counts (`None` for torque loops).
    fn stream_hits(&self) -> Option<StreamLimitHits> {
        None
    }
    /// Clears what the loop counts (a new run).
    fn reset(&mut self) {}
    /// Writes the command (`τ`, or the joint targets of a streaming loop)
    /// and the state rates for the reference at state `(q, v)`.
    fn torque(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &InnerInput,
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError>;
}

dyn_clone::clone_trait_object!(InnerLoop);

/// The measured state an inner loop's [`InnerLoop::prepare`] computed at,
/// consumed by the next [`InnerLoop::torque`] if that is at the same
/// `(q, v)`: any other call computes again.
#[derive(Clone, Debug)]
pub(crate) struct PreparedAt {
    q: DVector<f64>,
    v: DVector<f64>,
    valid: bool,
}

impl PreparedAt {
    pub(crate) fn new(nv: usize) -> Self {
        Self {
            q: DVector::zeros(nv),
            v: DVector::zeros(nv),
            valid: false,
        }
    }

    /// What was computed is at `(q, v)`.
    pub(crate) fn mark(&mut self, q: &[f64], v: &[f64]) {
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.valid = true;
    }

    /// Whether what was computed is at `(q, v)`; either way, it is used up.
    pub(crate) fn take(&mut self, q: &[f64], v: &[f64]) -> bool {
        let at = self.valid && self.q.as_slice() == q && self.v.as_slice() == v;
        self.valid = false;
        at
    }
}

/// Checks that a frame exists (and a posture has one value per joint)
/// when an inner loop is built.
pub(crate) fn check_setup(
    model: &Model,
    frame: crate::model::FrameId,
    posture: Option<&[f64]>,
) -> Result<(), ControlError> {
    if let Some(p) = posture {
        crate::dynamics::check_len("posture", p.len(), model.nv())?;
    }
    if frame.0 >= model.frames().len() {
        return Err(ControlError::UnknownFrame {
            index: frame.0,
            count: model.frames().len(),
        });
    }
    Ok(())
}

/// The buffer sizes of a controller update (a wrong size is a programming
/// error reported as [`ControlError::Dimension`], before anything is written).
pub(crate) fn check_sizes(
    nv: usize,
    nz: usize,
    input: &ControlInput,
    state: &[f64],
    tau: &DVector<f64>,
    state_rate: &[f64],
) -> Result<(), ControlError> {
    crate::dynamics::check_len("q", input.q.len(), nv)?;
    crate::dynamics::check_len("v", input.v.len(), nv)?;
    crate::dynamics::check_len("tau", tau.len(), nv)?;
    crate::dynamics::check_len("state", state.len(), nz)?;
    crate::dynamics::check_len("state_rate", state_rate.len(), nz)?;
    Ok(())
}

/// The sensor values of a controller update: time, `q`, `q̇` and the state must be finite.
pub(crate) fn check_values(input: &ControlInput, state: &[f64]) -> Result<(), ControlError> {
    check_finite("t", &[input.t])?;
    check_finite("q", input.q)?;
    check_finite("v", input.v)?;
    check_finite("state", state)
}

/// Checks a slice for NaN/∞, naming the first bad entry.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<(), ControlError> {
    match x.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(ControlError::NonFiniteInput {
            what,
            index,
            value: x[index],
        }),
    }
}
