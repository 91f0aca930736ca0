#![allow(clippy::needless_range_loop)]
//! The torque QP against an independent solution (enumeration of active
//! sets on small random problems), its unconstrained limit, and its fallbacks.

use crate::common;

use common::Lcg;
use delayref::qp::{Fallback, QpInput, QpSettings, TorqueQp};
use nalgebra::{DMatrix, DVector};

/// A random SPD matrix (inverse mass matrix).
fn spd(rng: &mut Lcg, n: usize) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
    &a * a.transpose() + DMatrix::identity(n, n) * 0.3
}

struct Problem {
    w: DMatrix<f64>,
    tau0: Vec<f64>,
    tau1: Vec<f64>,
    bias: Vec<f64>,
    r_des: f64,
    reg: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
    rlim: f64,
    alim: Option<f64>,
}

impl Problem {
    /// The objective from its definition.
    fn cost(&self, x: &DVector<f64>) -> f64 {
        let n = self.tau0.len();
        let e =
            DVector::from_iterator(n, (0..n).map(|i| x[i] - self.tau0[i] - self.tau1[i] * x[n]));
        0.5 * e.dot(&(&self.w * &e)) + 0.5 * self.reg * (x[n] - self.r_des).powi(2)
    }
    /// Constraints G x ≤ h from their definitions.
    fn constraints(&self) -> (DMatrix<f64>, DVector<f64>) {
        let n = self.tau0.len();
        let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
        for i in 0..n {
            let mut g = vec![0.0; n + 1];
            g[i] = 1.0;
            rows.push((g.clone(), self.hi[i]));
            g[i] = -1.0;
            rows.push((g, -self.lo[i]));
        }
        let mut g = vec![0.0; n + 1];
        g[n] = 1.0;
        rows.push((g.clone(), self.rlim));
        g[n] = -1.0;
        rows.push((g, self.rlim));
        if let Some(a) = self.alim {
            // |W (τ − bias)| ≤ a per joint
            let wb = &self.w * DVector::from_column_slice(&self.bias);
            for i in 0..n {
                let mut g: Vec<f64> = (0..n).map(|j| self.w[(i, j)]).collect();
                g.push(0.0);
                rows.push((g.clone(), a + wb[i]));
                rows.push((g.iter().map(|v| -v).collect(), a - wb[i]));
            }
        }
        let m = rows.len();
        (
            DMatrix::from_fn(m, n + 1, |r, c| rows[r].0[c]),
            DVector::from_iterator(m, rows.iter().map(|r| r.1)),
        )
    }
    /// The minimiser by enumerating active sets (KKT systems).
    /// `None` when no active set gives a feasible KKT point (infeasible problem).
    fn brute_force(&self) -> Option<DVector<f64>> {
        let n = self.tau0.len();
        let nx = n + 1;
        // Hessian and gradient at 0 by finite differences of the exact quadratic.
        let mut p = DMatrix::zeros(nx, nx);
        let mut q = DVector::zeros(nx);
        let f0 = self.cost(&DVector::zeros(nx));
        for i in 0..nx {
            let mut e = DVector::zeros(nx);
            e[i] = 1.0;
            let fp = self.cost(&e);
            let fm = self.cost(&(-&e));
            p[(i, i)] = fp + fm - 2.0 * f0;
            q[i] = 0.5 * (fp - fm);
        }
        for i in 0..nx {
            for j in 0..i {
                let mut e = DVector::zeros(nx);
                e[i] = 1.0;
                e[j] = 1.0;
                let v = self.cost(&e) - f0 - q[i] - q[j] - 0.5 * p[(i, i)] - 0.5 * p[(j, j)];
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
        let (g, h) = self.constraints();
        let m = g.nrows();
        let mut best: Option<(f64, DVector<f64>)> = None;
        let mut subset = vec![];
        fn rec(k: usize, m: usize, max: usize, subset: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
            out.push(subset.clone());
            if subset.len() == max {
                return;
            }
            for i in k..m {
                subset.push(i);
                rec(i + 1, m, max, subset, out);
                subset.pop();
            }
        }
        let mut all = Vec::new();
        rec(0, m, nx, &mut subset, &mut all);
        for s in all {
            let k = s.len();
            let mut kkt = DMatrix::zeros(nx + k, nx + k);
            let mut rhs = DVector::zeros(nx + k);
            kkt.view_mut((0, 0), (nx, nx)).copy_from(&p);
            for (a, &row) in s.iter().enumerate() {
                for c in 0..nx {
                    kkt[(nx + a, c)] = g[(row, c)];
                    kkt[(c, nx + a)] = g[(row, c)];
                }
                rhs[nx + a] = h[row];
            }
            rhs.rows_mut(0, nx).copy_from(&(-&q));
            let Some(sol) = kkt.lu().solve(&rhs) else {
                continue;
            };
            let x = sol.rows(0, nx).into_owned();
            let feasible = (&g * &x - &h).iter().all(|v| *v <= 1e-9);
            let duals_ok = sol.rows(nx, k).iter().all(|l| *l >= -1e-9);
            if feasible && duals_ok {
                let c = self.cost(&x);
                if best.as_ref().is_none_or(|b| c < b.0) {
                    best = Some((c, x));
                }
            }
        }
        best.map(|b| b.1)
    }
}

fn random_problem(rng: &mut Lcg, n: usize, with_accel: bool) -> Problem {
    let w = spd(rng, n);
    Problem {
        tau0: rng.vec(n, -20.0, 20.0),
        tau1: rng.vec(n, -5.0, 5.0),
        bias: rng.vec(n, -3.0, 3.0),
        r_des: rng.uniform(-1.0, 1.0),
        reg: 1e-2,
        lo: rng.vec(n, -12.0, -4.0),
        hi: rng.vec(n, 4.0, 12.0),
        rlim: 2.0,
        alim: with_accel.then(|| 8.0 + rng.uniform(0.0, 10.0)),
        w,
    }
}

fn solve(p: &Problem) -> (Vec<f64>, f64, Option<Fallback>, TorqueQp) {
    let n = p.tau0.len();
    // Tight tolerances: an interior-point gap ε bounds the error along the
    // flattest direction of the objective only to √(ε / λ_min).
    let s = QpSettings {
        regularization: p.reg,
        path_rate_change_limit: p.rlim,
        joint_acceleration_limit: p.alim,
        tolerance: 1e-13,
        max_iter: 100,
        deadline: delayref::qp::Deadline::WallClock(1.0),
        joint_limits: None,
    };
    let mut qp = TorqueQp::new(&p.lo, &p.hi, s).unwrap();
    let mut tau = vec![0.0; n];
    let out = qp.solve(
        &QpInput {
            mass_inverse: &p.w,
            tau0: &p.tau0,
            tau1: &p.tau1,
            bias: &p.bias,
            rate_change_desired: p.r_des,
            acceleration_bounds: None,
        },
        &mut tau,
    );
    (tau, out.rate_change, out.fallback, qp)
}

#[test]
fn qp_matches_an_enumeration_of_active_sets() {
    let mut rng = Lcg(77);
    let mut active_cases = 0;
    let mut infeasible_cases = 0;
    for case in 0..60 {
        let n = 2 + case % 2;
        let p = random_problem(&mut rng, n, case % 3 == 0);
        let (tau, r, fb, _) = solve(&p);
        let want = p.brute_force();
        if fb.is_some() {
            // A fallback is right only where the enumeration finds the problem infeasible.
            assert!(
                want.is_none(),
                "case {case}: the QP fell back ({fb:?}) on a feasible problem"
            );
            infeasible_cases += 1;
            continue;
        }
        let want = want.unwrap_or_else(|| panic!("case {case}: solved an infeasible problem"));
        let got = DVector::from_iterator(n + 1, tau.iter().copied().chain([r]));
        assert!(
            (&got - &want).norm() <= 1e-6 * (1.0 + want.norm()),
            "case {case}: QP {got} (cost {}) vs enumeration {want} (cost {})",
            p.cost(&got),
            p.cost(&want)
        );
        if (0..n).any(|i| (tau[i] - p.hi[i]).abs() < 1e-6 || (tau[i] - p.lo[i]).abs() < 1e-6) {
            active_cases += 1;
        }
    }
    println!("{active_cases} cases with active torque limits, {infeasible_cases} infeasible");
    assert!(
        active_cases > 10,
        "the comparison must include active limits ({active_cases})"
    );
}

#[test]
fn without_active_limits_the_qp_returns_the_unconstrained_torque() {
    let mut rng = Lcg(5);
    for _ in 0..20 {
        let mut p = random_problem(&mut rng, 7, false);
        p.lo = vec![-1e3; 7];
        p.hi = vec![1e3; 7];
        p.r_des = 0.0;
        p.tau1 = vec![0.0; 7];
        let (tau, r, fb, _) = solve(&p);
        assert_eq!(fb, None);
        for i in 0..7 {
            assert!(
                (tau[i] - p.tau0[i]).abs() <= 1e-6,
                "τ {} vs {}",
                tau[i],
                p.tau0[i]
            );
        }
        assert!(r.abs() <= 1e-6);
    }
}

#[test]
fn infeasible_limits_nan_inputs_and_time_outs_fall_back_to_the_clamped_torque() {
    let mut rng = Lcg(9);
    // Gravity load above τ_max with an acceleration bound: no τ in the limits keeps |q̈| ≤ a.
    let mut p = random_problem(&mut rng, 2, true);
    p.w = DMatrix::identity(2, 2);
    p.bias = vec![50.0, 0.0]; // needs τ₀ ≥ 49 for |q̈₀| ≤ 1
    p.alim = Some(1.0);
    p.hi = vec![10.0, 10.0];
    let (tau, _, fb, qp) = solve(&p);
    assert_eq!(fb, Some(Fallback::NotSolved));
    assert_eq!(qp.stats().fallbacks, 1);
    for i in 0..2 {
        assert_eq!(tau[i], p.tau0[i].clamp(p.lo[i], p.hi[i]));
    }
    // NaN input.
    let mut p = random_problem(&mut rng, 3, false);
    p.tau0[1] = f64::NAN;
    let (tau, _, fb, _) = solve(&p);
    assert_eq!(fb, Some(Fallback::NonFinite));
    assert!(tau.iter().all(|t| t.is_finite()));
    // A time limit no solve can meet.
    let p = random_problem(&mut rng, 3, true);
    let s = QpSettings {
        deadline: delayref::qp::Deadline::WallClock(1e-12),
        joint_acceleration_limit: p.alim,
        ..QpSettings::default()
    };
    let mut qp = TorqueQp::new(&p.lo, &p.hi, s).unwrap();
    let mut tau = vec![0.0; 3];
    let out = qp.solve(
        &QpInput {
            mass_inverse: &p.w,
            tau0: &p.tau0,
            tau1: &p.tau1,
            bias: &p.bias,
            rate_change_desired: 0.0,
            acceleration_bounds: None,
        },
        &mut tau,
    );
    assert_eq!(out.fallback, Some(Fallback::NotSolved));
    for i in 0..3 {
        assert_eq!(tau[i], p.tau0[i].clamp(p.lo[i], p.hi[i]));
    }
    // Bad settings are errors.
    assert!(TorqueQp::new(&[1.0], &[0.0], QpSettings::default()).is_err());
    assert!(TorqueQp::new(
        &[0.0],
        &[1.0],
        QpSettings {
            regularization: 0.0,
            ..QpSettings::default()
        }
    )
    .is_err());
}
