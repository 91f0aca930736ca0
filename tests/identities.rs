//! Identities of rigid-body dynamics on random configurations of every robot
//! (bundled, branched test tree, and the shared Panda and UR5):
//! M symmetric positive definite, rnea = M a + h, g = rnea(q, 0, 0),
//! aba inverts rnea, Jacobian and J̇q̇ against finite differences of
//! kinematics, and the power balance dE/dt = q̇ᵀτ without gravity.

use crate::common;

use common::*;
use delayref::{dynamics, Data, Model};
use nalgebra::{DVector, Matrix6xX, Vector3};
use proptest::prelude::*;

struct Robot {
    name: String,
    model: Model,
}

fn robots() -> Vec<Robot> {
    all_robots()
        .into_iter()
        .map(|(name, path)| Robot {
            model: Model::from_urdf_file(&path).unwrap_or_else(|e| panic!("{name}: {e}")),
            name,
        })
        .collect()
}

/// A configuration inside the limits (clamped to ±π) and random rates.
fn state(model: &Model, rng: &mut Lcg) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let l = model.limits();
    let q = (0..model.nv())
        .map(|i| {
            let lo = l.position_lower[i].max(-std::f64::consts::PI);
            let hi = l.position_upper[i].min(std::f64::consts::PI);
            rng.uniform(lo, hi)
        })
        .collect();
    (
        q,
        rng.vec(model.nv(), -2.0, 2.0),
        rng.vec(model.nv(), -3.0, 3.0),
    )
}

fn rel_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    let scale = want.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    assert_close(what, got, want, 0.0, tol * scale);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        for r in robots() {
            let mut data = Data::new(&r.model);
            let (q, _, _) = state(&r.model, &mut rng);
            let m = dynamics::crba(&r.model, &mut data, &q).unwrap().clone();
            let asym = (&m - m.transpose()).abs().max();
            prop_assert!(asym <= 1e-14 * m.abs().max(), "{}: asymmetry {asym}", r.name);
            let eig = m.clone().symmetric_eigenvalues();
            prop_assert!(eig.min() > 0.0, "{}: eigenvalues {eig}", r.name);
            prop_assert!(m.cholesky().is_some(), "{}: Cholesky failed", r.name);
        }
    }

    #[test]
    fn rnea_equals_mass_matrix_times_a_plus_h(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        for r in robots() {
            let mut data = Data::new(&r.model);
            let (q, v, a) = state(&r.model, &mut rng);
            let tau = dynamics::rnea(&r.model, &mut data, &q, &v, &a).unwrap().clone();
            let h = dynamics::nonlinear_effects(&r.model, &mut data, &q, &v).unwrap().clone();
            let m = dynamics::crba(&r.model, &mut data, &q).unwrap().clone();
            let expect = m * DVector::from_column_slice(&a) + h;
            rel_close(&format!("{} rnea", r.name), tau.as_slice(), expect.as_slice(), 1e-12);
        }
    }

    #[test]
    fn gravity_is_rnea_at_rest(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        for r in robots() {
            let mut data = Data::new(&r.model);
            let (q, _, _) = state(&r.model, &mut rng);
            let zero = vec![0.0; r.model.nv()];
            let g = dynamics::gravity_torques(&r.model, &mut data, &q).unwrap().clone();
            let t = dynamics::rnea(&r.model, &mut data, &q, &zero, &zero).unwrap().clone();
            rel_close(&format!("{} g", r.name), g.as_slice(), t.as_slice(), 1e-14);
            // and g is the gradient of the potential energy (central difference)
            let h = 1e-6;
            for i in 0..r.model.nv() {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                let d = (dynamics::potential_energy(&r.model, &mut data, &qp).unwrap()
                    - dynamics::potential_energy(&r.model, &mut data, &qm).unwrap()) / (2.0 * h);
                prop_assert!((d - g[i]).abs() <= 1e-6 * (1.0 + g[i].abs()), "{} dV/dq{i} {d} vs g {}", r.name, g[i]);
            }
        }
    }

    #[test]
    fn aba_inverts_rnea(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        for r in robots() {
            let mut data = Data::new(&r.model);
            let (q, v, a) = state(&r.model, &mut rng);
            let tau = dynamics::rnea(&r.model, &mut data, &q, &v, &a).unwrap().clone();
            let ddq = dynamics::aba(&r.model, &mut data, &q, &v, tau.as_slice()).unwrap().clone();
            // M can be ill-conditioned (light wrist links): compare in the M-norm scale.
            rel_close(&format!("{} aba", r.name), ddq.as_slice(), &a, 1e-9);
        }
    }

    #[test]
    fn kinetic_energy_is_half_v_m_v(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        for r in robots() {
            let mut data = Data::new(&r.model);
            let (q, v, _) = state(&r.model, &mut rng);
            let ke = dynamics::kinetic_energy(&r.model, &mut data, &q, &v).unwrap();
            let m = dynamics::crba(&r.model, &mut data, &q).unwrap();
            let vv = DVector::from_column_slice(&v);
            let expect = 0.5 * vv.dot(&(m * &vv));
            prop_assert!((ke - expect).abs() <= 1e-12 * expect.abs().max(1.0), "{}: {ke} vs {expect}", r.name);
        }
    }

    #[test]
    fn jacobian_matches_finite_difference_of_kinematics(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        let h = f64::EPSILON.sqrt();
        for r in robots() {
            let model = &r.model;
            let mut data = Data::new(model);
            let (q, _, _) = state(model, &mut rng);
            let mut jac = Matrix6xX::zeros(model.nv());
            for (fi, frame) in model.frames().iter().enumerate() {
                let id = delayref::model::FrameId(fi);
                dynamics::forward_kinematics(model, &mut data, &q).unwrap();
                dynamics::frame_jacobian(model, &data, id, &mut jac).unwrap();
                for i in 0..model.nv() {
                    let mut qp = q.clone();
                    let mut qm = q.clone();
                    qp[i] += h;
                    qm[i] -= h;
                    dynamics::forward_kinematics(model, &mut data, &qp).unwrap();
                    let xp = dynamics::frame_placement(model, &data, id).unwrap();
                    dynamics::forward_kinematics(model, &mut data, &qm).unwrap();
                    let xm = dynamics::frame_placement(model, &data, id).unwrap();
                    let dp = (xp.translation - xm.translation) / (2.0 * h);
                    // Small rotation: dR ≈ I + [θ]×, θ = vee(skew part); exact to O(θ³).
                    let dr = xp.rotation * xm.rotation.transpose();
                    let w = Vector3::new(dr[(2, 1)] - dr[(1, 2)], dr[(0, 2)] - dr[(2, 0)], dr[(1, 0)] - dr[(0, 1)])
                        / (4.0 * h);
                    let col = jac.column(i);
                    let got: Vec<f64> = col.iter().copied().collect();
                    let want = [dp.x, dp.y, dp.z, w.x, w.y, w.z];
                    assert_close(&format!("{} J[{}] col {i}", r.name, frame.name), &got, &want, 0.0, 2e-7);
                }
            }
        }
    }

    #[test]
    fn bias_acceleration_matches_finite_difference_of_jacobian(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        let h = 1e-6;
        for r in robots() {
            let model = &r.model;
            let mut data = Data::new(model);
            let (q, v, _) = state(model, &mut rng);
            let vv = DVector::from_column_slice(&v);
            let mut jac = Matrix6xX::zeros(model.nv());
            for (fi, frame) in model.frames().iter().enumerate() {
                let id = delayref::model::FrameId(fi);
                let bias = dynamics::frame_bias_acceleration(model, &mut data, &q, &v, id).unwrap();
                let qp: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a + h * b).collect();
                let qm: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a - h * b).collect();
                dynamics::forward_kinematics(model, &mut data, &qp).unwrap();
                dynamics::frame_jacobian(model, &data, id, &mut jac).unwrap();
                let tp = &jac * &vv;
                dynamics::forward_kinematics(model, &mut data, &qm).unwrap();
                dynamics::frame_jacobian(model, &data, id, &mut jac).unwrap();
                let tm = &jac * &vv;
                let fd = (tp - tm) / (2.0 * h);
                assert_close(&format!("{} J̇q̇[{}]", r.name, frame.name), bias.as_slice(), fd.as_slice(), 1e-6, 1e-6);
            }
        }
    }

    #[test]
    fn power_balance_without_gravity(seed in any::<u64>()) {
        let mut rng = Lcg(seed);
        let h = 1e-5;
        for r in robots() {
            let mut model = r.model.clone();
            model.set_gravity(Vector3::zeros()).unwrap();
            let mut data = Data::new(&model);
            let (q, v, _) = state(&model, &mut rng);
            let tau = rng.vec(model.nv(), -5.0, 5.0);
            let ddq = dynamics::aba(&model, &mut data, &q, &v, &tau).unwrap().clone();
            let step = |s: f64| -> (Vec<f64>, Vec<f64>) {
                (q.iter().zip(&v).map(|(a, b)| a + s * b).collect(),
                 v.iter().zip(ddq.iter()).map(|(a, b)| a + s * b).collect())
            };
            let (qp, vp) = step(h);
            let (qm, vm) = step(-h);
            let de = (dynamics::kinetic_energy(&model, &mut data, &qp, &vp).unwrap()
                - dynamics::kinetic_energy(&model, &mut data, &qm, &vm).unwrap()) / (2.0 * h);
            let power: f64 = v.iter().zip(&tau).map(|(a, b)| a * b).sum();
            prop_assert!((de - power).abs() <= 1e-6 * (1.0 + power.abs()), "{}: dE/dt {de} vs q̇ᵀτ {power}", r.name);
        }
    }
}
