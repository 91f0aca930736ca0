//! A DRC controller update (kinematics, dynamics, delay law, inner loop),
//! with every inner loop on both arms (and, filtered, a user's force
//! stage and the force estimated from joint torques), and a simulator
//! control period (with a joint-torque measurement among the plant's effects)
//! (contacts, controller, integration) allocate nothing after construction.

mod common;

use common::arms::*;
use common::counting::{allocations, Counting};
use delayref::contact::{ContactModel, RobotShapes};
use delayref::control::{ContactMeasurement, ControlInput, Controller};
use delayref::drc::{DrcController, Linear};
use delayref::sim::{SimSettings, Simulator};
use nalgebra::{DVector, Vector3};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// A force stage with a state of its own (the force it took off,
/// integrated), so that a user's stage is in the counted tick.
#[derive(Clone, Debug)]
struct Offset(f64);

impl delayref::drc::ForceStage for Offset {
    fn state_len(&self) -> usize {
        1
    }
    fn begin(&mut self, _t: f64, _state: &[f64], state_rate: &mut [f64]) {
        state_rate[0] = 0.0;
    }
    fn force(&mut self, _: &ContactMeasurement, f: f64, _: &[f64], rate: &mut [f64]) -> f64 {
        rate[0] += self.0.min(f);
        (f - self.0).max(0.0)
    }
}

#[test]
fn control_ticks_and_simulation_steps_allocate_nothing() {
    for arm in ARMS {
        for (kind, filtered) in LOOPS.iter().flat_map(|k| [(*k, false), (*k, true)]) {
            let model = arm.model();
            let p = Press::new(arm, kind, 1e4, 0.1);
            let mut drc =
                DrcController::builder(&model, Box::new(p.path(&model)), inner(&model, arm, kind))
                    .contacts(["table"])
                    .law("table", Box::new(Linear::new(0.1).unwrap()));
            if filtered {
                drc = drc
                    .force_filter(50.0)
                    .rate_filter(Some(20.0))
                    .force_stage(Box::new(Offset(0.5)));
                let tool = model.frame_id(arm.tool()).unwrap();
                let mut estimate = delayref::drc::ForceEstimation::new("table", tool);
                estimate.tare_samples = 10;
                drc = drc.force_estimate(estimate, 1000.0);
            }
            let mut drc = drc.build().unwrap();
            let q = arm.home();
            let v: Vec<f64> = (0..model.nv()).map(|i| 0.1 * i as f64 - 0.2).collect();
            let mut state = vec![0.0; drc.state_len()];
            drc.initial_state(&q, &mut state);
            let mut rate = vec![0.0; drc.state_len()];
            let mut tau = DVector::zeros(model.nv());
            let touch = [ContactMeasurement {
                contact: 0,
                normal_force: 4.0,
                normal: Vector3::z(),
                point: Vector3::zeros(),
                force: Vector3::z() * 4.0,
            }];
            let measured: Vec<f64> = (0..model.nv()).map(|i| 1.0 - 0.3 * i as f64).collect();
            let reading = |t: f64| {
                filtered.then_some(delayref::control::TorqueSample {
                    tau: &measured,
                    time: t,
                })
            };
            let mut t = 0.5;
            // one warm-up tick, then count (the estimate's settling and
            // tare, then its force)
            drc.update(
                &ControlInput {
                    t,
                    q: &q,
                    v: &v,
                    contacts: &touch,
                    wrench: None,
                    joint_torque: reading(t),
                },
                &state,
                &mut tau,
                &mut rate,
            )
            .unwrap();
            let n = allocations(|| {
                for _ in 0..100 {
                    t += 1e-3;
                    drc.update(
                        &ControlInput {
                            t,
                            q: &q,
                            v: &v,
                            contacts: &touch,
                            wrench: None,
                            joint_torque: reading(t),
                        },
                        &state,
                        &mut tau,
                        &mut rate,
                    )
                    .unwrap();
                }
            });
            assert!(tau.iter().all(|x| x.is_finite()));
            assert_eq!(
                n, 0,
                "{arm:?} {kind:?} (force and rate filters {filtered}): {n} allocations in 100 DRC updates"
            );
        }
    }
    // A simulator run: allocations do not grow with the number of steps
    // (the only ones are the run's own setup and the observer's records).
    let arm = Arm::Ur5e;
    let model = arm.model();
    let tool = model.frame_id(arm.tool()).unwrap();
    let p = Press::new(arm, Loop::Osc, 1e4, 0.1);
    // With every plant effect on too (friction, armature, actuators).
    let full = delayref::sim::PlantSettings {
        coulomb: vec![1.0; 6],
        stiction: 1.2,
        viscous: vec![0.5; 6],
        armature: vec![0.1; 6],
        torque_latency: 0.002,
        torque_bandwidth: Some(200.0),
        torque_noise: 0.01,
        torque_sensor: Some(delayref::sim::TorqueSensorSettings {
            noise: 0.05,
            bandwidth: Some(300.0),
            ..Default::default()
        }),
        ..delayref::sim::PlantSettings::default()
    };
    for plant in [delayref::sim::PlantSettings::default(), full] {
        let count = |duration: f64| {
            let contacts =
                ContactModel::new(&model, RobotShapes::Tool(tool), p.tables.clone()).unwrap();
            let mut sim = Simulator::new(
                &model,
                contacts,
                SimSettings {
                    duration,
                    integrator: delayref::sim::Integrator::Rk4,
                    ..SimSettings::default()
                },
            )
            .unwrap();
            sim.set_plant(plant.clone()).unwrap();
            sim.set_state(0.0, &arm.home(), &vec![0.0; model.nv()])
                .unwrap();
            let mut drc = DrcController::builder(
                &model,
                Box::new(p.path(&model)),
                inner(&model, arm, Loop::Osc),
            )
            .contacts(["table"])
            .law("table", Box::new(Linear::new(0.1).unwrap()))
            .build()
            .unwrap();
            allocations(|| sim.run(&mut drc, &mut ()).unwrap())
        };
        let short = count(0.1);
        let long = count(1.5);
        assert_eq!(
            short, long,
            "allocations grow with simulated time: {short} for 0.1 s, {long} for 1.5 s ({plant:?})"
        );
    }

    // Multi-point contacts in a bundled cell: the flat pad on the cylinder
    // (parry's manifolds) and the tight peg in its bore (sampled rims and
    // edges, stiction and the spiral search), once in contact.
    // And the UR5e with elastic joints (the motors' states in every step).
    for (name, warm_up) in [
        ("polish_cylinder_ur5e", 4000),
        ("peg_tight_panda", 4500),
        ("polish_ur5e_elastic", 4000),
    ] {
        let mut cell = common::bundled(name).build().unwrap();
        let (sim, drc) = cell.parts_mut();
        sim.start(drc).unwrap();
        for _ in 0..warm_up {
            sim.step(drc).unwrap();
        }
        assert!(
            sim.contacts().states().iter().any(|c| c.active),
            "{name}: in contact after the warm-up"
        );
        let n = allocations(|| {
            for _ in 0..500 {
                sim.step(drc).unwrap();
            }
        });
        assert_eq!(n, 0, "{name}: {n} allocations in 500 control periods");
    }

    // A stiff point contact with friction (3·10⁶ N/m, μ = 0.6): steps in
    // touch divided into substeps, linearly implicit, with the friction's
    // coupling to the normal force; and the same with stiction (the
    // point's anchor, `contact::stiction`).
    for stiction in [false, true] {
        let mut s = common::bundled("polish_ur5e");
        s.set("environment[0].stiffness", "3e6").unwrap();
        s.set("environment[0].damping", "800").unwrap();
        s.set("environment[0].friction", "0.6").unwrap();
        if stiction {
            s.set("environment[0].static_friction", "0.6").unwrap();
        }
        let mut cell = s.build().unwrap();
        let (sim, drc) = cell.parts_mut();
        sim.start(drc).unwrap();
        // The scenario's approach (slowed band, then the regulated loop
        // with its stiffness estimate) touches at about 3.3 s.
        for _ in 0..4000 {
            sim.step(drc).unwrap();
        }
        assert!(sim.contacts().states()[0].active, "in touch after 4 s");
        let before = sim.numerics().substeps;
        let n = allocations(|| {
            for _ in 0..500 {
                sim.step(drc).unwrap();
            }
        });
        assert!(
            sim.numerics().substeps - before > 500,
            "{:?}",
            sim.numerics()
        );
        assert_eq!(
            n, 0,
            "a stiff contact (stiction {stiction}): {n} allocations in 500 control periods"
        );
    }

    // A path projected onto a part samples its height field, planned before
    // the run: sampling it in the tick allocates nothing (and casts no ray).
    {
        use delayref::contact::{EnvObject, EnvShape};
        use delayref::path::{Curve, Path, Projection, SurfacePath, TimedPath, Trapezoidal};
        let part = EnvObject::new(
            "part",
            EnvShape::Sphere { radius: 0.2 },
            delayref::spatial::Se3::identity(),
            1e4,
        );
        let plane =
            Projection::new(Vector3::new(0.0, 0.0, 0.2), Vector3::x(), Vector3::y()).unwrap();
        let surface = part
            .projected(plane, ([-0.05, 0.05], [-0.05, 0.05]), 0.002)
            .unwrap();
        let curve = Curve::line(
            Vector3::new(-0.04, 0.0, 0.0),
            Vector3::new(0.04, 0.03, -0.001),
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
        let mut sink = 0.0;
        let n = allocations(|| {
            for k in 0..100 {
                let l = 0.02 * k as f64;
                sink += path.sample(l).position.z;
                sink += path.split(l, 0.5 * l, 0.5).unwrap().velocity.x;
            }
        });
        assert!(sink.is_finite());
        assert_eq!(n, 0, "a projected path allocates {n} times in 100 samples");
    }

    // The torque QP: the data update writes in place (no allocation);
    // Clarabel's own solve is reported.
    use delayref::qp::{QpInput, QpSettings, TorqueQp};
    let n = 7;
    let minv =
        nalgebra::DMatrix::<f64>::from_fn(n, n, |i, j| if i == j { 1.0 + i as f64 } else { 0.1 });
    let tau0: Vec<f64> = (0..n).map(|i| 30.0 * (i as f64 - 3.0)).collect();
    let tau1 = vec![0.5; n];
    let bias = vec![1.0; n];
    let lo = vec![-40.0; n];
    let hi = vec![40.0; n];
    let mut qp = TorqueQp::new(&lo, &hi, QpSettings::default()).unwrap();
    let input = QpInput {
        mass_inverse: &minv,
        tau0: &tau0,
        tau1: &tau1,
        bias: &bias,
        rate_change_desired: 0.1,
        acceleration_bounds: None,
    };
    let mut tau = vec![0.0; n];
    qp.solve(&input, &mut tau);
    let update = allocations(|| qp.update(&input).unwrap());
    assert_eq!(update, 0, "the QP data update allocates");
    let solve = allocations(|| {
        qp.solve(&input, &mut tau);
    });
    println!("Clarabel allocations per solve (data update included): {solve}");
    assert!(tau.iter().all(|t| t.abs() <= 40.0));
    // With the joint limits' acceleration rows, their bounds given per tick.
    let settings = QpSettings {
        joint_limits: Some(delayref::qp::JointLimitSettings::default()),
        ..QpSettings::default()
    };
    let mut qp = TorqueQp::new(&lo, &hi, settings).unwrap();
    let (a_lo, a_hi) = (vec![-5.0; n], vec![5.0; n]);
    let bounded = QpInput {
        acceleration_bounds: Some((&a_lo, &a_hi)),
        ..input
    };
    qp.solve(&bounded, &mut tau);
    let update = allocations(|| qp.update(&bounded).unwrap());
    assert_eq!(update, 0, "the QP data update with joint limits allocates");

    // The force/torque sensor chain: a processed reading allocates nothing.
    use delayref::sensor_processing::{ForceChain, ToolLoad, Wrench};
    let load = ToolLoad {
        mass: 1.0,
        com: Vector3::new(0.0, 0.0, 0.05),
    };
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut chain = ForceChain::new(load, g, 1, Some((50.0, 1000.0))).unwrap();
    let r = nalgebra::Matrix3::identity();
    chain.tare(&load.weight(&r, &g), &r).unwrap();
    let reading = Wrench {
        force: Vector3::new(0.1, 0.2, 5.0),
        torque: Vector3::new(0.0, 0.01, 0.0),
    };
    let n = allocations(|| {
        for _ in 0..100 {
            chain.process(&reading, &r).unwrap();
        }
    });
    assert_eq!(n, 0, "the sensor chain allocates");
}
