//! One DRC controller update — kinematics, dynamics, delay law and inner
//! loop — on the 6- and 7-DOF arms with each inner loop:
//! `control/drc_tick/<robot>/<loop>` (`_estimate`: the force from the
//! joint torques' momentum observer; `_approach`: with the approach's
//! slowdown); `control/estimate_interleaved/<robot>/<loop>`, the estimate's
//! tick and the exact forces' tick in turn, which prints the per-sample
//! ratio of the two (the machine's drift, ±30 % and more between runs here,
//! falls on both); and the surface-normal delay's
//! reference on a surface path, `control/surface_split/<surface>` (the
//! analytic cylinder, and the same cylinder projected as a height field).
//! The ticks alternate between two joint positions 1e-9 rad apart: a
//! `Data` keeps each joint's last sine and cosine for the next pass at the
//! same `q`, which a fixed input would hit on every tick, and a loop on
//! every tick but the first pass. Run with `cargo bench --bench control`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use delayref::control::{
    ContactMeasurement, ControlInput, Controller, InnerLoop, JointComputedTorque, JointCtGains,
    OperationalSpace, OperationalSpaceGains, TaskPd, TaskPdGains,
};
use delayref::drc::{DrcController, Linear};
use delayref::path::{Curve, MinimumJerk, TimedPath};
use delayref::{dynamics, Data};
use nalgebra::{DVector, Vector3};

fn bench(c: &mut Criterion) {
    for robot in [delayref::robots::UR5E, delayref::robots::PANDA_ARM] {
        let (name, home) = (robot.name, robot.home.to_vec());
        let model = robot.model().unwrap();
        let tool = model.frame_id(robot.tool).unwrap();
        let mut data = Data::new(&model);
        dynamics::forward_kinematics(&model, &mut data, &home).unwrap();
        let x = dynamics::frame_placement(&model, &data, tool).unwrap();
        let loops: Vec<(&str, Box<dyn InnerLoop>)> = vec![
            (
                "task_pd",
                Box::new(
                    TaskPd::new(
                        &model,
                        tool,
                        TaskPdGains {
                            kp: Vector3::repeat(3000.0),
                            kd: Vector3::repeat(150.0),
                            kr: Vector3::repeat(10.0),
                            kw: Vector3::repeat(0.2),
                            joint_damping: 0.1,
                            gravity_compensation: true,
                        },
                    )
                    .unwrap(),
                ),
            ),
            (
                "joint_ct",
                Box::new(
                    JointComputedTorque::new(&model, tool, JointCtGains::default(), &home).unwrap(),
                ),
            ),
            (
                "osc",
                Box::new(
                    OperationalSpace::new(&model, tool, OperationalSpaceGains::default(), &home)
                        .unwrap(),
                ),
            ),
        ];
        for (loop_name, inner) in loops {
            let curve =
                Curve::line(x.translation, x.translation - Vector3::new(0.0, 0.0, 0.1)).unwrap();
            let path = TimedPath::new(
                curve.clone(),
                Box::new(MinimumJerk::new(curve.length(), 2.0).unwrap()),
                x.rotation,
                x.rotation,
            )
            .unwrap();
            let plain = DrcController::builder(&model, Box::new(path.clone()), inner.clone())
                .contacts(["table"])
                .law("table", Box::new(Linear::new(0.1).unwrap()))
                .build()
                .unwrap();
            // The same with `[drc.approach]`'s slowdown over the tick's path
            // time and its no-contact trigger (issue 21: at most 1.2×).
            let plan = delayref::drc::approach::ApproachPlan {
                expected: 1.0,
                cap: delayref::drc::approach::SpeedCap {
                    start: 0.5,
                    end: 1.5,
                    speed: 0.002,
                },
                effective_mass: 3.0,
                budget: 10.0,
                law_slope: 0.1,
                touch_threshold: 1.0,
                normal: [0.0, 0.0, 1.0],
                servo_stiffness: Some(4000.0),
                settings: Default::default(),
            };
            // The same with its force estimated from joint torques (issue
            // 33: at most 1.3× the exact forces' tick).
            let mut estimate = delayref::drc::ForceEstimation::new("table", tool);
            estimate.tare_samples = 0;
            let estimating = DrcController::builder(&model, Box::new(path.clone()), inner.clone())
                .contacts(["table"])
                .law("table", Box::new(Linear::new(0.1).unwrap()))
                .force_estimate(estimate, 1000.0)
                .build()
                .unwrap();
            let slowed = DrcController::builder(&model, Box::new(path), inner)
                .contacts(["table"])
                .law("table", Box::new(Linear::new(0.1).unwrap()))
                .watchdog(delayref::drc::WatchdogSettings {
                    no_contact: Some(delayref::drc::NoContactSettings {
                        band_end: plan.cap.end,
                        threshold: plan.touch_threshold,
                    }),
                    ..Default::default()
                })
                .approach(plan, "table")
                .build()
                .unwrap();
            let v: Vec<f64> = (0..model.nv()).map(|i| 0.1 * i as f64 - 0.2).collect();
            let touch = [ContactMeasurement {
                contact: 0,
                normal_force: 4.0,
                normal: Vector3::z(),
                point: x.translation,
                force: Vector3::z() * 4.0,
            }];
            let measured: Vec<f64> = (0..model.nv()).map(|i| 2.0 - 0.5 * i as f64).collect();
            interleaved(
                c,
                &format!("{name}/{loop_name}"),
                [plain.clone(), estimating.clone()],
                (&home, &v, &touch, &measured),
            );
            for (suffix, mut drc) in [
                ("", plain),
                ("_estimate", estimating),
                ("_approach", slowed),
            ] {
                let mut state = vec![0.0; drc.state_len()];
                drc.initial_state(&home, &mut state);
                let mut rate = vec![0.0; drc.state_len()];
                let mut tau = DVector::zeros(model.nv());
                let reading = delayref::control::TorqueSample {
                    tau: &measured,
                    time: 0.8,
                };
                // Past the estimate's settling (5/K), to its steady tick.
                for _ in 0..100 {
                    let input = ControlInput {
                        t: 0.8,
                        q: &home,
                        v: &v,
                        contacts: &touch,
                        wrench: None,
                        joint_torque: Some(reading),
                    };
                    drc.update(&input, &state, &mut tau, &mut rate).unwrap();
                }
                // `home` and a position 1e-9 rad from it in turn: each tick
                // takes its own joint sines, as in a loop (module docs).
                let qs = [home.clone(), nudged(&home)];
                let mut turn = 0usize;
                c.bench_function(
                    &format!("control/drc_tick/{name}/{loop_name}{suffix}"),
                    |b| {
                        b.iter(|| {
                            turn ^= 1;
                            let input = ControlInput {
                                t: black_box(0.8),
                                q: black_box(&qs[turn]),
                                v: black_box(&v),
                                contacts: &touch,
                                wrench: None,
                                joint_torque: Some(reading),
                            };
                            drc.update(&input, &state, &mut tau, &mut rate).unwrap();
                            tau[0]
                        })
                    },
                );
            }
        }
    }
}

/// The estimate's tick (`drcs[1]`) and the exact forces' (`drcs[0]`) in
/// turn, one each per iteration, each timed alone: the bench's time is
/// the estimate's, and each sample's ratio of the two is printed as the
/// median and 10th–90th percentiles.
fn interleaved(
    c: &mut Criterion,
    name: &str,
    mut drcs: [DrcController; 2],
    (q, v, touch, measured): (&[f64], &[f64], &[ContactMeasurement], &[f64]),
) {
    use std::time::Instant;
    let nv = q.len();
    let states: Vec<Vec<f64>> = drcs
        .iter()
        .map(|d| {
            let mut s = vec![0.0; d.state_len()];
            d.initial_state(q, &mut s);
            s
        })
        .collect();
    let mut rates: Vec<Vec<f64>> = states.iter().map(|s| vec![0.0; s.len()]).collect();
    let mut tau = DVector::zeros(nv);
    let reading = delayref::control::TorqueSample {
        tau: measured,
        time: 0.8,
    };
    let input = ControlInput {
        t: 0.8,
        q,
        v,
        contacts: touch,
        wrench: None,
        joint_torque: Some(reading),
    };
    // Past the estimate's settling (5/K), to its steady tick.
    for _ in 0..100 {
        for (k, d) in drcs.iter_mut().enumerate() {
            d.update(&input, &states[k], &mut tau, &mut rates[k])
                .unwrap();
        }
    }
    let ratios = std::cell::RefCell::new(Vec::new());
    let nudged_q = nudged(q);
    let inputs = [
        input,
        ControlInput {
            q: &nudged_q,
            ..input
        },
    ];
    c.bench_function(&format!("control/estimate_interleaved/{name}"), |b| {
        b.iter_custom(|iters| {
            let mut spent = [Duration::ZERO; 2];
            for i in 0..iters {
                let input = &inputs[(i % 2) as usize];
                for (k, d) in drcs.iter_mut().enumerate() {
                    let start = Instant::now();
                    d.update(black_box(input), &states[k], &mut tau, &mut rates[k])
                        .unwrap();
                    spent[k] += start.elapsed();
                    black_box(tau[0]);
                }
            }
            ratios
                .borrow_mut()
                .push(spent[1].as_secs_f64() / spent[0].as_secs_f64().max(1e-12));
            spent[1]
        })
    });
    let mut r = ratios.into_inner();
    if r.len() > 2 {
        r.sort_by(f64::total_cmp);
        let at = |p: f64| r[((r.len() - 1) as f64 * p).round() as usize];
        eprintln!(
            "control/estimate_interleaved/{name}: estimate / exact = {:.2}× median ({:.2}–{:.2}×, 10th–90th percentile of {} samples)",
            at(0.5),
            at(0.1),
            at(0.9),
            r.len()
        );
    }
}

/// `q` moved by 1e-9 rad per joint: a tick at it takes new joint sines
/// (a `Data` keeps the last ones for the next pass at the same `q`).
fn nudged(q: &[f64]) -> Vec<f64> {
    q.iter().map(|x| x + 1e-9).collect()
}

/// The split reference of a raster-like move on the bundled cylinder,
/// analytic and projected.
fn surface_split(c: &mut Criterion) {
    use delayref::contact::{EnvObject, EnvShape};
    use delayref::path::{Path, Projection, Surface, SurfacePath, Trapezoidal};
    let centre = Vector3::new(-0.5, -0.175, 0.25);
    let analytic = Surface::cylinder(centre, Vector3::x(), Vector3::z(), 0.15).unwrap();
    let part = EnvObject::new(
        "cylinder",
        EnvShape::Cylinder {
            radius: 0.15,
            length: 0.6,
        },
        delayref::spatial::Se3::from_rpy_xyz(
            [0.0, std::f64::consts::FRAC_PI_2, 0.0],
            [centre.x, centre.y, centre.z],
        ),
        1e4,
    );
    let plane = Projection::new(centre + Vector3::z() * 0.15, -Vector3::y(), Vector3::x()).unwrap();
    let projected = part
        .projected(plane, ([-0.07, 0.07], [-0.06, 0.06]), 0.002)
        .unwrap();
    for (name, surface) in [("cylinder", analytic), ("projected", projected)] {
        let curve = Curve::line(
            Vector3::new(-0.06, -0.05, 0.0),
            Vector3::new(0.06, 0.05, -0.001),
        )
        .unwrap();
        let timing = Trapezoidal::new(curve.length(), 0.05, 0.5).unwrap();
        let plan = TimedPath::new(
            curve,
            Box::new(timing),
            nalgebra::Matrix3::identity(),
            nalgebra::Matrix3::identity(),
        )
        .unwrap();
        let path = SurfacePath::new(surface, plan);
        c.bench_function(&format!("control/surface_split/{name}"), |b| {
            b.iter(|| {
                path.split(black_box(1.3), black_box(0.4), 0.5)
                    .unwrap()
                    .position
                    .x
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(60);
    targets = bench, surface_split
}
criterion_main!(benches);
