//! Where the equilibrium is taken: the settling run, its verdict
//! ([`Settling`]), and Newton's refinement of the state it ends in (module
//! docs of [`super`]).

use super::*;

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
    let (theta, omega) = sim.motor_state();
    x.extend_from_slice(theta);
    x.extend_from_slice(omega);
    refine_from_run(cell, t, &x, false)
}

/// Newton from a simulated state `x = (q, q̇, z, θ, θ̇)` (with `T` in `z`;
/// the motors' `θ, θ̇` only with elastic joints) at `t`.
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
    let delay = cell.controller().delay_state();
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
pub(super) fn refine(
    mut cell: Cell,
    t: f64,
    guess: &[f64],
) -> Result<(Cell, Equilibrium), StabilityError> {
    let nv = cell.model().nv();
    let delay = cell.controller().delay_state();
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
