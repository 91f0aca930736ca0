//! [`TorqueQp`]: Clarabel built once, re-solved every tick from the data
//! [`Formulation`] writes, with the clamped-torque fallback.

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::formulation::{Formulation, QpInput};
use super::stats::{Histogram, QpStats};
use super::{Deadline, QpError, QpSettings};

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
    data: Formulation,
    /// With the joint limits: the same QP without its acceleration rows,
    /// tried first (see [`solve`](Self::solve)).
    plain: Option<Box<TorqueQp>>,
    /// The last tick's whole solve had an acceleration bound active: this
    /// tick goes to the whole QP at once.
    bound_last: bool,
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
        copy.bound_last = self.bound_last;
        copy.solves = self.solves;
        copy.fallbacks = self.fallbacks;
        copy
    }
}

impl TorqueQp {
    /// A QP for torque limits `[tau_min, tau_max]` (joint order; infinite
    /// entries mean no limit on that side).
    pub fn new(tau_min: &[f64], tau_max: &[f64], settings: QpSettings) -> Result<Self, QpError> {
        let n = tau_min.len();
        if tau_max.len() != n || n == 0 {
            return Err(QpError::LimitLengths {
                min: n,
                max: tau_max.len(),
            });
        }
        if tau_min
            .iter()
            .zip(tau_max)
            .any(|(a, b)| a.is_nan() || b.is_nan() || a > b)
        {
            return Err(QpError::LimitOrder);
        }
        let s = settings;
        s.validate()?;
        let (data, p0, a) = Formulation::new(tau_min, tau_max, &s);
        let rows = data.b.len();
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
        let solver = DefaultSolver::new(&p0, &data.q, &a, &data.b, &cones, st)
            .map_err(|e| QpError::Solver(format!("{e:?}")))?;
        let plain = match s.joint_limits {
            Some(_) => Some(Box::new(Self::new(
                tau_min,
                tau_max,
                QpSettings {
                    joint_limits: None,
                    joint_acceleration_limit: None,
                    ..s
                },
            )?)),
            None => None,
        };
        Ok(Self {
            n,
            data,
            solver,
            plain,
            bound_last: false,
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
        if let Some(plain) = self.plain.as_mut() {
            plain.reset_stats();
        }
        self.bound_last = false;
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
        self.data.write(input, &self.settings)?;
        let d = &self.data;
        let ok = self.solver.update_P(&d.p_values).is_ok()
            && self.solver.update_q(&d.q).is_ok()
            && self.solver.update_A(&d.a_values).is_ok()
            && self.solver.update_b(&d.b).is_ok();
        if ok {
            Ok(())
        } else {
            Err(Fallback::Update)
        }
    }

    /// One tick: writes the limited torque into `tau` and returns `ṙ`.
    ///
    /// With the joint limits ([`QpSettings::joint_limits`]) the QP without
    /// its acceleration rows is solved first: where its optimum meets the
    /// acceleration bounds it is the whole QP's optimum (a constraint that
    /// holds at the optimum of the problem without it does not move it),
    /// and the rows' dense block is solved only on the ticks where a bound
    /// binds. A tick after one where a bound was active goes to the whole
    /// QP at once (a joint at its bound tends to stay there), and the QP
    /// without the rows is tried again once the whole QP's optimum is off
    /// every bound. The time recorded is the tick's whole.
    pub fn solve(&mut self, input: &QpInput, tau: &mut [f64]) -> QpOutcome {
        let start = std::time::Instant::now();
        if let Some(plain) = self.plain.as_mut().filter(|_| !self.bound_last) {
            let out = plain.solve(input, tau);
            let within = self
                .data
                .accelerations_within(input, tau, &self.settings, 0.0);
            if out.fallback.is_none() && within {
                self.histogram.add(start.elapsed().as_secs_f64() * 1e6);
                self.solves += 1;
                return out;
            }
        }
        let out = self.solve_whole(input, tau, start);
        if self.plain.is_some() {
            // Active: within a millionth of its scale of a bound.
            self.bound_last = out.fallback.is_some()
                || !self
                    .data
                    .accelerations_within(input, tau, &self.settings, -1e-6);
        }
        out
    }

    /// The whole QP, its acceleration rows included, timed from `start`.
    fn solve_whole(
        &mut self,
        input: &QpInput,
        tau: &mut [f64],
        start: std::time::Instant,
    ) -> QpOutcome {
        if let Err(why) = self.update(input) {
            return self.fallback(why, input.tau0, tau);
        }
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
