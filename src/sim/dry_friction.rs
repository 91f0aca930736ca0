//! The plant's dry joint friction over one step: Karnopp's stick-slip law
//! with the joints coupled through the mass matrix.
//!
//! Each joint's friction is a torque at that joint alone, bounded by its
//! level: `|λ_j| ≤ dt · c_j`, with `c_j` the breakaway level
//! `stiction × coulomb_j` while joint `j` was stuck and `coulomb_j` while
//! it slid. The impulses `λ` change the velocity the smooth step left,
//! `v*`, as
//!
//! ```text
//! v⁺ = v* + A λ,    A = (M + diag(armature))⁻¹
//! ```
//!
//! and are the box-constrained problem of maximal dissipation,
//! `min ½ λᵀ A λ + λᵀ v*` over the box: a joint whose impulse is inside its
//! bound sticks (`v⁺_j = 0`, set exactly), and a joint at its bound slides
//! against it (`λ_j = −dt c_j sign v⁺_j`). A joint that was stuck and
//! needs more than its breakaway impulse slides on at the Coulomb level,
//! and the problem is solved again with that bound.
//!
//! The solver is an active-set method, exact: from every joint with
//! friction held, each pass solves `M (v⁺ − v*) = λ` with the held joints'
//! `v⁺ = 0` and the sliding joints' `λ` at their bounds (one Cholesky of
//! `M` with the held rows and columns made the identity, so the
//! buffers stay `n × n`), then holds every sliding joint that would move
//! along its friction and slides every held joint whose impulse exceeds
//! its bound, until no joint changes. It uses `M` itself, not its inverse.
//! Should the sets not settle within `4 n + 4` passes, projected
//! Gauss–Seidel on `A` from zero (strictly convex, so it converges, but
//! slowly where `M` is ill-conditioned: on the Panda it needed more than
//! 500 sweeps at a third of the steps) takes over, and the solve is
//! counted in [`Numerics::friction_unconverged`](super::Numerics::friction_unconverged)
//! (`summary.json`'s `numerics`). Both are deterministic, functions of the
//! state alone, and allocation-free in buffers made with the simulator.
//! On one joint both are the scalar Karnopp step exactly: `v⁺ = 0` when
//! `|v*| m ≤ dt c`, else `v* − sign(v*) dt c / m`.
//!
//! Coupling matters because stopping one joint of an arm alone takes
//! torques at the others (`M`'s off-diagonal terms): an impulse on one
//! joint's velocity alone, `m_jj Δv_j`, is a generalized impulse
//! `M e_j Δv_j` that no joint's friction makes. A link-side torque sensor
//! (which reads the friction's torque as `λ / dt`) and a momentum observer
//! would see that difference as an external force.

use nalgebra::{DMatrix, DVector};

use super::{SimError, Simulator};
use crate::dynamics;
use crate::spatial::linalg::{
    cholesky_in_place, cholesky_solve_columns_in_place, cholesky_solve_in_place,
};

/// Most Gauss–Seidel sweeps per solve.
const MAX_SWEEPS: usize = 500;

/// A sweep whose largest impulse change is at most this fraction of the
/// largest bound ends the solve.
const TOLERANCE: f64 = 1e-10;

/// The buffers of the friction step, sized at construction.
#[derive(Clone, Debug)]
pub(super) struct DryFriction {
    /// `M + diag(armature)`.
    mass: DMatrix<f64>,
    /// The active set's system (`mass` with the held joints' rows and
    /// columns made the identity), then its factor.
    work: DMatrix<f64>,
    rhs: DVector<f64>,
    /// `A = (M + diag(armature))⁻¹`, for Gauss–Seidel only.
    delassus: DMatrix<f64>,
    /// The impulses `λ`, N·m·s.
    impulse: DVector<f64>,
    /// The bounds `dt c_j`.
    bound: DVector<f64>,
    /// The velocity before the friction, `v*`, and after it, `v⁺`.
    free: DVector<f64>,
    after: DVector<f64>,
    /// Per joint: held (`v⁺ = 0`) or sliding against `sign × bound`.
    held: Vec<bool>,
    sign: Vec<f64>,
}

impl DryFriction {
    pub(super) fn new(nv: usize) -> Self {
        Self {
            mass: DMatrix::zeros(nv, nv),
            work: DMatrix::zeros(nv, nv),
            rhs: DVector::zeros(nv),
            delassus: DMatrix::zeros(nv, nv),
            impulse: DVector::zeros(nv),
            bound: DVector::zeros(nv),
            free: DVector::zeros(nv),
            after: DVector::zeros(nv),
            held: vec![false; nv],
            sign: vec![0.0; nv],
        }
    }

    /// The box problem by active sets, exactly: each pass holds the joints
    /// of the held set (`v⁺ = 0`) and slides the others against their
    /// bounds, solves `M (v⁺ − v*) = λ` for the sliding joints' `v⁺` and
    /// the held joints' `λ`, then holds every sliding joint that would
    /// move along its friction and slides every held joint whose impulse
    /// exceeds its bound. From every joint with friction held. `false`
    /// when the sets do not settle within `4 n + 4` passes.
    fn solve_active(&mut self) -> bool {
        let n = self.free.len();
        for j in 0..n {
            self.held[j] = self.bound[j] > 0.0;
            self.sign[j] = 0.0;
        }
        for _ in 0..4 * n + 4 {
            // M_SS (v⁺_S − v*_S) = λ_S + M_SH v*_H, the held rows and
            // columns replaced by the identity (their unknowns zero).
            self.work.copy_from(&self.mass);
            for j in 0..n {
                self.rhs[j] = 0.0;
                if self.held[j] {
                    self.work.row_mut(j).fill(0.0);
                    self.work.column_mut(j).fill(0.0);
                    self.work[(j, j)] = 1.0;
                    continue;
                }
                let mut r = self.sign[j] * self.bound[j];
                for k in (0..n).filter(|&k| self.held[k]) {
                    r += self.mass[(j, k)] * self.free[k];
                }
                self.rhs[j] = r;
            }
            if !cholesky_in_place(&mut self.work) {
                return false;
            }
            cholesky_solve_in_place(&self.work, self.rhs.as_mut_slice());
            for j in 0..n {
                self.after[j] = if self.held[j] {
                    0.0
                } else {
                    self.free[j] + self.rhs[j]
                };
            }
            for j in 0..n {
                self.impulse[j] = if self.held[j] {
                    let mut l = 0.0;
                    for k in 0..n {
                        l += self.mass[(j, k)] * (self.after[k] - self.free[k]);
                    }
                    l
                } else {
                    self.sign[j] * self.bound[j]
                };
            }
            let mut changed = false;
            for j in 0..n {
                if self.held[j] && self.impulse[j].abs() > self.bound[j] {
                    self.held[j] = false;
                    self.sign[j] = self.impulse[j].signum();
                    changed = true;
                } else if !self.held[j] && self.bound[j] > 0.0 && self.sign[j] * self.after[j] > 0.0
                {
                    self.held[j] = true;
                    changed = true;
                }
            }
            if !changed {
                return true;
            }
        }
        false
    }

    /// The fallback: Gauss–Seidel on `A` from zero, `v⁺ = v* + A λ`, and
    /// the held set as the impulses strictly inside their bounds.
    fn solve_gauss_seidel(&mut self) {
        self.work.copy_from(&self.mass);
        if !cholesky_in_place(&mut self.work) {
            return;
        }
        self.delassus.fill_with_identity();
        cholesky_solve_columns_in_place(&self.work, &mut self.delassus);
        self.impulse.fill(0.0);
        solve_box(
            &self.delassus,
            self.free.as_slice(),
            self.bound.as_slice(),
            self.impulse.as_mut_slice(),
        );
        let n = self.free.len();
        for j in 0..n {
            let mut v = self.free[j];
            for k in 0..n {
                v += self.delassus[(j, k)] * self.impulse[k];
            }
            self.held[j] = self.impulse[j].abs() < self.bound[j];
            self.after[j] = if self.held[j] { 0.0 } else { v };
        }
    }
}

/// Projected Gauss–Seidel on `min ½ λᵀ A λ + λᵀ v` over `|λ_j| ≤ bound_j`,
/// from the `lambda` given. Returns the sweeps taken, or `None` when
/// [`MAX_SWEEPS`] did not reach the tolerance (`lambda` is the last
/// iterate, inside the box).
pub(super) fn solve_box(
    a: &DMatrix<f64>,
    v: &[f64],
    bound: &[f64],
    lambda: &mut [f64],
) -> Option<usize> {
    let n = v.len();
    let scale = bound.iter().fold(0.0f64, |m, b| m.max(*b));
    for (l, b) in lambda.iter_mut().zip(bound) {
        *l = l.clamp(-b, *b);
    }
    for sweep in 1..=MAX_SWEEPS {
        let mut change = 0.0f64;
        for j in 0..n {
            let mut w = v[j];
            for k in 0..n {
                w += a[(j, k)] * lambda[k];
            }
            let next = (lambda[j] - w / a[(j, j)]).clamp(-bound[j], bound[j]);
            change = change.max((next - lambda[j]).abs());
            lambda[j] = next;
        }
        if change <= TOLERANCE * scale {
            return Some(sweep);
        }
    }
    None
}

impl Simulator {
    /// The plant's dry friction over one step of `dt` (the module's law).
    /// `hold_position`: the step has moved `q` already (RK4), so a
    /// sticking joint goes back to where the step started. The link-side
    /// torque sensor records the impulses.
    pub(super) fn dry_friction(&mut self, dt: f64, hold_position: bool) -> Result<(), SimError> {
        if self.plant.coulomb.is_empty() {
            return Ok(());
        }
        let nv = self.model.nv();
        let m = dynamics::crba(&self.model, &mut self.data, &self.x.as_slice()[..nv])?;
        let f = &mut self.dry;
        f.mass.copy_from(m);
        for (j, a) in self.plant.armature.iter().enumerate() {
            f.mass[(j, j)] += a;
        }
        f.free.copy_from(&self.x.rows(nv, nv));
        for j in 0..nv {
            let c = self.plant.coulomb[j];
            f.bound[j] = dt
                * if self.stuck[j] {
                    c * self.plant.stiction
                } else {
                    c
                };
        }
        // A stuck joint that its breakaway impulse cannot hold slides on
        // at the Coulomb level: solve again with that bound.
        loop {
            if !f.solve_active() {
                self.numerics.friction_unconverged += 1;
                f.solve_gauss_seidel();
            }
            let mut broke = false;
            for j in 0..nv {
                let c = dt * self.plant.coulomb[j];
                if self.stuck[j] && f.bound[j] > c && !f.held[j] {
                    f.bound[j] = c;
                    self.stuck[j] = false;
                    broke = true;
                }
            }
            if !broke {
                break;
            }
        }
        for j in 0..nv {
            self.stuck[j] = f.held[j];
            if f.held[j] && hold_position {
                self.x[j] = self.q_start[j];
            }
            self.x[nv + j] = f.after[j];
            if let Some(s) = self.torque_sensor.as_mut() {
                // The friction's impulse, for the link-side reading.
                s.motor_side[j] -= f.impulse[j];
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric positive definite `A` from a fixed seed.
    fn spd(n: usize, seed: u64) -> DMatrix<f64> {
        let mut s = seed;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let b = DMatrix::from_fn(n, n, |_, _| next());
        &b * b.transpose() + DMatrix::identity(n, n) * 0.05
    }

    /// The solution meets the box problem's optimality conditions: inside
    /// its bound a joint's velocity is zero; at its bound the velocity
    /// is against the impulse (friction opposes the motion).
    #[test]
    fn the_impulses_meet_the_box_problems_conditions() {
        for seed in 0..20 {
            let n = 7;
            let a = spd(n, seed);
            let v: Vec<f64> = (0..n)
                .map(|j| ((j as f64 + seed as f64) * 1.7).sin())
                .collect();
            let bound: Vec<f64> = (0..n)
                .map(|j| 0.2 + 0.3 * ((j * 3 + 1) % 5) as f64)
                .collect();
            let mut lambda = vec![0.0; n];
            let sweeps = solve_box(&a, &v, &bound, &mut lambda);
            assert!(sweeps.is_some(), "seed {seed}: no convergence");
            let w = &a * DVector::from_column_slice(&lambda) + DVector::from_column_slice(&v);
            for j in 0..n {
                assert!(lambda[j].abs() <= bound[j]);
                if lambda[j].abs() < bound[j] - 1e-12 {
                    assert!(
                        w[j].abs() < 1e-9,
                        "seed {seed} joint {j}: interior, v⁺ = {}",
                        w[j]
                    );
                } else {
                    // λ_j = +b needs v⁺_j ≤ 0; λ_j = −b needs v⁺_j ≥ 0.
                    assert!(lambda[j] * w[j] <= 1e-9, "seed {seed} joint {j}");
                }
            }
        }
    }

    /// The active sets on the same problems, given `M = A⁻¹`: the same
    /// conditions, exactly (`v⁺ = 0` held, the velocity against the
    /// friction sliding), and Gauss–Seidel's impulses to its tolerance.
    #[test]
    fn the_active_sets_solve_the_same_problems_exactly() {
        let mut settled = 0;
        for seed in 0..20 {
            let n = 7;
            let a = spd(n, seed);
            let mut f = DryFriction::new(n);
            f.mass.copy_from(&a.clone().try_inverse().unwrap());
            for j in 0..n {
                f.free[j] = ((j as f64 + seed as f64) * 1.7).sin();
                f.bound[j] = 0.2 + 0.3 * ((j * 3 + 1) % 5) as f64;
            }
            assert!(f.solve_active(), "seed {seed}: the sets did not settle");
            settled += 1;
            let m = f.mass.clone();
            let dv = DVector::from_iterator(n, (0..n).map(|j| f.after[j] - f.free[j]));
            let residual = (&m * dv - &f.impulse).amax();
            assert!(residual < 1e-12, "seed {seed}: M Δv − λ = {residual:e}");
            for j in 0..n {
                assert!(f.impulse[j].abs() <= f.bound[j] * (1.0 + 1e-12));
                if f.held[j] {
                    assert_eq!(f.after[j], 0.0);
                } else {
                    assert!((f.impulse[j].abs() - f.bound[j]).abs() < 1e-15);
                    assert!(f.impulse[j] * f.after[j] <= 0.0, "seed {seed} joint {j}");
                }
            }
            let mut lambda = vec![0.0; n];
            solve_box(&a, f.free.as_slice(), f.bound.as_slice(), &mut lambda).unwrap();
            for (j, (l, i)) in lambda.iter().zip(f.impulse.iter()).enumerate() {
                assert!((l - i).abs() < 1e-8, "seed {seed} joint {j}");
            }
        }
        assert_eq!(settled, 20);
    }

    /// One joint: the scalar Karnopp step.
    #[test]
    fn one_joint_is_the_scalar_karnopp_step() {
        let m = 4.0;
        let a = DMatrix::from_element(1, 1, 1.0 / m);
        for (v, b, expected) in [
            (0.2, 1.0, 0.0),
            (0.2, 0.5, 0.2 - 0.5 / m),
            (-0.3, 0.2, -0.3 + 0.2 / m),
        ] {
            let mut lambda = [0.0];
            solve_box(&a, &[v], &[b], &mut lambda);
            assert!((v + lambda[0] / m - expected).abs() < 1e-15, "{v} {b}");
        }
    }
}
