//! Inner loops against their defining equations, on random states.

use crate::common;

use common::arms::*;
use common::Lcg;
use delayref::control::{
    InnerInput, InnerLoop, JointComputedTorque, JointCtGains, OperationalSpace,
    OperationalSpaceGains, TaskReference,
};
use delayref::{dynamics, Data};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6xX, Vector3};

fn reference(rng: &mut Lcg, p: Vector3<f64>, r: Matrix3<f64>) -> TaskReference {
    let v = |rng: &mut Lcg| {
        Vector3::new(
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
        )
    };
    TaskReference {
        position: p + v(rng) * 0.1,
        rotation: r,
        velocity: v(rng),
        angular_velocity: v(rng),
        acceleration: v(rng),
        angular_acceleration: v(rng),
    }
}

#[test]
fn operational_space_null_torque_does_not_accelerate_the_task() {
    for arm in ARMS {
        let model = arm.model();
        let tool = model.frame_id(arm.tool()).unwrap();
        let mut data = Data::new(&model);
        let mut rng = Lcg(11);
        let home = arm.home();
        let x0 = home_pose(&model, arm);
        for _ in 0..10 {
            let q: Vec<f64> = home.iter().map(|h| h + rng.uniform(-0.3, 0.3)).collect();
            let v: Vec<f64> = (0..model.nv()).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let r = reference(&mut rng, x0.translation, x0.rotation);
            let input = InnerInput {
                reference: &r,
                q: &q,
                v: &v,
                state: &[],
            };
            let mut with =
                OperationalSpace::new(&model, tool, OperationalSpaceGains::default(), &home)
                    .unwrap();
            let mut without = OperationalSpace::new(
                &model,
                tool,
                OperationalSpaceGains {
                    kp_null: 0.0,
                    kd_null: 0.0,
                    ..Default::default()
                },
                &home,
            )
            .unwrap();
            let (mut t1, mut t2) = (DVector::zeros(model.nv()), DVector::zeros(model.nv()));
            with.torque(&model, &mut data, &input, &mut t1, &mut [])
                .unwrap();
            without
                .torque(&model, &mut data, &input, &mut t2, &mut [])
                .unwrap();
            let dtau = &t1 - &t2;
            // Task acceleration caused by δτ: J M⁻¹ δτ, must vanish.
            let m = dynamics::crba(&model, &mut data, &q).unwrap().clone();
            let mut j = Matrix6xX::zeros(model.nv());
            dynamics::frame_jacobian(&model, &data, tool, &mut j).unwrap();
            let acc = DMatrix::from_column_slice(6, model.nv(), j.as_slice())
                * m.clone().lu().solve(&dtau).unwrap();
            // Scale: the task acceleration the unprojected posture command
            // M⁻¹τ₀ = k_n (q_p − q) − d_n q̇ would cause.
            let g = OperationalSpaceGains::default();
            let a0 = DVector::from_iterator(
                model.nv(),
                (0..model.nv()).map(|i| g.kp_null * (home[i] - q[i]) - g.kd_null * v[i]),
            );
            let scale = (DMatrix::from_column_slice(6, model.nv(), j.as_slice()) * a0).norm();
            assert!(
                acc.norm() <= 1e-9 * scale,
                "{arm:?}: |J M⁻¹ δτ| = {:e} vs unprojected {scale:e}",
                acc.norm()
            );
            if arm == Arm::Panda {
                assert!(
                    dtau.norm() > 1e-3,
                    "the posture task acts on the redundant arm"
                );
            }
        }
    }
}

#[test]
fn joint_computed_torque_realises_the_reference_task_acceleration_when_tracking() {
    for arm in ARMS {
        let model = arm.model();
        let tool = model.frame_id(arm.tool()).unwrap();
        let nv = model.nv();
        let mut data = Data::new(&model);
        let mut rng = Lcg(21);
        let home = arm.home();
        for _ in 0..10 {
            let q: Vec<f64> = home.iter().map(|h| h + rng.uniform(-0.3, 0.3)).collect();
            dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
            let x = dynamics::frame_placement(&model, &data, tool).unwrap();
            // Reference at the current pose (zero IK error), moving and accelerating.
            let r = TaskReference {
                position: x.translation,
                rotation: x.rotation,
                ..reference(&mut rng, x.translation, x.rotation)
            };
            let gains = JointCtGains {
                null_gain: 0.0,
                ..JointCtGains::default()
            };
            let mut ct = JointComputedTorque::new(&model, tool, gains, &home).unwrap();
            let (mut tau, mut qd_dot) = (DVector::zeros(nv), vec![0.0; nv]);
            let zero = vec![0.0; nv];
            ct.torque(
                &model,
                &mut data,
                &InnerInput {
                    reference: &r,
                    q: &q,
                    v: &zero,
                    state: &q,
                },
                &mut tau,
                &mut qd_dot,
            )
            .unwrap();
            // Now the arm moves exactly at q̇_d: q̈ from the torque must give the reference task acceleration.
            let v = qd_dot.clone();
            ct.torque(
                &model,
                &mut data,
                &InnerInput {
                    reference: &r,
                    q: &q,
                    v: &v,
                    state: &q,
                },
                &mut tau,
                &mut qd_dot,
            )
            .unwrap();
            let qdd = dynamics::aba(&model, &mut data, &q, &v, tau.as_slice())
                .unwrap()
                .clone();
            dynamics::forward_kinematics_acceleration(&model, &mut data, &q, &v, qdd.as_slice())
                .unwrap();
            let acc =
                dynamics::point_bias_acceleration(&model, &data, tool, &Vector3::zeros()).unwrap();
            let want = r.twist_rate();
            let twist = {
                let mut j = Matrix6xX::zeros(nv);
                dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
                dynamics::frame_jacobian(&model, &data, tool, &mut j).unwrap();
                DMatrix::from_column_slice(6, nv, j.as_slice()) * DVector::from_column_slice(&v)
            };
            let want_twist = r.twist();
            // Damped least squares trades a little accuracy (λ = 0.02) for bounded rates.
            assert!(
                (DVector::from_column_slice(want_twist.as_slice()) - &twist).norm()
                    <= 2e-2 * want_twist.norm(),
                "{arm:?}: twist {twist} vs {want_twist}"
            );
            assert!(
                (acc - want).norm() <= 2e-2 * (want.norm() + 1.0),
                "{arm:?}: task acceleration {acc} vs {want}"
            );
        }
    }
}

#[test]
fn operational_space_realises_the_commanded_task_acceleration_exactly() {
    for arm in ARMS {
        let model = arm.model();
        let tool = model.frame_id(arm.tool()).unwrap();
        let nv = model.nv();
        let mut data = Data::new(&model);
        let mut rng = Lcg(31);
        let home = arm.home();
        let x0 = home_pose(&model, arm);
        for _ in 0..10 {
            let q: Vec<f64> = home.iter().map(|h| h + rng.uniform(-0.3, 0.3)).collect();
            let v: Vec<f64> = (0..nv).map(|_| rng.uniform(-1.0, 1.0)).collect();
            let r = reference(&mut rng, x0.translation, x0.rotation);
            let gains = OperationalSpaceGains::default();
            let mut osc = OperationalSpace::new(&model, tool, gains, &home).unwrap();
            let mut tau = DVector::zeros(nv);
            osc.torque(
                &model,
                &mut data,
                &InnerInput {
                    reference: &r,
                    q: &q,
                    v: &v,
                    state: &[],
                },
                &mut tau,
                &mut [],
            )
            .unwrap();
            // The commanded task acceleration, from the definitions.
            dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
            let x = dynamics::frame_placement(&model, &data, tool).unwrap();
            let mut j = Matrix6xX::zeros(nv);
            dynamics::frame_jacobian(&model, &data, tool, &mut j).unwrap();
            let twist =
                DMatrix::from_column_slice(6, nv, j.as_slice()) * DVector::from_column_slice(&v);
            let e_p = r.position - x.translation;
            let e_r = delayref::spatial::rotation_log(&(r.rotation * x.rotation.transpose()));
            let mut a_cmd = nalgebra::Vector6::zeros();
            for k in 0..3 {
                a_cmd[k] = r.acceleration[k]
                    + gains.kd[k] * (r.velocity[k] - twist[k])
                    + gains.kp[k] * e_p[k];
                a_cmd[3 + k] = r.angular_acceleration[k]
                    + gains.kd[3 + k] * (r.angular_velocity[k] - twist[3 + k])
                    + gains.kp[3 + k] * e_r[k];
            }
            // What the arm does under τ: ẍ = J q̈ + J̇ q̇.
            let qdd = dynamics::aba(&model, &mut data, &q, &v, tau.as_slice())
                .unwrap()
                .clone();
            dynamics::forward_kinematics_acceleration(&model, &mut data, &q, &v, qdd.as_slice())
                .unwrap();
            let acc =
                dynamics::point_bias_acceleration(&model, &data, tool, &Vector3::zeros()).unwrap();
            assert!(
                (acc - a_cmd).norm() <= 1e-8 * (1.0 + a_cmd.norm()),
                "{arm:?}: ẍ {acc} vs a_cmd {a_cmd}"
            );
        }
    }
}

/// A measured state near `home`: q within ±0.3 rad, q̇ within ±1 rad/s.
fn measured_state(seed: u64, home: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Lcg(seed);
    let q = home.iter().map(|h| h + rng.uniform(-0.3, 0.3)).collect();
    let v = home.iter().map(|_| rng.uniform(-1.0, 1.0)).collect();
    (q, v)
}

#[test]
fn loops_that_say_so_leave_the_mass_matrix_and_bias_of_the_measured_state() {
    for arm in ARMS {
        let model = arm.model();
        let tool = model.frame_id(arm.tool()).unwrap();
        let nv = model.nv();
        let home = arm.home();
        let x0 = home_pose(&model, arm);
        let (q, v) = measured_state(41, &home);
        let mut rng = Lcg(42);
        let r = reference(&mut rng, x0.translation, x0.rotation);
        let loops: Vec<Box<dyn InnerLoop>> = vec![
            Box::new(
                OperationalSpace::new(&model, tool, OperationalSpaceGains::default(), &home)
                    .unwrap(),
            ),
            Box::new(
                JointComputedTorque::new(&model, tool, JointCtGains::default(), &home).unwrap(),
            ),
        ];
        for mut l in loops {
            assert!(l.leaves_mass_matrix_and_bias());
            let mut data = Data::new(&model);
            let state = home.clone();
            let mut rate = vec![0.0; l.state_len()];
            let st: &[f64] = if l.state_len() > 0 { &state } else { &[] };
            l.torque(
                &model,
                &mut data,
                &InnerInput {
                    reference: &r,
                    q: &q,
                    v: &v,
                    state: st,
                },
                &mut DVector::zeros(nv),
                &mut rate,
            )
            .unwrap();
            let (m_left, h_left) = (data.mass_matrix().clone(), data.nle().clone());
            let mut fresh = Data::new(&model);
            let m = dynamics::crba(&model, &mut fresh, &q).unwrap().clone();
            let h = dynamics::nonlinear_effects(&model, &mut fresh, &q, &v)
                .unwrap()
                .clone();
            assert_eq!(m_left, m);
            assert_eq!(h_left, h);
        }
    }
}

#[test]
fn the_osc_lends_the_jacobian_and_placement_of_its_prepared_state_bit_for_bit() {
    // The force estimate reuses the loop's tool Jacobian (and placement)
    // in place of its own: they must be the dynamics' own at the prepared
    // q, to the bit, or the sensorless cells would drift from their hashes.
    for arm in ARMS {
        let model = arm.model();
        let tool = model.frame_id(arm.tool()).unwrap();
        let nv = model.nv();
        let home = arm.home();
        let (q, v) = measured_state(43, &home);
        let mut osc =
            OperationalSpace::new(&model, tool, OperationalSpaceGains::default(), &home).unwrap();
        let mut data = Data::new(&model);
        assert!(osc.prepare(&model, &mut data, &q, &v).unwrap());
        let (frame, lent) = osc.prepared_jacobian().unwrap();
        assert_eq!(frame, tool);
        let mut fresh = Data::new(&model);
        dynamics::forward_kinematics(&model, &mut fresh, &q).unwrap();
        let mut own = Matrix6xX::zeros(nv);
        dynamics::frame_jacobian(&model, &fresh, tool, &mut own).unwrap();
        assert!(own.amax() > 0.0);
        assert_eq!(
            lent.map(f64::to_bits),
            own.map(f64::to_bits),
            "{}",
            arm.tool()
        );
        let placed = dynamics::frame_placement(&model, &fresh, tool).unwrap();
        let held = osc.tool_placement();
        assert_eq!(
            held.translation.map(f64::to_bits),
            placed.translation.map(f64::to_bits)
        );
        assert_eq!(
            held.rotation.map(f64::to_bits),
            placed.rotation.map(f64::to_bits)
        );
        // A loop that keeps no Jacobian of the measured state says so.
        let mut ct =
            JointComputedTorque::new(&model, tool, JointCtGains::default(), &home).unwrap();
        ct.prepare(&model, &mut data, &q, &v).unwrap();
        assert!(ct.prepared_jacobian().is_none());
    }
}
