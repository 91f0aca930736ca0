//! The generalized-momentum observer (`delayref::force_estimate`, issue
//! 33's first part) against closed forms and independent oracles:
//! * on the paper's rail (a 19 kg free mass, `M` constant) the residual
//!   after a step in external force follows `r_k = (1 − (1 − K dt)^k) τ_ext`,
//!   the closed form of the discrete update the module documents;
//! * on the UR5e held still against a force, the residual settles on
//!   `Jᵀ f` and the force comes back through the Jacobian;
//! * a sample after the first is Pinocchio's inverse dynamics of the
//!   shared URDFs (`../shared/golden`) less the measured torque, from the
//!   observer's own RNEA pass and from `M` and `h` given to it;
//! * a velocity error at one sample moves the residual by `K M δ` (to
//!   first order), and back by the next: no `1/dt` gain on `q̇`'s noise;
//! * bad input is a typed error naming what and where.

use crate::common;

use delayref::force_estimate::{MomentumObserver, ObserverError, ObserverFriction};
use delayref::{dynamics, Data, Model};
use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3};

#[test]
fn on_the_paper_rail_the_residual_after_a_force_step_follows_the_discrete_first_order_form() {
    let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    let mut data = Data::new(&model);
    let mass = dynamics::crba(&model, &mut data, &[0.0]).unwrap()[(0, 0)];
    assert_eq!(mass, 19.0, "the paper's cart");
    // A free mass (no friction in the observer, none in this plant), the
    // motor pushing 3 N and the surface 5 N from sample 0 on: the plant's
    // momentum grows by exactly dt (τ + τ_ext) per sample, so
    // M (q̇_k − q̇_{k−1}) = dt (τ_k − h + τ_ext) with h = 0.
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

/// Pinocchio's `[q, v, a, tau = ID(q, v, a)]` of one sample.
type Sample = [Vec<f64>; 4];

/// The shared URDFs' Pinocchio samples, and `M(q)` of each.
fn pinocchio_samples(robot: &str) -> (Model, Vec<Sample>, Vec<DMatrix<f64>>) {
    let shared = common::shared();
    let model = Model::from_urdf_file(shared.join(format!("robots/{robot}.urdf"))).unwrap();
    let golden = common::load_json(&shared.join(format!("golden/{robot}.json")));
    let samples = golden["samples"].as_array().unwrap();
    assert!(!samples.is_empty());
    let field = |s: &serde_json::Value, k: &str| common::vec_of(&s[k]);
    let vectors = samples
        .iter()
        .map(|s| [field(s, "q"), field(s, "v"), field(s, "a"), field(s, "tau")])
        .collect();
    let masses = samples.iter().map(|s| common::mat_of(&s["M"])).collect();
    (model, vectors, masses)
}

#[test]
fn a_sample_after_the_first_is_pinocchios_inverse_dynamics_less_the_measured_torque() {
    // With q̇_0 = v − dt a and sample 1 at Pinocchio's (q, v), the update's
    // u_1 = M(q) (q̇_1 − q̇_0)/dt + h(q, q̇_1) is Pinocchio's ID(q, v, a), so
    // r_1 = K dt (ID + τ_f(v) − τ): from the observer's own RNEA pass, and
    // from Pinocchio's M and h given to `update_from_dynamics`.
    let mut rng = common::Lcg(34);
    for robot in ["panda", "ur5_robot"] {
        let (model, samples, masses) = pinocchio_samples(robot);
        let nv = model.nv();
        let mut data = Data::new(&model);
        let friction = ObserverFriction {
            viscous: (0..nv).map(|j| 0.2 + 0.1 * j as f64).collect(),
            coulomb: vec![1.5; nv],
            coulomb_velocity: 0.05,
        };
        let (gain, dt) = (80.0, 1e-3);
        for ([q, v, a, id], mass) in samples.iter().zip(&masses) {
            let tau = rng.vec(nv, -5.0, 5.0);
            let v0: Vec<f64> = v.iter().zip(a).map(|(v, a)| v - dt * a).collect();
            let tau_f = DVector::from_fn(nv, |j, _| {
                friction.viscous[j] * v[j] + 1.5 * (v[j] / 0.05).tanh()
            });
            let want = (DVector::from_column_slice(id) + tau_f - DVector::from_column_slice(&tau))
                * (gain * dt);
            let scale = gain * dt * DVector::from_column_slice(id).amax().max(1.0);
            let mut own = MomentumObserver::new(&model, gain, dt, friction.clone()).unwrap();
            own.update(&model, q, &v0, &tau).unwrap();
            let r = own.update(&model, q, v, &tau).unwrap();
            let gap = (r - &want).amax();
            assert!(gap < 1e-8 * scale, "{robot}: own pass off by {gap:e}");
            // Pinocchio's M, and its h as ID(q, v, 0) = τ − M a.
            let h = DVector::from_column_slice(id) - mass * DVector::from_column_slice(a);
            let mut given = MomentumObserver::new(&model, gain, dt, friction.clone()).unwrap();
            given.update_from_dynamics(mass, &h, &v0, &tau).unwrap();
            let r = given.update_from_dynamics(mass, &h, v, &tau).unwrap();
            let gap = (r - &want).amax();
            assert!(gap < 1e-8 * scale, "{robot}: given M, h off by {gap:e}");
            // And the contact force from the caller's placements is the
            // one from the observer's own.
            dynamics::forward_kinematics(&model, &mut data, q).unwrap();
            let frame = model.frames().len() - 1;
            let frame = delayref::model::FrameId(frame);
            let point = Vector3::new(0.01, 0.0, 0.05);
            let theirs = given
                .contact_force_in(&model, &data, frame, &point, 1e-3)
                .unwrap();
            let ours = own.contact_force(&model, q, frame, &point, 1e-3).unwrap();
            assert!((theirs - ours).amax() < 1e-9 * ours.amax().max(1.0));
            // A Jacobian the caller holds (an OSC loop's, at the frame's
            // origin) gives the force `contact_force_in` builds, bit for bit.
            let origin = given
                .contact_force_in(&model, &data, frame, &Vector3::zeros(), 1e-3)
                .unwrap();
            let mut jacobian = Matrix6xX::zeros(nv);
            dynamics::frame_jacobian(&model, &data, frame, &mut jacobian).unwrap();
            let held = given.contact_force_from_jacobian(&jacobian, 1e-3).unwrap();
            assert_eq!(held.map(f64::to_bits), origin.map(f64::to_bits), "{robot}");
            assert!(origin.amax() > 0.0, "{robot}: a force to compare");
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
    assert_eq!(
        observer
            .contact_force_from_jacobian(&Matrix6xX::zeros(5), 1e-3)
            .unwrap_err(),
        ObserverError::Length {
            what: "jacobian columns",
            got: 5,
            expected: 6
        }
    );
}

#[test]
fn a_velocity_error_moves_the_residual_by_k_m_delta_and_then_decays() {
    // The module's claim that q̇'s difference is never divided by dt
    // alone: on the UR5e held still, a velocity error δ at one sample moves
    // r by K (M(q) δ + dt C(q, δ) δ) there, K M δ to first order, and by
    // (1 − K dt) times that less K M δ at the next (the difference back),
    // −K² dt M δ to first order, as K (M q̇ − p̂) does in the momentum form.
    let model = Model::from_urdf_str(delayref::robots::UR5E_URDF).unwrap();
    let nv = model.nv();
    let mut data = Data::new(&model);
    let q = [0.2, -1.3, 1.5, -1.8, -1.5, 0.3];
    let tau = dynamics::gravity_torques(&model, &mut data, &q)
        .unwrap()
        .clone();
    let mass = dynamics::crba(&model, &mut data, &q).unwrap().clone();
    let (gain, dt) = (100.0, 1e-3);
    let delta = DVector::from_fn(nv, |j, _| 1e-3 * (j as f64 + 1.0));
    let coriolis =
        dynamics::nonlinear_effects(&model, &mut data, &q, delta.as_slice()).unwrap() - &tau;
    let run = |error_at: Option<usize>| {
        let mut observer =
            MomentumObserver::new(&model, gain, dt, ObserverFriction::default()).unwrap();
        (0..12)
            .map(|k| {
                let v: Vec<f64> = (0..nv)
                    .map(|j| if Some(k) == error_at { delta[j] } else { 0.0 })
                    .collect();
                observer
                    .update(&model, &q, &v, tau.as_slice())
                    .unwrap()
                    .clone()
            })
            .collect::<Vec<_>>()
    };
    let (clean, noisy) = (run(None), run(Some(10)));
    let m_delta = &mass * &delta;
    let jump = &noisy[10] - &clean[10];
    let want = (&m_delta + &coriolis * dt) * gain;
    assert!(
        (&jump - &want).amax() < 1e-9 * want.amax(),
        "{jump:?} against K (M δ + dt C δ) = {want:?}"
    );
    // The quadratic part is small: K M δ to 1e-4.
    assert!((&jump - &m_delta * gain).amax() < 1e-4 * want.amax());
    let next = &noisy[11] - &clean[11];
    let want = &want * (1.0 - gain * dt) - &m_delta * gain;
    assert!(
        (&next - &want).amax() < 1e-9 * want.amax(),
        "{next:?} against {want:?}"
    );
    assert!((&next + &m_delta * (gain * gain * dt)).amax() < 1e-3 * want.amax());
}
