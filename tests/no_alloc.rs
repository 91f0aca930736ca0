//! FK, Jacobians, bias accelerations, RNEA, CRBA, ABA and the energies
//! allocate nothing once `Data` exists, nor the momentum observer once
//! built (a counting global allocator).

mod common;

use common::counting::{allocations, Counting};
use delayref::{dynamics, Data, Model};
use nalgebra::Matrix6xX;

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn dynamics_allocate_nothing_after_data_new() {
    // One test function: the counter is global, and other tests in this
    // binary running in parallel would be counted too.
    for (name, path) in common::all_robots() {
        let model = Model::from_urdf_file(&path).unwrap();
        let mut data = Data::new(&model);
        let nv = model.nv();
        let q: Vec<f64> = (0..nv).map(|i| 0.1 * i as f64).collect();
        let v: Vec<f64> = (0..nv).map(|i| 0.2 - 0.05 * i as f64).collect();
        let a: Vec<f64> = (0..nv).map(|i| 0.3 * i as f64 - 0.4).collect();
        let frame = model
            .frame_id(&model.frames().last().unwrap().name.clone())
            .unwrap();
        let mut jac = Matrix6xX::zeros(nv);
        let mut sink = 0.0;
        let n = allocations(|| {
            dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
            sink += dynamics::frame_placement(&model, &data, frame)
                .unwrap()
                .translation
                .x;
            dynamics::frame_jacobian(&model, &data, frame, &mut jac).unwrap();
            sink += jac[(0, 0)];
            sink += dynamics::frame_bias_acceleration(&model, &mut data, &q, &v, frame).unwrap()[0];
            sink += dynamics::rnea(&model, &mut data, &q, &v, &a).unwrap()[0];
            sink += dynamics::gravity_torques(&model, &mut data, &q).unwrap()[0];
            sink += dynamics::nonlinear_effects(&model, &mut data, &q, &v).unwrap()[0];
            sink += dynamics::crba(&model, &mut data, &q).unwrap()[(0, 0)];
            sink += dynamics::aba(&model, &mut data, &q, &v, &a).unwrap()[0];
            sink += dynamics::kinetic_energy(&model, &mut data, &q, &v).unwrap();
            sink += dynamics::potential_energy(&model, &mut data, &q).unwrap();
        });
        assert!(sink.is_finite());
        assert_eq!(n, 0, "{name}: {n} allocations in the dynamics");
        // The momentum observer's sample and force, moving (Ṁ q̇ taken).
        let friction = delayref::force_estimate::ObserverFriction {
            viscous: vec![0.1; nv],
            coulomb: vec![0.5; nv],
            coulomb_velocity: 0.01,
        };
        let mut observer =
            delayref::force_estimate::MomentumObserver::new(&model, 50.0, 1e-3, friction).unwrap();
        let n = allocations(|| {
            for _ in 0..3 {
                sink += observer.update(&model, &q, &v, &a).unwrap()[0];
            }
            let point = nalgebra::Vector3::zeros();
            sink += observer
                .contact_force(&model, &q, frame, &point, 1e-3)
                .unwrap()
                .x;
        });
        assert!(sink.is_finite());
        assert_eq!(n, 0, "{name}: {n} allocations in the momentum observer");
        // The counter itself works: a Vec allocates.
        let m = allocations(|| {
            let v: Vec<f64> = Vec::with_capacity(16);
            assert_eq!(std::hint::black_box(v).capacity(), 16);
        });
        assert!(m >= 1);
    }
}
