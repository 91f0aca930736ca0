//! Stability of a cell's loop **as it is sampled**: the map of one
//! control period, linearised at an operating point, its multipliers
//! `z`, `α_max` where the largest `|z|` reaches 1, and the added actuator
//! latency the loop tolerates. What `delayref stability` reports by
//! default; [`crate::analysis::stability`] is the continuous-time
//! analysis (`--continuous`).
//!
//! # The map
//!
//! The state `w` is everything the next control period depends on
//! ([`Simulator::visit_tick_state`](crate::sim::Simulator::visit_tick_state)):
//! `q`, `q̇`, the controller's states (the delay, the force and rate
//! filters, the search), the actuators' or the servo's delay lines and
//! filters, the wrist sensor's low-pass, latency line and held sample, and
//! the controller's own filter on the sensor (the Butterworth of
//! `[drc.sensor]`). A latency enters as a whole number of steps in those
//! lines, one state per control period and joint. `Φ(w)` is what the
//! simulator does from `w`: the control tick (contacts and sensor
//! measured, the command computed and held, zero-order), then the plant
//! integrated over the period in the simulator's own steps and substeps
//! with its integrator, and the controller's states advanced by their
//! explicit-Euler step. Nothing in it is modelled twice: the analysis and
//! the simulation run the same code, so where they disagree the cause is
//! the linearisation or the operating point, not a second model. Its
//! Jacobian comes from central differences (module `map`); its
//! eigenvalues, the multipliers `z`, decide stability: `|z| < 1` for every
//! non-neutral one ([`NEUTRAL_Z`]). Each is also given as the continuous
//! `s = ln z / period`, a frequency and a damping ratio. On a linear loop
//! (the paper's rig) with an accurate integrator, `Φ` is the exact
//! zero-order-hold discretisation of the continuous loop
//! (`tests/sampled_stability.rs`).
//!
//! When the sensor or the servo runs slower than the control loop, one
//! map spans the periods after which their phase repeats (at most 10), and
//! `z` is given per control period.
//!
//! # The operating point
//!
//! The cell is first simulated as configured (module `operating`), with
//! its noise left out (the actuators', the wrist sensor's, the joint
//! torques': [`Simulator::silence_noise`](crate::sim::Simulator::silence_noise),
//! and the report says so): noise disturbs the loop but is not part of
//! its dynamics, and a map that draws new noise each period has no fixed
//! point. A
//! polishing pass is not at rest: its chatter happens while the tool
//! slides, where friction's slope across the slip is `μF_n/|v|` and its
//! coupling to the normal force is `μ`, not the steep stick of a tool at
//! rest (`μF_n/v_ε`, which the continuous analysis has to freeze). So,
//! when the reference slides along the surface at mid-contact, the
//! operating point is **frozen-time sliding**: the path's clock is held at
//! a tick of steady sliding nearest the middle of the contact, the
//! surface moves under the tool at minus the pass's tangential velocity
//! ([`ContactModel::set_surface_velocities`](crate::contact::ContactModel::set_surface_velocities)),
//! and the map's fixed point (Newton) is the tool at rest pressing while
//! the surface slides: the steady pass seen from the tool. Friction is
//! linearised where it slides, the tangential motion is steady, and the
//! fixed point exists whether or not the loop is stable, so that `α_max`
//! can be found on either side of it. This is exact for a flat surface
//! and a straight pass as long as the arm's posture changes slowly
//! against the loop's modes (the Jacobians of the next few periods are
//! those of this one); a corner or a curved part is a different operating
//! point (`--at`). Where the reference does not slide (a press, the
//! paper's rig, a seated peg), the point is at rest: the last tick in
//! touch, as in the continuous analysis. The report names which.
//!
//! Where the map has no fixed point in touch (Newton fails: a limit cycle,
//! an intermittent contact), the report says so and gives the run's cycle
//! ([`LimitCycle`]) instead of multipliers. The cycle is also given where
//! the fixed point is stable but the run does not settle: a cycle that
//! coexists with a stable equilibrium, such as a stiff contact's first
//! impact bouncing on under the force loop, is beyond any linearisation,
//! and the report says that the run does not reach the fixed point rather
//! than hide it. `[drc.approach]` bounds that impact; with `regulate =
//! false` it leaves the law's own loop, whose α_max this analysis gives,
//! after the touch (`docs/stability/grid.md`: 10 of 95 grid cells hop
//! without it, 2 with it).
//!
//! # `α_max` and the latency margin
//!
//! Every law's α is scaled together (the first law's is reported), the
//! fixed point is continued by Newton along a log-spaced scan of
//! [`SampledOptions::scan_points`] from α/100 to 100 α, and the first
//! crossing of `|z|_max = 1` is bisected to [`SampledOptions::tolerance`].
//! The latency margin is the smallest whole number of control periods of
//! latency, added to the plant's, at which `|z|_max ≥ 1` (doubling, then
//! bisection, up to [`SampledOptions::latency_cap`]): the actuators'
//! latency, the fixed point continued along it; for a position-streaming
//! cell the servo's (`plant.servo.latency`, the targets' way to the servo),
//! each latency tried analysed from a run of its own (the servo's line and
//! smoothing filter do not continue from the last fixed point), so that
//! the margin costs a dozen analyses.
//!
//! Every map evaluation counts against [`SampledOptions::budget`], so no
//! input makes the analysis run unbounded ([`SampledError::Budget`]).
//!
//! # Files
//!
//! * this file: the options, the report, [`analyze`] and its per-point step;
//! * `map.rs`: [`TickMap`], the frozen-time period map, its Jacobian and
//!   Newton's method on it;
//! * `operating.rs`: the run, its operating points and its [`LimitCycle`];
//! * `fixed.rs`: the map at a point, the fixed point with its fallbacks,
//!   and whether it is the DRC's;
//! * `bound.rs`: `α_max` and the latency margin;
//! * `spectrum.rs`: [`Multiplier`]s and the dominant [`Mode`];
//! * `verify.rs`: `--verify` ([`verify`]).

mod bound;
mod fixed;
mod map;
mod operating;
mod spectrum;
mod verify;

pub use map::{FixedPoint, TickMap, NEWTON_ITERATIONS};
pub use operating::{LimitCycle, OperatingKind, SLIDING_SPEED};
pub use spectrum::{multipliers, spectral_radius, Mode, Multiplier, NEUTRAL_Z};
pub use verify::{verify, DecayCheck, RunCheck, Verification};

use serde::Serialize;

use crate::analysis::stability::{first_alpha, rigid_contact_gains, RigidContactGain};
use crate::analysis::trace::TraceStats;
use crate::cell::{Cell, CellError};
use bound::{alpha_bound, latency_margin, servo_latency_margin};
use fixed::{map_at, robust_fixed_point, total_rate, Linearized};
use operating::Run;

/// Why the sampled analysis could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SampledError {
    /// The cell could not be changed (α or the plant out of range).
    #[error(transparent)]
    Cell(#[from] CellError),
    /// A simulation step failed.
    #[error("the simulation failed: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// The scenario has no delay law.
    #[error("the scenario has no delay law, so there is no α to analyse")]
    NoLaw,
    /// The run never touches.
    #[error("no contact with a delay law is in touch in the run (it ends at t = {t} s): α does not matter; lengthen the run or move the surface into the path")]
    NoContact {
        /// The end of the run, s.
        t: f64,
    },
    /// `--at` names a time the run does not reach.
    #[error("the run ends at t = {end} s, before the requested time {at} s")]
    TimeNotReached {
        /// Requested time, s.
        at: f64,
        /// End of the run, s.
        end: f64,
    },
    /// The analysis used its evaluation budget.
    #[error("the analysis stopped after {evaluations} evaluations of the period map (its budget, SampledOptions::budget)")]
    Budget {
        /// Evaluations made.
        evaluations: u64,
    },
    /// The stability module failed (the rigid-contact gains).
    #[error(transparent)]
    Continuous(#[from] crate::analysis::stability::StabilityError),
}

/// Options of [`analyze`]; [`Default`] is the one source of their defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SampledOptions {
    /// α range searched, 1/(N·s) (default α/100 to 100 α).
    pub alpha_range: Option<(f64, f64)>,
    /// Points of the log-spaced scan. Default 13 (a factor 2.15 apart
    /// over the default range).
    pub scan_points: usize,
    /// Relative tolerance of the bisection. Default 1e-3.
    pub tolerance: f64,
    /// Take the operating point at this time, s (default: module docs).
    pub at: Option<f64>,
    /// Largest added latency tried, control periods. Default 40.
    pub latency_cap: usize,
    /// Most evaluations of the period map, over all the operating points.
    /// Default 1 000 000 (about a minute at a 0.1 ms step; the bundled
    /// polishing cell takes about 10 000).
    pub budget: u64,
}

impl Default for SampledOptions {
    fn default() -> Self {
        Self {
            alpha_range: None,
            scan_points: 13,
            tolerance: 1e-3,
            at: None,
            latency_cap: 40,
            budget: 1_000_000,
        }
    }
}

/// The operating point the map is linearised at.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatingPoint {
    /// Sliding or at rest.
    #[serde(flatten)]
    pub kind: OperatingKind,
    /// The frozen time `t*`, s.
    pub t: f64,
    /// The path variable at the fixed point, s.
    pub path_variable: f64,
    /// Joint positions at the fixed point, joint order.
    pub q: Vec<f64>,
    /// Normal forces in touch there, by contact, N.
    pub forces: Vec<(String, f64)>,
    /// Length of the map's state, and of the part it reads.
    pub states: [usize; 2],
    /// Control periods one map evaluation spans.
    pub periods_per_map: usize,
    /// `Σ c(F)` there: 1 where the delay regulates the force; below 1
    /// where the path presses less than the laws' force (or has ended)
    /// and sets the force itself, `l` drifting forward.
    pub total_rate: f64,
}

/// The latency margin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LatencyMargin {
    /// The least added latency (the actuators', or a servo's) at which
    /// `|z|_max ≥ 1`, control periods (None: stable up to [`SampledOptions::latency_cap`]; 0:
    /// unstable as configured).
    pub periods: Option<usize>,
    /// The same in seconds.
    pub seconds: Option<f64>,
    /// The largest latency tried, control periods.
    pub cap: usize,
    /// `|z|_max` at the margin (or at the cap).
    pub spectral_radius: f64,
}

/// The analysis at one operating point.
#[derive(Clone, Debug, Serialize)]
pub struct PointReport {
    /// The operating point (None: no fixed point in touch there).
    pub operating_point: Option<OperatingPoint>,
    /// Its tick's time in the run, s.
    pub t: f64,
    /// The multipliers at the configured α, largest `|z|` first.
    pub multipliers: Vec<Multiplier>,
    /// `|z|_max` over the non-neutral multipliers at the configured α.
    pub spectral_radius: Option<f64>,
    /// Whether the linearised loop is stable there at the configured α.
    pub stable: bool,
    /// The smallest α in the searched range where `|z|_max` reaches 1
    /// above a stable α (None: none there).
    pub alpha_max: Option<f64>,
    /// `[α, |z|_max]` along the scan and the bisection.
    pub curve: Vec<[f64; 2]>,
    /// The dominant mode at the configured α.
    pub dominant_mode: Option<Mode>,
    /// The latency margin (None: not computed, or no fixed point).
    pub latency_margin: Option<LatencyMargin>,
    /// The rigid-contact loop gains at the fixed point ([`RigidContactGain`]).
    pub rigid_contact_gains: Vec<RigidContactGain>,
}

/// The sampled analysis of a cell: every operating point, and the
/// verdict of the one that decides (the largest `|z|_max`; a point
/// without a fixed point decides first).
#[derive(Clone, Debug, Serialize)]
pub struct SampledReport {
    /// Always `"sampled"` (the continuous analysis says `"continuous"`).
    pub analysis: &'static str,
    /// The control period, s.
    pub period: f64,
    /// The configured α of the first law, 1/(N·s).
    pub alpha: f64,
    /// The α range searched.
    pub alpha_range: [f64; 2],
    /// Each operating point's analysis, in the run's order.
    pub points: Vec<PointReport>,
    /// The index in `points` of the deciding one.
    pub deciding: usize,
    /// Whether every point is stable at the configured α (false where one
    /// has no fixed point).
    pub stable: bool,
    /// The least `α_max` over the points (None: no bound at any).
    pub alpha_max: Option<f64>,
    /// `α_max / α`.
    pub margin: Option<f64>,
    /// The least latency margin over the points.
    pub latency_margin: Option<LatencyMargin>,
    /// The run's cycle over the last half of its contact, where a point
    /// has no fixed point in touch or the run does not settle. With
    /// `stable` true it is a cycle the run ends in although the fixed
    /// point is stable (an impact's bounce that sustains itself): the
    /// linearisation cannot see it, and the text says so.
    pub limit_cycle: Option<LimitCycle>,
    /// The run as configured, by issue 20's criterion ([`TraceStats`]).
    pub run: Option<TraceStats>,
    /// Whether the run settles by that criterion.
    pub run_settles: bool,
    /// The cell had noise (actuators, wrist sensor, joint torques): the
    /// run and the map are of the noise-free loop.
    pub noise_removed: bool,
    /// Map evaluations made.
    pub evaluations: u64,
}

impl SampledReport {
    /// The deciding point.
    pub fn decided(&self) -> &PointReport {
        &self.points[self.deciding]
    }
}

/// Simulates `cell` as configured and judges its first law's force trace
/// by issue 20's criterion: whether it settles ([`TraceStats::settles`],
/// false also when the run fails), and the figures (None: never in touch).
pub fn simulate_verdict(cell: &Cell) -> Result<(bool, Option<TraceStats>), SampledError> {
    let run = Run::simulate(cell, first_alpha_of(cell)?)?;
    Ok((
        run.failure.is_none() && run.stats.is_some_and(|s| s.settles()),
        run.stats,
    ))
}

/// The configured α of the cell's first law.
fn first_alpha_of(cell: &Cell) -> Result<f64, SampledError> {
    first_alpha(cell).map_err(|_| SampledError::NoLaw)
}

/// The whole sampled analysis of a cell (module docs). The cell is not changed.
pub fn analyze(cell: &Cell, options: &SampledOptions) -> Result<SampledReport, SampledError> {
    analyze_with(cell, options, true)
}

/// [`analyze`], with the α bound and the latency margin only when
/// `bounds` (a servo cell's margin analyses the cell again at each latency
/// it tries, without them).
fn analyze_with(
    cell: &Cell,
    options: &SampledOptions,
    bounds: bool,
) -> Result<SampledReport, SampledError> {
    let alpha0 = first_alpha_of(cell)?;
    let run = Run::simulate(cell, alpha0)?;
    let period = cell.simulator().control_period();
    let (lo, hi) = options
        .alpha_range
        .unwrap_or((alpha0 / 100.0, alpha0 * 100.0));
    let mut points = Vec::new();
    let mut evaluations = 0;
    for (i, kind) in run.points(options.at)? {
        let remaining = SampledOptions {
            budget: options.budget.saturating_sub(evaluations),
            ..*options
        };
        let (p, n) = analyze_point(&run, i, kind, alpha0, (lo, hi), &remaining, bounds)?;
        evaluations += n;
        points.push(p);
    }
    let key = |p: &PointReport| p.spectral_radius.unwrap_or(f64::INFINITY);
    let deciding = (0..points.len())
        .max_by(|&a, &b| key(&points[a]).total_cmp(&key(&points[b])))
        .unwrap_or(0);
    let alpha_max = points
        .iter()
        .filter_map(|p| p.alpha_max)
        .min_by(f64::total_cmp);
    let fixed = points.iter().all(|p| p.operating_point.is_some());
    let stable = fixed && points.iter().all(|p| p.stable);
    let latency_margin = if !bounds {
        None
    } else if cell.simulator().plant().servo.is_some() {
        let radius = points
            .iter()
            .filter_map(|p| p.spectral_radius)
            .fold(0.0, f64::max);
        let remaining = SampledOptions {
            budget: options.budget.saturating_sub(evaluations),
            ..*options
        };
        let (margin, n) = servo_latency_margin(cell, &remaining, stable, radius)?;
        evaluations += n;
        Some(margin)
    } else {
        points
            .iter()
            .filter_map(|p| p.latency_margin)
            .min_by_key(|m| m.periods.unwrap_or(usize::MAX))
    };
    let run_settles = run.stats.is_some_and(|s| s.settles()) && run.failure.is_none();
    Ok(SampledReport {
        analysis: "sampled",
        period,
        alpha: alpha0,
        alpha_range: [lo, hi],
        stable,
        alpha_max,
        margin: alpha_max.map(|a| a / alpha0),
        latency_margin,
        limit_cycle: if fixed && run_settles {
            None
        } else {
            run.limit_cycle()
        },
        run_settles,
        noise_removed: run.noise_removed,
        run: run.stats,
        points,
        deciding,
        evaluations,
    })
}

/// The analysis at the operating point of tick `i`; and the map
/// evaluations it made.
fn analyze_point(
    run: &Run,
    i: usize,
    kind: OperatingKind,
    alpha0: f64,
    (lo, hi): (f64, f64),
    options: &SampledOptions,
    bounds: bool,
) -> Result<(PointReport, u64), SampledError> {
    let (mut map, guess) = map_at(run, i, kind, options)?;
    let mut report = PointReport {
        operating_point: None,
        t: map.time(),
        multipliers: Vec::new(),
        spectral_radius: None,
        stable: false,
        alpha_max: None,
        curve: Vec::new(),
        dominant_mode: None,
        latency_margin: None,
        rigid_contact_gains: Vec::new(),
    };
    let Some(lin) = robust_fixed_point(&mut map, &guess)? else {
        return Ok((report, map.evaluations()));
    };
    let nv = map.base().model().nv();
    let q = lin.w[..nv].to_vec();
    report.operating_point = Some(operating_point(&mut map, &lin, kind));
    report.dominant_mode =
        spectrum::dominant_mode(map.base(), &q, &lin.a, &lin.multipliers, map.span());
    report.spectral_radius = Some(lin.radius);
    report.stable = lin.radius < 1.0;
    report.rigid_contact_gains = rigid_gains(&mut map, &lin.w).unwrap_or_default();
    if bounds {
        let (alpha_max, curve) = alpha_bound(&mut map, &lin, alpha0, (lo, hi), options)?;
        report.alpha_max = alpha_max;
        report.curve = curve;
        report.latency_margin = latency_margin(&mut map, &lin, options)?;
    }
    report.multipliers = lin.multipliers;
    Ok((report, map.evaluations()))
}

fn operating_point(map: &mut TickMap, lin: &Linearized, kind: OperatingKind) -> OperatingPoint {
    let nv = map.base().model().nv();
    let mut out = Vec::new();
    // The forces at the fixed point itself.
    let _ = map.apply(&lin.w, &mut out);
    let names = map.base().contact_names().to_vec();
    OperatingPoint {
        kind,
        t: map.time(),
        path_variable: lin.w[map.path_index()],
        q: lin.w[..nv].to_vec(),
        forces: map
            .forces()
            .iter()
            .map(|(k, f)| (names.get(*k).cloned().unwrap_or_default(), *f))
            .collect(),
        states: [lin.a.nrows(), spectrum::read_states(&lin.a).len()],
        periods_per_map: map.ticks(),
        total_rate: total_rate(map),
    }
}

/// The rigid-contact gains at the fixed point (the continuous module's
/// closed forms, at the map's state).
fn rigid_gains(map: &mut TickMap, w: &[f64]) -> Option<Vec<RigidContactGain>> {
    let mut cell = map.base().clone();
    let nv = cell.model().nv();
    let (sim, c) = cell.parts_mut();
    let mut x = w.to_vec();
    x[map.path_index()] = map.time() - c.delay_state().start_time - w[map.path_index()];
    sim.write_tick_state(c, &x);
    sim.run_tick(c).ok()?;
    let n = sim.state_len_for(c);
    let eq = crate::analysis::stability::Equilibrium {
        t: map.time(),
        state: w[..n].to_vec(),
        q: w[..nv].to_vec(),
        path_variable: w[map.path_index()],
        forces: Vec::new(),
    };
    rigid_contact_gains(&cell, &eq).ok()
}
