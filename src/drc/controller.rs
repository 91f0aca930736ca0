//! [`DrcController`]: the delay, the reference (scalar or directional) and
//! the inner loop each tick, with the limiter when torque limits are on.

use nalgebra::{DVector, Vector3};

use super::builder::{DrcBuilder, LAW_CHECK_FORCE};
use super::limiter::{Limiter, Timing};
use super::safety::{HoldReason, TorqueRateLimit, Watchdog};
use super::search::SpiralSearch;
use super::sensing::{Sensed, Sensing};
use super::{check_law, DelayLaw, PathVariable};
use crate::control::{
    check_finite, CommandKind, ContactMeasurement, ControlError, ControlInput, Controller,
    ControllerSignals, InnerInput, InnerLoop, StreamLimitHits, TaskReference,
};
use crate::model::Model;
use crate::path::{Path, PathPoint};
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
    /// The directional delay along the local normal of a path planned on a
    /// surface ([`SurfacePath`](crate::path::SurfacePath)): the reference's
    /// place on the surface (its coordinates `u`, `v`) and its orientation,
    /// the tool axis along the normal there, follow the on-time path
    /// `t − t₀`, and only its height `h` along the normal is delayed,
    /// `x_d = F(u(t − t₀), v(t − t₀), h(l))` ([`Path::split`]). On a flat
    /// surface it is [`DelayMode::Directional`]; on a curved one the delayed
    /// direction turns with the surface, where a fixed normal would push
    /// along the wrong direction.
    SurfaceNormal,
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
/// let mut drc = DrcController::builder(&model, Box::new(path), Box::new(inner))
///     .contacts(["surface"])
///     .law("surface", Box::new(Linear::new(1.0).unwrap()))
///     .build()
///     .unwrap();
/// let touch = [ContactMeasurement { contact: 0, normal_force: 0.5, normal: -Vector3::x(),
///     point: Vector3::zeros(), force: -Vector3::x() * 0.5 }];
/// let (mut tau, mut rate) = (DVector::zeros(1), [0.0]);
/// drc.update(&ControlInput { t: 1.0, q: &[0.1], v: &[0.1], contacts: &touch, wrench: None }, &[0.0], &mut tau, &mut rate).unwrap();
/// assert_eq!(rate[0], 0.5); // Ṫ = αF
/// ```
#[derive(Clone, Debug)]
pub struct DrcController {
    pub(super) model: Model,
    pub(super) data: Data,
    pub(super) path: Box<dyn Path>,
    pub(super) inner: Box<dyn InnerLoop>,
    /// Law per contact index (None: the contact does not delay the path).
    pub(super) laws: Vec<Option<Box<dyn DelayLaw>>>,
    pub(super) start_time: f64,
    pub(super) mode: DelayMode,
    pub(super) signals: DrcSignals,
    pub(super) last_tau: DVector<f64>,
    pub(super) limiter: Option<Box<Limiter>>,
    /// Time constant of the first-order low-pass on the measured normal
    /// forces, s (None: the laws see the measurement itself).
    pub(super) filter: Option<f64>,
    /// Time constant of the first-order low-pass on the contacts' path rate
    /// `1 − Σ c(F)` where it enters the reference's velocity and
    /// acceleration, s (None: `l̇` itself).
    pub(super) rate_filter: Option<f64>,
    /// The wrist sensor as the force signal, when configured.
    pub(super) sensing: Option<Box<Sensing>>,
    /// The watchdog (no trigger set: never holds).
    pub(super) watchdog: Watchdog,
    /// The approach's slowdown ([`super::approach`]).
    /// The approach's plan and the index of the contact that marks its
    /// touch.
    pub(super) approach: Option<(super::approach::ApproachPlan, usize)>,
    /// The torque-rate limit on the command, when set.
    pub(super) torque_rate: Option<TorqueRateLimit>,
    /// Ticks whose command the torque-rate limit clamped.
    pub(super) torque_rate_hits: u64,
    /// The hole search, when set.
    pub(super) search: Option<SpiralSearch>,
}

/// What the safety layer counted and decided since the run started
/// ([`DrcController::safety`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyReport {
    /// The watchdog: its first trip and how often each condition held.
    pub watchdog: Watchdog,
    /// Ticks whose torque command the torque-rate limit clamped.
    pub torque_rate_hits: u64,
    /// A streaming inner loop's shaping counts.
    pub stream: Option<StreamLimitHits>,
    /// Whether the sensor's tare has its readings (true without a sensor or tare).
    pub tare_done: bool,
}

/// Where the DRC keeps its continuous states, in order: the delay `T`;
/// with torque-aware timing the path rate `r` and the torque part of the
/// delay `T_τ`; with the force filter one filtered force `F̄` per contact;
/// with the rate filter the filtered contact rate `ρ̄`; with the
/// torque-rate limit the previous command `τ_p` (one per joint) and a flag
/// `s` (0 before the first tick, 1 after); with a
/// sensor, a watchdog or a search the held time `H` (the on-time clock stops while
/// the path is held); with a search its phase `σ`; then the inner loop's states.
#[derive(Clone, Copy, Debug)]
struct Layout {
    timing: bool,
    filtered: usize,
    rate_filtered: bool,
    shaped: usize,
    held: bool,
    search: bool,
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

    /// Index of the filtered contact rate `ρ̄` (with the rate filter).
    fn rate(&self) -> usize {
        self.filters().end
    }

    /// The previous command `τ_p` (with the torque-rate limit).
    fn previous(&self) -> std::ops::Range<usize> {
        let start = self.rate() + usize::from(self.rate_filtered);
        start..start + self.shaped
    }

    /// Index of the flag `s` that the first tick has run (with the
    /// torque-rate limit).
    fn started(&self) -> usize {
        self.previous().end
    }

    /// Index of the held time `H` (with a sensor or a watchdog).
    fn held(&self) -> usize {
        self.previous().end + usize::from(self.shaped > 0)
    }

    /// Index of the search phase `σ` (with a search).
    fn search(&self) -> usize {
        self.held() + usize::from(self.held)
    }

    /// Number of states before the inner loop's.
    fn own(&self) -> usize {
        self.search() + usize::from(self.search)
    }
}

impl DrcController {
    /// A builder for a DRC on `model` tracking `path` with `inner`
    /// ([`DrcBuilder`] states the defaults).
    pub fn builder(model: &Model, path: Box<dyn Path>, inner: Box<dyn InnerLoop>) -> DrcBuilder {
        DrcBuilder::new(model, path, inner)
    }

    /// QP statistics, when the torque limits are enforced.
    pub fn qp_stats(&self) -> Option<crate::qp::QpStats> {
        self.limiter.as_ref().map(|l| l.qp().stats())
    }

    /// The fallback of the last tick, if the QP fell back.
    pub fn last_qp_fallback(&self) -> Option<crate::qp::Fallback> {
        self.limiter.as_ref().and_then(|l| l.last)
    }

    /// The force filter's time constant `τ = 1/(2π f_c)`, s, when the
    /// filter is on ([`DrcBuilder::force_filter`]): `dF̄/dt = (F − F̄)/τ`,
    /// one state per contact (a contact left out of a tick's measurements
    /// reads 0). The equilibrium is unchanged (`F̄ = F` there); what changes
    /// is the loop from the measured force back to itself, which a contact
    /// whose force answers the commanded torque within a tick (a stiff,
    /// rigid-like surface, as in MuJoCo) closes without lag:
    /// `docs/validation.md` measures the chatter it causes and the 50 Hz
    /// cut-off that removes it.
    pub fn force_filter_time_constant(&self) -> Option<f64> {
        self.filter
    }

    /// The rate filter's time constant `τ = 1/(2π f_c)`, s, when it is on
    /// ([`DrcBuilder::rate_filter`]; off by default). The path variable moves
    /// at `l̇ = min(ρ, r)` with the contacts' rate `ρ = 1 − Σ c(F)` of the
    /// measured forces, and `T` integrates `1 − l̇`; the reference velocity
    /// and acceleration (`ẋ_d = g′(l) l̄̇`, `ẍ_d = g″(l) l̄̇²`) use
    /// `l̄̇ = min(ρ̄, r)`, with `dρ̄/dt = (ρ − ρ̄)/τ` (one state, starting
    /// at 1). The equilibrium, `x_d` and the steady force are unchanged, and
    /// so is a run without contact; what goes is the direct path from the
    /// measured force to the torque within a tick, which against a contact
    /// that answers within a tick (a stiff surface; MuJoCo's) closes a loop
    /// of gain `G = α k_d |g′_n| m_n` ([`crate::analysis::stability::RigidContactGain`]).
    /// With the filter the tick-to-tick multiplier is `1 − a(1 + G)`,
    /// `a = period/τ`: stable while `G < 2/a − 1` (15 at 20 Hz and 1 kHz).
    pub fn rate_filter_time_constant(&self) -> Option<f64> {
        self.rate_filter
    }

    /// Index of the rate filter's state `ρ̄` in the controller's state,
    /// when the filter is on.
    pub fn rate_filter_state(&self) -> Option<usize> {
        let layout = self.layout();
        layout.rate_filtered.then(|| layout.rate())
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
            rate_filtered: self.rate_filter.is_some(),
            shaped: if self.torque_rate.is_some() {
                self.model.nv()
            } else {
                0
            },
            held: self.sensing.is_some()
                || self.watchdog.settings != Default::default()
                || self.search.is_some(),
            search: self.search.is_some(),
        }
    }

    /// Number of states before the inner loop's.
    fn own_states(&self) -> usize {
        self.layout().own()
    }

    /// `Σ c(F)` over the contacts with a law: of the measured forces, or of
    /// the filtered ones (whose rates it writes) when the filter is on.
    #[inline]
    fn delay_rate_of_forces(
        &self,
        contacts: &[ContactMeasurement],
        state: &[f64],
        state_rate: &mut [f64],
    ) -> f64 {
        let mut rate = 0.0;
        let Some(tau) = self.filter else {
            for c in contacts {
                if let Some(law) = &self.laws[c.contact] {
                    rate += law.rate(c.normal_force);
                }
            }
            return rate;
        };
        let at = self.layout().filters();
        let (filtered, rates) = (&state[at.clone()], &mut state_rate[at]);
        for (r, f) in rates.iter_mut().zip(filtered) {
            *r = -f / tau;
        }
        for c in contacts {
            rates[c.contact] += c.normal_force / tau;
        }
        for (law, f) in self.laws.iter().zip(filtered) {
            if let Some(law) = law {
                rate += law.rate(*f);
            }
        }
        rate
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
    /// The watchdog is re-armed, the sensor's chain is as built (its tare
    /// to take again) and the safety counts are cleared.
    pub fn reset(&mut self) {
        self.signals = DrcSignals::default();
        self.last_tau.fill(0.0);
        if let Some(l) = self.limiter.as_mut() {
            l.reset();
        }
        if let Some(s) = self.sensing.as_mut() {
            s.reset();
        }
        self.watchdog.reset();
        self.torque_rate_hits = 0;
        self.inner.reset();
    }

    /// What the safety layer counted and decided since the run started.
    pub fn safety(&self) -> SafetyReport {
        SafetyReport {
            watchdog: self.watchdog,
            torque_rate_hits: self.torque_rate_hits,
            stream: self.inner.stream_hits(),
            tare_done: self.sensing.as_ref().is_none_or(|s| s.chain().tare_done()),
        }
    }

    /// Whether any part of the safety layer is on: a sensor, a watchdog
    /// trigger, a torque-rate limit, a search (whose exhaustion holds the
    /// path) or a streaming inner loop.
    pub fn has_safety(&self) -> bool {
        self.sensing.is_some()
            || self.search.is_some()
            || self.watchdog.settings != Default::default()
            || self.torque_rate.is_some()
            || self.inner.stream_hits().is_some()
    }

    /// The sensor's processing chain, when the DRC has a sensor.
    pub fn force_chain(&self) -> Option<&crate::sensor::ForceChain> {
        self.sensing.as_ref().map(|s| s.chain())
    }

    /// The torque-rate limit, when set.
    pub fn torque_rate_limit(&self) -> Option<TorqueRateLimit> {
        self.torque_rate
    }

    /// Replaces the law of contact `i` (checked with [`check_law`]); `None`
    /// removes it. The controller's state layout does not change.
    pub fn set_law(&mut self, i: usize, law: Option<Box<dyn DelayLaw>>) -> Result<(), SetLawError> {
        let count = self.laws.len();
        let slot = self
            .laws
            .get_mut(i)
            .ok_or(SetLawError::Index { index: i, count })?;
        if let Some(l) = &law {
            check_law(l.as_ref(), LAW_CHECK_FORCE).map_err(SetLawError::Law)?;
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

    /// One tick: the force signal and the watchdog, the delay rate, the
    /// reference, the inner loop, the limiter and the torque-rate limit
    /// when there are some. Returns `Ṫ = 1 − l̇`.
    // About 140 lines: the control tick, in the order its stages feed
    // each other, over the controller's own buffers. Issue 30 makes the
    // stages types of their own; a split into functions before that would
    // pass a dozen borrowed fields to each.
    fn tick(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<f64, ControlError> {
        let layout = self.layout();
        let own = layout.own();
        let pv = PathVariable::with_delay(self.start_time, state[Layout::DELAY]);
        let l = pv.path_variable(input.t);
        let mut sensed = [ContactMeasurement {
            contact: 0,
            normal_force: 0.0,
            normal: Vector3::zeros(),
            point: Vector3::zeros(),
            force: Vector3::zeros(),
        }];
        let (contacts, taring) = self.force_signal(input, &mut sensed)?;
        let hold = taring || self.watchdog.holding();
        let force_rate = self.delay_rate_of_forces(contacts, state, state_rate);
        let law_force = contacts
            .iter()
            .filter(|c| self.laws[c.contact].is_some())
            .map(|c| c.normal_force)
            .sum();
        // The approach's touch is its own contact's force (a peg grazing a
        // wall on its way to the bottom does not end the bottom's band);
        // with a wrist sensor, the one force it gives.
        let touch_force = match &self.approach {
            Some((_, i)) if self.sensing.is_none() => contacts
                .iter()
                .filter(|c| c.contact == *i)
                .map(|c| c.normal_force)
                .sum(),
            _ => law_force,
        };
        // The path rate is the smaller of what the contacts allow (1 − Σc)
        // and what the torques allow (r, torque-aware timing; 1 without it);
        // zero while the path is held.
        let r = if layout.timing {
            state[Layout::PATH_RATE]
        } else {
            1.0
        };
        // The approach band slows the path (super::approach): the plan's
        // own clock t − H − t₀ and the delayed path variable (times the
        // laws' rate) each by their factor.
        // The path at l, and at the plan's own clock when the approach
        // asks for it: sampled once, shared with the reference below.
        let g = self.path.sample(l);
        let mut on_time_point = None;
        let (slow_on, slow) = match (&self.approach, layout.held) {
            (Some((a, _)), true) if !hold => {
                let on_time = input.t - state[layout.held()] - self.start_time;
                let touch = self.watchdog.touched;
                let since = touch.map(|m| input.t - m.t);
                // The link side's stiffness since the touch, from the last
                // tick's tool position (the inner loop computes this one's).
                let k = touch.map_or(a.settings.stiffness_bound, |m| {
                    a.stiffness_estimate(&m, &self.inner.tool_position(), touch_force)
                });
                let on_rate = a.on_time_rate(
                    on_time,
                    || {
                        let p = self.path.sample(on_time);
                        on_time_point = Some(p);
                        p.velocity.norm()
                    },
                    since,
                );
                (on_rate, a.delayed_rate(l, || g.velocity.norm(), since, k))
            }
            _ => (1.0, 1.0),
        };
        let force_ldot = (1.0 - force_rate) * slow;
        let torque_binds = !hold && r <= force_ldot;
        let ldot = if hold { 0.0 } else { force_ldot.min(r) };
        let delay_rate = 1.0 - ldot;
        let held_time = if layout.held {
            state_rate[layout.held()] = if hold { 1.0 } else { 1.0 - slow_on };
            state[layout.held()]
        } else {
            0.0
        };
        // The reference velocity sees the contacts' rate through the rate
        // filter when it is on; the torques' rate `r` and `l` itself not.
        let ldot_reference = match self.rate_filter {
            Some(tau) if !hold => {
                let filtered = state[layout.rate()];
                state_rate[layout.rate()] = (1.0 - force_rate - filtered) / tau;
                (filtered * slow).min(r)
            }
            _ => ldot,
        };
        let mut reference =
            self.reference(input.t - held_time, (l, &g), on_time_point, ldot_reference);
        let search_offset = self.search(
            (input.t, contacts),
            layout,
            (state, state_rate),
            hold,
            &mut reference,
        );
        if hold {
            held(&mut reference);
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
        if self.limiter.is_some() {
            let binding = layout.timing && torque_binds;
            self.limit(&inner, state, (&g, binding), tau, state_rate)?;
        }
        self.shape(layout, input, state, tau, state_rate)?;
        let done = match self.mode {
            DelayMode::Scalar => l >= self.path.duration(),
            _ => input.t - held_time - self.start_time >= self.path.duration(),
        };
        self.watchdog.watch_stall(
            input.t,
            !hold && !done && ldot <= super::safety::STALLED_RATE,
            law_force,
            &self.inner.tool_position(),
            l,
        );
        self.watchdog
            .watch_contact(input.t, touch_force, &self.inner.tool_position(), l);
        if let Some(limit) = self.watchdog.settings.ik_residual {
            let residual = self.inner.ik_residual();
            if residual > limit || residual.is_nan() {
                self.watchdog
                    .raise(input.t, HoldReason::IkResidual { residual });
            }
        }
        self.signals = DrcSignals {
            path_variable: l,
            delay: pv.delay(),
            delay_rate,
            reference_position: reference.position,
            reference_velocity: reference.velocity,
            tool_position: self.inner.tool_position(),
            ik_residual: self.inner.ik_residual(),
            law_force,
            path_held: hold,
            held_time,
            search_offset,
        };
        Ok(delay_rate)
    }

    /// The search's part of a tick at time `t`: its phase's rate, the delay
    /// rate of the contacts that drive it among `contacts` (those the laws
    /// see: with a wrist sensor, the sensed one), zero while held or once
    /// the spiral has reached its radius (which trips the watchdog), and the
    /// spiral's offset added to the reference. Returns the offset.
    fn search(
        &mut self,
        (t, contacts): (f64, &[ContactMeasurement]),
        layout: Layout,
        (state, state_rate): (&[f64], &mut [f64]),
        hold: bool,
        reference: &mut TaskReference,
    ) -> Vector3<f64> {
        let Some(search) = &self.search else {
            return Vector3::zeros();
        };
        let sigma = state[layout.search()];
        let (offset, tangent) = search.offset(sigma);
        let exhausted = offset.norm() >= search.radius();
        let mut rate = 0.0;
        if !hold && !exhausted {
            for c in contacts {
                if search.contacts.contains(&c.contact) {
                    if let Some(law) = &self.laws[c.contact] {
                        rate += law.rate(c.normal_force);
                    }
                }
            }
        }
        if exhausted {
            let reason = HoldReason::SearchExhausted {
                radius: search.radius(),
                searched: search.speed() * sigma,
            };
            self.watchdog.raise(t, reason);
        }
        state_rate[layout.search()] = rate;
        reference.position += offset;
        reference.velocity += tangent * (search.speed() * rate);
        offset
    }

    /// The hole search, when set.
    pub fn spiral_search(&self) -> Option<&SpiralSearch> {
        self.search.as_ref()
    }

    /// The contacts the laws see this tick: the measured ones, or the
    /// sensor's (written into `sensed`); and whether the sensor's tare is
    /// still taking readings. Raises the watchdog's force triggers.
    fn force_signal<'a>(
        &mut self,
        input: &'a ControlInput,
        sensed: &'a mut [ContactMeasurement; 1],
    ) -> Result<(&'a [ContactMeasurement], bool), ControlError> {
        let (contacts, taring): (&'a [ContactMeasurement], bool) = match self.sensing.as_mut() {
            None => (input.contacts, false),
            Some(s) => match s.read(&self.model, &mut self.data, input, &self.watchdog)? {
                Sensed::Taring => (&[], true),
                Sensed::Force(m) => {
                    sensed[0] = m;
                    (&sensed[..], false)
                }
                Sensed::Hold(reason) => {
                    self.watchdog.raise(input.t, reason);
                    (&[], false)
                }
            },
        };
        if let Some(limit) = self.watchdog.settings.force_limit {
            if let Some(c) = contacts.iter().find(|c| c.normal_force > limit) {
                self.watchdog.raise(
                    input.t,
                    HoldReason::ForceLimit {
                        contact: c.contact,
                        force: c.normal_force,
                    },
                );
            }
        }
        Ok((contacts, taring))
    }

    /// The torque-rate limit on the command, against the previous command
    /// `τ_p` (a state, whose rate it writes); on the first tick against the
    /// gravity torque at the measured `q`, what an arm holding itself
    /// already applies.
    fn shape(
        &mut self,
        layout: Layout,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let Some(limit) = self.torque_rate else {
            return Ok(());
        };
        let at = layout.previous();
        let previous = &state[at.clone()];
        let first = state[layout.started()] < 0.5;
        let hit = if first {
            let g = crate::dynamics::gravity_torques(&self.model, &mut self.data, input.q)?;
            limit.apply(g.as_slice(), tau)
        } else {
            limit.apply(previous, tau)
        };
        if hit {
            self.torque_rate_hits += 1;
        }
        for ((r, t), p) in state_rate[at].iter_mut().zip(tau.iter()).zip(previous) {
            *r = (t - p) / limit.period;
        }
        state_rate[layout.started()] = if first { 1.0 / limit.period } else { 0.0 };
        Ok(())
    }

    /// The path sample at `l` and the inner loop's reference:
    /// `x_d = g(l)`, `ẋ_d = g′(l) l̇`, `ẍ_d = g″(l) l̇²`, or its directional
    /// form ([`DelayMode::Directional`]).
    #[inline]
    /// The reference at time `t` from the path's point `g` at the delayed
    /// path variable `l` and, when already sampled, its point at the plan's
    /// own clock `t − t₀` (`on_time`).
    fn reference(
        &self,
        t: f64,
        (l, g): (f64, &PathPoint),
        on_time: Option<PathPoint>,
        ldot: f64,
    ) -> TaskReference {
        match self.mode {
            DelayMode::Scalar => TaskReference {
                position: g.position,
                rotation: g.rotation,
                velocity: g.velocity * ldot,
                angular_velocity: g.angular_velocity * ldot,
                acceleration: g.acceleration * (ldot * ldot),
                angular_acceleration: g.angular_acceleration * (ldot * ldot),
            },
            DelayMode::Directional { normal } => {
                let on = on_time.unwrap_or_else(|| self.path.sample(t - self.start_time));
                directional(&on, g, ldot, &normal)
            }
            DelayMode::SurfaceNormal => {
                let split = self.path.split(t - self.start_time, l, ldot).unwrap_or(*g);
                TaskReference {
                    position: split.position,
                    rotation: split.rotation,
                    velocity: split.velocity,
                    angular_velocity: split.angular_velocity,
                    acceleration: split.acceleration,
                    angular_acceleration: split.angular_acceleration,
                }
            }
        }
    }

    /// The torque limiter's part of a tick: `∂τ/∂ṙ` when the torques set
    /// the path rate, `M⁻¹` and `h`, then the QP. `inner` is what the inner
    /// loop was given, `state` the whole controller state, and `at` the path
    /// sample and whether the torque limits set the path rate.
    fn limit(
        &mut self,
        inner: &InnerInput,
        state: &[f64],
        at: (&PathPoint, bool),
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let (g, binding) = at;
        let own = self.layout().own();
        let Some(lim) = self.limiter.as_mut() else {
            return Ok(());
        };
        lim.tau0.copy_from(tau);
        if binding {
            // ∂τ/∂ṙ: the inner loop again with the reference accelerated by g′(l)·1.
            let mut shifted = *inner.reference;
            shifted.acceleration += g.velocity;
            shifted.angular_acceleration += g.angular_velocity;
            let again = InnerInput {
                reference: &shifted,
                ..*inner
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
        let computed = self.inner.leaves_mass_matrix_and_bias();
        lim.load_dynamics(&self.model, &mut self.data, inner.q, inner.v, computed)?;
        let timing = if lim.timing {
            let (rest, timing_rates) = state_rate.split_at_mut(Layout::TORQUE_DELAY);
            Some(Timing {
                r: state[Layout::PATH_RATE],
                torque_delay: state[Layout::TORQUE_DELAY],
                rate_change: &mut rest[Layout::PATH_RATE],
                torque_delay_rate: &mut timing_rates[0],
            })
        } else {
            None
        };
        lim.solve(tau, timing, (inner.q, inner.v));
        Ok(())
    }
}

/// The directional reference: the on-time sample `on` along the surface,
/// the delayed sample `g` along the unit normal `n`; the orientation
/// follows the on-time path.
#[inline]
fn directional(on: &PathPoint, g: &PathPoint, ldot: f64, n: &Vector3<f64>) -> TaskReference {
    let along = |on_time: Vector3<f64>, delayed: Vector3<f64>| {
        on_time - n * n.dot(&on_time) + n * n.dot(&delayed)
    };
    TaskReference {
        position: along(on.position, g.position),
        rotation: on.rotation,
        velocity: along(on.velocity, g.velocity * ldot),
        angular_velocity: on.angular_velocity,
        acceleration: along(on.acceleration, g.acceleration * (ldot * ldot)),
        angular_acceleration: on.angular_acceleration,
    }
}

/// The reference held still: where it is, at zero velocity and acceleration.
fn held(r: &mut TaskReference) {
    r.velocity = Vector3::zeros();
    r.angular_velocity = Vector3::zeros();
    r.acceleration = Vector3::zeros();
    r.angular_acceleration = Vector3::zeros();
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
        if layout.rate_filtered {
            state[layout.rate()] = 1.0;
        }
        self.inner.initial_state(q, &mut state[own..]);
    }

    fn command_kind(&self) -> CommandKind {
        self.inner.command()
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

    fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        // The wrist sensor's Butterworth runs inside the tick.
        if let Some(s) = self.sensing.as_mut() {
            s.visit_state(f);
        }
    }
}

impl DrcController {
    /// Reference position of the last update (m).
    pub fn reference_position(&self) -> Vector3<f64> {
        self.signals.reference_position
    }
}

/// Why [`DrcController::set_law`] refused a law.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SetLawError {
    /// No contact has that measurement index.
    #[error("contact index {index} is out of range ({count} contacts configured)")]
    Index {
        /// The index given.
        index: usize,
        /// How many contacts the controller has.
        count: usize,
    },
    /// The law fails [`check_law`].
    #[error(transparent)]
    Law(#[from] super::LawError),
}
