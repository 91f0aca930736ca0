use nalgebra::{DVector, Vector3};

use super::{check_law, DelayLaw, PathVariable};
use crate::control::{
    check_finite, ControlError, ControlInput, Controller, ControllerSignals, InnerInput, InnerLoop,
    TaskReference,
};
use crate::model::Model;
use crate::path::Path;
use crate::Data;

/// What the DRC computed at its last update.
pub type DrcSignals = ControllerSignals;

/// Which part of the path the delay acts on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum DelayMode {
    /// The paper's DRC: the whole reference follows the delayed `l = t − t₀ − T`.
    /// Contact stalls the path; this is what assembly needs.
    #[default]
    Scalar,
    /// Directional delay (for polishing, beyond the paper): with `n` the
    /// unit surface normal (world), the reference is
    /// `x_d = (I − n nᵀ) g(t − t₀) + n nᵀ g(t − t₀ − T)`:
    /// progress along the surface stays on time and only the motion along
    /// `n` is delayed, so the normal force settles at the law's equilibrium
    /// while the tool keeps its planned tangential speed. The orientation
    /// follows the on-time path.
    Directional {
        /// Unit surface normal, world frame.
        normal: Vector3<f64>,
    },
}

/// The Delayed Reference Controller: an outer force loop (the delay) around
/// an inner position loop.
///
/// Each tick, with `T` its internal state:
/// 1. `l = t − t₀ − T`; the delay rate is `Ṫ = Σᵢ cᵢ(Fᵢ)` over the measured
///    contacts that have a law (a contact without a law does not delay);
/// 2. the reference is `x_d = g(l)`, `ẋ_d = g′(l) l̇` with `l̇ = 1 − Ṫ`, and
///    `ẍ_d = g″(l) l̇²` (the `g′ l̈` term needs the force rate, which is not
///    measured, and is left out);
/// 3. the inner loop turns the reference into torques.
///
/// On a non-finite input the safe command is the last valid torque
/// (held), and every state rate is zero.
///
/// Internal state: `[T, inner loop states...]`.
///
/// ```
/// use delayref::{control::{TaskPd, TaskPdGains, ContactMeasurement, ControlInput, Controller},
///     drc::{DrcController, Linear}, path::StraightLine, Model};
/// use nalgebra::{DVector, Matrix3, Vector3};
/// let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
/// let tool = model.frame_id("tool").unwrap();
/// let inner = TaskPd::new(&model, tool, TaskPdGains::position(4000.0, 370.0)).unwrap();
/// let path = StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, Matrix3::identity()).unwrap();
/// let mut drc = DrcController::new(&model, Box::new(path), Box::new(inner), 0.0,
///     &["surface"], vec![("surface".to_string(), Box::new(Linear::new(1.0).unwrap()) as _)]).unwrap();
/// let touch = [ContactMeasurement { contact: 0, normal_force: 0.5, normal: -Vector3::x(),
///     point: Vector3::zeros(), force: -Vector3::x() * 0.5 }];
/// let (mut tau, mut rate) = (DVector::zeros(1), [0.0]);
/// drc.update(&ControlInput { t: 1.0, q: &[0.1], v: &[0.1], contacts: &touch }, &[0.0], &mut tau, &mut rate).unwrap();
/// assert_eq!(rate[0], 0.5); // Ṫ = αF
/// ```
#[derive(Debug)]
pub struct DrcController {
    model: Model,
    data: Data,
    path: Box<dyn Path>,
    inner: Box<dyn InnerLoop>,
    /// Law per contact index (None: the contact does not delay the path).
    laws: Vec<Option<Box<dyn DelayLaw>>>,
    start_time: f64,
    mode: DelayMode,
    signals: DrcSignals,
    last_tau: DVector<f64>,
}

impl DrcController {
    /// Builds a DRC for `model` tracking `path` with `inner`, the path
    /// starting at `start_time` s. `contact_names` lists the contacts the
    /// measurements will refer to by index; `laws` gives a law per contact
    /// name (each checked with [`check_law`]).
    pub fn new(
        model: &Model,
        path: Box<dyn Path>,
        inner: Box<dyn InnerLoop>,
        start_time: f64,
        contact_names: &[&str],
        laws: Vec<(String, Box<dyn DelayLaw>)>,
    ) -> Result<Self, ControlError> {
        if !start_time.is_finite() {
            return Err(ControlError::Config(format!(
                "start time {start_time} is not finite"
            )));
        }
        let mut by_index: Vec<Option<Box<dyn DelayLaw>>> =
            (0..contact_names.len()).map(|_| None).collect();
        for (name, law) in laws {
            let i = contact_names
                .iter()
                .position(|n| *n == name)
                .ok_or_else(|| {
                    ControlError::Config(format!(
                        "delay law for unknown contact '{name}' (contacts: {})",
                        contact_names.join(", ")
                    ))
                })?;
            check_law(law.as_ref(), 1e4)
                .map_err(|e| ControlError::Config(format!("contact '{name}': {e}")))?;
            if by_index[i].is_some() {
                return Err(ControlError::Config(format!(
                    "two delay laws for contact '{name}'"
                )));
            }
            by_index[i] = Some(law);
        }
        Ok(Self {
            data: Data::new(model),
            model: model.clone(),
            path,
            inner,
            laws: by_index,
            start_time,
            mode: DelayMode::Scalar,
            signals: DrcSignals::default(),
            last_tau: DVector::zeros(model.nv()),
        })
    }

    /// Sets the delay mode (default [`DelayMode::Scalar`]); a directional
    /// normal is normalised and must be non-zero and finite.
    pub fn with_mode(mut self, mode: DelayMode) -> Result<Self, ControlError> {
        self.mode = match mode {
            DelayMode::Scalar => DelayMode::Scalar,
            DelayMode::Directional { normal } => {
                let n = normal
                    .try_normalize(1e-12)
                    .filter(|n| n.iter().all(|x| x.is_finite()))
                    .ok_or_else(|| {
                        ControlError::Config(format!(
                            "directional delay normal {normal:?} must be finite and non-zero"
                        ))
                    })?;
                DelayMode::Directional { normal: n }
            }
        };
        Ok(self)
    }

    /// The delay mode.
    pub fn mode(&self) -> DelayMode {
        self.mode
    }

    /// The path being tracked.
    pub fn path(&self) -> &dyn Path {
        self.path.as_ref()
    }

    /// The law of contact `i`, if any.
    pub fn law(&self, i: usize) -> Option<&dyn DelayLaw> {
        self.laws.get(i).and_then(|l| l.as_deref())
    }

    /// The path start time `t₀`, s.
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    fn check_inputs(&self, input: &ControlInput, state: &[f64]) -> Result<(), ControlError> {
        check_finite("t", &[input.t])?;
        check_finite("q", input.q)?;
        check_finite("v", input.v)?;
        check_finite("state", state)?;
        for c in input.contacts {
            if c.contact >= self.laws.len() {
                return Err(ControlError::UnknownContact {
                    index: c.contact,
                    count: self.laws.len(),
                });
            }
            check_finite("contact force", &[c.normal_force])?;
        }
        Ok(())
    }

    fn tick(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<f64, ControlError> {
        let pv = PathVariable::with_delay(self.start_time, state[0]);
        let l = pv.path_variable(input.t);
        let mut rate = 0.0;
        for c in input.contacts {
            if let Some(law) = &self.laws[c.contact] {
                rate += law.rate(c.normal_force);
            }
        }
        let ldot = 1.0 - rate;
        let g = self.path.sample(l);
        let mut reference = TaskReference {
            position: g.position,
            rotation: g.rotation,
            velocity: g.velocity * ldot,
            angular_velocity: g.angular_velocity * ldot,
            acceleration: g.acceleration * (ldot * ldot),
            angular_acceleration: g.angular_acceleration * (ldot * ldot),
        };
        if let DelayMode::Directional { normal: n } = self.mode {
            // On-time part along the surface, delayed part along n.
            let on = self.path.sample(input.t - self.start_time);
            let along = |on_time: Vector3<f64>, delayed: Vector3<f64>| {
                on_time - n * n.dot(&on_time) + n * n.dot(&delayed)
            };
            reference = TaskReference {
                position: along(on.position, g.position),
                rotation: on.rotation,
                velocity: along(on.velocity, g.velocity * ldot),
                angular_velocity: on.angular_velocity,
                acceleration: along(on.acceleration, g.acceleration * (ldot * ldot)),
                angular_acceleration: on.angular_acceleration,
            };
        }
        let inner = InnerInput {
            reference: &reference,
            q: input.q,
            v: input.v,
            state: &state[1..],
        };
        self.inner.torque(
            &self.model,
            &mut self.data,
            &inner,
            tau,
            &mut state_rate[1..],
        )?;
        self.signals = DrcSignals {
            path_variable: l,
            delay: pv.delay(),
            delay_rate: rate,
            reference_position: reference.position,
            reference_velocity: reference.velocity,
            tool_position: self.inner.tool_position(),
            ik_residual: self.inner.ik_residual(),
        };
        Ok(rate)
    }
}

impl Controller for DrcController {
    fn state_len(&self) -> usize {
        1 + self.inner.state_len()
    }

    fn initial_state(&self, q: &[f64], state: &mut [f64]) {
        state[0] = 0.0;
        self.inner.initial_state(q, &mut state[1..]);
    }

    fn update(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let nv = self.model.nv();
        crate::dynamics::check_len("q", input.q.len(), nv)?;
        crate::dynamics::check_len("v", input.v.len(), nv)?;
        crate::dynamics::check_len("tau", tau.len(), nv)?;
        let nz = self.state_len();
        crate::dynamics::check_len("state", state.len(), nz)?;
        crate::dynamics::check_len("state_rate", state_rate.len(), nz)?;
        let result = self
            .check_inputs(input, state)
            .and_then(|_| self.tick(input, state, tau, state_rate));
        match result {
            Ok(rate) => {
                state_rate[0] = rate;
                self.last_tau.copy_from(tau);
                Ok(())
            }
            Err(e) => {
                state_rate.fill(0.0);
                tau.copy_from(&self.last_tau);
                Err(e)
            }
        }
    }

    fn signals(&self) -> ControllerSignals {
        self.signals
    }

    fn delay_state(&self) -> Option<crate::control::DelayState> {
        Some(crate::control::DelayState {
            index: 0,
            start_time: self.start_time,
        })
    }
}

impl DrcController {
    /// Reference position of the last update (m).
    pub fn reference_position(&self) -> Vector3<f64> {
        self.signals.reference_position
    }
}
