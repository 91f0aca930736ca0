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
//! The solver is projected Gauss–Seidel on `A` (strictly convex, so it
//! converges for any start), in a fixed order from zero impulses:
//! deterministic, a function of the state alone, and allocation-free in
//! buffers made with the simulator. On one joint it is the scalar Karnopp step exactly:
//! `v⁺ = 0` when `|v*| m ≤ dt c`, else `v* − sign(v*) dt c / m`.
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
use crate::spatial::linalg::{cholesky_in_place, cholesky_solve_columns_in_place};

/// Most Gauss–Seidel sweeps per solve.
const MAX_SWEEPS: usize = 500;

/// A sweep whose largest impulse change is at most this fraction of the
/// largest bound ends the solve.
const TOLERANCE: f64 = 1e-13;

/// The buffers of the friction step, sized at construction.
#[derive(Clone, Debug)]
pub(super) struct DryFriction {
    /// `A = (M + diag(armature))⁻¹`, then its factor's workspace.
    delassus: DMatrix<f64>,
    /// The factor of `M + diag(armature)`.
    factor: DMatrix<f64>,
    /// The impulses `λ`, N·m·s.
    impulse: DVector<f64>,
    /// The bounds `dt c_j`.
    bound: DVector<f64>,
    /// The velocity before the friction, `v*`.
    free: DVector<f64>,
}

impl DryFriction {
    pub(super) fn new(nv: usize) -> Self {
        Self {
            delassus: DMatrix::zeros(nv, nv),
            factor: DMatrix::zeros(nv, nv),
            impulse: DVector::zeros(nv),
            bound: DVector::zeros(nv),
            free: DVector::zeros(nv),
        }
    }
}

/// Projected Gauss–Seidel on `min ½ λᵀ A λ + λᵀ v` over `|λ_j| ≤ bound_j`,
/// from the `lambda` given. Returns the sweeps taken.
pub(super) fn solve_box(a: &DMatrix<f64>, v: &[f64], bound: &[f64], lambda: &mut [f64]) -> usize {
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
            return sweep;
        }
    }
    MAX_SWEEPS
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
        f.factor.copy_from(m);
        for (j, a) in self.plant.armature.iter().enumerate() {
            f.factor[(j, j)] += a;
        }
        if !cholesky_in_place(&mut f.factor) {
            return Err(SimError::Diverged { t: self.t });
        }
        f.delassus.fill_with_identity();
        cholesky_solve_columns_in_place(&f.factor, &mut f.delassus);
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
        // From zero every step, so that the step depends on the state
        // alone. A stuck joint that its breakaway impulse cannot hold
        // slides on at the Coulomb level: solve again with that bound.
        f.impulse.fill(0.0);
        loop {
            solve_box(
                &f.delassus,
                f.free.as_slice(),
                f.bound.as_slice(),
                f.impulse.as_mut_slice(),
            );
            let mut broke = false;
            for j in 0..nv {
                let c = dt * self.plant.coulomb[j];
                if self.stuck[j] && f.bound[j] > c && f.impulse[j].abs() >= f.bound[j] {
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
            let mut v = f.free[j];
            for k in 0..nv {
                v += f.delassus[(j, k)] * f.impulse[k];
            }
            let inside = f.impulse[j].abs() < f.bound[j];
            self.stuck[j] = inside;
            if inside {
                v = 0.0;
                if hold_position {
                    self.x[j] = self.q_start[j];
                }
            }
            self.x[nv + j] = v;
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
            assert!(sweeps < MAX_SWEEPS, "seed {seed}: no convergence");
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
