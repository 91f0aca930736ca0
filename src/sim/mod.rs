//! The simulator: forward dynamics of a [`Model`](crate::model::Model) with joint damping and
//! friction, penalty contacts against an environment, and a [`Controller`](crate::control::Controller)
//! at a configurable rate.
//!
//! # The loop
//!
//! The full state is `x = (q, q̇, z)` with `z` the controller's internal
//! states (the DRC delay `T`), followed by the motors' `(θ, θ̇)` when the
//! plant has elastic joints ([`elastic`]). Each step of `dt`:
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
//! friction, dry friction with stiction as joint impulses after each step
//! (Karnopp's law, the joints coupled through `M`: a joint sticks while
//! its impulse can hold it; `dry_friction.rs`), the
//! actuators' latency, bandwidth and noise between `τ` and the plant, and
//! the joint stops, applied after each step (on by default), and elastic
//! joints ([`elastic`]: each listed joint's torque reaches its link through
//! a spring, from a motor with its own inertia and state).
//!
//! # Stiff contacts
//!
//! A penalty contact of stiffness `k` and damping `b` against an effective
//! mass `m` is, explicitly, stable only while `ω²dt² + 2(b/m)dt < 4`
//! (`ω² = k/m`), and regularised friction is a damper of slope
//! `c_f = μ F_n / v_ε` (6000 N·s/m at 10 N, μ = 0.6): at 1 ms a metal
//! part (10⁵–10⁷ N/m) is far past both. With
//! [`ContactIntegration::Implicit`] (the default) a semi-implicit Euler
//! step **in touch** is instead:
//!
//! * **divided** into the fewest substeps `h = dt/n` with `ω h ≤
//!   max_omega_h` (0.5) for every contact touching or about to (a pair
//!   parry finds closer than its approach speed times `dt` is planned
//!   for before it touches: [`crate::contact::linearize`]) and, where a
//!   contact's spring needs substeps, as many as its dampers'
//!   `((b + c_f)/m) h ≤ 4 max_omega_h` ask for ([`DAMPER_RESOLUTION`]), up
//!   to `max_substeps` (64). `ω² = λ_max(M⁻¹ Jᵀ K J)` is the contact's
//!   stiffest mode through its Jacobian, so a pad's light rotation counts,
//!   not only the tool's mass along the normal;
//! * **linearly implicit**, through each contact's Jacobian
//!   ([`ContactModel::linearizations`](crate::contact::ContactModel::linearizations)):
//!   `(M + h Σ θ_i D_i + (h²/4) K) Δv = h (τ − h(q, q̇)) − (h²/2) K q̇`,
//!   `q ← q + (h/2)(q̇ + q̇⁺)`. The springs `K = Σ Jᵀ K_c J` take the
//!   trapezoidal rule (Newmark's average acceleration: second order, no
//!   numerical damping, stable at any `ω h`). Every damper `D_i` — the
//!   contacts' normal dampers and friction slopes, the URDF damping and
//!   joint friction, the plant's viscous friction, as MuJoCo's
//!   `implicitfast` treats damping — takes the θ-method with the
//!   exponentially fitted `θ(x) = (e^{−x} − 1 + x) / (x (1 − e^{−x}))`,
//!   `x = (c/m) h`: ½ (trapezoidal) for a light damper, → 1 (backward
//!   Euler, which damps out instead of ringing) for friction's stiff
//!   slope, exact for a scalar damper at any `h`. A point contact's
//!   friction also follows its normal force within the step (`∂f_t/∂x =
//!   μ k ŝ nᵀ`, not symmetric): it enters by Sherman–Morrison. The
//!   contact stays a penalty spring, so its stiffness stays in N/m and its
//!   static force is unchanged.
//!
//! Each part was needed on the grid of `docs/stiff_contacts.md` (the
//! polishing cell from 10³ to 10⁷ N/m against the explicit scheme at
//! 10 µs, which it then matches in all but three of 36 cells, with the
//! causes given there): the explicit step at 1 ms peaks at 982 N for 10 N on 5·10⁶
//! N/m (the 10 µs reference: 160 N); backward Euler in touch keeps it
//! stable but leaves a 10⁵ N/m, ζ = 0.05 cell ringing at a seventh of its
//! true chatter (a first-order step lags the velocity by `h/2`), which
//! the trapezoidal springs and fitted dampers restore; and without the
//! friction–normal coupling the stick-slip chatter of a 10⁶ N/m, μ = 0.6
//! cell comes out 10–100× too small, an optimistic answer where the truth
//! is a loop that chatters. Substeps alone would need `(c_f/m) dt ≈ 100`
//! of them while a stuck tool bounces. The cost is only where a contact
//! is stiff: out of touch, and in touch when no contact needs a substep,
//! the step costs about what it did.
//!
//! **The bound.** A contact whose `ω dt / max_omega_h` exceeds
//! `max_substeps`, that is `ω > max_substeps · max_omega_h / dt` (32 000
//! rad/s at the defaults: `k/m ≤ 1.0·10⁹ s⁻²`, for instance 3·10⁶ N/m on
//! 3 g or 10⁷ N/m on 10 g of effective mass), is refused with
//! [`SimError::StiffContact`] ([`StiffContact`]), which names the
//! contact, its `k` and `b`, the effective mass `k/ω²`, `ω²dt² +
//! 2(b/m)dt` and the step that needs no substep. The dampers' substeps stop at the cap and never refuse: their
//! fitted θ is exact for a scalar damper at any `h`, and L-stable. With
//! RK4 (explicit) the dampers and the friction count for stability too.
//!
//! Out of touch the step is exactly the semi-implicit Euler step it was,
//! and [`ContactIntegration::Explicit`] keeps the contacts explicit in
//! whole steps too (every bundled scenario's signals as before, bit for
//! bit): for references at a fine step. [`Simulator::numerics`] (and
//! `summary.json`'s `numerics`) gives the substeps taken and, per contact,
//! the largest `ω dt`, `(b/m) dt` and `(c_f/m) dt` met, with when.
//!
//! # Files
//!
//! * this file: [`JOINT_FRICTION_VELOCITY`] and the re-exports;
//! * `settings.rs`: [`SimSettings`], [`Integrator`], [`ControlRate`];
//! * `error.rs`: [`SimError`];
//! * `simulator.rs`: the [`Simulator`], its state and its control ticks;
//! * `integrate.rs`: the plant's equations of motion and the integrators;
//! * `dry_friction.rs`: the joints' coupled stick-slip friction over a step;
//! * `elastic.rs`: [`ElasticJoint`], a spring and damper between a motor
//!   and its link, and the motors' state;
//! * `plant.rs`: [`PlantModel`], [`PlantSettings`] and the actuators;
//! * `servo.rs`: [`ServoSettings`], a position-controlled arm's servo;
//! * `sensor.rs`: [`SensorSettings`], a wrist force/torque sensor;
//! * `stiff.rs`: the substeps of a step in touch, the implicit step's
//!   matrix, and [`Numerics`];
//! * `tick_state.rs`: the state between two control ticks as one vector
//!   ([`Simulator::visit_tick_state`]), for the sampled analysis;
//! * `recorder.rs`: observers and the [`Recorder`].

mod dry_friction;
pub mod elastic;
mod error;
mod integrate;
pub mod plant;
mod recorder;
pub mod sensor_model;
pub mod servo;
mod settings;
mod simulator;
mod stiff;
mod tick_state;
pub mod torque_sensor;

pub use elastic::{ElasticJoint, ELASTIC_STEP_BOUND};
pub use error::{SimError, SimSetting, StiffContact};
pub use plant::{
    Payload, PlantError, PlantModel, PlantModelError, PlantSettings, StopHits, MAX_LATENCY,
};
pub use recorder::{Observer, Recorder, Signal, SignalGroup, SimSample};
pub use sensor_model::SensorSettings;
pub use servo::ServoSettings;
pub use settings::{ContactIntegration, ControlRate, Integrator, SimSettings};
pub use simulator::Simulator;
pub use stiff::{
    fitted_theta, ContactNumerics, Numerics, NumericsSettings, Peak, DAMPER_RESOLUTION,
};
pub use torque_sensor::{TorqueSensing, TorqueSensorSettings};

/// Velocity scale of the joint friction regularisation, rad/s or m/s.
pub const JOINT_FRICTION_VELOCITY: f64 = 1e-3;
