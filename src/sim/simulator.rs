//! The [`Simulator`]: the plant state, its buffers, and the control ticks
//! between integration periods (the module docs of [`crate::sim`] give the
//! loop).

use nalgebra::{DMatrix, DVector};

use super::plant::{Actuator, PlantSettings, StopHits};
use super::sensor_model::{SensorModel, SensorSettings};
use super::servo::Servo;
use super::settings::{check_duration, check_substeps, steps_per_control};
use super::stiff::Numerics;
use super::torque_sensor::{TorqueSensor, TorqueSensorSettings};
use super::{ControlRate, Integrator, Observer, SimError, SimSample, SimSetting, SimSettings};
use crate::contact::ContactModel;
use crate::control::{
    CommandKind, ContactMeasurement, ControlError, ControlInput, Controller, TorqueSample,
};
use crate::dynamics;
use crate::model::Model;
use crate::sensor_processing::WrenchSample;
use crate::Data;

/// The controller of [`Simulator::step_plant`]: the torque is already in
/// `tau_cmd`, and under sampled control the integrator never asks for it.
pub(super) struct HeldTorque;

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
    pub(super) model: Model,
    pub(super) data: Data,
    pub(super) contacts: ContactModel,
    pub(super) settings: SimSettings,
    pub(super) steps_per_control: usize,
    pub(super) t: f64,
    /// Start time of the stepped run and the number of periods done.
    pub(super) origin: (f64, u64),
    pub(super) x: DVector<f64>,
    // buffers
    pub(super) k: [DVector<f64>; 4],
    pub(super) x_stage: DVector<f64>,
    pub(super) tau_cmd: DVector<f64>,
    pub(super) tau_total: DVector<f64>,
    /// Generalised contact forces of the last control tick, valid while the
    /// state has not moved since (the first integrator stage reuses them).
    pub(super) tau_contact: DVector<f64>,
    pub(super) contact_cache_valid: bool,
    pub(super) z_rate: Vec<f64>,
    pub(super) measurements: Vec<ContactMeasurement>,
    /// What the plant adds that the controller does not know.
    pub(super) plant: PlantSettings,
    pub(super) actuator: Actuator,
    pub(super) stop_hits: StopHits,
    /// Per joint: −1 at its lower stop, +1 at its upper one, 0 free.
    pub(super) at_stop: Vec<i8>,
    /// Per joint: held by dry friction at the last step.
    pub(super) stuck: Vec<bool>,
    /// `q` at the start of the current step (dry friction holds it there).
    pub(super) q_start: DVector<f64>,
    /// The dry friction's buffers.
    pub(super) dry: super::dry_friction::DryFriction,
    /// `M + diag(armature)` and its factor, with armature (in touch: the
    /// implicit step's `M + diag(armature) + h D`).
    pub(super) mass: DMatrix<f64>,
    /// The factor of `M + diag(armature)` for a step's plan.
    pub(super) mass_factor: DMatrix<f64>,
    /// `M + diag(armature)` at the state the step's plan saw, valid until
    /// its first substep moves the state.
    pub(super) mass_plain: DMatrix<f64>,
    pub(super) mass_plain_valid: bool,
    /// `J M⁻¹` of one contact, for its effective mass.
    pub(super) jm: nalgebra::Matrix6xX<f64>,
    /// What the contacts asked of the integrator since the run started.
    pub(super) numerics: Numerics,
    /// `(h/2) K v` of the implicit step in touch.
    pub(super) stiff_correction: DVector<f64>,
    /// The friction coupling's `u` (then `A⁻¹ u`) and `w`.
    pub(super) stiff_u: DVector<f64>,
    pub(super) stiff_w: DVector<f64>,
    /// The last semi-implicit Euler step was the implicit one (in touch).
    pub(super) implicit_step: bool,
    /// Per contact: its damping rate `(b + c_f)/m` while a step is
    /// planned, then the weight θ of its dampers in that step.
    pub(super) damping_rates: Vec<f64>,
    /// The arm's own servo, for a position-controlled arm.
    pub(super) servo: Option<Servo>,
    /// The wrist sensor, when there is one.
    pub(super) sensor: Option<SensorModel>,
    /// Its reading at the last control tick.
    pub(super) wrench: Option<WrenchSample>,
    /// The joint-torque measurement, when there is one.
    pub(super) torque_sensor: Option<TorqueSensor>,
    /// Steps done by [`Simulator::advance_plant_to`] since `start_plant`.
    pub(super) free_steps: u64,
    /// The elastic joints' motors (none: a rigid arm).
    pub(super) motors: super::elastic::Motors,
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
                name: SimSetting::Dt,
                reason: format!("{} must be finite and positive", settings.dt),
            });
        }
        check_duration(settings.duration)?;
        check_substeps(&settings)?;
        let steps_per_control = steps_per_control(settings.dt, settings.control)?;
        let nv = model.nv();
        let n = 2 * nv;
        let mut contacts = contacts;
        contacts.set_anticipation(Some(settings.dt));
        let numerics = Numerics::new(contacts.len());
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
            actuator: Actuator::new(&PlantSettings::default(), nv, settings.dt),
            plant: PlantSettings::default(),
            stop_hits: StopHits {
                count: vec![0; nv],
                first: vec![None; nv],
            },
            at_stop: vec![0; nv],
            stuck: vec![false; nv],
            q_start: DVector::zeros(nv),
            dry: super::dry_friction::DryFriction::new(nv),
            mass: DMatrix::zeros(nv, nv),
            mass_factor: DMatrix::zeros(nv, nv),
            mass_plain: DMatrix::zeros(nv, nv),
            mass_plain_valid: false,
            jm: nalgebra::Matrix6xX::zeros(nv),
            stiff_correction: DVector::zeros(nv),
            stiff_u: DVector::zeros(nv),
            stiff_w: DVector::zeros(nv),
            implicit_step: false,
            damping_rates: vec![0.5; numerics.contacts.len()],
            numerics,
            servo: None,
            sensor: None,
            wrench: None,
            torque_sensor: None,
            free_steps: 0,
            motors: super::elastic::Motors::default(),
        })
    }

    /// What the plant adds that the controller does not know
    /// ([`PlantSettings`]; checked against the model).
    pub fn set_plant(&mut self, plant: PlantSettings) -> Result<(), SimError> {
        plant
            .validate(self.model.nv())
            .map_err(|e| SimError::Setting {
                name: SimSetting::Plant(e.field),
                reason: match e.joint {
                    Some(j) => format!("joint {j}: {}", e.reason),
                    None => e.reason,
                },
            })?;
        let bad = |field, reason| SimError::Setting {
            name: SimSetting::Plant(field),
            reason,
        };
        if let Some(servo) = plant.servo {
            servo
                .validate(self.settings.dt)
                .map_err(|(f, r)| bad(f, r))?;
            if !plant.ideal_actuators() {
                return Err(bad(
                    "servo",
                    "a position-controlled arm's servo sets its torques: the torque latency, bandwidth and noise do not apply".into(),
                ));
            }
        }
        self.actuator = Actuator::new(&plant, self.model.nv(), self.settings.dt);
        // Its low-pass runs at the control period.
        let period = self.control_period();
        self.torque_sensor = plant
            .torque_sensor
            .clone()
            .map(|s| TorqueSensor::new(s, self.model.nv(), period));
        self.servo = plant
            .servo
            .map(|s| Servo::new(s, self.model.nv(), self.settings.dt));
        self.motors = super::elastic::Motors::new(&plant.elasticity, self.model.nv());
        self.plant = plant;
        self.size_state(self.z_rate.len());
        Ok(())
    }

    /// The length of the state `x = (q, q̇, z, θ, θ̇)`: the joints, the
    /// controller's states and the elastic joints' motors.
    pub fn state_len(&self) -> usize {
        self.x.len()
    }

    /// [`state_len`](Self::state_len) with `controller`'s states, before a
    /// run has sized the state for it.
    pub fn state_len_for(&self, controller: &dyn Controller) -> usize {
        2 * self.model.nv() + controller.state_len() + 2 * self.motors.len()
    }

    /// The elastic joints ([`PlantSettings::elasticity`]; empty: a rigid arm).
    pub fn elastic_joints(&self) -> &[super::ElasticJoint] {
        &self.motors.joints
    }

    /// The motors' angles `θ` and velocities `θ̇` (link side, in the order
    /// of [`elastic_joints`](Self::elastic_joints); empty for a rigid arm).
    pub fn motor_state(&self) -> (&[f64], &[f64]) {
        let (off, ne) = self.motor_offset();
        let m = &self.x.as_slice()[off..off + 2 * ne];
        m.split_at(ne)
    }

    /// Where the motors' state starts in `x = (q, q̇, z, θ, θ̇)`, and how
    /// many elastic joints there are.
    pub(super) fn motor_offset(&self) -> (usize, usize) {
        (2 * self.model.nv() + self.z_rate.len(), self.motors.len())
    }

    /// The motors at rest in their springs' static equilibrium under
    /// gravity at the current `q` ([`super::elastic`]), and the step
    /// checked against the springs' stiffest mode there.
    fn motors_at_rest(&mut self) -> Result<(), SimError> {
        if self.motors.len() == 0 {
            return Ok(());
        }
        let nv = self.model.nv();
        let nz = self.z_rate.len();
        let (qv, rest) = self.x.as_mut_slice().split_at_mut(2 * nv);
        let (q, v) = qv.split_at(nv);
        let g = dynamics::gravity_torques(&self.model, &mut self.data, q)?;
        self.motors.rest(q, v, g, &mut rest[nz..]);
        let mass = dynamics::crba(&self.model, &mut self.data, q)?;
        let dt = self.settings.dt;
        let (omega, c) = super::elastic::step_bound(&self.motors.joints, mass);
        let measure = omega * omega * dt * dt + 2.0 * c * dt;
        if measure > super::ELASTIC_STEP_BOUND {
            // ω² h² + 2 c h = bound.
            let b = super::ELASTIC_STEP_BOUND;
            let passing = b / (c + (c * c + b * omega * omega).sqrt());
            return Err(SimError::Setting {
                name: SimSetting::Plant("elasticity"),
                reason: format!(
                    "the joints' springs (stiffest mode ω ≤ {omega:.4e} rad/s, damping rate ≤ {c:.4e} 1/s) give ω²dt² + 2c·dt = {measure:.3} at dt = {dt:e} s, above {b}: a step of at most {passing:.3e} s resolves them"
                ),
            });
        }
        Ok(())
    }

    /// A wrist force/torque sensor ([`SensorSettings`]; `None`: none, and
    /// the controller sees no wrench, exactly as before).
    pub fn set_sensor(&mut self, sensor: Option<SensorSettings>) -> Result<(), SimError> {
        if let Some(s) = &sensor {
            s.validate()?;
            if s.frame.0 >= self.model.frames().len() {
                return Err(SimError::Setting {
                    name: SimSetting::Sensor("frame"),
                    reason: format!("frame index {} out of range", s.frame.0),
                });
            }
        }
        let period = match self.settings.control {
            ControlRate::Period(p) => p,
            ControlRate::Continuous => self.settings.dt,
        };
        self.sensor = sensor.map(|s| SensorModel::new(s, period));
        self.wrench = None;
        Ok(())
    }

    /// The joint-torque measurement's settings, when the plant has one
    /// ([`PlantSettings::torque_sensor`]).
    pub fn torque_sensor(&self) -> Option<&TorqueSensorSettings> {
        self.torque_sensor.as_ref().map(|s| &s.settings)
    }

    /// The joint torques' reading at the last control tick (or plant
    /// step), when there is a measurement.
    pub fn torque_reading(&self) -> Option<TorqueSample<'_>> {
        self.torque_sensor.as_ref().and_then(TorqueSensor::sample)
    }

    /// The sensor's settings, when there is one.
    pub fn sensor(&self) -> Option<&SensorSettings> {
        self.sensor.as_ref().map(|s| &s.settings)
    }

    /// The sensor's reading at the last control tick (or plant step).
    pub fn sensor_reading(&self) -> Option<WrenchSample> {
        self.wrench
    }

    /// The command the plant holds (torques, or a servo's joint targets).
    pub fn command(&self) -> &[f64] {
        self.tau_cmd.as_slice()
    }

    /// The servo's rate, Hz, for a position-controlled arm.
    pub fn servo_rate(&self) -> Option<f64> {
        self.plant.servo.map(|s| s.rate)
    }

    /// The servo's torque, for a position-controlled arm.
    pub fn servo_torque(&self) -> Option<&[f64]> {
        self.servo.as_ref().map(|s| s.torque.as_slice())
    }

    /// The plant's settings.
    pub fn plant(&self) -> &PlantSettings {
        &self.plant
    }

    /// Turns every noise source off (σ = 0): the actuators', the wrist
    /// sensor's and the joint-torque sensor's, their other effects (bias,
    /// lag, latency) kept. Returns whether any was on. Takes effect from
    /// the next [`start`](Self::start) or reset. The sampled analysis
    /// linearises the noise-free loop: noise disturbs the loop and is not
    /// part of its dynamics, and a map that draws new noise at each
    /// period has no fixed point.
    pub fn silence_noise(&mut self) -> bool {
        let mut any = self.plant.torque_noise > 0.0;
        self.plant.torque_noise = 0.0;
        if let Some(s) = self.sensor.as_mut() {
            any |= s.settings.noise_force > 0.0 || s.settings.noise_torque > 0.0;
            s.settings.noise_force = 0.0;
            s.settings.noise_torque = 0.0;
        }
        if let Some(s) = self.torque_sensor.as_mut() {
            any |= s.settings.noise > 0.0;
            s.settings.noise = 0.0;
        }
        any
    }

    /// The joint stops reached since the run started.
    pub fn stop_hits(&self) -> &StopHits {
        &self.stop_hits
    }

    /// Back to a fresh actuator (its noise from the seed again), no joint
    /// at a stop or stuck, no stop hit counted: the start of a run.
    fn reset_plant_state(&mut self) {
        self.actuator = Actuator::new(&self.plant, self.model.nv(), self.settings.dt);
        self.stop_hits.count.fill(0);
        self.stop_hits.first.fill(None);
        self.at_stop.fill(0);
        // A joint at rest starts held by its dry friction.
        let nv = self.model.nv();
        for (s, v) in self.stuck.iter_mut().zip(&self.x.as_slice()[nv..2 * nv]) {
            *s = *v == 0.0;
        }
        if let Some(servo) = self.servo.as_mut() {
            servo.start(&self.x.as_slice()[..nv]);
        }
        if let Some(sensor) = self.sensor.as_mut() {
            sensor.reset();
        }
        if let Some(sensor) = self.torque_sensor.as_mut() {
            sensor.reset();
        }
        self.contacts.reset_stiction();
        self.wrench = None;
        self.numerics.reset();
    }

    /// What the contacts asked of the integrator since the run (or the
    /// stepped plant) started: the substeps taken and, per contact in the
    /// contact model's order, the largest `ω dt`, `(b/m) dt` and
    /// `(c_f/m) dt` met ([`crate::sim`]'s "Stiff contacts").
    pub fn numerics(&self) -> &Numerics {
        &self.numerics
    }

    /// Checks that a controller's command kind is what the plant takes:
    /// joint targets for an arm with a servo, torques otherwise; and that a
    /// servo has sampled control. [`start`](Self::start) checks it too.
    pub fn check_command(&self, kind: CommandKind) -> Result<(), SimError> {
        let servo = self.servo.is_some();
        let reason = match (kind, servo) {
            (CommandKind::JointPosition, false) => "the controller streams joint positions, but the plant takes torques: give the plant a servo ([plant.servo])",
            (CommandKind::Torque, true) => "the plant is a position-controlled arm (it has a servo), but the controller commands torques: use a position-streaming inner loop",
            _ if servo && matches!(self.settings.control, ControlRate::Continuous) => "a servo takes targets at the control ticks, which needs sampled control",
            _ => return Ok(()),
        };
        Err(SimError::Setting {
            name: SimSetting::Plant("servo"),
            reason: reason.into(),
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

    /// The control period, s (the step `dt` under continuous control).
    pub fn control_period(&self) -> f64 {
        self.steps_per_control as f64 * self.settings.dt
    }

    /// Control ticks after the first in a run of the configured duration
    /// ([`run`](Self::run) steps this many times).
    pub fn control_ticks(&self) -> u64 {
        let total = (self.settings.duration / self.settings.dt).round() as u64;
        total / self.steps_per_control as u64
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
        let nv = self.model.nv();
        &self.x.as_slice()[2 * nv..2 * nv + self.z_rate.len()]
    }

    /// Sets the plant state and time.
    pub fn set_state(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        let nv = self.model.nv();
        dynamics::check_len("q", q.len(), nv)?;
        dynamics::check_len("v", v.len(), nv)?;
        if !t.is_finite() || !q.iter().chain(v).all(|x| x.is_finite()) {
            return Err(SimError::Setting {
                name: SimSetting::InitialState,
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
        let nz = self.z_rate.len();
        let (qv, z) = self.x.as_mut_slice().split_at_mut(2 * nv);
        controller.initial_state(&qv[..nv], &mut z[..nz]);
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
        self.check_command(controller.command_kind())?;
        self.measurements.reserve(self.contacts.len());
        self.attach(controller);
        self.origin = (self.t, 0);
        self.reset_plant_state();
        self.motors_at_rest()?;
        self.control_tick(controller)
    }

    /// Advances one control period (one step when control is continuous)
    /// and runs the next control tick. Call [`start`](Self::start) first.
    pub fn step(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        self.advance_to_tick(controller)?;
        self.control_tick(controller)
    }

    /// The first half of [`step`](Self::step): advances the controller's
    /// state and the plant one control period with the command held, and
    /// stops before the next control tick. The state then is the one the
    /// sampled analysis maps ([`Simulator::visit_tick_state`]); finish the
    /// step with [`run_tick`](Self::run_tick).
    pub fn advance_to_tick(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        let (t0, k) = self.origin;
        self.advance_controller_state();
        self.advance_control_period(controller, t0, k)?;
        self.origin.1 += 1;
        Ok(())
    }

    /// The second half of [`step`](Self::step): measures the contacts and
    /// the sensor at the current state and runs the control tick.
    pub fn run_tick(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        self.control_tick(controller)
    }

    /// Evaluates the contacts at the current state, keeps their generalised
    /// forces for the first integrator stage, lists them as measurements and
    /// reads the sensor from them.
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
        self.contacts.measurements(&mut self.measurements);
        self.read_torques();
        self.read_sensor()
    }

    /// Prepares stepping the plant alone with [`step_plant`](Self::step_plant),
    /// for a controller that runs outside the simulator (a Python loop, a
    /// co-simulation): the periods are counted from the current time, and the
    /// contacts are measured at the current state.
    pub fn start_plant(&mut self) -> Result<(), SimError> {
        self.origin = (self.t, 0);
        self.free_steps = 0;
        // A cloned simulator's lists have no spare capacity: reserve it here
        // so that stepping allocates nothing.
        self.measurements.reserve(self.contacts.len());
        self.tau_cmd.fill(0.0);
        if self.servo.is_some() {
            // A servo holds where the arm is until a target arrives.
            let nv = self.model.nv();
            self.tau_cmd
                .as_mut_slice()
                .copy_from_slice(&self.x.as_slice()[..nv]);
        }
        self.reset_plant_state();
        self.motors_at_rest()?;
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
                name: SimSetting::ControlPeriod,
                reason: "the plant alone is stepped with a held torque, which needs sampled control (a control period, not \"continuous\")".into(),
            });
        }
        dynamics::check_len("tau", tau.len(), self.model.nv())?;
        if !tau.iter().all(|x| x.is_finite()) {
            return Err(SimError::Setting {
                name: SimSetting::Torque,
                reason: "every torque must be finite".into(),
            });
        }
        self.tau_cmd.as_mut_slice().copy_from_slice(tau);
        self.send_command();
        let (t0, k) = self.origin;
        self.advance_control_period(&mut HeldTorque, t0, k)?;
        self.origin.1 += 1;
        self.measure_contacts()
    }

    /// Sets the command the plant holds (joint order: torques, or joint
    /// targets for an arm with a servo) without advancing it: for a robot
    /// loop that writes its command and lets the plant run until its next
    /// read ([`advance_plant_to`](Self::advance_plant_to)). Call
    /// [`start_plant`](Self::start_plant) first.
    pub fn command_plant(&mut self, command: &[f64]) -> Result<(), SimError> {
        dynamics::check_len("command", command.len(), self.model.nv())?;
        if !command.iter().all(|x| x.is_finite()) {
            return Err(SimError::Setting {
                name: SimSetting::Torque,
                reason: "every command must be finite".into(),
            });
        }
        self.tau_cmd.as_mut_slice().copy_from_slice(command);
        self.send_command();
        Ok(())
    }

    /// Advances the plant with the held command to the simulation step
    /// nearest `t` (whole steps of `dt` counted from
    /// [`start_plant`](Self::start_plant), so the same times give the same
    /// states bit for bit), then measures the contacts and the sensor there.
    /// A `t` at or before the current step does not move the plant.
    pub fn advance_plant_to(&mut self, t: f64) -> Result<(), SimError> {
        if !t.is_finite() {
            return Err(SimError::Setting {
                name: SimSetting::Duration,
                reason: format!("time {t} s is not finite"),
            });
        }
        let (t0, _) = self.origin;
        let target = ((t - t0) / self.settings.dt).round().max(0.0) as u64;
        if target > self.free_steps {
            let first = self.free_steps;
            self.advance_steps(&mut HeldTorque, t0, first, target - first)?;
            self.free_steps = target;
        }
        self.measure_contacts()
    }

    /// The command in `tau_cmd` to the servo or the actuators.
    fn send_command(&mut self) {
        if let Some(servo) = self.servo.as_mut() {
            servo.command(&self.tau_cmd);
        } else if !self.plant.ideal_actuators() {
            self.actuator.command(&self.tau_cmd);
        }
    }

    /// The sensor's reading at the current state, from the contacts just
    /// measured there (`measurements`).
    fn read_sensor(&mut self) -> Result<(), SimError> {
        let Some(sensor) = self.sensor.as_mut() else {
            return Ok(());
        };
        let pose = dynamics::frame_placement(&self.model, &self.data, sensor.settings.frame)?;
        let w = sensor.true_wrench(&pose, &self.measurements, &self.model.gravity());
        self.wrench = sensor.read(self.t, &w);
        Ok(())
    }

    /// The joint torques' reading at the current state: the torque the
    /// last step delivered, less (link side) the plant's friction at the
    /// current velocity and the last step's dry-friction and rotor torques.
    fn read_torques(&mut self) {
        let Some(mut sensor) = self.torque_sensor.take() else {
            return;
        };
        let nv = self.model.nv();
        let v = &self.x.as_slice()[nv..2 * nv];
        sensor.read(self.t, |j| self.smooth_friction(j, v[j]));
        self.torque_sensor = Some(sensor);
    }

    /// Measures the contacts and runs the controller at the current state
    /// (sampled mode: holds `τ` and advances `z` by one control period).
    fn control_tick(&mut self, controller: &mut dyn Controller) -> Result<(), SimError> {
        let nv = self.model.nv();
        self.measure_contacts()?;
        let (qv, z) = self.x.as_slice().split_at(2 * nv);
        let z = &z[..self.z_rate.len()];
        let input = ControlInput {
            t: self.t,
            q: &qv[..nv],
            v: &qv[nv..],
            contacts: &self.measurements,
            wrench: self.wrench,
            joint_torque: self.torque_sensor.as_ref().and_then(TorqueSensor::sample),
        };
        controller
            .update(&input, z, &mut self.tau_cmd, &mut self.z_rate)
            .map_err(|source| SimError::Control { t: self.t, source })?;
        self.send_command();
        Ok(())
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
            controller_state: &xs[2 * nv..2 * nv + self.z_rate.len()],
            // A position-controlled arm's torque is its servo's.
            tau: match &self.servo {
                Some(servo) => servo.torque.as_slice(),
                None => self.tau_cmd.as_slice(),
            },
            contacts: self.contacts.states(),
            signals: controller.signals(),
        });
    }
}
