//! The plant where it is not the controller's model: what a real arm adds
//! that the controller does not know.
//!
//! Two parts, applied at two places:
//! * [`PlantModel`] changes the *model* the simulator integrates (a payload
//!   at a frame, link masses scaled), before the simulator is built
//!   ([`PlantModel::apply`]);
//! * [`PlantSettings`] changes the *equations* the simulator integrates:
//!   joint stops, dry friction with stiction, viscous friction, rotor
//!   inertia (armature), and the actuators' latency, bandwidth and noise.
//!
//! Without either (the defaults, apart from the stops) the simulator is
//! exactly as before. Units are SI and per joint in velocity order: N·m,
//! N·m·s/rad, kg·m² (N, N·s/m, kg for prismatic joints).

use nalgebra::{Matrix3, Vector3};

use crate::model::{FrameId, Model};
use crate::spatial::Inertia;

/// Below this speed, rad/s (m/s), a joint with dry friction may stick
/// (the Karnopp model's band): a speed the integrator crosses in one step
/// at a typical arm's accelerations, and far below any task speed.
pub const STICK_VELOCITY: f64 = 1e-3;

/// A mass the controller does not know, rigidly held at a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Payload {
    /// The frame it is held at (a tool frame, say).
    pub frame: FrameId,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in that frame, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in that frame, kg·m².
    pub inertia: Matrix3<f64>,
}

/// Changes to the plant's model. `Default`: none.
#[derive(Clone, Debug)]
pub struct PlantModel {
    /// The plant's own description (another URDF of the same arm: other
    /// masses, other geometry), its joints matched to the controller's by
    /// name; `None`: the controller's model.
    pub model: Option<Model>,
    /// A payload, if any.
    pub payload: Option<Payload>,
    /// Every link's mass and inertia times this factor (1: as in the
    /// URDF).
    pub mass_scale: f64,
    /// Per link, a further factor on the mass and inertia of the body that
    /// carries it (the links fixed to it included: the URDF's fixed links
    /// are merged into their body).
    pub link_scales: Vec<(FrameId, f64)>,
}

impl Default for PlantModel {
    fn default() -> Self {
        Self {
            model: None,
            payload: None,
            mass_scale: 1.0,
            link_scales: Vec::new(),
        }
    }
}

impl PlantModel {
    /// The plant's model: [`model`](Self::model) or else `model`, with the
    /// links scaled, then the payload added to the body that carries its
    /// frame. The frames are `model`'s, found in the plant's by name.
    pub fn apply(&self, model: &Model) -> Result<Model, PlantModelError> {
        let mut plant = match &self.model {
            None => model.clone(),
            Some(own) => {
                if own.joint_names() != model.joint_names() {
                    let names = |m: &Model| m.joint_names().iter().map(|n| n.to_string()).collect();
                    return Err(PlantModelError::Joints {
                        own: names(own),
                        controller: names(model),
                    });
                }
                own.clone()
            }
        };
        let s = self.mass_scale;
        if !(s.is_finite() && s > 0.0) {
            return Err(PlantModelError::MassScale(s));
        }
        if s != 1.0 {
            for j in 1..=plant.nv() {
                let i = plant.inertias()[j];
                plant.set_body_inertia(
                    j,
                    Inertia {
                        mass: i.mass * s,
                        first_moment: i.first_moment * s,
                        rotational_about_origin: i.rotational_about_origin * s,
                    },
                )?;
            }
        }
        let in_plant = |plant: &Model, id: FrameId| plant.frame_id(&model.frame(id).name);
        for &(frame, f) in &self.link_scales {
            let frame = plant.frame(in_plant(&plant, frame)?).clone();
            if frame.joint == 0 {
                return Err(PlantModelError::LinkOnBase(frame.name));
            }
            if !(f.is_finite() && f > 0.0) {
                return Err(PlantModelError::LinkScale {
                    link: frame.name,
                    value: f,
                });
            }
            let i = plant.inertias()[frame.joint];
            plant.set_body_inertia(
                frame.joint,
                Inertia {
                    mass: i.mass * f,
                    first_moment: i.first_moment * f,
                    rotational_about_origin: i.rotational_about_origin * f,
                },
            )?;
        }
        if let Some(p) = &self.payload {
            let frame = plant.frame(in_plant(&plant, p.frame)?).clone();
            if frame.joint == 0 {
                return Err(PlantModelError::PayloadOnBase(frame.name));
            }
            let added = Inertia::from_com(p.mass, p.com, p.inertia).transformed(&frame.placement);
            let mut body = plant.inertias()[frame.joint];
            body.add_assign(&added);
            plant.set_body_inertia(frame.joint, body)?;
        }
        Ok(plant)
    }
}

/// Why a [`PlantModel`] cannot be applied.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum PlantModelError {
    /// The plant's own URDF has other joints than the controller's.
    #[error(
        "its joints {own:?} are not the controller's {controller:?} (by name, in velocity order)"
    )]
    Joints {
        /// The plant's joints.
        own: Vec<String>,
        /// The controller's.
        controller: Vec<String>,
    },
    /// A whole-arm mass scale that is not finite and positive.
    #[error("{0} must be finite and positive")]
    MassScale(f64),
    /// A link's mass scale that is not finite and positive.
    #[error("link '{link}': {value} must be finite and positive")]
    LinkScale {
        /// The link.
        link: String,
        /// The scale.
        value: f64,
    },
    /// A mass scale on a link that does not move.
    #[error("link '{0}' does not move (it is on the base)")]
    LinkOnBase(String),
    /// A payload on a frame that does not move.
    #[error("payload at '{0}': the frame does not move (it is on the base)")]
    PayloadOnBase(String),
    /// A frame the plant's model does not have, or an inertia it refuses
    /// (shared: [`ModelError`](crate::model::ModelError) is not `Clone`).
    #[error("{0}")]
    Model(std::sync::Arc<crate::model::ModelError>),
}

impl PlantModelError {
    /// The [`PlantModel`] field at fault, by its scenario name under
    /// `[plant]` (`urdf`, `mass_scale`, `link_mass_scale`, `payload`), if one.
    pub fn field(&self) -> Option<&'static str> {
        match self {
            Self::Joints { .. } => Some("urdf"),
            Self::MassScale(_) => Some("mass_scale"),
            Self::LinkScale { .. } | Self::LinkOnBase(_) => Some("link_mass_scale"),
            Self::PayloadOnBase(_) => Some("payload"),
            Self::Model(_) => None,
        }
    }
}

impl From<crate::model::ModelError> for PlantModelError {
    fn from(e: crate::model::ModelError) -> Self {
        Self::Model(std::sync::Arc::new(e))
    }
}

/// What the simulator adds to the equations of motion. `Default`: the
/// joint stops only (from the URDF's position ranges), an ideal actuator,
/// and no friction or armature beyond the URDF's `<dynamics>`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantSettings {
    /// Joint position ranges as hard, inelastic stops: a joint that reaches
    /// its limit stays there with its velocity into the limit removed.
    /// On by default: a real joint has them.
    pub joint_stops: bool,
    /// Dry (Coulomb) friction per joint, N·m (empty: none).
    pub coulomb: Vec<f64>,
    /// Breakaway friction over Coulomb friction, ≥ 1: a sticking joint
    /// starts to move only when the rest of its torque exceeds
    /// `stiction × coulomb` (Karnopp's model, band [`STICK_VELOCITY`]).
    pub stiction: f64,
    /// Viscous friction per joint, N·m·s/rad, beyond the URDF's damping
    /// (empty: none).
    pub viscous: Vec<f64>,
    /// Rotor inertia per joint, kg·m², added to the mass matrix's diagonal
    /// (empty: none).
    pub armature: Vec<f64>,
    /// Time from a command to the torque it asks for, s (0: none). Rounded
    /// to whole simulation steps; until the first command arrives the
    /// actuators hold the first one.
    pub torque_latency: f64,
    /// First-order bandwidth of the torque the actuators deliver, Hz
    /// (`None`: instantaneous).
    pub torque_bandwidth: Option<f64>,
    /// Standard deviation of white noise on each commanded torque, N·m,
    /// drawn once per control tick from [`seed`](Self::seed) (0: none).
    pub torque_noise: f64,
    /// Seed of the torque noise.
    pub seed: u64,
    /// A position-controlled arm: its own servo turns streamed joint
    /// targets into torques (`None`: the arm takes torques).
    pub servo: Option<super::ServoSettings>,
    /// The joint torques measured for the controller (`None`: none, and
    /// the controller sees no joint torques).
    pub torque_sensor: Option<super::TorqueSensorSettings>,
    /// Elastic joints, a spring and damper between each listed joint's
    /// motor and its link ([`super::elastic`]; empty: every joint rigid).
    pub elasticity: Vec<super::ElasticJoint>,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            joint_stops: true,
            coulomb: Vec::new(),
            stiction: 1.0,
            viscous: Vec::new(),
            armature: Vec::new(),
            torque_latency: 0.0,
            torque_bandwidth: None,
            torque_noise: 0.0,
            seed: 0,
            servo: None,
            torque_sensor: None,
            elasticity: Vec::new(),
        }
    }
}

/// Which [`PlantSettings`] field is invalid, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}{}: {reason}", joint.map(|j| format!(" (joint {j})")).unwrap_or_default())]
pub struct PlantError {
    /// The field (for an elastic joint's, `elasticity.<field>`).
    pub field: &'static str,
    /// The joint (velocity index) the field is given for, when it is one
    /// joint's (an [`ElasticJoint`](super::ElasticJoint)'s).
    pub joint: Option<usize>,
    /// Why.
    pub reason: String,
}

/// The longest latency accepted (the actuators', the servo's, the
/// sensor's), s: a delay line holds one entry per simulation step or
/// reading (a second is 10⁵ entries at 10 µs), and no force loop survives
/// a latency near it.
pub const MAX_LATENCY: f64 = 1.0;

impl PlantSettings {
    /// Checks every field against a model of `nv` joints.
    pub fn validate(&self, nv: usize) -> Result<(), PlantError> {
        let bad = |field, reason: String| {
            Err(PlantError {
                field,
                joint: None,
                reason,
            })
        };
        for (field, values) in [
            ("coulomb", &self.coulomb),
            ("viscous", &self.viscous),
            ("armature", &self.armature),
        ] {
            if !values.is_empty() && values.len() != nv {
                return bad(field, format!("{} values for {nv} joints", values.len()));
            }
            if let Some(x) = values.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return bad(field, format!("{x} must be finite and ≥ 0"));
            }
        }
        if !(self.stiction.is_finite() && self.stiction >= 1.0) {
            return bad(
                "stiction",
                format!("{} must be finite and ≥ 1", self.stiction),
            );
        }
        if !(self.torque_latency.is_finite() && (0.0..=MAX_LATENCY).contains(&self.torque_latency))
        {
            return bad(
                "torque_latency",
                format!(
                    "{} s must be finite, ≥ 0 and at most {MAX_LATENCY} s",
                    self.torque_latency
                ),
            );
        }
        if let Some(f) = self.torque_bandwidth {
            if !(f.is_finite() && f > 0.0) {
                return bad("torque_bandwidth", format!("{f} Hz must be finite and > 0"));
            }
        }
        if let Some(t) = &self.torque_sensor {
            t.check(nv).map_err(|(field, reason)| PlantError {
                field,
                joint: None,
                reason,
            })?;
        }
        if !(self.torque_noise.is_finite() && self.torque_noise >= 0.0) {
            return bad(
                "torque_noise",
                format!("{} N·m must be finite and ≥ 0", self.torque_noise),
            );
        }
        self.validate_elasticity(nv)
    }

    /// The elastic joints: each in the model once, with a finite positive
    /// stiffness and motor inertia and a finite damping ≥ 0, and neither
    /// a rigid joint's armature nor a joint-torque sensor beside them.
    fn validate_elasticity(&self, nv: usize) -> Result<(), PlantError> {
        let Some(first) = self.elasticity.first() else {
            return Ok(());
        };
        let at = |field, joint, reason: String| {
            Err(PlantError {
                field,
                joint: Some(joint),
                reason,
            })
        };
        for (k, e) in self.elasticity.iter().enumerate() {
            let j = e.joint;
            if j >= nv {
                return at(
                    "elasticity",
                    j,
                    format!("the model has {nv} joints (velocity indices 0..{nv})"),
                );
            }
            if self.elasticity[..k].iter().any(|o| o.joint == j) {
                return at("elasticity", j, "the joint is listed twice".into());
            }
            for (field, x, zero_ok, unit) in [
                ("elasticity.stiffness", e.stiffness, false, "N·m/rad"),
                ("elasticity.damping", e.damping, true, "N·m·s/rad"),
                ("elasticity.motor_inertia", e.motor_inertia, false, "kg·m²"),
                ("elasticity.torque_gain", e.torque_gain, true, ""),
                ("elasticity.torque_damping", e.torque_damping, true, "s"),
            ] {
                if !(x.is_finite() && (x > 0.0 || (zero_ok && x == 0.0))) {
                    let sign = if zero_ok { "≥ 0" } else { "> 0" };
                    let x = format!("{x} {unit}");
                    return at(
                        field,
                        j,
                        format!("{} must be finite and {sign}", x.trim_end()),
                    );
                }
            }
        }
        if !self.armature.is_empty() {
            return at(
                "armature",
                first.joint,
                "with elastic joints the rotor's inertia is elasticity's motor_inertia, on the motor side: give it there, once".into(),
            );
        }
        if self.torque_sensor.is_some() {
            return at(
                "torque_sensor",
                first.joint,
                "joint-torque sensing is not modelled on elastic joints".into(),
            );
        }
        Ok(())
    }

    /// Whether the actuators are ideal (no latency, bandwidth or noise).
    pub fn ideal_actuators(&self) -> bool {
        self.torque_latency == 0.0 && self.torque_bandwidth.is_none() && self.torque_noise == 0.0
    }
}

/// How often, and first when, each joint reached a stop.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct StopHits {
    /// Arrivals at a stop, per joint (velocity order).
    pub count: Vec<u64>,
    /// The first arrival per joint, s.
    pub first: Vec<Option<f64>>,
}

/// The actuators between the controller's command and the plant: noise,
/// latency and bandwidth ([`PlantSettings`]), advanced once per
/// simulation step. Preallocated; steps allocate nothing.
#[derive(Clone, Debug)]
pub(crate) struct Actuator {
    /// Commands of the last `latency_steps + 1` steps, a ring.
    line: Vec<nalgebra::DVector<f64>>,
    head: usize,
    primed: bool,
    /// The command with this tick's noise.
    pub noisy: nalgebra::DVector<f64>,
    /// The torque delivered during the current step.
    pub output: nalgebra::DVector<f64>,
    /// `1 − e^{−2π f dt}` (1: no lag).
    lag: f64,
    noise: f64,
    rng: rand_xoshiro::Xoshiro256PlusPlus,
}

impl Actuator {
    pub(crate) fn new(plant: &PlantSettings, nv: usize, dt: f64) -> Self {
        use rand::SeedableRng;
        let steps = (plant.torque_latency / dt).round() as usize;
        Self {
            line: vec![nalgebra::DVector::zeros(nv); steps + 1],
            head: 0,
            primed: false,
            noisy: nalgebra::DVector::zeros(nv),
            output: nalgebra::DVector::zeros(nv),
            lag: plant
                .torque_bandwidth
                .map_or(1.0, |f| 1.0 - (-2.0 * std::f64::consts::PI * f * dt).exp()),
            noise: plant.torque_noise,
            rng: rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(plant.seed),
        }
    }

    /// A new command: adds this tick's noise.
    pub(crate) fn command(&mut self, tau: &nalgebra::DVector<f64>) {
        use rand_distr::Distribution;
        self.noisy.copy_from(tau);
        if self.noise > 0.0 {
            let normal = rand_distr::StandardNormal;
            for x in self.noisy.iter_mut() {
                let z: f64 = normal.sample(&mut self.rng);
                *x += self.noise * z;
            }
        }
    }

    /// The line, one entry per control period of `per` steps, then the
    /// lag's output ([`Simulator::visit_tick_state`](super::Simulator::visit_tick_state)).
    pub(crate) fn visit_state(&mut self, per: usize, f: &mut dyn FnMut(&mut f64)) {
        super::tick_state::visit_line(&mut self.line, self.head, per, f);
        if self.lag < 1.0 {
            for o in self.output.iter_mut() {
                f(o);
            }
        }
    }

    /// One simulation step: the command enters the delay line, the one
    /// from the latency ago leaves it through the lag into `output`.
    pub(crate) fn step(&mut self) {
        if !self.primed {
            // Until the first command has travelled the line, the actuators
            // hold it (and start at it).
            for slot in &mut self.line {
                slot.copy_from(&self.noisy);
            }
            self.output.copy_from(&self.noisy);
            self.primed = true;
        }
        let n = self.line.len();
        self.line[self.head].copy_from(&self.noisy);
        self.head = (self.head + 1) % n;
        let delayed = &self.line[self.head];
        let lag = self.lag;
        for (o, d) in self.output.iter_mut().zip(delayed.iter()) {
            *o += lag * (d - *o);
        }
    }
}
