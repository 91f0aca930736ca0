//! Inner loops against their defining equations, on random states.

mod common;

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
