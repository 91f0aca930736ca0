//! Stability of a scenario's DRC loop: the contact equilibrium, the
//! eigenvalues of the whole linearised closed loop (robot, contact, delay
//! and inner loop), and `α_max` by bracketing and bisection.
//!
//! The loop analysed is the continuous-time one (controller evaluated
//! continuously); a sampled controller at 1 kHz is close to it but not
//! identical. Scaling α means scaling every configured law's α by the same
//! factor; `alpha_max` is reported for the first law.
//!
//! Neutral modes (|λ| below 1e-6 s⁻¹), such as an undamped null-space
//! drift, do not decide stability here: they are listed but ignored.
//!
//! # Where the equilibrium is taken
//!
//! The cell is simulated (continuous control) and the state it settles in
//! is refined by Newton's method. The state is the one at the end of the
//! run when a contact is in touch then; otherwise the last state in which
//! one was (a surface removed before the run ends, as in the paper's
//! experiment); or the state at a time the caller names
//! ([`StabilityOptions::at`]).
//!
//! # Friction
//!
//! An equilibrium has `q̇ = 0`, where regularised Coulomb friction is
//! steepest (`μ F_n / v_ε` per m/s) and zero: the state a run settles in is
//! held by friction at a creep speed, and Newton on the frictional field
//! slides off to the frictionless equilibrium or stalls on a singular
//! step. So the analysis **freezes friction at its settled value**
//! ([`ContactModel::freeze_friction`](crate::contact::ContactModel::freeze_friction)):
//! each contact's friction force is held constant at what it was in the
//! settled state, and the linearisation sees it as a constant load. This
//! keeps the settled state an equilibrium and leaves the normal loop
//! (the one α acts on) exactly as it is; it ignores the tangential
//! stiffness of stick, which the normal-force bound does not depend on
//! to first order when the tangential and normal directions decouple (a
//! flat surface). Frictionless cells are unaffected (the frozen forces are
//! zero).

use nalgebra::Complex;
use nalgebra::{DMatrix, DVector};

use super::linearize::{eigenvalues, AnalysisError, DrcClosedLoop};
use crate::cell::{Cell, CellError};
use crate::control::Controller;
use crate::sim::{Observer, SimSample};

/// Why a stability analysis could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StabilityError {
    /// The cell could not be changed (α out of range).
    #[error(transparent)]
    Cell(#[from] CellError),
    /// A dynamics call failed (sizes).
    #[error(transparent)]
    Dynamics(#[from] crate::dynamics::DynamicsError),
    /// The settling simulation failed.
    #[error("the settling simulation failed: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// No contact is in touch at the end of the settling run.
    #[error("no contact is in touch at the equilibrium (t = {t} s): the DRC delay is inactive there, so α does not matter; lengthen the run or move the surface into the path")]
    NoContact {
        /// When the settling run ended.
        t: f64,
    },
    /// Newton's method did not find an equilibrium.
    #[error("no equilibrium found near the settled state ({0}); the loop may be oscillating or the contact intermittent")]
    NoEquilibrium(AnalysisError),
    /// The scenario has no delay law to scale.
    #[error("the scenario has no delay law, so there is no α to analyse")]
    NoLaw,
    /// The delay is not regulating where the run settles: `Σ c(F) < 1`, so
    /// the path still advances (or has ended) and the force is set by the
    /// path — its press depth or its end point — not by α. There is no DRC
    /// equilibrium to analyse.
    #[error("the delay is not regulating where the run settles: Σ c(F) = {total_rate:.4} < 1 at l = {path_variable:.4} s, so the force is set by the path (its press depth or its end), not by α (or the run ends before it settles); raise α, press deeper or run longer")]
    NotRegulating {
        /// Path variable at the settled state, s.
        path_variable: f64,
        /// `Σ c(F)` there.
        total_rate: f64,
    },
    /// `--at` names a time the run does not reach.
    #[error("the run ends at t = {end} s, before the requested time {at} s")]
    TimeNotReached {
        /// Requested time, s.
        at: f64,
        /// End of the run, s.
        end: f64,
    },
}

/// A closed-loop equilibrium in contact.
#[derive(Clone, Debug)]
pub struct Equilibrium {
    /// Time at which it is taken (inside every contact's time window), s.
    pub t: f64,
    /// State `(q, q̇, l, inner states)`.
    pub state: Vec<f64>,
    /// Joint positions, joint order.
    pub q: Vec<f64>,
    /// Path variable, s.
    pub path_variable: f64,
    /// Contacts in touch and their normal forces, N.
    pub forces: Vec<(String, f64)>,
}

/// The mode that decides stability.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DominantMode {
    /// Eigenvalue `[re, im]`, s⁻¹.
    pub eigenvalue: [f64; 2],
    /// Oscillation frequency `|im| / 2π`, Hz.
    pub frequency_hz: f64,
    /// Damping ratio `−re / |λ|`.
    pub damping_ratio: f64,
    /// The joint that moves most in the mode.
    pub joint: String,
    /// The tool's motion in the mode, `[vx vy vz wx wy wz]` (world,
    /// normalised; metres and radians mixed as in the Jacobian).
    pub task_direction: [f64; 6],
}

/// The analysis of one scenario.
#[derive(Clone, Debug)]
pub struct StabilityReport {
    /// The equilibrium at the configured α.
    pub equilibrium: Equilibrium,
    /// Its eigenvalues `(re, im)`, largest real part first.
    pub eigenvalues: Vec<(f64, f64)>,
    /// The configured α of the first law.
    pub alpha: f64,
    /// The largest stable α in the searched range (None: no bound found
    /// there, which says nothing about α outside it).
    pub alpha_max: Option<f64>,
    /// The α range searched, 1/(N·s).
    pub searched_range: (f64, f64),
    /// `1/α_max`: the smallest force the first law can regulate, N.
    pub min_force: Option<f64>,
    /// `α_max / α` (> 1: stable with that factor of margin).
    pub margin: Option<f64>,
    /// The dominant mode at the configured α.
    pub dominant_mode: DominantMode,
    /// `(α, largest real part)` along the search.
    pub curve: Vec<(f64, f64)>,
    /// The sampled-data loop through a rigid contact, per contact (see
    /// [`RigidContactGain`]).
    pub rigid_contact_gains: Vec<RigidContactGain>,
    /// Eigenvalues along the search (root locus), per α.
    pub locus: Vec<(f64, Vec<(f64, f64)>)>,
}

/// A [`StabilityReport`] as `delayref stability --json` prints it (and the
/// Python package's `Scenario.stability()` returns it).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReportJson {
    /// The equilibrium: `t`, `q`, `path_variable`, `forces` by contact.
    pub equilibrium: EquilibriumJson,
    /// Eigenvalues `[re, im]`, largest real part first, 1/s.
    pub eigenvalues: Vec<[f64; 2]>,
    /// The configured α of the first law.
    pub alpha: f64,
    /// The bound in the searched range (null: none there).
    pub alpha_max: Option<f64>,
    /// The α range searched, 1/(N·s): `alpha_max = null` means no bound in it.
    pub alpha_range: [f64; 2],
    /// `1/α_max`, N.
    pub min_force: Option<f64>,
    /// `α_max / α`.
    pub margin: Option<f64>,
    /// The dominant mode.
    pub dominant_mode: DominantMode,
    /// `[α, max Re λ]` along the search.
    pub curve: Vec<[f64; 2]>,
    /// `|∂F_{k+1}/∂F_k|` through a contact that answers within a tick,
    /// sliding and sticking, per contact: above 1 the loop chatters there.
    pub rigid_contact_gains: Vec<RigidContactGain>,
}

/// The equilibrium part of [`ReportJson`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct EquilibriumJson {
    /// s.
    pub t: f64,
    /// Joint positions.
    pub q: Vec<f64>,
    /// s.
    pub path_variable: f64,
    /// Normal force by contact, N.
    pub forces: std::collections::BTreeMap<String, f64>,
}

impl From<&StabilityReport> for ReportJson {
    fn from(r: &StabilityReport) -> Self {
        Self {
            equilibrium: EquilibriumJson {
                t: r.equilibrium.t,
                q: r.equilibrium.q.clone(),
                path_variable: r.equilibrium.path_variable,
                forces: r.equilibrium.forces.iter().cloned().collect(),
            },
            eigenvalues: r.eigenvalues.iter().map(|(a, b)| [*a, *b]).collect(),
            alpha: r.alpha,
            alpha_max: r.alpha_max,
            alpha_range: [r.searched_range.0, r.searched_range.1],
            min_force: r.min_force,
            margin: r.margin,
            dominant_mode: r.dominant_mode.clone(),
            curve: r.curve.iter().map(|(a, b)| [*a, *b]).collect(),
            rigid_contact_gains: r.rigid_contact_gains.clone(),
        }
    }
}

/// Options of [`analyze`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityOptions {
    /// α range searched for the bound (of the first law), 1/(N·s).
    /// Default: from α/100 to 100 α.
    pub alpha_range: Option<(f64, f64)>,
    /// Points of the bracketing scan (log-spaced). Default 24.
    pub scan_points: usize,
    /// Relative tolerance of the bisection. Default 1e-7.
    pub tolerance: f64,
    /// Take the equilibrium from the state at this time, s (default: the
    /// end of the run, or the last state in contact).
    pub at: Option<f64>,
}

impl Default for StabilityOptions {
    fn default() -> Self {
        Self {
            alpha_range: None,
            scan_points: 24,
            tolerance: 1e-7,
            at: None,
        }
    }
}

impl StabilityOptions {
    /// The α range searched for a first law of gain `alpha0`.
    pub fn range(&self, alpha0: f64) -> (f64, f64) {
        self.alpha_range.unwrap_or((alpha0 / 100.0, alpha0 * 100.0))
    }
}

const NEUTRAL: f64 = 1e-6;

/// The largest real part among the non-neutral eigenvalues.
pub fn deciding_real_part(ev: &[(f64, f64)]) -> f64 {
    ev.iter()
        .filter(|(re, im)| (re * re + im * im).sqrt() > NEUTRAL)
        .map(|e| e.0)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Fraction of a settling run, at its end, over which [`Settling`] judges it.
pub const SETTLE_WINDOW: f64 = 0.2;
/// Largest force spread over the window, as a fraction of the first law's
/// equilibrium force, of a run that settles.
pub const SETTLE_SPREAD: f64 = 0.02;

/// How a settling run ended, judged on the first law's contact over the
/// last [`SETTLE_WINDOW`] of the run: it **settles** when that contact
/// stays in touch throughout and its normal force moves by at most
/// [`SETTLE_SPREAD`] of the law's equilibrium force (1/α for `c = αF`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settling {
    /// Whether the run settles (false also when it diverged).
    pub settled: bool,
    /// Largest minus smallest normal force over the window, N.
    pub force_spread: f64,
    /// `Σ c(F)` at the end of the run.
    pub total_rate: f64,
}

/// A state of a run: `(t, q, q̇, z)`.
#[derive(Clone, Debug, Default)]
struct Snapshot {
    t: f64,
    x: Vec<f64>,
}

/// Keeps the last state in contact and the state at a requested time, and
/// judges the run ([`Settling`]).
struct SettleObserver {
    at: Option<f64>,
    at_state: Option<Snapshot>,
    last_contact: Option<Snapshot>,
    end: f64,
    /// Contact index of the first law, and the window start, s.
    judged: Option<usize>,
    window_start: f64,
    window: (f64, f64, bool),
    last_forces: Vec<f64>,
}

impl SettleObserver {
    fn new(cell: &Cell, at: Option<f64>) -> Self {
        let judged = cell
            .laws()
            .first()
            .and_then(|(n, _)| cell.contact_names().iter().position(|c| c == n));
        let duration = cell.simulator().settings().duration;
        Self {
            at,
            at_state: None,
            last_contact: None,
            end: 0.0,
            judged,
            window_start: cell.simulator().time() + (1.0 - SETTLE_WINDOW) * duration,
            window: (f64::INFINITY, f64::NEG_INFINITY, true),
            last_forces: Vec::new(),
        }
    }

    fn settling(&self, cell: &Cell, finished: bool) -> Settling {
        let total_rate = self
            .last_forces
            .iter()
            .enumerate()
            .filter_map(|(k, f)| cell.controller().law(k).map(|l| l.rate(*f)))
            .sum();
        let f_eq = cell
            .laws()
            .first()
            .and_then(|(_, l)| l.build().ok())
            .and_then(|l| l.equilibrium_force(1.0));
        let (lo, hi, touching) = self.window;
        let spread = hi - lo;
        let settled = finished
            && touching
            && spread.is_finite()
            && f_eq.is_some_and(|f| spread <= SETTLE_SPREAD * f);
        Settling {
            settled,
            force_spread: spread,
            total_rate,
        }
    }
}

impl SettleObserver {
    fn keep(s: &SimSample, slot: &mut Option<Snapshot>) {
        let snap = slot.get_or_insert_with(Snapshot::default);
        snap.t = s.t;
        snap.x.clear();
        snap.x.extend_from_slice(s.q);
        snap.x.extend_from_slice(s.v);
        snap.x.extend_from_slice(s.controller_state);
    }
}

impl Observer for SettleObserver {
    fn observe(&mut self, s: &SimSample) {
        self.end = s.t;
        self.last_forces.clear();
        self.last_forces.extend(
            s.contacts
                .iter()
                .map(|c| if c.active { c.normal_force } else { 0.0 }),
        );
        if let Some(k) = self.judged {
            if s.t >= self.window_start {
                let f = s.contacts.get(k).map_or(0.0, |c| c.normal_force);
                let w = &mut self.window;
                w.0 = w.0.min(f);
                w.1 = w.1.max(f);
                w.2 &= f > 0.0;
            }
        }
        if s.contacts.iter().any(|c| c.active && c.normal_force > 0.0) {
            Self::keep(s, &mut self.last_contact);
        }
        if let Some(at) = self.at {
            if self.at_state.is_none() && s.t >= at {
                Self::keep(s, &mut self.at_state);
            }
        }
    }
}

/// Simulates a copy of `cell` (continuous control) and refines the state
/// it settles in by Newton (see the module docs for which state); returns
/// the copy too, with friction frozen, for linearisation.
pub fn settle(cell: &Cell, at: Option<f64>) -> Result<(Cell, Equilibrium), StabilityError> {
    settle_judged(cell, at).0
}

/// [`settle`], and how the settling run ended.
pub fn settle_judged(
    cell: &Cell,
    at: Option<f64>,
) -> (Result<(Cell, Equilibrium), StabilityError>, Settling) {
    let mut cell = cell.clone().with_continuous_control();
    if let Err(e) = cell.reset() {
        let none = SettleObserver::new(&cell, at).settling(&cell, false);
        return (Err(e.into()), none);
    }
    let mut obs = SettleObserver::new(&cell, at);
    let (sim, controller) = cell.parts_mut();
    let ran = sim.run(controller, &mut obs);
    let verdict = obs.settling(&cell, ran.is_ok());
    let r = ran
        .map_err(StabilityError::from)
        .and_then(|()| equilibrium_from(cell, obs, at, verdict.settled));
    (r, verdict)
}

fn equilibrium_from(
    cell: Cell,
    obs: SettleObserver,
    at: Option<f64>,
    settled: bool,
) -> Result<(Cell, Equilibrium), StabilityError> {
    let snap = match at {
        Some(at) => obs
            .at_state
            .ok_or(StabilityError::TimeNotReached { at, end: obs.end })?,
        None => obs
            .last_contact
            .ok_or(StabilityError::NoContact { t: obs.end })?,
    };
    refine_from_run(cell, snap.t, &snap.x, settled)
}

/// The largest real part of the linearised closed loop at the state a run
/// of `cell` ends in, when it ends in contact and an equilibrium is found
/// there (None otherwise): positive means the configured α is above
/// α_max at that equilibrium. What `delayref run` warns about.
pub fn final_equilibrium_real_part(cell: Cell) -> Option<f64> {
    let (mut cell, eq) = equilibrium_after_run(cell, false).ok()?;
    let (_, ev) = linearize_at(&mut cell, &eq).ok()?;
    Some(deciding_real_part(&ev))
}

/// The equilibrium near the state a finished run left the cell in (Newton
/// from it), with the cell for linearisation. With `require_contact`, a
/// run that ends out of contact is [`StabilityError::NoContact`] at once;
/// without, Newton is tried anyway (an oscillating loop may have just lost
/// contact) and the equilibrium it finds must be in contact.
pub fn equilibrium_after_run(
    cell: Cell,
    require_contact: bool,
) -> Result<(Cell, Equilibrium), StabilityError> {
    let sim = cell.simulator();
    let t = sim.time();
    if require_contact
        && !sim
            .contacts()
            .states()
            .iter()
            .any(|s| s.active && s.normal_force > 0.0)
    {
        return Err(StabilityError::NoContact { t });
    }
    let mut x: Vec<f64> = sim.q().to_vec();
    x.extend_from_slice(sim.v());
    x.extend_from_slice(sim.controller_state());
    refine_from_run(cell, t, &x, false)
}

/// Newton from a simulated state `x = (q, q̇, z)` (with `T` in `z`) at `t`.
/// With `settled` (the run's force is steady at its end, [`Settling`]), a
/// state clearly short of `Σc = 1` is not regulating and Newton is not
/// tried; an oscillating run's last instant says nothing, so Newton is.
fn refine_from_run(
    cell: Cell,
    t: f64,
    x: &[f64],
    settled: bool,
) -> Result<(Cell, Equilibrium), StabilityError> {
    let nv = cell.model().nv();
    let delay = cell
        .controller()
        .delay_state()
        .ok_or(StabilityError::NoLaw)?;
    let mut guess = x.to_vec();
    // The simulation holds the delay T; the autonomous coordinates hold l = t − t₀ − T.
    guess[2 * nv + delay.index] = t - delay.start_time - x[2 * nv + delay.index];
    let l = guess[2 * nv + delay.index];
    let mut probe = cell.clone();
    // Past the path's end, or settled clearly short of Σc = 1
    // (l̇ = 1 − Σc > 5 %), the state is no DRC equilibrium and Newton is
    // not tried.
    if l >= cell.path_duration() {
        check_regulating(&mut probe, t, x, l, 1e-3)?;
    } else if settled {
        check_regulating(&mut probe, t, x, l, NOT_REGULATING_MARGIN)?;
    }
    match refine(cell, t, &guess) {
        Ok(r) => Ok(r),
        Err(e @ StabilityError::NoEquilibrium(_)) => {
            check_regulating(&mut probe, t, x, l, 1e-3)?;
            Err(e)
        }
        Err(e) => Err(e),
    }
}

/// A settled state past the path's end with `Σ c < 1` is not a DRC
/// equilibrium (the delay does not regulate there).
/// `1 − Σc` at a settled state above which the delay is taken as not
/// regulating without trying Newton: the path still advances at more than
/// 5 % of its planned rate there.
const NOT_REGULATING_MARGIN: f64 = 0.05;

/// [`StabilityError::NotRegulating`] when `Σ c(F) < 1 − margin` at state `x`.
fn check_regulating(
    cell: &mut Cell,
    t: f64,
    x: &[f64],
    l: f64,
    margin: f64,
) -> Result<(), StabilityError> {
    let mut xdot = vec![0.0; x.len()];
    let (sim, controller) = cell.parts_mut();
    sim.contacts_mut().unfreeze_friction();
    sim.closed_loop_derivative(controller, t, x, &mut xdot)?;
    let states = cell.simulator().contacts().states();
    let mut total = 0.0;
    for (k, s) in states.iter().enumerate() {
        if let Some(law) = cell.controller().law(k) {
            if s.active {
                total += law.rate(s.normal_force);
            }
        }
    }
    if total < 1.0 - margin {
        return Err(StabilityError::NotRegulating {
            path_variable: l,
            total_rate: total,
        });
    }
    Ok(())
}

/// Newton from `guess` (autonomous coordinates) at time `t`, with friction
/// frozen at its value at `guess`; checks that some contact carries load
/// at the equilibrium.
fn refine(mut cell: Cell, t: f64, guess: &[f64]) -> Result<(Cell, Equilibrium), StabilityError> {
    let nv = cell.model().nv();
    let delay = cell
        .controller()
        .delay_state()
        .ok_or(StabilityError::NoLaw)?;
    let to_sim = |w: &[f64]| {
        let mut x = w.to_vec();
        x[2 * nv + delay.index] = t - delay.start_time - w[2 * nv + delay.index];
        x
    };
    let mut xdot = vec![0.0; guess.len()];
    {
        let (sim, controller) = cell.parts_mut();
        sim.contacts_mut().unfreeze_friction();
        sim.closed_loop_derivative(controller, t, &to_sim(guess), &mut xdot)?;
        sim.contacts_mut().freeze_friction();
    }
    let w = {
        let (sim, controller) = cell.parts_mut();
        let mut lin =
            DrcClosedLoop::new(sim, controller, t).map_err(StabilityError::NoEquilibrium)?;
        lin.equilibrium(guess, 1e-9)
            .map_err(StabilityError::NoEquilibrium)?
    };
    // Contact forces at the equilibrium.
    {
        let (sim, controller) = cell.parts_mut();
        sim.closed_loop_derivative(controller, t, &to_sim(&w), &mut xdot)?;
    }
    let forces: Vec<(String, f64)> = cell
        .simulator()
        .contacts()
        .states()
        .iter()
        .zip(cell.contact_names())
        .filter(|(s, _)| s.active && s.normal_force > 0.0)
        .map(|(s, n)| (n.clone(), s.normal_force))
        .collect();
    if forces.is_empty() {
        return Err(StabilityError::NoContact { t });
    }
    let eq = Equilibrium {
        t,
        q: w[..nv].to_vec(),
        path_variable: w[2 * nv + delay.index],
        state: w,
        forces,
    };
    Ok((cell, eq))
}

/// Eigenvalues as `(re, im)` pairs.
pub type Spectrum = Vec<(f64, f64)>;

/// The tick-to-tick loop of one contact's measured force through a contact
/// that answers the commanded torque within a control period, as a rigid
/// surface does (MuJoCo's contact does; delayref's penalty contact lags):
/// the force a rigid contact would need at the next tick, per newton more
/// measured now, `G = ∂F_{k+1}/∂F_k`. `|G| < 1` is the sampled-data
/// condition for no chatter; it does not depend on the control period.
///
/// With `A = J_p M⁻¹ J_pᵀ` at the contact point and `a = J_p M⁻¹ ∂τ/∂F`
/// (the controller's torque answer to the measured force, by finite
/// differences), a sliding contact (normal constraint only) gives
/// `G = −nᵀa / nᵀAn`, a sticking one (the point held in all three
/// directions) `G = −nᵀ A⁻¹ a`. For the operational-space loop pressing
/// along a path of normal speed `g′_n` this is `α k_d |g′_n| m_n` with
/// `m_n` the contact point's effective mass along `n`. A force filter
/// removes the direct dependence (`G = 0`): its lag is in the eigenvalues.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RigidContactGain {
    /// The contact.
    pub contact: String,
    /// `|G|` with the contact sliding (frictionless).
    pub sliding: f64,
    /// `|G|` with the contact sticking.
    pub sticking: f64,
}

/// [`RigidContactGain`] of every contact with a law in touch at `eq`.
pub fn rigid_contact_gains(
    cell: &Cell,
    eq: &Equilibrium,
) -> Result<Vec<RigidContactGain>, StabilityError> {
    use crate::control::{ControlInput, Controller};
    use nalgebra::{Matrix3, Vector3};
    let mut cell = cell.clone();
    let nv = cell.model().nv();
    let delay = cell
        .controller()
        .delay_state()
        .ok_or(StabilityError::NoLaw)?;
    let mut x = eq.state.clone();
    x[2 * nv + delay.index] = eq.t - delay.start_time - eq.state[2 * nv + delay.index];
    let mut xdot = vec![0.0; x.len()];
    {
        let (sim, controller) = cell.parts_mut();
        sim.closed_loop_derivative(controller, eq.t, &x, &mut xdot)?;
    }
    let model = cell.model().clone();
    let mut data = crate::Data::new(&model);
    let q = &x[..nv];
    let v = &x[nv..2 * nv];
    let z = x[2 * nv..].to_vec();
    let m = crate::dynamics::crba(&model, &mut data, q)?.clone();
    let chol = m
        .cholesky()
        .ok_or(StabilityError::NoEquilibrium(AnalysisError::Singular))?;
    let states = cell.simulator().contacts().states().to_vec();
    let mut measurements = Vec::new();
    cell.simulator().contacts().measurements(&mut measurements);
    let mut out = Vec::new();
    let mut jac = nalgebra::Matrix6xX::zeros(nv);
    for (k, s) in states.iter().enumerate() {
        if !(s.active && s.normal_force > 0.0) || cell.controller().law(k).is_none() {
            continue;
        }
        let Some(frame) = cell.simulator().contacts().contact_frame(k) else {
            continue;
        };
        crate::dynamics::forward_kinematics(&model, &mut data, q)?;
        let world = crate::dynamics::frame_placement(&model, &data, frame)?;
        let local = world.inverse_transform_point(&s.point);
        crate::dynamics::point_jacobian(&model, &data, frame, &local, &mut jac)?;
        let jp = jac.rows(0, 3).into_owned();
        let minv_jt = chol.solve(&jp.transpose());
        let a_mat: Matrix3<f64> = (&jp * &minv_jt).fixed_view::<3, 3>(0, 0).into_owned();
        // ∂τ/∂F by central differences of the controller.
        let h = 1e-4 * s.normal_force.max(1.0);
        let mut torque = |df: f64| -> Result<nalgebra::DVector<f64>, StabilityError> {
            let mut meas = measurements.clone();
            for mm in meas.iter_mut().filter(|mm| mm.contact == k) {
                mm.normal_force += df;
            }
            let mut tau = nalgebra::DVector::zeros(nv);
            let mut rate = vec![0.0; z.len()];
            let input = ControlInput {
                t: eq.t,
                q,
                v,
                contacts: &meas,
            };
            cell.controller_mut()
                .update(&input, &z, &mut tau, &mut rate)
                .map_err(|source| crate::sim::SimError::Control { t: eq.t, source })?;
            Ok(tau)
        };
        let dtau = (torque(h)? - torque(-h)?) / (2.0 * h);
        let a: Vector3<f64> = (&jp * chol.solve(&dtau)).fixed_rows::<3>(0).into_owned();
        let n = s.normal;
        let sliding = (n.dot(&a) / n.dot(&(a_mat * n))).abs();
        let sticking = a_mat
            .try_inverse()
            .map(|ai| n.dot(&(ai * a)).abs())
            .unwrap_or(f64::INFINITY);
        out.push(RigidContactGain {
            contact: cell.contact_names()[k].clone(),
            sliding,
            sticking,
        });
    }
    Ok(out)
}

/// Linearises at an equilibrium; returns the Jacobian and its eigenvalues.
pub fn linearize_at(
    cell: &mut Cell,
    eq: &Equilibrium,
) -> Result<(DMatrix<f64>, Spectrum), StabilityError> {
    let (sim, controller) = cell.parts_mut();
    let mut lin =
        DrcClosedLoop::new(sim, controller, eq.t).map_err(StabilityError::NoEquilibrium)?;
    let a = lin
        .linearize(&eq.state)
        .map_err(StabilityError::NoEquilibrium)?;
    let ev = eigenvalues(&a);
    Ok((a, ev))
}

/// The dominant (largest-real-part, non-neutral) mode: frequency, damping,
/// and where it lives (by inverse iteration for its eigenvector).
pub fn dominant_mode(
    cell: &mut Cell,
    eq: &Equilibrium,
    a: &DMatrix<f64>,
    ev: &[(f64, f64)],
) -> DominantMode {
    let nv = cell.model().nv();
    let (re, im) = ev
        .iter()
        .copied()
        .filter(|(re, im)| (re * re + im * im).sqrt() > NEUTRAL)
        .fold((f64::NEG_INFINITY, 0.0), |best, e| {
            if e.0 > best.0 {
                e
            } else {
                best
            }
        });
    let n = a.nrows();
    let lambda = Complex::new(re, im.abs());
    let shift = lambda + Complex::new(1e-9 * (1.0 + lambda.norm()), 1e-9 * (1.0 + lambda.norm()));
    let mut m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(a[(i, j)], 0.0));
    for k in 0..n {
        m[(k, k)] -= shift;
    }
    let mut x = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.3));
    if let Some(lu) = Some(m.lu()) {
        for _ in 0..3 {
            if let Some(y) = lu.solve(&x) {
                let norm = y.norm();
                if norm > 0.0 && norm.is_finite() {
                    x = y / Complex::new(norm, 0.0);
                }
            }
        }
    }
    let qpart: Vec<f64> = (0..nv).map(|i| x[i].norm()).collect();
    let jmax = qpart
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (i, v)| if *v > b.1 { (i, *v) } else { b })
        .0;
    // Tool motion of the mode: J (real part of the dominant q-direction, phase-aligned).
    let phase = x[jmax].conj() / Complex::new(x[jmax].norm().max(1e-300), 0.0);
    let dq: Vec<f64> = (0..nv).map(|i| (x[i] * phase).re).collect();
    let model = cell.model();
    let mut data = crate::Data::new(model);
    let mut jac = nalgebra::Matrix6xX::zeros(nv);
    let mut dir = nalgebra::Vector6::zeros();
    if crate::dynamics::forward_kinematics(model, &mut data, &eq.q).is_ok()
        && crate::dynamics::frame_jacobian(model, &data, cell.tool(), &mut jac).is_ok()
    {
        for (c, d) in dq.iter().enumerate() {
            dir += jac.column(c) * *d;
        }
    }
    let dir = dir
        .try_normalize(1e-300)
        .unwrap_or_else(nalgebra::Vector6::zeros);
    let mag = (re * re + im * im).sqrt();
    DominantMode {
        eigenvalue: [re, im.abs()],
        frequency_hz: im.abs() / (2.0 * std::f64::consts::PI),
        damping_ratio: if mag > 0.0 { -re / mag } else { 0.0 },
        joint: model
            .joint_names()
            .get(jmax)
            .map(|s| s.to_string())
            .unwrap_or_default(),
        task_direction: [dir[0], dir[1], dir[2], dir[3], dir[4], dir[5]],
    }
}

/// The largest deciding real part, the eigenvalues and the equilibrium at
/// law scale `scale`, continuing from an equilibrium `guess` of a nearby
/// cell (Newton only; a settling simulation when Newton fails).
pub fn evaluate(
    cell: &Cell,
    scale: f64,
    guess: &Equilibrium,
) -> Result<(f64, Spectrum, Equilibrium), StabilityError> {
    continue_from(cell, scale, guess).or_else(|_| {
        let mut scaled = cell.clone();
        scaled.scale_alphas(scale)?;
        let (mut cell, eq) = settle(&scaled, None)?;
        let (_, ev) = linearize_at(&mut cell, &eq)?;
        Ok((deciding_real_part(&ev), ev, eq))
    })
}

/// [`evaluate`] by Newton from `guess` only (no settling run).
pub fn continue_from(
    cell: &Cell,
    scale: f64,
    guess: &Equilibrium,
) -> Result<(f64, Spectrum, Equilibrium), StabilityError> {
    let mut scaled = cell.clone();
    scaled.scale_alphas(scale)?;
    let (mut cell, eq) = refine(scaled, guess.t, &guess.state)?;
    let (_, ev) = linearize_at(&mut cell, &eq)?;
    Ok((deciding_real_part(&ev), ev, eq))
}

/// The configured α of the cell's first law (`NoLaw` without one).
pub fn first_alpha(cell: &Cell) -> Result<f64, StabilityError> {
    let a = cell
        .laws()
        .first()
        .map(|(_, l)| l.alpha())
        .ok_or(StabilityError::NoLaw)?;
    if a.is_nan() || a <= 0.0 {
        return Err(StabilityError::NoLaw);
    }
    Ok(a)
}

/// The whole analysis of a cell (under continuous control, whatever its
/// own rate): equilibrium and modes at the configured α, and the bound by
/// a log-spaced scan then bisection. The cell itself is not changed.
pub fn analyze(cell: &Cell, options: &StabilityOptions) -> Result<StabilityReport, StabilityError> {
    let alpha0 = first_alpha(cell)?;
    let base = &cell.clone().with_continuous_control();
    let (mut cell, eq) = settle(base, options.at)?;
    let rigid_contact_gains = rigid_contact_gains(&cell, &eq)?;
    let (a, ev) = linearize_at(&mut cell, &eq)?;
    let dominant = dominant_mode(&mut cell, &eq, &a, &ev);
    let (lo, hi) = options.range(alpha0);
    let n = options.scan_points.max(2);
    let mut curve = Vec::new();
    let mut locus = Vec::new();
    let mut bracket: Option<usize> = None;
    // Scan upwards from the configured α and downwards, continuing the equilibrium.
    let grid: Vec<f64> = (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect();
    let start = grid.iter().position(|a| *a >= alpha0).unwrap_or(n - 1);
    let mut results: Vec<Option<(f64, Equilibrium)>> = vec![None; n];
    let mut scan = |k: usize,
                    guess: &Equilibrium,
                    results: &mut Vec<Option<(f64, Equilibrium)>>|
     -> Option<Equilibrium> {
        let (re, evs, e) = evaluate(base, grid[k] / alpha0, guess).ok()?;
        results[k] = Some((re, e.clone()));
        locus.push((grid[k], evs));
        Some(e)
    };
    // Upwards from the configured α, then downwards, continuing the equilibrium.
    let mut guess = eq.clone();
    for k in start..n {
        match scan(k, &guess, &mut results) {
            Some(e) => guess = e,
            None => break,
        }
    }
    guess = eq.clone();
    for k in (0..start).rev() {
        match scan(k, &guess, &mut results) {
            Some(e) => guess = e,
            None => break,
        }
    }
    for k in 0..n {
        if let Some((re, _)) = &results[k] {
            curve.push((grid[k], *re));
        }
    }
    for k in 1..n {
        if let (Some((a, _)), Some((b, _))) = (&results[k - 1], &results[k]) {
            if *a < 0.0 && *b >= 0.0 {
                bracket = Some(k);
                break;
            }
        }
    }
    let alpha_max = match bracket {
        None => None,
        Some(k) => {
            let (mut a, mut b) = (grid[k - 1], grid[k]);
            let mut g = results[k - 1]
                .as_ref()
                .map(|r| r.1.clone())
                .unwrap_or_else(|| eq.clone());
            while (b - a) / a > options.tolerance {
                let mid = 0.5 * (a + b);
                let (re, _, e) = evaluate(base, mid / alpha0, &g)?;
                g = e;
                if re < 0.0 {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            Some(0.5 * (a + b))
        }
    };
    locus.sort_by(|x, y| x.0.total_cmp(&y.0));
    Ok(StabilityReport {
        rigid_contact_gains,
        searched_range: (lo, hi),
        eigenvalues: ev,
        alpha: alpha0,
        min_force: alpha_max.map(|a| 1.0 / a),
        margin: alpha_max.map(|a| a / alpha0),
        alpha_max,
        dominant_mode: dominant,
        curve,
        locus,
        equilibrium: eq,
    })
}
