//! Rigid-body dynamics timings: `rnea/<robot>`, `crba/<robot>`, `aba/<robot>`,
//! `fk/<robot>` and `jacobian/<robot>` (forward kinematics plus the
//! world-aligned Jacobian of the end frame, as Pinocchio's
//! `computeFrameJacobian` does), for the shared Panda (9 DOF) and UR5 and
//! the arms bundled in `robots/`; `observer/<robot>`, one sample of the
//! momentum observer and its contact force.
//!
//! Run with `cargo bench --bench dynamics`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::{dynamics, Data, Model};
use nalgebra::Matrix6xX;

fn robots() -> Vec<(&'static str, PathBuf, &'static str)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    vec![
        (
            "panda",
            root.join("../shared/robots/panda.urdf"),
            "panda_hand_tcp",
        ),
        (
            "ur5_robot",
            root.join("../shared/robots/ur5_robot.urdf"),
            "tool0",
        ),
        ("ur5e", root.join("robots/ur5e.urdf"), "tool0"),
        (
            "panda_arm",
            root.join("robots/panda_arm.urdf"),
            "panda_flange",
        ),
    ]
}

fn bench(c: &mut Criterion) {
    for (name, path, end) in robots() {
        let model = Model::from_urdf_file(&path).expect("load robot");
        let mut data = Data::new(&model);
        let nv = model.nv();
        // Two joint positions 1e-9 rad apart, taken in turn: a `Data` keeps
        // each joint's last sine and cosine for the next pass at the same
        // `q` (`JointValue::cached`), while a loop sees a new `q` every tick;
        // so every call here takes its own, as in a loop.
        let q: Vec<f64> = (0..nv).map(|i| 0.3 + 0.1 * i as f64).collect();
        let qs = [q.clone(), q.iter().map(|x| x + 1e-9).collect::<Vec<_>>()];
        let mut turn = 0usize;
        let v: Vec<f64> = (0..nv).map(|i| 0.5 - 0.1 * i as f64).collect();
        let a: Vec<f64> = (0..nv).map(|i| -0.2 + 0.07 * i as f64).collect();
        let frame = model.frame_id(end).unwrap();
        let mut jac = Matrix6xX::zeros(nv);

        c.bench_function(&format!("rnea/{name}"), |b| {
            b.iter(|| {
                turn ^= 1;
                dynamics::rnea(
                    &model,
                    &mut data,
                    black_box(&qs[turn]),
                    black_box(&v),
                    black_box(&a),
                )
                .unwrap()[0]
            })
        });
        c.bench_function(&format!("crba/{name}"), |b| {
            b.iter(|| {
                turn ^= 1;
                dynamics::crba(&model, &mut data, black_box(&qs[turn])).unwrap()[(0, 0)]
            })
        });
        c.bench_function(&format!("aba/{name}"), |b| {
            b.iter(|| {
                turn ^= 1;
                dynamics::aba(
                    &model,
                    &mut data,
                    black_box(&qs[turn]),
                    black_box(&v),
                    black_box(&a),
                )
                .unwrap()[0]
            })
        });
        c.bench_function(&format!("fk/{name}"), |b| {
            b.iter(|| {
                turn ^= 1;
                dynamics::forward_kinematics(&model, &mut data, black_box(&qs[turn])).unwrap();
                data.joint_placements()[nv].translation.x
            })
        });
        c.bench_function(&format!("jacobian/{name}"), |b| {
            b.iter(|| {
                turn ^= 1;
                dynamics::forward_kinematics(&model, &mut data, black_box(&qs[turn])).unwrap();
                dynamics::frame_jacobian(&model, &data, frame, &mut jac).unwrap();
                jac[(0, 0)]
            })
        });
        // One momentum-observer sample while moving, on its own (one RNEA
        // pass for `M Δq̇/dt + h`; with an inner loop's M and h it needs
        // none) and the contact force at the end frame (a point Jacobian
        // and a 6 × 6 solve).
        let friction = delayref::force_estimate::ObserverFriction::default();
        let mut observer =
            delayref::force_estimate::MomentumObserver::new(&model, 50.0, 1e-3, friction).unwrap();
        let point = nalgebra::Vector3::zeros();
        c.bench_function(&format!("observer/{name}"), |b| {
            b.iter(|| {
                turn ^= 1;
                let q = &qs[turn];
                observer
                    .update(&model, black_box(q), black_box(&v), black_box(&a))
                    .unwrap();
                observer
                    .contact_force(&model, q, frame, &point, 1e-3)
                    .unwrap()
                    .x
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(60);
    targets = bench
}
criterion_main!(benches);
