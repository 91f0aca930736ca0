//! The simulator: forward dynamics of a [`Model`] with joint damping and
//! friction, penalty contacts against an environment, and a [`Controller`]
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
//! (`v_ε` = [`JOINT_FRICTION_VELOCITY`]).

mod recorder;

pub use recorder::{Observer, Recorder, Signal, SimSample};

use nalgebra::DVector;

use crate::contact::ContactModel;
use crate::control::{ContactMeasurement, ControlError, ControlInput, Controller};
use crate::dynamics::{self, DynamicsError};
use crate::model::Model;
use crate::Data;

/// Velocity scale of the joint friction regularisation, rad/s or m/s.
pub const JOINT_FRICTION_VELOCITY: f64 = 1e-3;

/// Fixed-step integration scheme.
///
/// The default, for the library and for scenario files alike, is
/// semi-implicit Euler: it is symplectic (no artificial energy gain on
/// the penalty contacts), costs one dynamics evaluation a step instead of
/// RK4's four (the bundled polishing run is 2.7× faster), is stable for
/// the bundled contact stiffnesses at 1 ms (`ω dt ≈ 0.1`), and is the
/// scheme MuJoCo uses by default, which the cross-checks compare with.
/// RK4 is the choice for accuracy studies (energy, passive swings).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta (4 dynamics evaluations a step).
    Rk4,
    /// Semi-implicit (symplectic) Euler: `q̇ += dt q̈; q += dt q̇` (1 evaluation a step).
    #[default]
    SemiImplicitEuler,
}

/// When the controller runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlRate {
    /// Inside every integrator stage (no sampling).
    Continuous,
    /// Every `period` s with a zero-order hold; `period` must be a whole
    /// number of simulation steps.
    Period(f64),
}

/// Simulation settings. `Default` is the one source of the defaults, for
/// the library and for scenario files: `dt` = 1 ms, semi-implicit Euler
/// (see [`Integrator`]), control at 1 kHz (the rate of a typical
/// torque-controlled arm), 10 s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Integration step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Control rate.
    pub control: ControlRate,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            duration: 10.0,
            integrator: Integrator::SemiImplicitEuler,
            control: ControlRate::Period(1e-3),
        }
    }
}

/// A simulation failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is invalid.
    #[error("simulation setting {name}: {reason}")]
    Setting {
        /// Which.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The state became NaN or infinite (the closed loop diverged).
    #[error("the simulation diverged at t = {t} s (state not finite)")]
    Diverged {
        /// When.
        t: f64,
    },
    /// The controller failed.
    #[error("controller failed at t = {t} s: {source}")]
    Control {
        /// When.
        t: f64,
        /// Why.
        source: ControlError,
    },
    /// A dynamics call failed (sizes).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

fn check_duration(duration: f64) -> Result<(), SimError> {
    if duration.is_finite() && duration >= 0.0 {
        Ok(())
    } else {
        Err(SimError::Setting {
            name: "duration",
            reason: format!("{duration} must be finite and non-negative"),
        })
    }
}

/// Integration steps per control tick (1 when continuous).
fn steps_per_control(dt: f64, control: ControlRate) -> Result<usize, SimError> {
    match control {
        ControlRate::Continuous => Ok(1),
        ControlRate::Period(p) => {
            let ratio = p / dt;
            if !(p.is_finite() && p > 0.0)
                || ratio < 0.999_999
                || (ratio - ratio.round()).abs() > 1e-6 * ratio
            {
                return Err(SimError::Setting {
                    name: "control period",
                    reason: format!("{p} s must be a positive whole multiple of dt = {dt} s"),
                });
            }
            Ok(ratio.round() as usize)
        }
    }
}

/// The controller of [`Simulator::step_plant`]: the torque is already in
/// `tau_cmd`, and under sampled control the integrator never asks for it.
struct HeldTorque;

impl Controller for HeldTorque {
    fn update(
        &mut self,
        _: &ControlInput,
        _: &[f64],
        _: &mut DVector<f64>,
        _: &mut [f64],
    ) -> Result<(), ControlError> {
        Ok(())
    }
}

/// The simulator: owns the plant state and every buffer the loop needs.
#[derive(Clone, Debug)]
pub struct Simulator {
    model: Model,
    data: Data,
    contacts: ContactModel,
    settings: SimSettings,
    steps_per_control: usize,
    t: f64,
    /// Start time of the stepped run and the number of periods done.
    origin: (f64, u64),
    x: DVector<f64>,
    // buffers
    k: [DVector<f64>; 4],
    x_stage: DVector<f64>,
    tau_cmd: DVector<f64>,
    tau_total: DVector<f64>,
    /// Generalised contact forces of the last control tick, valid while the
    /// state has not moved since (the first integrator stage reuses them).
    tau_contact: DVector<f64>,
    contact_cache_valid: bool,
    z_rate: Vec<f64>,
    measurements: Vec<ContactMeasurement>,
}

impl Simulator {
    /// A simulator for `model` in contact with `contacts`, at rest at `q = 0`.
    pub fn new(
        model: &Model,
        contacts: ContactModel,
        settings: SimSettings,
    ) -> Result<Self, SimError> {
        if !(settings.dt.is_finite() && settings.dt > 0.0) {
            return Err(SimError::Setting {
                name: "dt",
                reason: format!("{} must be finite and positive", settings.dt),
            });
        }
        check_duration(settings.duration)?;
        let steps_per_control = steps_per_control(settings.dt, settings.control)?;
        let nv = model.nv();
        let n = 2 * nv;
        Ok(Self {
            data: Data::new(model),
            model: model.clone(),
            measurements: Vec::with_capacity(contacts.len()),
            contacts,
            settings,
            steps_per_control,
            t: 0.0,
            origin: (0.0, 0),
            x: DVector::zeros(n),
            k: std::array::from_fn(|_| DVector::zeros(n)),
            x_stage: DVector::zeros(n),
            tau_cmd: DVector::zeros(nv),
            tau_total: DVector::zeros(nv),
            tau_contact: DVector::zeros(nv),
            contact_cache_valid: false,
            z_rate: Vec::new(),
        })
    }

    /// The model simulated.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contact model (with the states of the last evaluation).
    pub fn contacts(&self) -> &ContactModel {
        &self.contacts
    }

    /// The settings.
    pub fn settings(&self) -> &SimSettings {
        &self.settings
    }

    /// The contact model, for changing object parameters between runs.
    pub fn contacts_mut(&mut self) -> &mut ContactModel {
        &mut self.contacts
    }

    /// Changes the control rate (checked as in [`new`](Self::new)).
    pub fn set_control_rate(&mut self, control: ControlRate) -> Result<(), SimError> {
        self.steps_per_control = steps_per_control(self.settings.dt, control)?;
        self.settings.control = control;
        Ok(())
    }

    /// Changes the integrator.
    pub fn set_integrator(&mut self, integrator: Integrator) {
        self.settings.integrator = integrator;
    }

    /// Changes the simulated duration, s (finite and non-negative).
    pub fn set_duration(&mut self, duration: f64) -> Result<(), SimError> {
        check_duration(duration)?;
        self.settings.duration = duration;
        Ok(())
    }

    /// Current time, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        &self.x.as_slice()[..self.model.nv()]
    }

    /// Joint velocities.
    pub fn v(&self) -> &[f64] {
        let nv = self.model.nv();
        &self.x.as_slice()[nv..2 * nv]
    }

    /// The controller's internal state (after [`run`](Self::run) set it up).
    pub fn controller_state(&self) -> &[f64] {
        &self.x.as_slice()[2 * self.model.nv()..]
    }

    /// Sets the plant state and time.
    pub fn set_state(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        let nv = self.model.nv();
        dynamics::check_len("q", q.len(), nv)?;
        dynamics::check_len("v", v.len(), nv)?;
        if !t.is_finite() || !q.iter().chain(v).all(|x| x.is_finite()) {
            return Err(SimError::Setting {
                name: "initial state",
                reason: "t, q and v must be finite".into(),
            });
        }
        self.x.as_mut_slice()[..nv].copy_from_slice(q);
        self.x.as_mut_slice()[nv..2 * nv].copy_from_slice(v);
        self.t = t;
        self.contact_cache_valid = false;
        Ok(())
    }

    /// Sizes the state for `controller` and writes its initial state.
    fn attach(&mut self, controller: &dyn Controller) {
        self.attach_sizes(controller);
        let nv = self.model.nv();
        let (qv, z) = self.x.as_mut_slice().split_at_mut(2 * nv);
        controller.initial_state(&qv[..nv], z);
    }

    /// Runs `controller` for the configured duration from the current
    /// state, calling `observer` after every control tick (and once at the
    /// start).
    pub fn run(
        &mut self,
        controller: &mut dyn Controller,
        observer: &mut dyn Observer,
    ) -> Result<(), SimError> {
        self.start(controller)?;
        self.notify(controller, observer);
        let total = (self.settings.duration / self.settings.dt).round() as u64;
        let ticks = total / self.steps_per_control as u64;
        for _ in 0..ticks {
            self.step(controller)?;
            self.notify(controller, observer);
        }
        observer.finish();
        Ok(())
    }

    /// Prepares a stepped run: sizes the state for `controller`, writes its
    /// initial state and runs the first control tick at the current time.
    pub fn start(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        self.attach(controller);
        self.origin = (self.t, 0);
        self.control_tick(controller)
    }

    /// Advances one control period (one step when control is continuous)
    /// and runs the next control tick. Call [`start`](Self::start) first.
    pub fn step(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        let (t0, k) = self.origin;
        self.advance_controller_state();
        self.advance_control_period(controller, t0, k)?;
        self.origin.1 += 1;
        self.control_tick(controller)
    }

    /// Evaluates the contacts at the current state and keeps their
    /// generalised forces for the first integrator stage.
    fn measure_contacts(&mut self) -> Result<(), SimError> {
        let nv = self.model.nv();
        self.tau_total.fill(0.0);
        let qv = &self.x.as_slice()[..2 * nv];
        self.contacts.evaluate(
            &self.model,
            &mut self.data,
            self.t,
            &qv[..nv],
            &qv[nv..],
            &mut self.tau_total,
        )?;
        self.tau_contact.copy_from(&self.tau_total);
        self.contact_cache_valid = true;
        Ok(())
    }

    /// Prepares stepping the plant alone with [`step_plant`](Self::step_plant),
    /// for a controller that runs outside the simulator (a Python loop, a
    /// co-simulation): the periods are counted from the current time, and the
    /// contacts are measured at the current state.
    pub fn start_plant(&mut self) -> Result<(), SimError> {
        self.origin = (self.t, 0);
        self.tau_cmd.fill(0.0);
        self.measure_contacts()
    }

    /// Advances the plant one control period with `tau` (joint order) held,
    /// then measures the contacts at the new state ([`contacts`](Self::contacts)).
    /// With sampled control only: under continuous control the simulator
    /// needs the controller itself. The time steps are those of
    /// [`run`](Self::run), so a controller stepped outside against this
    /// plant reproduces a run bit for bit. Call [`start_plant`](Self::start_plant) first.
    pub fn step_plant(&mut self, tau: &[f64]) -> Result<(), SimError> {
        if matches!(self.settings.control, ControlRate::Continuous) {
            return Err(SimError::Setting {
                name: "control period",
                reason: "the plant alone is stepped with a held torque, which needs sampled control (a control period, not \"continuous\")".into(),
            });
        }
        dynamics::check_len("tau", tau.len(), self.model.nv())?;
        if !tau.iter().all(|x| x.is_finite()) {
            return Err(SimError::Setting {
                name: "tau",
                reason: "every torque must be finite".into(),
            });
        }
        self.tau_cmd.as_mut_slice().copy_from_slice(tau);
        let (t0, k) = self.origin;
        self.advance_control_period(&mut HeldTorque, t0, k)?;
        self.origin.1 += 1;
        self.measure_contacts()
    }

    /// Measures the contacts and runs the controller at the current state
    /// (sampled mode: holds `τ` and advances `z` by one control period).
    fn control_tick(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        let nv = self.model.nv();
        self.measure_contacts()?;
        let (qv, z) = self.x.as_slice().split_at(2 * nv);
        self.contacts.measurements(&mut self.measurements);
        let input = ControlInput {
            t: self.t,
            q: &qv[..nv],
            v: &qv[nv..],
            contacts: &self.measurements,
        };
        controller
            .update(&input, z, &mut self.tau_cmd, &mut self.z_rate)
            .map_err(|source| SimError::Control { t: self.t, source })
    }

    /// Sampled mode: the controller's explicit-Euler state step over one period.
    fn advance_controller_state(&mut self) {
        if let ControlRate::Period(p) = self.settings.control {
            let nv = self.model.nv();
            let zs = &mut self.x.as_mut_slice()[2 * nv..];
            for (zi, ri) in zs.iter_mut().zip(&self.z_rate) {
                *zi += p * ri;
            }
        }
    }

    fn notify(&self, controller: &dyn Controller, observer: &mut dyn Observer) {
        let nv = self.model.nv();
        let xs = self.x.as_slice();
        observer.observe(&SimSample {
            t: self.t,
            q: &xs[..nv],
            v: &xs[nv..2 * nv],
            controller_state: &xs[2 * nv..],
            tau: self.tau_cmd.as_slice(),
            contacts: self.contacts.states(),
            signals: controller.signals(),
        });
    }

    /// Integrates over one control period (or one step when continuous).
    fn advance_control_period(
        &mut self,
        controller: &mut dyn Controller,
        t0: f64,
        tick: u64,
    ) -> Result<(), SimError> {
        let dt = self.settings.dt;
        for s in 0..self.steps_per_control {
            let step = tick * self.steps_per_control as u64 + s as u64;
            let t = self.t;
            let r = match self.settings.integrator {
                Integrator::Rk4 => self.rk4_step(controller, t, dt),
                Integrator::SemiImplicitEuler => self.euler_step(controller, t, dt),
            };
            self.contact_cache_valid = false;
            r?;
            self.t = t0 + (step + 1) as f64 * dt;
            if !self.x.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged { t: self.t });
            }
        }
        Ok(())
    }

    /// `ẋ = f(t, x)` into `k[out]`, with `x` the state (`from_stage = false`)
    /// or the stage buffer; continuous mode evaluates the controller.
    fn derivative(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        from_stage: bool,
        out: usize,
    ) -> Result<(), SimError> {
        let nv = self.model.nv();
        let xs = if from_stage {
            self.x_stage.as_slice()
        } else {
            self.x.as_slice()
        };
        let (q, rest) = xs.split_at(nv);
        let (v, z) = rest.split_at(nv);
        if !from_stage && self.contact_cache_valid {
            // Same state as the control tick that just ran: reuse its contacts.
            self.tau_total.copy_from(&self.tau_contact);
        } else {
            self.tau_total.fill(0.0);
            self.contacts
                .evaluate(&self.model, &mut self.data, t, q, v, &mut self.tau_total)?;
        }
        let continuous = matches!(self.settings.control, ControlRate::Continuous);
        // At the state of the control tick that just ran, its update is the
        // one this stage needs (same t, q, q̇, z): it is not run twice.
        let fresh = !from_stage && self.contact_cache_valid;
        if continuous && !fresh {
            self.contacts.measurements(&mut self.measurements);
            let input = ControlInput {
                t,
                q,
                v,
                contacts: &self.measurements,
            };
            controller
                .update(&input, z, &mut self.tau_cmd, &mut self.z_rate)
                .map_err(|source| SimError::Control { t, source })?;
        }
        let lim = self.model.limits();
        for (i, vi) in v.iter().enumerate() {
            self.tau_total[i] += self.tau_cmd[i]
                - lim.damping[i] * vi
                - lim.friction[i] * (vi / JOINT_FRICTION_VELOCITY).tanh();
        }
        let qdd = dynamics::aba(&self.model, &mut self.data, q, v, self.tau_total.as_slice())?;
        let o = self.k[out].as_mut_slice();
        o[..nv].copy_from_slice(v);
        o[nv..2 * nv].copy_from_slice(qdd.as_slice());
        for (zi, ri) in o[2 * nv..].iter_mut().zip(&self.z_rate) {
            *zi = if continuous { *ri } else { 0.0 };
        }
        Ok(())
    }

    fn rk4_step(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        dt: f64,
    ) -> Result<(), SimError> {
        self.derivative(controller, t, false, 0)?;
        for (stage, h) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
            self.x_stage.copy_from(&self.x);
            self.x_stage.axpy(h * dt, &self.k[stage - 1], 1.0);
            self.derivative(controller, t + h * dt, true, stage)?;
        }
        let [k0, k1, k2, k3] = &self.k;
        for i in 0..self.x.len() {
            self.x[i] += dt / 6.0 * (k0[i] + 2.0 * k1[i] + 2.0 * k2[i] + k3[i]);
        }
        Ok(())
    }

    fn euler_step(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        dt: f64,
    ) -> Result<(), SimError> {
        self.derivative(controller, t, false, 0)?;
        let nv = self.model.nv();
        let k = &self.k[0];
        for i in 0..nv {
            self.x[nv + i] += dt * k[nv + i];
        }
        for i in 0..nv {
            self.x[i] += dt * self.x[nv + i];
        }
        for i in 2 * nv..self.x.len() {
            self.x[i] += dt * k[i];
        }
        Ok(())
    }

    /// The closed-loop state derivative `ẋ = f(t, x)` with the controller
    /// evaluated at `x` (as in continuous mode), `x = (q, q̇, z)`; for
    /// linearisation and equilibrium search. The simulator's own state is
    /// not changed.
    pub fn closed_loop_derivative(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        x: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), SimError> {
        self.attach_sizes(controller);
        let n = self.x_stage.len();
        dynamics::check_len("x", x.len(), n)?;
        dynamics::check_len("xdot", xdot.len(), n)?;
        self.x_stage.as_mut_slice().copy_from_slice(x);
        let saved = self.settings.control;
        self.settings.control = ControlRate::Continuous;
        let r = self.derivative(controller, t, true, 0);
        self.settings.control = saved;
        r?;
        xdot.copy_from_slice(self.k[0].as_slice());
        Ok(())
    }

    fn attach_sizes(&mut self, controller: &dyn Controller) {
        let nv = self.model.nv();
        let n = 2 * nv + controller.state_len();
        if self.x_stage.len() != n {
            let mut x = DVector::zeros(n);
            x.rows_mut(0, 2 * nv).copy_from(&self.x.rows(0, 2 * nv));
            self.x = x;
            self.k = std::array::from_fn(|_| DVector::zeros(n));
            self.x_stage = DVector::zeros(n);
            self.z_rate = vec![0.0; controller.state_len()];
        }
    }
}
