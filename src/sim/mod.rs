//! The simulator: forward dynamics of a [`Model`](crate::model::Model) with joint damping and
//! friction, penalty contacts against an environment, and a [`Controller`](crate::control::Controller)
//! at a configurable rate.
//!
//! # The loop
//!
//! The full state is `x = (q, q̇, z)` with `z` the controller's internal
//! states (the DRC delay `T`). Each step of `dt`:
//!
//! * **sampled control** ([`ControlRate::Period`]): at each control tick
//!   the contacts are measured, the controller computes `τ` (held, zero-order,
//!   until the next tick) and its state rate, and `z` advances by one
//!   explicit-Euler step of the control period (as on hardware); the plant
//!   is integrated over the period in steps of `dt`;
//! * **continuous control** ([`ControlRate::Continuous`]): the controller is
//!   evaluated inside every integrator stage and `z` is integrated with the
//!   plant (the idealisation the paper's analysis assumes).
//!
//! The plant is `M q̈ + h = τ + Σ J_pᵀ f_c − b ⊙ q̇ − f_c,joint ⊙ tanh(q̇ / v_ε)`,
//! with `b` the URDF damping and `f_c,joint` the URDF friction
//! (`v_ε` = [`JOINT_FRICTION_VELOCITY`]). [`PlantSettings`] adds what the
//! controller does not know ([`plant`]): `(M + diag(armature)) q̈`, viscous
//! friction, dry friction with stiction as a per-joint impulse after each
//! step (Karnopp: a joint sticks while the impulse can hold it), the
//! actuators' latency, bandwidth and noise between `τ` and the plant, and
//! the joint stops, applied after each step (on by default).
//!
//! # Files
//!
//! * this file: [`JOINT_FRICTION_VELOCITY`] and the re-exports;
//! * `settings.rs`: [`SimSettings`], [`Integrator`], [`ControlRate`];
//! * `error.rs`: [`SimError`];
//! * `simulator.rs`: the [`Simulator`], its state and its control ticks;
//! * `integrate.rs`: the plant's equations of motion and the integrators;
//! * `plant.rs`: [`PlantModel`], [`PlantSettings`] and the actuators;
//! * `servo.rs`: [`ServoSettings`], a position-controlled arm's servo;
//! * `sensor.rs`: [`SensorSettings`], a wrist force/torque sensor;
//! * `recorder.rs`: observers and the [`Recorder`].

mod error;
mod integrate;
pub mod plant;
mod recorder;
pub mod sensor;
pub mod servo;
mod settings;
mod simulator;

pub use error::{SimError, SimSetting};
pub use plant::{Payload, PlantError, PlantModel, PlantSettings, StopHits};
pub use recorder::{Observer, Recorder, Signal, SimSample};
pub use sensor::SensorSettings;
pub use servo::ServoSettings;
pub use settings::{ControlRate, Integrator, SimSettings};
pub use simulator::Simulator;

/// Velocity scale of the joint friction regularisation, rad/s or m/s.
pub const JOINT_FRICTION_VELOCITY: f64 = 1e-3;
