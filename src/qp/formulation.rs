//! The problem data: how one tick's [`QpInput`] becomes Clarabel's
//! `P`, `q`, `A` and `b` (module docs of [`crate::qp`] give the QP).
//!
//! The sparsity patterns are built once ([`Formulation::new`]): a dense
//! upper triangle of `P` and a dense constraint block, with explicit zeros
//! kept, so that every tick only writes values in place
//! ([`Formulation::write`]).

use clarabel::algebra::CscMatrix;
use nalgebra::DMatrix;

use super::{Fallback, QpSettings};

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
    /// Per joint `(q̈_min, q̈_max)` for the acceleration rows (the joint
    /// limits' viable bounds); `None`: `±` [`QpSettings::joint_acceleration_limit`].
    pub acceleration_bounds: Option<(&'a [f64], &'a [f64])>,
}

/// A bound far beyond any torque, standing in for an infinite limit (keeps
/// the interior-point scaling sane).
const NO_LIMIT: f64 = 1e6;

/// The QP's data for `n` joints, in Clarabel's layout, updated in place.
///
/// Variables `x = (τ, ṙ)`. Constraint rows `A x + s = b, s ≥ 0`, in order:
/// `τ ≤ τ_max` (n), `−τ ≤ −τ_min` (n), `ṙ ≤ lim`, `−ṙ ≤ lim`, and with the
/// acceleration bounds `M⁻¹ τ ≤ M⁻¹ h + q̈_max` (n) and
/// `−M⁻¹ τ ≤ −M⁻¹ h − q̈_min` (n).
#[derive(Clone, Debug)]
pub(super) struct Formulation {
    n: usize,
    /// Upper triangle of `P`, column by column.
    pub(super) p_values: Vec<f64>,
    /// The linear term.
    pub(super) q: Vec<f64>,
    /// `A`'s values in its CSC pattern.
    pub(super) a_values: Vec<f64>,
    /// The constraint bounds.
    pub(super) b: Vec<f64>,
}

/// Upper-triangle CSC pattern of a dense `n × n` matrix, column by column.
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

impl Formulation {
    /// The patterns for limits `[tau_min, tau_max]` (checked by the
    /// caller), with `P = I` as a valid first value. Returns the
    /// formulation, `P` and `A` for the solver's set-up.
    pub(super) fn new(
        tau_min: &[f64],
        tau_max: &[f64],
        settings: &QpSettings,
    ) -> (Self, CscMatrix<f64>, CscMatrix<f64>) {
        let n = tau_min.len();
        let nx = n + 1;
        let accel = has_acceleration_rows(settings);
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
                    for r in 0..2 * n {
                        rowval.push(2 * n + 2 + r);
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
        let mut b = vec![NO_LIMIT; rows];
        for i in 0..n {
            b[i] = if tau_max[i].is_finite() {
                tau_max[i]
            } else {
                NO_LIMIT
            };
            b[n + i] = if tau_min[i].is_finite() {
                -tau_min[i]
            } else {
                NO_LIMIT
            };
        }
        b[2 * n] = settings.path_rate_change_limit;
        b[2 * n + 1] = settings.path_rate_change_limit;
        let mut p = dense_upper(nx);
        // A valid (positive definite) initial P; overwritten every tick.
        let mut k = 0;
        for c in 0..nx {
            for r in 0..=c {
                p.nzval[k] = if r == c { 1.0 } else { 0.0 };
                k += 1;
            }
        }
        let formulation = Self {
            n,
            p_values: p.nzval.clone(),
            q: vec![0.0; nx],
            a_values: values,
            b,
        };
        (formulation, p, a)
    }

    /// Writes one tick's values (no allocation). A non-finite input or one
    /// of the wrong size is [`Fallback::NonFinite`].
    pub(super) fn write(&mut self, input: &QpInput, settings: &QpSettings) -> Result<(), Fallback> {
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
        let sized = w.nrows() == n
            && w.ncols() == n
            && input.tau0.len() == n
            && input.tau1.len() == n
            && input.bias.len() == n;
        if !finite || !sized {
            return Err(Fallback::NonFinite);
        }
        self.write_objective(input, settings.regularization);
        if has_acceleration_rows(settings) {
            let a = settings.joint_acceleration_limit.unwrap_or(NO_LIMIT);
            match input.acceleration_bounds {
                Some((lo, hi)) if lo.len() == n && hi.len() == n => {
                    if !lo.iter().chain(hi).all(|x| !x.is_nan()) {
                        return Err(Fallback::NonFinite);
                    }
                    self.write_acceleration_bounds(input, |r| (lo[r], hi[r]));
                }
                Some(_) => return Err(Fallback::NonFinite),
                None => self.write_acceleration_bounds(input, |_| (-a, a)),
            }
        }
        Ok(())
    }

    /// `P = [[W, −W τ₁], [−τ₁ᵀ W, τ₁ᵀ W τ₁ + w]]` (upper triangle, by
    /// columns) and `q = [−W τ₀; τ₁ᵀ W τ₀ − w ṙ_des]`, with `W = M⁻¹`.
    fn write_objective(&mut self, input: &QpInput, regularization: f64) {
        let n = self.n;
        let w = input.mass_inverse;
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
        self.p_values[k] = wt1_norm + regularization;
        let mut last = 0.0;
        for r in 0..n {
            let mut wt0 = 0.0;
            for j in 0..n {
                wt0 += w[(r, j)] * input.tau0[j];
            }
            self.q[r] = -wt0;
            last += input.tau1[r] * wt0;
        }
        self.q[n] = last - regularization * input.rate_change_desired;
    }

    /// The acceleration rows: `M⁻¹ τ ≤ M⁻¹ h + q̈_max` and
    /// `−M⁻¹ τ ≤ −M⁻¹ h − q̈_min`, with `bounds(r)` joint `r`'s
    /// `(q̈_min, q̈_max)` (kept within [`NO_LIMIT`]).
    fn write_acceleration_bounds(&mut self, input: &QpInput, bounds: impl Fn(usize) -> (f64, f64)) {
        let n = self.n;
        let w = input.mass_inverse;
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
            let (lo, hi) = bounds(r);
            self.b[2 * n + 2 + r] = wh + hi.clamp(-NO_LIMIT, NO_LIMIT);
            self.b[3 * n + 2 + r] = -lo.clamp(-NO_LIMIT, NO_LIMIT) - wh;
        }
    }
}

impl Formulation {
    /// Whether `tau` meets the acceleration bounds of `input` (as
    /// [`write`](Self::write) would set them): `q̈_min ≤ M⁻¹ (τ − h) ≤ q̈_max`
    /// per joint, to 1e-9 of the bound's scale plus `slack` of it (negative:
    /// strictly inside by that much).
    pub(super) fn accelerations_within(
        &self,
        input: &QpInput,
        tau: &[f64],
        settings: &QpSettings,
        slack: f64,
    ) -> bool {
        let n = self.n;
        let a = settings.joint_acceleration_limit.unwrap_or(NO_LIMIT);
        let w = input.mass_inverse;
        if w.nrows() != n || tau.len() != n || input.bias.len() != n {
            return false;
        }
        (0..n).all(|r| {
            let (lo, hi) = match input.acceleration_bounds {
                Some((lo, hi)) if lo.len() == n && hi.len() == n => (lo[r], hi[r]),
                Some(_) => return false,
                None => (-a, a),
            };
            let acc: f64 = (0..n).map(|j| w[(r, j)] * (tau[j] - input.bias[j])).sum();
            let slack = (1e-9 + slack) * (1.0 + lo.abs().max(hi.abs()).min(NO_LIMIT));
            acc >= lo - slack && acc <= hi + slack
        })
    }
}

/// Whether the QP has the acceleration rows (an acceleration limit or the
/// joint limits).
fn has_acceleration_rows(settings: &QpSettings) -> bool {
    settings.joint_acceleration_limit.is_some() || settings.joint_limits.is_some()
}
