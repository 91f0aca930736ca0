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
#[derive(Clone, Debug)]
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
    limiter: Option<Box<Limiter>>,
    /// Time constant of the first-order low-pass on the measured normal
    /// forces, s (None: the laws see the measurement itself).
    filter: Option<f64>,
}

/// The torque-limiting QP inside the DRC, with its buffers.
#[derive(Clone, Debug)]
struct Limiter {
    qp: crate::qp::TorqueQp,
    timing: bool,
    chol: nalgebra::DMatrix<f64>,
    minv: nalgebra::DMatrix<f64>,
    column: DVector<f64>,
    tau0: DVector<f64>,
    tau1: DVector<f64>,
    bias: DVector<f64>,
    last: Option<crate::qp::Fallback>,
}

/// Where the DRC keeps its continuous states, in order: the delay `T`;
/// with torque-aware timing the path rate `r` and the torque part of the
/// delay `T_τ`; with the force filter one filtered force `F̄` per contact;
/// then the inner loop's states.
#[derive(Clone, Copy, Debug)]
struct Layout {
    timing: bool,
    filtered: usize,
}

impl Layout {
    /// Index of `T`.
    const DELAY: usize = 0;
    /// Index of `r` (with timing).
    const PATH_RATE: usize = 1;
    /// Index of `T_τ` (with timing).
    const TORQUE_DELAY: usize = 2;

    /// The filtered forces, by contact index.
    fn filters(&self) -> std::ops::Range<usize> {
        let start = if self.timing { 3 } else { 1 };
        start..start + self.filtered
    }

    /// Number of states before the inner loop's.
    fn own(&self) -> usize {
        self.filters().end
    }
}

/// Catch-up law of torque-aware timing: `ṙ_des = K_R (1 − r) + K_T T_τ`
/// (s⁻¹, s⁻²): after the limits stop binding the path rate returns to 1 and
/// the lost time is made up with a time constant of about 1 s. Faster
/// catch-up pushes the arm back into its limits sooner.
const CATCH_UP_RATE_GAIN: f64 = 1.0;
/// See [`CATCH_UP_RATE_GAIN`].
const CATCH_UP_DELAY_GAIN: f64 = 1.0;
/// Largest path rate when catching up.
const MAX_PATH_RATE: f64 = 1.5;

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
            limiter: None,
            filter: None,
        })
    }

    /// Enforces the model's effort limits with the torque QP
    /// ([`crate::qp`]); with `path_timing` the path also slows where the
    /// limits bind and catches up after (torque-aware timing: the path
    /// rate `r` becomes a state and `ṙ` a QP variable; the path moves at
    /// `l̇ = min(1 − Σ c(F), r)`, the smaller of what the contacts and the
    /// torques allow).
    /// Internal state becomes `[T, r, T_τ, inner...]` with timing, where
    /// `T_τ = ∫ (1 − r) dt` is the part of the delay due to the torques.
    pub fn with_torque_limits(
        mut self,
        settings: crate::qp::QpSettings,
        path_timing: bool,
    ) -> Result<Self, ControlError> {
        let nv = self.model.nv();
        let lim = self.model.limits();
        let lo: Vec<f64> = lim.effort.iter().map(|e| -e).collect();
        let hi: Vec<f64> = lim.effort.iter().copied().collect();
        let qp = crate::qp::TorqueQp::new(&lo, &hi, settings)
            .map_err(|e| ControlError::Config(e.to_string()))?;
        self.limiter = Some(Box::new(Limiter {
            qp,
            timing: path_timing,
            chol: nalgebra::DMatrix::zeros(nv, nv),
            minv: nalgebra::DMatrix::zeros(nv, nv),
            column: DVector::zeros(nv),
            tau0: DVector::zeros(nv),
            tau1: DVector::zeros(nv),
            bias: DVector::zeros(nv),
            last: None,
        }));
        Ok(self)
    }

    /// QP statistics, when the torque limits are enforced.
    pub fn qp_stats(&self) -> Option<crate::qp::QpStats> {
        self.limiter.as_ref().map(|l| l.qp.stats())
    }

    /// The fallback of the last tick, if the QP fell back.
    pub fn last_qp_fallback(&self) -> Option<crate::qp::Fallback> {
        self.limiter.as_ref().and_then(|l| l.last)
    }

    /// Passes every measured normal force through a first-order low-pass
    /// of cut-off `cutoff_hz` before the delay laws see it:
    /// `dF̄/dt = (F − F̄)/τ`, `τ = 1/(2π f_c)`, one state per contact (a
    /// contact left out of a tick's measurements reads 0). The equilibrium
    /// is unchanged (`F̄ = F` there); what changes is the loop from the
    /// measured force back to itself, which a contact whose force answers
    /// the commanded torque within a tick (a stiff, rigid-like surface, as
    /// in MuJoCo) closes without lag: `docs/validation.md` measures the
    /// chatter it causes and the 50 Hz cut-off that removes it.
    pub fn with_force_filter(mut self, cutoff_hz: f64) -> Result<Self, ControlError> {
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0) {
            return Err(ControlError::Config(format!(
                "force filter cut-off {cutoff_hz} Hz must be finite and positive"
            )));
        }
        self.filter = Some(1.0 / (2.0 * std::f64::consts::PI * cutoff_hz));
        Ok(self)
    }

    /// The force filter's time constant, s, when the filter is on.
    pub fn force_filter_time_constant(&self) -> Option<f64> {
        self.filter
    }

    /// The state layout.
    fn layout(&self) -> Layout {
        Layout {
            timing: matches!(&self.limiter, Some(l) if l.timing),
            filtered: if self.filter.is_some() {
                self.laws.len()
            } else {
                0
            },
        }
    }

    /// Number of states before the inner loop's.
    fn own_states(&self) -> usize {
        self.layout().own()
    }

    /// `Σ c(F)` over the contacts with a law: of the measured forces, or of
    /// the filtered ones (whose rates it writes) when the filter is on.
    fn delay_rate_of_forces(
        &self,
        input: &ControlInput,
        state: &[f64],
        state_rate: &mut [f64],
    ) -> f64 {
        let mut rate = 0.0;
        match self.filter {
            None => {
                for c in input.contacts {
                    if let Some(law) = &self.laws[c.contact] {
                        rate += law.rate(c.normal_force);
                    }
                }
            }
            Some(tau) => {
                let at = self.layout().filters();
                let (filtered, rates) = (&state[at.clone()], &mut state_rate[at]);
                for (r, f) in rates.iter_mut().zip(filtered) {
                    *r = -f / tau;
                }
                for c in input.contacts {
                    rates[c.contact] += c.normal_force / tau;
                }
                for (law, f) in self.laws.iter().zip(filtered) {
                    if let Some(law) = law {
                        rate += law.rate(*f);
                    }
                }
            }
        }
        rate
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

    /// Back to the state of a new controller: no signals, a zero held
    /// torque, no QP fallback and cleared QP statistics.
    pub fn reset(&mut self) {
        self.signals = DrcSignals::default();
        self.last_tau.fill(0.0);
        if let Some(l) = self.limiter.as_mut() {
            l.last = None;
            l.qp.reset_stats();
        }
    }

    /// Replaces the law of contact `i` (checked with [`check_law`]); `None`
    /// removes it. The controller's state layout does not change.
    pub fn set_law(
        &mut self,
        i: usize,
        law: Option<Box<dyn DelayLaw>>,
    ) -> Result<(), ControlError> {
        let count = self.laws.len();
        let slot = self
            .laws
            .get_mut(i)
            .ok_or(ControlError::UnknownContact { index: i, count })?;
        if let Some(l) = &law {
            check_law(l.as_ref(), 1e4)
                .map_err(|e| ControlError::Config(format!("contact {i}: {e}")))?;
        }
        *slot = law;
        Ok(())
    }

    /// The path start time `t₀`, s.
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    fn check_inputs(&self, input: &ControlInput, state: &[f64]) -> Result<(), ControlError> {
        crate::control::check_values(input, state)?;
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
        let pv = PathVariable::with_delay(self.start_time, state[Layout::DELAY]);
        let l = pv.path_variable(input.t);
        let rate = self.delay_rate_of_forces(input, state, state_rate);
        let layout = self.layout();
        let own = layout.own();
        // The path rate is the smaller of what the contacts allow (1 − Σc)
        // and what the torques allow (r, torque-aware timing; 1 without it).
        let r = if layout.timing {
            state[Layout::PATH_RATE]
        } else {
            1.0
        };
        let torque_binds = r <= 1.0 - rate;
        let ldot = (1.0 - rate).min(r);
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
            state: &state[own..],
        };
        self.inner.torque(
            &self.model,
            &mut self.data,
            &inner,
            tau,
            &mut state_rate[own..],
        )?;
        let delay_rate = 1.0 - ldot;
        if let Some(lim) = self.limiter.as_mut() {
            lim.tau0.copy_from(tau);
            if lim.timing && torque_binds {
                // ∂τ/∂ṙ: the inner loop again with the reference accelerated by g′(l)·1.
                let mut shifted = reference;
                shifted.acceleration += g.velocity;
                shifted.angular_acceleration += g.angular_velocity;
                let again = InnerInput {
                    reference: &shifted,
                    ..inner
                };
                self.inner.torque(
                    &self.model,
                    &mut self.data,
                    &again,
                    &mut lim.tau1,
                    &mut state_rate[own..],
                )?;
                lim.tau1 -= &lim.tau0;
            } else {
                // Without timing, or while the contacts set the path rate, ṙ
                // does not move the reference.
                lim.tau1.fill(0.0);
            }
            // M⁻¹ and h at the measured state (from the inner loop when it left them).
            if !self.inner.leaves_mass_matrix_and_bias() {
                crate::dynamics::crba(&self.model, &mut self.data, input.q)?;
                crate::dynamics::nonlinear_effects(&self.model, &mut self.data, input.q, input.v)?;
            }
            lim.chol.copy_from(self.data.mass_matrix());
            if !crate::spatial::linalg::cholesky_in_place(&mut lim.chol) {
                return Err(ControlError::NotPositiveDefinite {
                    what: "the mass matrix",
                });
            }
            let nv = self.model.nv();
            for c in 0..nv {
                lim.column.fill(0.0);
                lim.column[c] = 1.0;
                crate::spatial::linalg::cholesky_solve_in_place(
                    &lim.chol,
                    lim.column.as_mut_slice(),
                );
                lim.minv.set_column(c, &lim.column);
            }
            lim.bias.copy_from(self.data.nle());
            let r_des = if lim.timing {
                CATCH_UP_RATE_GAIN * (1.0 - r) + CATCH_UP_DELAY_GAIN * state[Layout::TORQUE_DELAY]
            } else {
                0.0
            };
            let out = lim.qp.solve(
                &crate::qp::QpInput {
                    mass_inverse: &lim.minv,
                    tau0: lim.tau0.as_slice(),
                    tau1: lim.tau1.as_slice(),
                    bias: lim.bias.as_slice(),
                    rate_change_desired: r_des,
                },
                tau.as_mut_slice(),
            );
            lim.last = out.fallback;
            if lim.timing {
                // Keep 0 ≤ r ≤ r_max.
                let blocked = (r <= 0.0 && out.rate_change < 0.0)
                    || (r >= MAX_PATH_RATE && out.rate_change > 0.0);
                state_rate[Layout::PATH_RATE] = if blocked { 0.0 } else { out.rate_change };
                state_rate[Layout::TORQUE_DELAY] = 1.0 - r;
            }
        }
        self.signals = DrcSignals {
            path_variable: l,
            delay: pv.delay(),
            delay_rate: 1.0 - ldot,
            reference_position: reference.position,
            reference_velocity: reference.velocity,
            tool_position: self.inner.tool_position(),
            ik_residual: self.inner.ik_residual(),
        };
        Ok(delay_rate)
    }
}

impl Controller for DrcController {
    fn state_len(&self) -> usize {
        self.own_states() + self.inner.state_len()
    }

    fn initial_state(&self, q: &[f64], state: &mut [f64]) {
        let layout = self.layout();
        let own = layout.own();
        state[..own].fill(0.0);
        if layout.timing {
            state[Layout::PATH_RATE] = 1.0;
        }
        self.inner.initial_state(q, &mut state[own..]);
    }

    fn update(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        crate::control::check_sizes(
            self.model.nv(),
            self.state_len(),
            input,
            state,
            tau,
            state_rate,
        )?;
        let result = self
            .check_inputs(input, state)
            .and_then(|_| self.tick(input, state, tau, state_rate));
        match result {
            Ok(rate) => {
                state_rate[Layout::DELAY] = rate;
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
