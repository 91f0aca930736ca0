//! [`DrcController`]: the DRC's stages ([`super::stage`]) in the order of
//! a tick, over the controller's own buffers.

use nalgebra::{DVector, Matrix3, Vector3};

use super::approach::{Approach, ApproachTick};
use super::filter::{ForceFilter, RateFilter};
use super::force_source::{self, Source};
use super::forces::{ContactDelay, Forces, Walk};
use super::limiter::Limiter;
use super::path_variable::{Delay, DelayState};
use super::reference::{held, Reference};
use super::safety::{HoldReason, Safety, TorqueRateLimit, Watchdog};
use super::search::{Search, SpiralSearch};
use super::stage::Placed;
use super::{check_law, DelayLaw, DelayMode, LAW_CHECK_FORCE};
use crate::control::{
    check_finite, CommandKind, ContactMeasurement, ControlError, ControlInput, Controller,
    ControllerSignals, InnerInput, InnerLoop, StreamLimitHits, TaskReference,
};
use crate::model::Model;
use crate::path::{Path, PathPoint};
use crate::Data;

/// What the DRC computed at its last update.
pub type DrcSignals = ControllerSignals;

/// The force-sensing buffer's value before a reading.
const NO_MEASUREMENT: ContactMeasurement = ContactMeasurement {
    contact: 0,
    normal_force: 0.0,
    normal: Vector3::new(0.0, 0.0, 0.0),
    point: Vector3::new(0.0, 0.0, 0.0),
    force: Vector3::new(0.0, 0.0, 0.0),
};

/// The path's pace in a tick ([`DrcController`]'s `pace`).
struct Pace {
    /// `l̇`.
    ldot: f64,
    /// The path rate the reference's velocity and acceleration use (the
    /// rate filter's, when on).
    ldot_reference: f64,
    /// Whether the torques set the path rate.
    torque_binds: bool,
    /// The hold clock `H`, s.
    held_time: f64,
    /// The plan's own clock `t − H − t₀`, s.
    on_time: f64,
    /// The path's point at the plan's own clock, when already sampled.
    on_time_point: Option<PathPoint>,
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
/// Internal state: `[T, the stages' blocks..., inner loop states...]`
/// ([`super::stage`]: the stages and the layout their blocks make).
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
/// drc.update(&ControlInput { t: 1.0, q: &[0.1], v: &[0.1], contacts: &touch, wrench: None, joint_torque: None }, &[0.0], &mut tau, &mut rate).unwrap();
/// assert_eq!(rate[0], 0.5); // Ṫ = αF
/// ```
#[derive(Clone, Debug)]
pub struct DrcController {
    pub(super) model: Model,
    pub(super) data: Data,
    /// The path, its start time and the delay mode.
    pub(super) reference: Reference,
    /// The path variable and delay: `T` and the laws.
    pub(super) delay: Delay,
    /// The torque limiter, when torque limits are on.
    pub(super) limiter: Option<Box<Limiter>>,
    /// Force sensing: the wrist sensor or the joint-torque estimate, when
    /// one is the force signal (else the exact contacts).
    pub(super) sensing: Option<Box<Source>>,
    /// The force stages in front of the laws.
    pub(super) stages: Vec<Placed>,
    /// The force filter, when on.
    pub(super) filter: Option<ForceFilter>,
    /// The rate filter, when on.
    pub(super) rate_filter: Option<RateFilter>,
    /// Safety: the watchdog, the hold clock and the torque-rate limit.
    pub(super) safety: Safety,
    /// The hole search, when set.
    pub(super) search: Option<Search>,
    /// The approach's slowdown, when set.
    pub(super) approach: Option<Approach>,
    /// The inner loop, and where its states start.
    pub(super) inner: Box<dyn InnerLoop>,
    pub(super) inner_start: usize,
    pub(super) signals: DrcSignals,
    /// The plan's own clock `t − t₀ − H` at the last tick: the recorded
    /// `planned` pose is the path there, sampled when the signals are
    /// asked for ([`Controller::signals`]), not in the tick.
    pub(super) plan_clock: f64,
    pub(super) last_tau: DVector<f64>,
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

impl DrcController {
    /// QP statistics, when the torque limits are enforced.
    pub fn qp_stats(&self) -> Option<crate::qp::QpStats> {
        self.limiter.as_ref().map(|l| l.qp().stats())
    }

    /// The fallback of the last tick, if the QP fell back.
    pub fn last_qp_fallback(&self) -> Option<crate::qp::Fallback> {
        self.limiter.as_ref().and_then(|l| l.last)
    }

    /// The force filter's time constant `τ = 1/(2π f_c)`, s, when the
    /// filter is on ([`DrcBuilder::force_filter`](super::DrcBuilder::force_filter)): `dF̄/dt = (F − F̄)/τ`,
    /// one state per contact (a contact left out of a tick's measurements
    /// reads 0). The equilibrium is unchanged (`F̄ = F` there); what changes
    /// is the loop from the measured force back to itself, which a contact
    /// whose force answers the commanded torque within a tick (a stiff,
    /// rigid-like surface, as in MuJoCo) closes without lag:
    /// `docs/validation.md` measures the chatter it causes and the 50 Hz
    /// cut-off that removes it.
    pub fn force_filter_time_constant(&self) -> Option<f64> {
        self.filter.as_ref().map(|f| f.tau)
    }

    /// The rate filter's time constant `τ = 1/(2π f_c)`, s, when it is on
    /// ([`DrcBuilder::rate_filter`](super::DrcBuilder::rate_filter); off by default). The path variable moves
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
        self.rate_filter.map(|f| f.tau)
    }

    /// Index of the rate filter's state `ρ̄` in the controller's state,
    /// when the filter is on.
    pub fn rate_filter_state(&self) -> Option<usize> {
        self.rate_filter.map(|f| f.block.start())
    }

    /// Where the delay `T` sits in the controller's state, and the path's
    /// start time: what the DRC's analysis ([`crate::analysis`]) reads.
    pub fn delay_state(&self) -> DelayState {
        DelayState {
            index: self.delay.block.start(),
            start_time: self.delay.start_time,
        }
    }

    /// Number of states before the inner loop's.
    fn own_states(&self) -> usize {
        self.inner_start
    }

    /// The delay mode.
    pub fn mode(&self) -> DelayMode {
        self.reference.mode
    }

    /// The path being tracked.
    pub fn path(&self) -> &dyn Path {
        self.reference.path.as_ref()
    }

    /// The law of contact `i`, if any.
    pub fn law(&self, i: usize) -> Option<&dyn DelayLaw> {
        self.delay.laws.get(i).and_then(|l| l.as_deref())
    }

    /// The signals of the last update as the tick wrote them, without the
    /// plan's own pose ([`Controller::signals`] samples the path for it;
    /// here `planned_*` are as the tick left them): for a caller that
    /// reads them every tick.
    pub fn tick_signals(&self) -> &DrcSignals {
        &self.signals
    }

    /// Each contact's force and delay rate `c(F)` at the last update, by
    /// contact index (the builder's contact order).
    pub fn contact_delays(&self) -> &[ContactDelay] {
        &self.delay.seen
    }

    /// Advances `state` over `dt` s in which the controller was not
    /// updated (its caller held: no valid measurement, or an operator's
    /// hold), holding the path where it was: the delay `T` and the hold
    /// clock `H` grow by `dt`, so that `l = t − t₀ − T` and the plan's own
    /// clock `t − t₀ − H` stay; every other state stays. The next update
    /// then goes on from the same reference.
    pub fn hold_over(&self, dt: f64, state: &mut [f64]) {
        if !(dt.is_finite() && dt > 0.0) || state.len() != self.state_len() {
            return;
        }
        state[self.delay.block.start()] += dt;
        if let Some(c) = &self.safety.clock {
            c.hold_over(dt, state);
        }
    }

    /// Back to the state of a new controller: no signals, a zero held
    /// torque, no QP fallback and cleared QP statistics.
    /// The watchdog is re-armed, the sensor's chain is as built (its tare
    /// to take again) and the safety counts are cleared.
    pub fn reset(&mut self) {
        self.signals = DrcSignals::default();
        self.delay.seen.fill(ContactDelay::default());
        self.plan_clock = 0.0;
        self.last_tau.fill(0.0);
        if let Some(l) = self.limiter.as_mut() {
            l.reset();
        }
        if let Some(s) = self.sensing.as_mut() {
            s.reset();
        }
        self.safety.watchdog.reset();
        if let Some(t) = self.safety.torque_rate.as_mut() {
            t.hits = 0;
        }
        self.inner.reset();
    }

    /// What the safety layer counted and decided since the run started.
    pub fn safety(&self) -> SafetyReport {
        SafetyReport {
            watchdog: self.safety.watchdog,
            torque_rate_hits: self.safety.torque_rate.as_ref().map_or(0, |t| t.hits),
            stream: self.inner.stream_hits(),
            tare_done: self.sensing.as_ref().is_none_or(|s| s.tare_done()),
        }
    }

    /// Whether any part of the safety layer is on: a sensor or a force
    /// estimate, a watchdog
    /// trigger, a torque-rate limit, a search (whose exhaustion holds the
    /// path) or a streaming inner loop.
    pub fn has_safety(&self) -> bool {
        self.sensing.is_some()
            || self.search.is_some()
            || self.safety.watchdog.settings != Default::default()
            || self.safety.torque_rate.is_some()
            || self.inner.stream_hits().is_some()
    }

    /// The sensor's processing chain, when the DRC has a sensor.
    pub fn force_chain(&self) -> Option<&crate::sensor_processing::ForceChain> {
        self.sensing
            .as_ref()
            .and_then(|s| s.wrist())
            .map(|s| s.chain())
    }

    /// The joint-torque force estimate's observer, when the DRC's force
    /// is estimated ([`DrcBuilder::force_estimate`](super::DrcBuilder::force_estimate)).
    pub fn force_observer(&self) -> Option<&crate::force_estimate::MomentumObserver> {
        self.sensing
            .as_ref()
            .and_then(|s| s.estimate())
            .map(|e| e.observer())
    }

    /// The torque-rate limit, when set.
    pub fn torque_rate_limit(&self) -> Option<TorqueRateLimit> {
        self.safety.torque_rate.as_ref().map(|t| t.limit)
    }

    /// The hole search, when set.
    pub fn spiral_search(&self) -> Option<&SpiralSearch> {
        self.search.as_ref().map(|s| &s.spiral)
    }

    /// Replaces the law of contact `i` (checked with [`check_law`]); `None`
    /// removes it. The controller's state layout does not change.
    pub fn set_law(&mut self, i: usize, law: Option<Box<dyn DelayLaw>>) -> Result<(), SetLawError> {
        let count = self.delay.laws.len();
        let slot = self
            .delay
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
        self.delay.start_time
    }

    /// Reference position of the last update (m).
    pub fn reference_position(&self) -> Vector3<f64> {
        self.signals.reference_position
    }

    fn check_inputs(&self, input: &ControlInput, state: &[f64]) -> Result<(), ControlError> {
        crate::control::check_values(input, state)?;
        let count = self.delay.laws.len();
        for c in input.contacts {
            if c.contact >= count {
                return Err(ControlError::UnknownContact {
                    index: c.contact,
                    count,
                });
            }
            check_finite("contact force", &[c.normal_force])?;
        }
        Ok(())
    }

    /// One tick, the stages in order ([`super::stage`]): the path variable,
    /// force sensing and the one walk over its contacts, the pace (the
    /// approach, the limiter's timing, the hold clock, the rate filter),
    /// the reference with the search's offset, the torques (the inner loop,
    /// the limiter, the torque-rate limit), the watchdog. Returns
    /// `Ṫ = 1 − l̇`.
    fn tick(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<f64, ControlError> {
        let pv = self.delay.at(state);
        let l = pv.path_variable(input.t);
        let mut sensed = [NO_MEASUREMENT];
        let (contacts, taring) = force_source::read(
            self.sensing.as_deref_mut(),
            (&self.model, &mut self.data, self.inner.as_mut()),
            input,
            &mut self.safety.watchdog,
            &mut sensed,
        )?;
        let forces = self.walk(input.t, contacts, state, state_rate);
        let hold = taring || self.safety.watchdog.holding();
        let g = self.reference.path.sample(l);
        let pace = self.pace((input.t, l, &g), &forces, hold, state, state_rate);
        let (reference, search_offset) =
            self.reference_at((input.t, l, &g), &pace, &forces, hold, state, state_rate);
        self.torques(
            input,
            &reference,
            (&g, pace.torque_binds),
            state,
            tau,
            state_rate,
        )?;
        let stalled = !hold
            && !self.reference.done(l, pace.on_time)
            && pace.ldot <= super::safety::STALLED_RATE;
        self.watch(input.t, stalled, &forces, l);
        let tool = self.inner.tool_placement();
        self.signals = DrcSignals {
            path_variable: l,
            delay: pv.delay(),
            delay_rate: 1.0 - pace.ldot,
            reference_position: reference.position,
            reference_velocity: reference.velocity,
            reference_rotation: reference.rotation,
            // The plan's pose: filled in by `signals`.
            planned_position: Vector3::zeros(),
            planned_rotation: Matrix3::identity(),
            tool_position: tool.translation,
            tool_rotation: tool.rotation,
            ik_residual: self.inner.ik_residual(),
            law_force: forces.law_force,
            path_held: hold,
            held_time: pace.held_time,
            search_offset,
        };
        self.plan_clock = pace.on_time;
        Ok(1.0 - pace.ldot)
    }

    /// The path's pace at `(t, l, g(l))`: the path rate is the smaller of
    /// what the contacts allow (`1 − Σc`, times the approach's factor) and
    /// what the torques allow (`r`, torque-aware timing; 1 without it),
    /// zero while the path is held; the hold clock's and the rate filter's
    /// rates are written.
    fn pace(
        &self,
        (t, l, g): (f64, f64, &PathPoint),
        forces: &Forces,
        hold: bool,
        state: &[f64],
        state_rate: &mut [f64],
    ) -> Pace {
        let mut on_time_point = None;
        let (slow_on, slow) = self.slowdown(t, (l, g), forces, hold, state, &mut on_time_point);
        let r = self
            .limiter
            .as_ref()
            .map_or(1.0, |lim| lim.path_rate(state));
        let force_ldot = (1.0 - forces.delay_rate) * slow;
        let ldot = if hold { 0.0 } else { force_ldot.min(r) };
        let held_time = self
            .safety
            .clock
            .map_or(0.0, |c| c.tick(hold, slow_on, state, state_rate));
        // The reference velocity sees the contacts' rate through the rate
        // filter when it is on; the torques' rate `r` and `l` itself not.
        let ldot_reference = match &self.rate_filter {
            Some(f) => f.reference_rate(
                (forces.delay_rate, slow, r),
                (hold, ldot),
                state,
                state_rate,
            ),
            None => ldot,
        };
        Pace {
            ldot,
            ldot_reference,
            torque_binds: !hold && r <= force_ldot,
            held_time,
            on_time: t - held_time - self.delay.start_time,
            on_time_point,
        }
    }

    /// The inner loop's reference at `(t, l, g(l))` with the search's
    /// offset (which it returns), held still while the path is held.
    fn reference_at(
        &mut self,
        (t, l, g): (f64, f64, &PathPoint),
        pace: &Pace,
        forces: &Forces,
        hold: bool,
        state: &[f64],
        state_rate: &mut [f64],
    ) -> (TaskReference, Vector3<f64>) {
        let mut reference = self.reference.at(
            pace.on_time,
            (l, g),
            pace.on_time_point,
            pace.ldot_reference,
        );
        let offset = self.search.as_ref().map_or(Vector3::zeros(), |s| {
            s.apply(
                (t, forces.search_rate, hold),
                (state, state_rate),
                &mut reference,
                &mut self.safety.watchdog,
            )
        });
        if hold {
            held(&mut reference);
        }
        (reference, offset)
    }

    /// The torques for `reference`: the inner loop, then the limiter (with
    /// the path's point `g` and whether the torques set the path rate) and
    /// the torque-rate limit, when they are on.
    fn torques(
        &mut self,
        input: &ControlInput,
        reference: &TaskReference,
        (g, torque_binds): (&PathPoint, bool),
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let own = self.inner_start;
        let inner = InnerInput {
            reference,
            q: input.q,
            v: input.v,
            state: &state[own..],
        };
        let rates = &mut state_rate[own..];
        self.inner
            .torque(&self.model, &mut self.data, &inner, tau, rates)?;
        if let Some(lim) = self.limiter.as_mut() {
            lim.apply(
                (&self.model, &mut self.data, self.inner.as_mut()),
                (&inner, own),
                (g, torque_binds),
                state,
                tau,
                state_rate,
            )?;
        }
        if let Some(t) = self.safety.torque_rate.as_mut() {
            let dynamics = (&self.model, &mut self.data);
            t.shape(dynamics, input.q, state, tau, state_rate)?;
        }
        Ok(())
    }

    /// The one walk over the contacts the laws see ([`super::forces`]),
    /// raising the watchdog's force limit.
    fn walk(
        &mut self,
        t: f64,
        contacts: &[ContactMeasurement],
        state: &[f64],
        state_rate: &mut [f64],
    ) -> Forces {
        let forces = Walk {
            laws: &self.delay.laws,
            seen: &mut self.delay.seen,
            stages: &mut self.stages,
            filter: self.filter.as_ref(),
            search: self.search.as_ref().map_or(&[], |s| &s.spiral.contacts),
            // The approach's touch is its own contact's force (a peg grazing
            // a wall on its way to the bottom does not end the bottom's
            // band); with a wrist sensor or an estimate, the one force it gives.
            touch: self
                .approach
                .as_ref()
                .filter(|_| self.sensing.is_none())
                .map(|a| a.contact),
            force_limit: self.safety.watchdog.settings.force_limit,
            unexpected: (
                &self.safety.unexpected,
                self.safety.watchdog.settings.unexpected_contact,
            ),
        }
        .run(t, contacts, state, state_rate);
        if let Some((contact, force)) = forces.over_limit {
            self.safety
                .watchdog
                .raise(t, HoldReason::ForceLimit { contact, force });
        }
        if let Some((contact, force)) = forces.unexpected {
            self.safety
                .watchdog
                .raise(t, HoldReason::UnexpectedContact { contact, force });
        }
        forces
    }

    /// The approach's factors of the plan's own clock and of the delayed
    /// path variable (1 and 1 without an approach, and while held).
    fn slowdown(
        &self,
        t: f64,
        at: (f64, &PathPoint),
        forces: &Forces,
        hold: bool,
        state: &[f64],
        on_time_point: &mut Option<PathPoint>,
    ) -> (f64, f64) {
        let (Some(a), Some(clock)) = (&self.approach, &self.safety.clock) else {
            return (1.0, 1.0);
        };
        if hold {
            return (1.0, 1.0);
        }
        let tick = ApproachTick {
            t,
            on_time: t - clock.held_time(state) - self.delay.start_time,
            at,
            touched: self.safety.watchdog.touched,
            tool_position: self.inner.tool_position(),
            touch_force: forces.touch_force,
        };
        a.factors(&tick, self.reference.path.as_ref(), on_time_point)
    }

    /// The watchdog's end of a tick: the jam (`stalled`: stopped by force
    /// with the plan not done), the no-contact band, the IK residual.
    fn watch(&mut self, t: f64, stalled: bool, forces: &Forces, l: f64) {
        let tool = self.inner.tool_position();
        self.safety
            .watchdog
            .watch_stall(t, stalled, forces.law_force, &tool, l);
        self.safety
            .watchdog
            .watch_contact(t, forces.touch_force, &tool, l);
        if let Some(limit) = self.safety.watchdog.settings.ik_residual {
            let residual = self.inner.ik_residual();
            if residual > limit || residual.is_nan() {
                self.safety
                    .watchdog
                    .raise(t, HoldReason::IkResidual { residual });
            }
        }
    }
}

impl Controller for DrcController {
    fn state_len(&self) -> usize {
        self.own_states() + self.inner.state_len()
    }

    fn initial_state(&self, q: &[f64], state: &mut [f64]) {
        let own = self.own_states();
        state[..own].fill(0.0);
        if let Some(lim) = &self.limiter {
            lim.initial_state(state);
        }
        if let Some(f) = &self.rate_filter {
            f.initial_state(state);
        }
        for p in &self.stages {
            p.stage.initial_state(p.block.of_mut(state));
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
                self.delay.set_rate(rate, state_rate);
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

    /// The last tick's signals, with the plan's own pose at its clock
    /// sampled now (one path sample, kept out of the tick).
    fn signals(&self) -> ControllerSignals {
        let planned = self.reference.path.sample(self.plan_clock);
        ControllerSignals {
            planned_position: planned.position,
            planned_rotation: planned.rotation,
            ..self.signals
        }
    }

    fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        // The wrist sensor's Butterworth and the estimate's observer run
        // inside the tick.
        if let Some(s) = self.sensing.as_mut() {
            s.visit_state(f);
        }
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
