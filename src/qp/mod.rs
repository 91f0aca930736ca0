//! Torque limits as a quadratic programme, solved every control tick with
//! Clarabel.
//!
//! # Formulation
//!
//! Decision variables `x = (τ, ṙ)`: the joint torques and, with
//! torque-aware path timing, the rate of change `ṙ` of the path rate (the
//! "path acceleration" `l̈` when no contact delays the path). The inner
//! loop's torque is affine in the path acceleration,
//! `τ_des(ṙ) = τ₀ + τ₁ ṙ`, and the objective is Gauss's principle of least
//! constraint around it plus a pull of `ṙ` towards a catch-up law:
//!
//! `min ½ (τ − τ₀ − τ₁ ṙ)ᵀ M⁻¹ (τ − τ₀ − τ₁ ṙ) + ½ w (ṙ − ṙ_des)²`
//!
//! i.e. the joint-acceleration error weighted by the mass matrix (the
//! kinetic-energy metric). Constraints: `τ_min ≤ τ ≤ τ_max` (simple
//! bounds — the reason τ is the variable), optional joint-acceleration
//! bounds `a_min ≤ M⁻¹ (τ − h) ≤ a_max`, and `ṙ_min ≤ ṙ ≤ ṙ_max`.
//! When no limit is active the optimum is `τ = τ₀` exactly.
//!
//! # Real-time shape
//!
//! The solver is built once with a fixed sparsity pattern (dense upper
//! triangle of `P`, dense constraint block, explicit zeros kept) and
//! presolve off; every tick only the values are updated in place
//! (`update_P`, `update_q`, `update_A`, `update_b`). When the solver does
//! not return `Solved` within its iteration limit (and its wall-clock
//! deadline, when one is set; `AlmostSolved` is not accepted), or an input
//! is not finite, the command falls back to the unconstrained torque
//! clamped to the limits, and the fallback is counted.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;

/// How a tick's solve is cut short.
///
/// A simulation wants [`Deadline::Iterations`]: its signals then depend
/// only on its inputs, so two runs of the same cell are bit-identical on
/// any machine under any load. A real-time loop wants
/// [`Deadline::WallClock`], which falls back to the clamped torque when a
/// solve overruns, at the cost of results that depend on the machine.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Deadline {
    /// Only the iteration limit [`QpSettings::max_iter`] stops a solve
    /// (deterministic). The default, and what `delayref run` uses.
    #[default]
    Iterations,
    /// The iteration limit and a wall-clock limit per solve, s.
    WallClock(f64),
}

/// QP settings. `Default` is the one source of the defaults:
/// regularisation weight `w = 1e-3` (a path-rate change costs as much as a
/// 0.03 rad/s² acceleration error), iteration limit 50 (a solve on the
/// bundled arms takes 8–15), no wall-clock deadline (deterministic, see
/// [`Deadline`]), tolerances 1e-9, path-rate change limited to ±5 s⁻¹, no
/// joint-acceleration bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings {
    /// Weight `w` of the path-rate term.
    pub regularization: f64,
    /// Solver iteration limit.
    pub max_iter: u32,
    /// What else cuts a solve short.
    pub deadline: Deadline,
    /// Solver feasibility and gap tolerance.
    pub tolerance: f64,
    /// Bounds on `ṙ`, 1/s.
    pub path_rate_change_limit: f64,
    /// Joint-acceleration bound `|q̈| ≤ a`, rad/s² (None: no bound).
    pub joint_acceleration_limit: Option<f64>,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            regularization: 1e-3,
            max_iter: 50,
            deadline: Deadline::Iterations,
            tolerance: 1e-9,
            path_rate_change_limit: 5.0,
            joint_acceleration_limit: None,
        }
    }
}

/// A QP that cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum QpError {
    /// A limit or setting is invalid.
    #[error("QP setting {0}")]
    Setting(String),
    /// Clarabel refused the problem.
    #[error("the QP solver could not be set up: {0}")]
    Solver(String),
}

/// Why a tick fell back to the clamped torque.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fallback {
    /// An input was NaN or infinite.
    NonFinite,
    /// The solver stopped without a solution (infeasible, iteration or time limit).
    NotSolved,
    /// A data update was refused.
    Update,
}

/// Solve statistics.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct QpStats {
    /// Ticks solved.
    pub solves: u64,
    /// Ticks that fell back.
    pub fallbacks: u64,
    /// Median solve time, µs.
    pub median_us: f64,
    /// 99th-percentile solve time, µs.
    pub p99_us: f64,
    /// Largest solve time, µs.
    pub max_us: f64,
}

/// Solve-time histogram: 1 µs bins up to 10 ms, preallocated.
#[derive(Clone, Debug)]
struct Histogram {
    bins: Vec<u64>,
    max_us: f64,
}

impl Histogram {
    fn new() -> Self {
        Self {
            bins: vec![0; 10_000],
            max_us: 0.0,
        }
    }
    fn add(&mut self, us: f64) {
        let i = (us.max(0.0) as usize).min(self.bins.len() - 1);
        self.bins[i] += 1;
        self.max_us = self.max_us.max(us);
    }
    /// The `p` quantile (0..1), µs, to the bin width.
    fn quantile(&self, p: f64) -> f64 {
        let n: u64 = self.bins.iter().sum();
        if n == 0 {
            return 0.0;
        }
        let target = (p * n as f64).ceil().max(1.0) as u64;
        let mut acc = 0;
        for (i, c) in self.bins.iter().enumerate() {
            acc += c;
            if acc >= target {
                return i as f64 + 0.5;
            }
        }
        self.max_us
    }
}

/// One tick's problem data.
#[derive(Clone, Copy, Debug)]
pub struct QpInput<'a> {
    /// `M⁻¹` (n × n, symmetric).
    pub mass_inverse: &'a DMatrix<f64>,
    /// The inner loop's torque at `ṙ = 0`.
    pub tau0: &'a [f64],
    /// `∂τ/∂ṙ` (zeros without path timing).
    pub tau1: &'a [f64],
    /// The bias `h(q, q̇)` for the acceleration bounds `M⁻¹ (τ − bias)`.
    /// The DRC passes `h` alone: the controller does not measure the contact
    /// torque `Jᵀf`, so the joint-acceleration bounds leave contact forces out.
    pub bias: &'a [f64],
    /// Desired `ṙ` (catch-up law).
    pub rate_change_desired: f64,
}

/// The result of a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpOutcome {
    /// `ṙ` chosen (0 on fallback).
    pub rate_change: f64,
    /// Set when the tick fell back.
    pub fallback: Option<Fallback>,
}

/// The torque-limiting QP, built once for `n` joints.
///
/// `Clone` builds a fresh solver from the same limits and settings (Clarabel's
/// solver is not `Clone`; it keeps no warm start between solves, so the copy
/// solves every later tick exactly as the original would) and keeps the
/// statistics so far.
pub struct TorqueQp {
    n: usize,
    solver: DefaultSolver<f64>,
    tau_min: Vec<f64>,
    tau_max: Vec<f64>,
    settings: QpSettings,
    p_values: Vec<f64>,
    q: Vec<f64>,
    a_values: Vec<f64>,
    b: Vec<f64>,
    histogram: Histogram,
    solves: u64,
    fallbacks: u64,
}

impl std::fmt::Debug for TorqueQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TorqueQp")
            .field("n", &self.n)
            .field("settings", &self.settings)
            .finish()
    }
}

impl Clone for TorqueQp {
    fn clone(&self) -> Self {
        let mut copy = Self::new(&self.tau_min, &self.tau_max, self.settings)
            .expect("limits and settings were accepted when the original was built");
        copy.histogram = self.histogram.clone();
        copy.solves = self.solves;
        copy.fallbacks = self.fallbacks;
        copy
    }
}

/// Upper-triangle CSC pattern of a dense (n+1)² matrix, column by column.
fn dense_upper(n: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for c in 0..n {
        for r in 0..=c {
            rowval.push(r);
        }
        colptr.push(rowval.len());
    }
    let nz = rowval.len();
    CscMatrix::new(n, n, colptr, rowval, vec![0.0; nz])
}

impl TorqueQp {
    /// A QP for torque limits `[tau_min, tau_max]` (joint order; infinite
    /// entries mean no limit on that side).
    pub fn new(tau_min: &[f64], tau_max: &[f64], settings: QpSettings) -> Result<Self, QpError> {
        let n = tau_min.len();
        if tau_max.len() != n || n == 0 {
            return Err(QpError::Setting(format!(
                "limits have lengths {} and {}",
                n,
                tau_max.len()
            )));
        }
        if tau_min
            .iter()
            .zip(tau_max)
            .any(|(a, b)| a.is_nan() || b.is_nan() || a > b)
        {
            return Err(QpError::Setting(
                "every torque limit needs tau_min ≤ tau_max".into(),
            ));
        }
        let s = settings;
        let deadline_ok = match s.deadline {
            Deadline::Iterations => true,
            Deadline::WallClock(t) => t > 0.0,
        };
        if !(s.regularization > 0.0
            && deadline_ok
            && s.tolerance > 0.0
            && s.path_rate_change_limit >= 0.0)
            || s.max_iter == 0
        {
            return Err(QpError::Setting(format!(
                "{s:?}: weights, limits and tolerances must be positive"
            )));
        }
        if let Some(a) = s.joint_acceleration_limit {
            if a.is_nan() || a <= 0.0 {
                return Err(QpError::Setting(format!(
                    "joint acceleration limit {a} must be positive"
                )));
            }
        }
        let nx = n + 1;
        let p = dense_upper(nx);
        // Constraints A x + s = b, s ≥ 0: τ ≤ max, −τ ≤ −min, ṙ ≤ lim, −ṙ ≤ lim,
        // and (2n rows) ±M⁻¹ τ ≤ ... for the acceleration bounds.
        let accel = s.joint_acceleration_limit.is_some();
        let rows = 2 * n + 2 + if accel { 2 * n } else { 0 };
        let mut colptr = vec![0];
        let mut rowval = Vec::new();
        let mut values = Vec::new();
        for c in 0..nx {
            if c < n {
                rowval.push(c);
                values.push(1.0);
                rowval.push(n + c);
                values.push(-1.0);
                if accel {
                    for r in 0..n {
                        rowval.push(2 * n + 2 + r);
                        values.push(0.0);
                    }
                    for r in 0..n {
                        rowval.push(3 * n + 2 + r);
                        values.push(0.0);
                    }
                }
            } else {
                rowval.push(2 * n);
                values.push(1.0);
                rowval.push(2 * n + 1);
                values.push(-1.0);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(rows, nx, colptr, rowval, values.clone());
        // An infinite limit becomes a bound far beyond any torque (keeps the
        // interior-point scaling sane).
        let big = 1e6;
        let mut b = vec![big; rows];
        for i in 0..n {
            b[i] = if tau_max[i].is_finite() {
                tau_max[i]
            } else {
                big
            };
            b[n + i] = if tau_min[i].is_finite() {
                -tau_min[i]
            } else {
                big
            };
        }
        b[2 * n] = s.path_rate_change_limit;
        b[2 * n + 1] = s.path_rate_change_limit;
        let cones = [SupportedConeT::NonnegativeConeT(rows)];
        // Clarabel 0.11 measures its time limit over the solver's lifetime
        // (its timers are not reset between re-solves), so after enough ticks
        // every solve would stop at once with MaxTime. The limit is enforced
        // here instead, on the measured time of each solve.
        let st = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            max_iter: s.max_iter,
            time_limit: f64::INFINITY,
            tol_gap_abs: s.tolerance,
            tol_gap_rel: s.tolerance,
            tol_feas: s.tolerance,
            input_sparse_dropzeros: false,
            ..DefaultSettings::default()
        };
        let q = vec![0.0; nx];
        let mut p0 = p.clone();
        // A valid (positive definite) initial P; overwritten every tick.
        let mut k = 0;
        for c in 0..nx {
            for r in 0..=c {
                p0.nzval[k] = if r == c { 1.0 } else { 0.0 };
                k += 1;
            }
        }
        let solver = DefaultSolver::new(&p0, &q, &a, &b, &cones, st)
            .map_err(|e| QpError::Solver(format!("{e:?}")))?;
        Ok(Self {
            n,
            p_values: p0.nzval.clone(),
            q,
            a_values: values,
            b,
            solver,
            tau_min: tau_min.to_vec(),
            tau_max: tau_max.to_vec(),
            settings: s,
            histogram: Histogram::new(),
            solves: 0,
            fallbacks: 0,
        })
    }

    /// Statistics so far.
    pub fn stats(&self) -> QpStats {
        QpStats {
            solves: self.solves,
            fallbacks: self.fallbacks,
            median_us: self.histogram.quantile(0.5),
            p99_us: self.histogram.quantile(0.99),
            max_us: self.histogram.max_us,
        }
    }

    /// Clears the statistics (solves, fallbacks, timings).
    pub fn reset_stats(&mut self) {
        self.histogram = Histogram::new();
        self.solves = 0;
        self.fallbacks = 0;
    }

    /// The settings.
    pub fn settings(&self) -> &QpSettings {
        &self.settings
    }

    fn clamp_into(&self, tau0: &[f64], out: &mut [f64]) {
        for i in 0..self.n {
            out[i] = if tau0[i].is_finite() {
                tau0[i].clamp(self.tau_min[i], self.tau_max[i])
            } else {
                0.0
            };
        }
    }

    fn fallback(&mut self, why: Fallback, tau0: &[f64], out: &mut [f64]) -> QpOutcome {
        self.fallbacks += 1;
        self.clamp_into(tau0, out);
        QpOutcome {
            rate_change: 0.0,
            fallback: Some(why),
        }
    }

    /// Writes the data of one tick in place (no allocation of this crate's own).
    pub fn update(&mut self, input: &QpInput) -> Result<(), Fallback> {
        let n = self.n;
        let w = input.mass_inverse;
        let finite = input
            .tau0
            .iter()
            .chain(input.tau1)
            .chain(input.bias)
            .all(|x| x.is_finite())
            && input.rate_change_desired.is_finite()
            && w.iter().all(|x| x.is_finite());
        if !finite || w.nrows() != n || input.tau0.len() != n {
            return Err(Fallback::NonFinite);
        }
        // P = [[W, −W τ₁], [−τ₁ᵀ W, τ₁ᵀ W τ₁ + w]] (upper triangle, by columns).
        let mut k = 0;
        for c in 0..n {
            for r in 0..=c {
                self.p_values[k] = w[(r, c)];
                k += 1;
            }
        }
        let mut wt1_norm = 0.0;
        for r in 0..n {
            let mut wt1 = 0.0;
            for j in 0..n {
                wt1 += w[(r, j)] * input.tau1[j];
            }
            self.p_values[k] = -wt1;
            k += 1;
            wt1_norm += input.tau1[r] * wt1;
        }
        self.p_values[k] = wt1_norm + self.settings.regularization;
        // q = [−W τ₀; τ₁ᵀ W τ₀ − w ṙ_des]
        let mut last = 0.0;
        for r in 0..n {
            let mut wt0 = 0.0;
            for j in 0..n {
                wt0 += w[(r, j)] * input.tau0[j];
            }
            self.q[r] = -wt0;
            last += input.tau1[r] * wt0;
        }
        self.q[n] = last - self.settings.regularization * input.rate_change_desired;
        // Acceleration bounds: ±M⁻¹ τ ≤ ±M⁻¹ h + a.
        if let Some(a) = self.settings.joint_acceleration_limit {
            let mut idx = 0;
            for c in 0..n {
                idx += 2;
                for r in 0..n {
                    self.a_values[idx] = w[(r, c)];
                    idx += 1;
                }
                for r in 0..n {
                    self.a_values[idx] = -w[(r, c)];
                    idx += 1;
                }
            }
            for r in 0..n {
                let mut wh = 0.0;
                for j in 0..n {
                    wh += w[(r, j)] * input.bias[j];
                }
                self.b[2 * n + 2 + r] = wh + a;
                self.b[3 * n + 2 + r] = a - wh;
            }
        }
        let ok = self.solver.update_P(&self.p_values).is_ok()
            && self.solver.update_q(&self.q).is_ok()
            && self.solver.update_A(&self.a_values).is_ok()
            && self.solver.update_b(&self.b).is_ok();
        if ok {
            Ok(())
        } else {
            Err(Fallback::Update)
        }
    }

    /// One tick: writes the limited torque into `tau` and returns `ṙ`.
    pub fn solve(&mut self, input: &QpInput, tau: &mut [f64]) -> QpOutcome {
        if let Err(why) = self.update(input) {
            return self.fallback(why, input.tau0, tau);
        }
        let start = std::time::Instant::now();
        self.solver.solve();
        let elapsed = start.elapsed().as_secs_f64();
        self.histogram.add(elapsed * 1e6);
        if matches!(self.settings.deadline, Deadline::WallClock(limit) if elapsed > limit) {
            return self.fallback(Fallback::NotSolved, input.tau0, tau);
        }
        match self.solver.solution.status {
            SolverStatus::Solved => {
                let x = &self.solver.solution.x;
                if x.iter().all(|v| v.is_finite()) {
                    self.solves += 1;
                    for i in 0..self.n {
                        tau[i] = x[i].clamp(self.tau_min[i], self.tau_max[i]);
                    }
                    return QpOutcome {
                        rate_change: x[self.n],
                        fallback: None,
                    };
                }
                self.fallback(Fallback::NotSolved, input.tau0, tau)
            }
            _ => self.fallback(Fallback::NotSolved, input.tau0, tau),
        }
    }
}
