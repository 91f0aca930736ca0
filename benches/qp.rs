//! One torque-QP tick (data update and solve) on the 6- and 7-DOF arms:
//! `qp/torque_limits/<robot>`, with the inverse mass matrix and bias of a
//! real configuration and a desired torque beyond the limits on some joints.
//! Run with `cargo bench --bench qp`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::qp::{viable_acceleration_bounds, JointLimitSettings, QpInput, QpSettings, TorqueQp};
use delayref::{dynamics, Data, Model};

fn bench(c: &mut Criterion) {
    for (name, urdf, q) in [
        (
            "ur5e",
            delayref::robots::UR5E_URDF,
            vec![0.0, -1.2, 1.4, -1.57, -1.57, 0.0],
        ),
        (
            "panda_arm",
            delayref::robots::PANDA_ARM_URDF,
            vec![0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785],
        ),
    ] {
        let model = Model::from_urdf_str(urdf).unwrap();
        let n = model.nv();
        let mut data = Data::new(&model);
        let m = dynamics::crba(&model, &mut data, &q).unwrap().clone();
        let minv = m.try_inverse().unwrap();
        let h = dynamics::gravity_torques(&model, &mut data, &q)
            .unwrap()
            .clone();
        let effort: Vec<f64> = model.limits().effort.iter().copied().collect();
        let lo: Vec<f64> = effort.iter().map(|e| -e).collect();
        // Desired torque: gravity plus a large acceleration demand on the first joints.
        let tau0: Vec<f64> = (0..n)
            .map(|i| {
                h[i] + if i < 2 {
                    1.5 * effort[i]
                } else {
                    0.2 * effort[i]
                }
            })
            .collect();
        let tau1: Vec<f64> = (0..n).map(|i| 0.5 + 0.1 * i as f64).collect();
        // The joint limits' bounds, recomputed every solve as the DRC does:
        // `/joint_limits`, at a state moving at 1 rad/s toward each joint's
        // upper end, 0.1 rad from it (or at q where the range is wider),
        // where the demand above exceeds the viable bounds and the
        // acceleration rows are solved. `/gentle` asks 1 % of each effort
        // limit beyond gravity, and `/gentle/joint_limits` the same at q at
        // rest, whose bounds it stays within: a tick far from every limit,
        // where the QP without the rows answers.
        let limits = model.limits();
        let jl = JointLimitSettings::default();
        let near: Vec<f64> = (0..n)
            .map(|i| q[i].max(limits.position_upper[i] - jl.margin - 0.1))
            .collect();
        let gentle: Vec<f64> = (0..n).map(|i| h[i] + 0.01 * effort[i]).collect();
        let (mut a_lo, mut a_hi) = (vec![0.0; n], vec![0.0; n]);
        for (tag, timing, joints, tau0) in [
            ("", false, None, &tau0),
            ("/timing", true, None, &tau0),
            ("/joint_limits", false, Some((jl, &near, 1.0)), &tau0),
            ("/gentle", false, None, &gentle),
            ("/gentle/joint_limits", false, Some((jl, &q, 0.0)), &gentle),
        ] {
            let settings = QpSettings {
                joint_limits: joints.map(|j| j.0),
                ..QpSettings::default()
            };
            let mut qp = TorqueQp::new(&lo, &effort, settings).unwrap();
            let t1 = if timing { tau1.clone() } else { vec![0.0; n] };
            let mut tau = vec![0.0; n];
            c.bench_function(&format!("qp/torque_limits/{name}{tag}"), |b| {
                b.iter(|| {
                    if let Some((j, at, speed)) = joints {
                        for i in 0..n {
                            (a_lo[i], a_hi[i]) = viable_acceleration_bounds(
                                black_box(at[i]),
                                speed,
                                (
                                    limits.position_lower[i] + j.margin,
                                    limits.position_upper[i] - j.margin,
                                ),
                                limits.velocity[i],
                                j.acceleration,
                                1e-3,
                            );
                        }
                    }
                    let input = QpInput {
                        mass_inverse: &minv,
                        tau0: black_box(tau0),
                        tau1: &t1,
                        bias: h.as_slice(),
                        rate_change_desired: 0.0,
                        acceleration_bounds: joints.map(|_| (a_lo.as_slice(), a_hi.as_slice())),
                    };
                    qp.solve(&input, &mut tau);
                    tau[0]
                })
            });
            let s = qp.stats();
            // The solver's own view over every iteration criterion ran
            // (fallbacks here are ticks that overran the 500 µs time limit).
            eprintln!("qp/torque_limits/{name}{tag}: {s:?}");
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(2)).sample_size(50);
    targets = bench
}
criterion_main!(benches);
