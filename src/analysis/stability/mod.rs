//! Stability of a scenario's DRC loop: the contact equilibrium, the
//! eigenvalues of the whole linearised closed loop (robot, contact, delay
//! and inner loop), and `α_max` by bracketing and bisection.
//!
//! The loop analysed is the continuous-time one (controller evaluated
//! continuously): `delayref stability --continuous`. On stiff contacts a
//! sampled controller is **not** close to it: the contact mode sits at
//! 100–300 Hz, where the zero-order hold, the control period, the filters
//! and the latency decide stability, and this analysis calls cells
//! stable that chatter (issue 20's table, `docs/stability/grid.md`). The
//! loop as it is sampled is [`crate::analysis::sampled`], `delayref
//! stability`'s default. Scaling α means scaling every configured law's α by the same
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
use crate::sim::{Observer, SimSample};

#[cfg(feature = "plot")]
mod plot;
mod report;
mod rigid;
mod settle;

#[cfg(feature = "plot")]
pub use plot::write_plots;

/// Without the `plot` feature: [`PlotError::no_plot_feature`](crate::plot::PlotError::no_plot_feature).
#[cfg(not(feature = "plot"))]
pub fn write_plots(
    _report: &StabilityReport,
    dir: &std::path::Path,
) -> Result<Vec<std::path::PathBuf>, crate::plot::PlotError> {
    Err(crate::plot::PlotError::no_plot_feature(dir))
}
pub use report::{EquilibriumJson, ReportJson};
pub use rigid::{rigid_contact_gains, RigidContactGain};
use settle::refine;
pub use settle::{
    equilibrium_after_run, final_equilibrium_real_part, settle, settle_judged, Settling,
    SETTLE_SPREAD, SETTLE_WINDOW,
};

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

/// Eigenvalues as `(re, im)` pairs.
pub type Spectrum = Vec<(f64, f64)>;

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
    let (joint, task_direction) = mode_shape(cell, &eq.q, &x);
    let mag = (re * re + im * im).sqrt();
    DominantMode {
        eigenvalue: [re, im.abs()],
        frequency_hz: im.abs() / (2.0 * std::f64::consts::PI),
        damping_ratio: if mag > 0.0 { -re / mag } else { 0.0 },
        joint,
        task_direction,
    }
}

/// Where a mode lives, from its eigenvector `x` (joint velocities or
/// positions first, `n_v` of them) at joint positions `q`: the joint that
/// moves most, and the tool's motion `J ẋ` of the phase-aligned real
/// part, normalised (`[vx vy vz wx wy wz]`, world; metres and radians
/// mixed as in the Jacobian). Shared by the continuous and the sampled
/// analyses.
pub(crate) fn mode_shape(cell: &Cell, q: &[f64], x: &DVector<Complex<f64>>) -> (String, [f64; 6]) {
    let model = cell.model();
    let nv = model.nv();
    let jmax = (0..nv)
        .fold((0, -1.0), |b, i| {
            if x[i].norm() > b.1 {
                (i, x[i].norm())
            } else {
                b
            }
        })
        .0;
    let phase = x[jmax].conj() / Complex::new(x[jmax].norm().max(1e-300), 0.0);
    let mut data = crate::Data::new(model);
    let mut jac = nalgebra::Matrix6xX::zeros(nv);
    let mut dir = nalgebra::Vector6::zeros();
    if crate::dynamics::forward_kinematics(model, &mut data, q).is_ok()
        && crate::dynamics::frame_jacobian(model, &data, cell.tool(), &mut jac).is_ok()
    {
        for c in 0..nv {
            dir += jac.column(c) * (x[c] * phase).re;
        }
    }
    let dir = dir
        .try_normalize(1e-300)
        .unwrap_or_else(nalgebra::Vector6::zeros);
    let joint = model
        .joint_names()
        .get(jmax)
        .map(|s| s.to_string())
        .unwrap_or_default();
    (joint, [dir[0], dir[1], dir[2], dir[3], dir[4], dir[5]])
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
// About 90 lines: settle, modes, scan, bracket and bisect are one
// sequence whose steps share the continuation state (the last equilibrium).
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
