//! The generalized-momentum observer (`delayref::force_estimate`, issue
//! 33's first part) against closed forms and independent oracles:
//! * on the paper's rail (a 19 kg free mass, `M` constant) the residual
//!   after a step in external force follows `r_k = (1 − (1 − K dt)^k) τ_ext`,
//!   the closed form of the discrete update the module documents;
//! * on the UR5e held still against a force, the residual settles on
//!   `Jᵀ f` and the force comes back through the Jacobian;
//! * its `β = Cᵀ q̇ − g − τ_f` equals `∂T/∂q − g − τ_f` with `∂T/∂q` a
//!   central difference of the kinetic energy (the identity
//!   `Cᵀ q̇ = ∂T/∂q` of Lagrange's equations), at random moving states;
//! * bad input is a typed error naming what and where.

use crate::common;

use delayref::force_estimate::{MomentumObserver, ObserverError, ObserverFriction};
use delayref::{dynamics, Data, Model};
use nalgebra::{DVector, Matrix6xX, Vector3};

#[test]
fn on_the_paper_rail_the_residual_after_a_force_step_follows_the_discrete_first_order_form() {
    let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    let mut data = Data::new(&model);
    let mass = dynamics::crba(&model, &mut data, &[0.0]).unwrap()[(0, 0)];
    assert_eq!(mass, 19.0, "the paper's cart");
    // A free mass (no friction in the observer, none in this plant), the
    // motor pushing 3 N and the surface 5 N from sample 0 on: the plant's
    // momentum grows by exactly dt (τ + τ_ext) per sample.
    let (tau, external, dt) = (3.0, 5.0, 1e-3);
    for gain in [20.0, 150.0, 1900.0] {
        let mut observer =
            MomentumObserver::new(&model, gain, dt, ObserverFriction::default()).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..3000 {
            let t = k as f64 * dt;
            let v = t * (tau + external) / mass;
            let q = 0.5 * t * t * (tau + external) / mass;
            let r = observer.update(&model, &[q], &[v], &[tau]).unwrap()[0];
            let form = (1.0 - (1.0 - gain * dt).powi(k)) * external;
            worst = worst.max((r - form).abs());
        }
        assert!(
            worst < 1e-9,
            "K = {gain}: off the closed form by {worst:e} N"
        );
        // And it has converged onto the force.
        assert!((observer.residual()[0] - external).abs() < 1e-9);
    }
}

#[test]
fn the_ur5e_held_against_a_force_settles_on_j_transpose_f_and_gives_the_force_back() {
    let model = Model::from_urdf_str(delayref::robots::UR5E_URDF).unwrap();
    let nv = model.nv();
    let tool = model.frame_id("tool0").unwrap();
    let mut data = Data::new(&model);
    let q = [0.2, -1.3, 1.5, -1.8, -1.5, 0.3];
    let point = Vector3::new(0.0, 0.0, 0.02);
    let force = Vector3::new(3.0, -2.0, 12.0);
    dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
    let mut jacobian = Matrix6xX::zeros(nv);
    dynamics::point_jacobian(&model, &data, tool, &point, &mut jacobian).unwrap();
    let external: DVector<f64> = jacobian.fixed_rows::<3>(0).transpose() * force;
    // At rest the joints hold gravity less the external torque.
    let tau = dynamics::gravity_torques(&model, &mut data, &q).unwrap() - &external;
    let mut observer =
        MomentumObserver::new(&model, 100.0, 1e-3, ObserverFriction::default()).unwrap();
    for _ in 0..2000 {
        observer
            .update(&model, &q, &[0.0; 6], tau.as_slice())
            .unwrap();
    }
    let gap = (observer.residual() - &external).amax();
    assert!(gap < 1e-9, "residual off Jᵀf by {gap:e} N·m");
    let back = observer
        .contact_force(&model, &q, tool, &point, 0.0)
        .unwrap();
    assert!((back - force).amax() < 1e-9, "{back:?} against {force:?}");
    // The damped inverse gives a little less, by about λ²/σ² of J.
    let damped = observer
        .contact_force(&model, &q, tool, &point, 1e-2)
        .unwrap();
    assert!((damped - force).norm() < 0.01 * force.norm(), "{damped:?}");
    assert!(damped != back);
}

/// `∂T/∂q` by central differences of the kinetic energy.
fn kinetic_gradient(model: &Model, q: &[f64], v: &[f64]) -> DVector<f64> {
    let mut data = Data::new(model);
    let h = 1e-6;
    DVector::from_fn(q.len(), |i, _| {
        let mut plus = q.to_vec();
        let mut minus = q.to_vec();
        plus[i] += h;
        minus[i] -= h;
        let tp = dynamics::kinetic_energy(model, &mut data, &plus, v).unwrap();
        let tm = dynamics::kinetic_energy(model, &mut data, &minus, v).unwrap();
        (tp - tm) / (2.0 * h)
    })
}

#[test]
fn its_beta_is_the_kinetic_energy_gradient_less_gravity_and_friction_on_both_arms() {
    let mut rng = common::Lcg(33);
    for urdf in [
        delayref::robots::UR5E_URDF,
        delayref::robots::PANDA_ARM_URDF,
    ] {
        let model = Model::from_urdf_str(urdf).unwrap();
        let nv = model.nv();
        let mut data = Data::new(&model);
        let friction = ObserverFriction {
            viscous: (0..nv).map(|j| 0.2 + 0.1 * j as f64).collect(),
            coulomb: vec![1.5; nv],
            coulomb_velocity: 0.05,
        };
        let (gain, dt) = (80.0, 1e-3);
        for _ in 0..5 {
            let q0: Vec<f64> = (0..nv).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let v0: Vec<f64> = (0..nv).map(|_| rng.uniform(-1.5, 1.5)).collect();
            let tau0: Vec<f64> = (0..nv).map(|_| rng.uniform(-5.0, 5.0)).collect();
            let q1: Vec<f64> = q0.iter().zip(&v0).map(|(q, v)| q + dt * v).collect();
            let v1: Vec<f64> = (0..nv).map(|_| rng.uniform(-1.5, 1.5)).collect();
            let mut observer = MomentumObserver::new(&model, gain, dt, friction.clone()).unwrap();
            observer.update(&model, &q0, &v0, &tau0).unwrap();
            let r1 = observer.update(&model, &q1, &v1, &tau0).unwrap().clone();
            // r_1 = K (p_1 − p_0 − dt (τ_0 + β_0)): β_0 recovered.
            let momentum = |data: &mut Data, q: &[f64], v: &[f64]| {
                dynamics::crba(&model, data, q).unwrap() * DVector::from_column_slice(v)
            };
            let p0 = momentum(&mut data, &q0, &v0);
            let p1 = momentum(&mut data, &q1, &v1);
            let beta = (p1 - p0 - r1 / gain) / dt - DVector::from_column_slice(&tau0);
            let g = dynamics::gravity_torques(&model, &mut data, &q0)
                .unwrap()
                .clone();
            let tau_f = DVector::from_fn(nv, |j, _| {
                friction.viscous[j] * v0[j] + 1.5 * (v0[j] / 0.05).tanh()
            });
            let oracle = kinetic_gradient(&model, &q0, &v0) - g - tau_f;
            let gap = (&beta - &oracle).amax();
            assert!(
                gap < 1e-5 * oracle.amax().max(1.0),
                "{}: β off the energy gradient by {gap:e}: {beta:?} vs {oracle:?}",
                model.name()
            );
        }
    }
}

#[test]
fn bad_settings_and_measurements_are_typed_errors_naming_what_and_where() {
    let model = Model::from_urdf_str(delayref::robots::UR5E_URDF).unwrap();
    let none = ObserverFriction::default;
    assert_eq!(
        MomentumObserver::new(&model, 2000.0, 1e-3, none()).unwrap_err(),
        ObserverError::Gain {
            gain: 2000.0,
            dt: 1e-3
        }
    );
    assert!(matches!(
        MomentumObserver::new(&model, f64::NAN, 1e-3, none()),
        Err(ObserverError::Gain { .. })
    ));
    assert_eq!(
        MomentumObserver::new(&model, 50.0, 0.0, none()).unwrap_err(),
        ObserverError::Period(0.0)
    );
    let short = ObserverFriction {
        viscous: vec![0.1; 5],
        ..none()
    };
    let e = MomentumObserver::new(&model, 50.0, 1e-3, short).unwrap_err();
    assert_eq!(
        e.to_string(),
        "observer friction viscous: 5 values for 6 joints (give none or one per joint)"
    );
    let negative = ObserverFriction {
        coulomb: vec![1.0, 1.0, -1.0, 1.0, 1.0, 1.0],
        ..none()
    };
    let e = MomentumObserver::new(&model, 50.0, 1e-3, negative).unwrap_err();
    assert_eq!(
        e.to_string(),
        "observer friction coulomb: [2] = -1: must be finite and non-negative"
    );
    let mut observer = MomentumObserver::new(&model, 50.0, 1e-3, none()).unwrap();
    let q = [0.0; 6];
    let e = observer
        .update(&model, &q, &[0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0], &q)
        .unwrap_err();
    assert_eq!(e.to_string(), "observer input v[3] = NaN: not finite");
    let e = observer.update(&model, &q, &q, &[0.0; 5]).unwrap_err();
    assert_eq!(
        e,
        ObserverError::Length {
            what: "tau",
            got: 5,
            expected: 6
        }
    );
    // A refused sample leaves the observer as it was: it starts on the
    // next good one.
    let r = observer.update(&model, &q, &q, &q).unwrap();
    assert_eq!(r.amax(), 0.0);
}

#[test]
fn the_momentum_is_the_crba_matrix_times_the_velocity_on_both_arms() {
    // `dynamics::momentum_terms`' `p` (the subtrees' spatial momenta, one
    // pass) against the CRBA's matrix times `q̇`: two algorithms for the
    // same `M`; its `g`, carried in the same sweeps, against RNEA's
    // gravity pass, value for value. Its `Cᵀ q̇` is checked against the
    // kinetic energy's gradient through `β` above.
    let mut rng = common::Lcg(7);
    for robot in [delayref::robots::UR5E, delayref::robots::PANDA_ARM] {
        let model = robot.model().unwrap();
        let nv = model.nv();
        let mut data = Data::new(&model);
        let (mut p, mut ct) = (vec![0.0; nv], vec![0.0; nv]);
        for _ in 0..10 {
            let q = rng.vec(nv, -2.5, 2.5);
            let v = rng.vec(nv, -3.0, 3.0);
            let want =
                dynamics::crba(&model, &mut data, &q).unwrap() * DVector::from_column_slice(&v);
            dynamics::momentum_terms(&model, &mut data, &q, &v, &mut p, &mut ct).unwrap();
            let gap = (DVector::from_column_slice(&p) - &want).amax();
            assert!(
                gap < 1e-12 * want.amax().max(1.0),
                "{}: p off by {gap:e}",
                robot.name
            );
            let g = data.g().clone();
            let mut other = Data::new(&model);
            assert_eq!(
                &g,
                dynamics::gravity_torques(&model, &mut other, &q).unwrap()
            );
            assert!(g.amax() > 1.0, "{}: g = {g}", robot.name);
        }
        let q = vec![0.0; nv];
        let e =
            dynamics::momentum_terms(&model, &mut data, &q, &q, &mut [0.0], &mut ct).unwrap_err();
        assert!(e.to_string().contains("momentum"), "{e}");
    }
}
