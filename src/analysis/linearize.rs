//! Numerical linearisation of a closed loop: finite-difference Jacobians,
//! Newton's method for equilibria, eigenvalues and characteristic
//! polynomials. Generic: it sees the closed loop only through its state
//! derivative, so the same code serves the 1-DOF rig and the arms.

use nalgebra::DMatrix;

use crate::sim::{SimError, Simulator};

/// A failure of the analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// Evaluating the closed loop failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Newton's method did not converge.
    #[error("no equilibrium found: residual {residual:e} after {iterations} Newton iterations")]
    NoEquilibrium {
        /// Final residual norm.
        residual: f64,
        /// Iterations made.
        iterations: usize,
    },
    /// The Jacobian at the current point is singular.
    #[error("singular Jacobian during the equilibrium search")]
    Singular,
}

/// A vector field `f(x) → out`, as the analysis functions take it.
pub type VectorField<'a, E> = dyn FnMut(&[f64], &mut [f64]) -> Result<(), E> + 'a;

/// Central-difference Jacobian `∂f/∂x` at `x`, step `h_i = 1e-6 · max(1, |x_i|)`
/// (error O(h²) ≈ 1e-12 relative for smooth `f`).
pub fn jacobian<E>(f: &mut VectorField<E>, x: &[f64]) -> Result<DMatrix<f64>, E> {
    let n = x.len();
    let mut a = DMatrix::zeros(n, n);
    let mut xp = x.to_vec();
    let mut fp = vec![0.0; n];
    let mut fm = vec![0.0; n];
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        f(&xp, &mut fp)?;
        xp[j] = x[j] - h;
        f(&xp, &mut fm)?;
        xp[j] = x[j];
        for i in 0..n {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    Ok(a)
}

/// Forward-difference Jacobian at `x` given `fx = f(x)`, step
/// `h_i = 1e-7 · max(1, |x_i|)` (error O(h)).
fn forward_jacobian<E>(f: &mut VectorField<E>, x: &[f64], fx: &[f64]) -> Result<DMatrix<f64>, E> {
    let n = x.len();
    let mut a = DMatrix::zeros(n, n);
    let mut xp = x.to_vec();
    let mut fp = vec![0.0; n];
    for j in 0..n {
        let h = 1e-7 * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        f(&xp, &mut fp)?;
        xp[j] = x[j];
        for i in 0..n {
            a[(i, j)] = (fp[i] - fx[i]) / h;
        }
    }
    Ok(a)
}

/// Iterations of the real Schur decomposition per state before
/// [`eigenvalues`] gives up (nalgebra's own `complex_eigenvalues` iterates
/// without a bound, and some matrices, stiff ones with decoupled blocks,
/// never meet its tolerance: the run would hang).
pub const SCHUR_ITERATIONS_PER_STATE: usize = 1000;

/// Eigenvalues as `(re, im)`, sorted by decreasing real part; one
/// `(NaN, NaN)` when the Schur decomposition does not converge within
/// [`SCHUR_ITERATIONS_PER_STATE`] iterations per state (a margin that is not
/// known, never a made-up one).
///
/// nalgebra's QR iteration deflates only where a subdiagonal entry is
/// below `ε` times its two diagonal neighbours, with no absolute floor
/// (LAPACK's has one) and no exceptional shifts. A map with a cluster of
/// exact zero multipliers (an observer's copy of the last velocity beside
/// a sensor's delay line: 7 of them, nilpotent) can then iterate without
/// end. Where `a` itself does not converge at `ε` = machine epsilon, the
/// matrix is balanced (a diagonal similarity by powers of two, as
/// LAPACK's `gebal` does: exact, the eigenvalues unchanged) and tried at
/// the tolerances [`SCHUR_FALLBACK_TOLERANCES`], each as it is and shifted
/// by `2 I` (the eigenvalues moved by 2 and moved back). A tolerance of
/// `1e-12` moves an eigenvalue by about `1e-12 ‖A‖`, far below the
/// margins a verdict rests on.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let limit = SCHUR_ITERATIONS_PER_STATE * a.nrows().max(1);
    let schur = |m: DMatrix<f64>, eps: f64, shift: f64| {
        nalgebra::linalg::Schur::try_new(m, eps, limit).map(|s| {
            s.complex_eigenvalues()
                .iter()
                .map(|c| (c.re - shift, c.im))
                .collect::<Vec<_>>()
        })
    };
    let found = schur(a.clone(), f64::EPSILON, 0.0).or_else(|| {
        let balanced = balance(a);
        let n = balanced.nrows();
        SCHUR_FALLBACK_TOLERANCES.iter().find_map(|&eps| {
            schur(balanced.clone(), eps, 0.0)
                .or_else(|| schur(&balanced + DMatrix::identity(n, n) * 2.0, eps, 2.0))
        })
    });
    let Some(mut v) = found else {
        return vec![(f64::NAN, f64::NAN)];
    };
    v.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
    v
}

/// The relative tolerances [`eigenvalues`] tries, in turn, on the balanced
/// matrix when the plain one does not converge.
pub const SCHUR_FALLBACK_TOLERANCES: [f64; 4] = [f64::EPSILON, 1e-14, 1e-13, 1e-12];

/// `D⁻¹ A D` with `D` diagonal, powers of two, that brings each state's
/// row and column sums (off the diagonal) within a factor of 2 of each
/// other (Parlett and Reinsch, 1969): exact in floating point.
fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut b = a.clone();
    let n = b.nrows();
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..n).filter(|&j| j != i) {
                c += b[(j, i)].abs();
                r += b[(i, j)].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let (sum, mut f) = (c + r, 1.0);
            while c < r / 2.0 {
                c *= 2.0;
                r /= 2.0;
                f *= 2.0;
            }
            while c >= r * 2.0 {
                c /= 2.0;
                r *= 2.0;
                f /= 2.0;
            }
            if c + r < 0.95 * sum {
                done = false;
                b.row_mut(i).scale_mut(1.0 / f);
                b.column_mut(i).scale_mut(f);
            }
        }
        if done {
            break;
        }
    }
    b
}

/// The largest real part of the eigenvalues (the stability margin's sign).
pub fn max_real_part(a: &DMatrix<f64>) -> f64 {
    eigenvalues(a).first().map_or(f64::NEG_INFINITY, |e| e.0)
}

/// `det(sI − A)`, monic, highest power first (Faddeev–LeVerrier).
pub fn characteristic_polynomial(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut coeffs = vec![0.0; n + 1];
    coeffs[0] = 1.0;
    let mut m = DMatrix::<f64>::zeros(n, n);
    let eye = DMatrix::<f64>::identity(n, n);
    for k in 1..=n {
        m = a * &m + &eye * coeffs[k - 1];
        coeffs[k] = -(a * &m).trace() / k as f64;
    }
    coeffs
}

/// Newton's method on `f(x) = 0` from `x0` with finite-difference Jacobians
/// and a backtracking step; stops when `|f|∞ ≤ tol`, and gives up when no
/// step along the Newton direction (down to 1e-6 of it) lowers `|f|∞`.
pub fn find_equilibrium<E: Into<AnalysisError>>(
    f: &mut VectorField<E>,
    x0: &[f64],
    tol: f64,
    max_iter: usize,
) -> Result<Vec<f64>, AnalysisError> {
    let n = x0.len();
    let mut x = x0.to_vec();
    let mut fx = vec![0.0; n];
    f(&x, &mut fx).map_err(Into::into)?;
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    for it in 0..max_iter {
        let r = norm(&fx);
        if r <= tol {
            return Ok(x);
        }
        // Forward differences from the residual already at hand: half the
        // evaluations of the central `jacobian`, and Newton's answer is set
        // by the residual tolerance, not by the Jacobian's accuracy.
        let j = forward_jacobian(f, &x, &fx).map_err(Into::into)?;
        let rhs = nalgebra::DVector::from_iterator(n, fx.iter().map(|v| -v));
        let dx = newton_step(&j, &rhs).ok_or(AnalysisError::Singular)?;
        // The line search takes a step that lowers the residual, either as
        // it is or with each row divided by its Jacobian row's largest
        // entry, so that a stiff row (a fast filter state, a stiff
        // contact) does not veto every step by its scale.
        let scale: Vec<f64> = (0..n)
            .map(|i| 1.0 / j.row(i).iter().fold(1e-12f64, |m, a| m.max(a.abs())))
            .collect();
        let merit = |v: &[f64]| {
            v.iter()
                .zip(&scale)
                .fold(0.0f64, |m, (a, s)| m.max((a * s).abs()))
        };
        let r_merit = merit(&fx);
        let mut step = 1.0;
        let mut xn = x.clone();
        let mut fnew = vec![0.0; n];
        loop {
            for i in 0..n {
                xn[i] = x[i] + step * dx[i];
            }
            f(&xn, &mut fnew).map_err(Into::into)?;
            let lower = merit(&fnew) < r_merit || norm(&fnew) < r;
            if lower || step < 1e-6 {
                break;
            }
            step *= 0.5;
        }
        if merit(&fnew) >= r_merit && norm(&fnew) >= r {
            // No step along the Newton direction lowers the residual: stop.
            return Err(AnalysisError::NoEquilibrium {
                residual: r,
                iterations: it + 1,
            });
        }
        x.copy_from_slice(&xn);
        fx.copy_from_slice(&fnew);
        if it + 1 == max_iter {
            break;
        }
    }
    let r = norm(&fx);
    if r <= tol {
        Ok(x)
    } else {
        Err(AnalysisError::NoEquilibrium {
            residual: r,
            iterations: max_iter,
        })
    }
}

/// The Newton step `J dx = rhs`; where `J` is singular (a state that
/// leaves contact makes the delay's column vanish), the damped
/// least-squares step `(JᵀJ + μI) dx = Jᵀ rhs` (Levenberg–Marquardt) with
/// `μ` from 1e-9 of the largest diagonal of `JᵀJ` up, the first that solves.
pub(crate) fn newton_step(
    j: &DMatrix<f64>,
    rhs: &nalgebra::DVector<f64>,
) -> Option<nalgebra::DVector<f64>> {
    let finite = |v: &nalgebra::DVector<f64>| v.iter().all(|x| x.is_finite());
    if let Some(dx) = j.clone().lu().solve(rhs).filter(finite) {
        return Some(dx);
    }
    let jtj = j.transpose() * j;
    let jtr = j.transpose() * rhs;
    let scale = jtj
        .diagonal()
        .iter()
        .fold(0.0f64, |m, d| m.max(*d))
        .max(1e-300);
    let mut mu = 1e-9 * scale;
    for _ in 0..12 {
        let mut m = jtj.clone();
        for k in 0..m.nrows() {
            m[(k, k)] += mu;
        }
        if let Some(dx) = m.cholesky().map(|c| c.solve(&jtr)).filter(finite) {
            return Some(dx);
        }
        mu *= 100.0;
    }
    None
}

/// The DRC closed loop `ẇ = F(w)` in autonomous coordinates
/// `w = (q, q̇, z)` where the delay `T` in `z` is replaced by the path
/// variable `l = t − t₀ − T` (so that `l̇ = 1 − Ṫ` vanishes at equilibrium),
/// evaluated at a fixed time `t` (inside the contact's time window).
pub struct DrcClosedLoop<'a> {
    sim: &'a mut Simulator,
    controller: &'a mut crate::drc::DrcController,
    t: f64,
    delay: crate::drc::DelayState,
    offset: usize,
    x: Vec<f64>,
    xdot: Vec<f64>,
}

impl<'a> DrcClosedLoop<'a> {
    /// Wraps a simulator and a controller with a DRC delay state.
    pub fn new(
        sim: &'a mut Simulator,
        controller: &'a mut crate::drc::DrcController,
        t: f64,
    ) -> Result<Self, AnalysisError> {
        let delay = controller.delay_state();
        let nv = sim.model().nv();
        let n = sim.state_len_for(controller);
        Ok(Self {
            offset: 2 * nv + delay.index,
            sim,
            controller,
            t,
            delay,
            x: vec![0.0; n],
            xdot: vec![0.0; n],
        })
    }

    /// Length of `w`.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Always false (a closed loop has at least the delay state).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Index of `l` in `w`.
    pub fn path_variable_index(&self) -> usize {
        self.offset
    }

    /// `F(w)` into `wdot`.
    pub fn derivative(&mut self, w: &[f64], wdot: &mut [f64]) -> Result<(), SimError> {
        self.x.copy_from_slice(w);
        self.x[self.offset] = self.t - self.delay.start_time - w[self.offset];
        self.sim
            .closed_loop_derivative(self.controller, self.t, &self.x, &mut self.xdot)?;
        wdot.copy_from_slice(&self.xdot);
        wdot[self.offset] = 1.0 - self.xdot[self.offset];
        Ok(())
    }

    /// The equilibrium near `guess` (Newton, `|F|∞ ≤ tol`).
    pub fn equilibrium(&mut self, guess: &[f64], tol: f64) -> Result<Vec<f64>, AnalysisError> {
        let mut f = |w: &[f64], o: &mut [f64]| self.derivative(w, o);
        find_equilibrium(&mut f, guess, tol, 50)
    }

    /// The Jacobian `∂F/∂w` at `w`.
    pub fn linearize(&mut self, w: &[f64]) -> Result<DMatrix<f64>, AnalysisError> {
        let mut f = |x: &[f64], o: &mut [f64]| self.derivative(x, o);
        Ok(jacobian(&mut f, w)?)
    }
}
