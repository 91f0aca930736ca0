//! Running a controller on a robot: the [`RobotInterface`] a robot driver
//! implements, the fixed-rate [`LoopRunner`] with its deadline statistics,
//! the [`Clock`]s it waits on, and [`SimulatedRobot`], the simulator behind
//! the same interface.
//!
//! The same runner and controller run against the simulator in real time
//! ([`RealClock`]), and offline from a real run's recorded timestamps
//! ([`ReplayClock`]): a run replayed from its timestamps gives the same
//! signals, bit for bit, because the simulated robot advances to each
//! timestamp in whole simulation steps and the controller integrates its
//! states over the same measured periods.
//!
//! Python robot clients (`ur_rtde`, `pylibfranka`) run their own loop and
//! call the controller's `step` each cycle (`python/examples`); the runner
//! is for Rust drivers.
//!
//! # Files
//!
//! * this file: [`RobotInterface`], [`RobotState`], [`RobotError`];
//! * `clock.rs`: [`Clock`], [`RealClock`], [`ReplayClock`];
//! * `runner.rs`: [`LoopRunner`], [`LoopSettings`], [`DeadlineStats`];
//! * `simulated.rs`: [`SimulatedRobot`].

mod clock;
mod runner;
mod simulated;

pub use clock::{Clock, RealClock, ReplayClock};
pub use runner::{DeadlineStats, LoopRunner, LoopSettings, RunnerError, TickSample};
pub use simulated::SimulatedRobot;

use crate::control::{CommandKind, ContactMeasurement};
use crate::sensor_processing::WrenchSample;

/// What a robot reports each cycle (joint order, SI). Preallocated by its
/// owner ([`RobotState::new`]); reading into it allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    /// Joint positions, rad (m).
    pub q: Vec<f64>,
    /// Joint velocities, rad/s (m/s).
    pub v: Vec<f64>,
    /// The wrist sensor's latest reading (its time on the runner's clock),
    /// if the robot has one.
    pub wrench: Option<WrenchSample>,
    /// Exact contact measurements, which only a simulated robot has (a
    /// real one leaves this empty; its force comes from `wrench`).
    pub contacts: Vec<ContactMeasurement>,
    /// The measured joint torques (link-side sensors, or motor currents
    /// times their torque constants), N·m, joint order, for a controller
    /// that estimates its force from them; valid when `torque_time` is set.
    pub torque: Vec<f64>,
    /// When `torque` was measured, on the runner's clock (`None`: no
    /// reading).
    pub torque_time: Option<f64>,
}

impl RobotState {
    /// A state for `dof` joints and up to `contacts` exact contacts.
    pub fn new(dof: usize, contacts: usize) -> Self {
        Self {
            q: vec![0.0; dof],
            v: vec![0.0; dof],
            wrench: None,
            contacts: Vec::with_capacity(contacts),
            torque: vec![0.0; dof],
            torque_time: None,
        }
    }
}

/// Why a robot could not be read or commanded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// The robot stopped itself (a protective or emergency stop): the loop
    /// must end.
    #[error("protective stop: {0}")]
    ProtectiveStop(String),
    /// The connection failed.
    #[error("communication: {0}")]
    Communication(String),
    /// The simulated robot's simulator failed.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
}

/// A robot driver, as the [`LoopRunner`] uses it each cycle: `read` the
/// state at the cycle's time, then `write` the controller's command.
pub trait RobotInterface {
    /// Number of joints.
    fn dof(&self) -> usize;
    /// What [`write`](Self::write) takes: torques or joint positions.
    fn command_kind(&self) -> CommandKind;
    /// The state at `t`, s on the runner's clock (from its start), into `state`.
    fn read(&mut self, t: f64, state: &mut RobotState) -> Result<(), RobotError>;
    /// The controller's command for this cycle (joint order).
    fn write(&mut self, command: &[f64]) -> Result<(), RobotError>;
}
