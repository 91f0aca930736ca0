//! Elastic joints (`[plant.elasticity]`, `delayref::sim::elastic`): the
//! paper's cart on a spring against the linear system's matrix
//! exponential, a UR5e at rest in its springs' static deflection, and bad
//! input named by field. The free swing against MuJoCo is
//! `python/tests/test_elastic.py`.

use crate::common;

use delayref::scenario::Scenario;
use delayref::sim::{ElasticJoint, Integrator, PlantSettings, Simulator};
use nalgebra::{DMatrix, DVector};

const MASS: f64 = 19.0;
const DAMPING: f64 = 20.0;

fn cart(plant: PlantSettings, dt: f64, integrator: Integrator) -> Simulator {
    let model = delayref::robots::PAPER_SDOF.model().unwrap();
    let mut sim = common::paper_cart(&model, dt, integrator);
    sim.set_plant(plant).unwrap();
    sim.set_state(0.0, &[0.0], &[0.0]).unwrap();
    sim.start_plant().unwrap();
    sim
}

/// The cart (mass `m`, the URDF's damping `b`) on a spring `K`, `D` from a
/// motor of mass `B` pushed by `F` from rest, through a drive's torque loop
/// `k_τ`, `d_τ`: `ṡ = A s + u` with `s = (q, θ, q̇, θ̇)`, solved as `exp(Ā
/// t)` of the system with the constant appended (nalgebra's Padé matrix
/// exponential: no simulator code).
fn cart_exact(e: &ElasticJoint, force: f64, t: f64) -> DVector<f64> {
    let (k, d, b) = (e.stiffness, e.damping, e.motor_inertia);
    let (gain, rate) = (e.torque_gain, e.torque_damping);
    let mut a = DMatrix::<f64>::zeros(5, 5);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    // m q̈ = K (θ − q) + D (θ̇ − q̇) − b q̇
    a[(2, 0)] = -k / MASS;
    a[(2, 1)] = k / MASS;
    a[(2, 2)] = -(d + DAMPING) / MASS;
    a[(2, 3)] = d / MASS;
    // B θ̈ = τ_m − K (θ − q) − D (θ̇ − q̇), τ_m = F + k_τ (F − K (θ − q)) −
    // d_τ K (θ̇ − q̇)
    let stiff = (1.0 + gain) * k;
    let damp = d + rate * k;
    a[(3, 0)] = stiff / b;
    a[(3, 1)] = -stiff / b;
    a[(3, 2)] = damp / b;
    a[(3, 3)] = -damp / b;
    a[(3, 4)] = (1.0 + gain) * force / b;
    let s0 = DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, 1.0]);
    (a * t).exp() * s0
}

fn spring(k: f64, d: f64, b: f64) -> PlantSettings {
    PlantSettings {
        elasticity: vec![ElasticJoint::new(0, k, d, b)],
        ..PlantSettings::default()
    }
}

#[test]
fn the_cart_on_a_spring_follows_the_matrix_exponential() {
    // ω = √(K (1/m + 1/B)) = 145 rad/s, the spring's damping ratio 0.1.
    let (k, d, b, force) = (2e4, 30.0, 1.0, 10.0);
    let plain = ElasticJoint::new(0, k, d, b);
    // The drive's torque loop: the motor's inertia seen by the link 1/5 of
    // B, ω = 280 rad/s, and its spring damped.
    let looped = ElasticJoint {
        torque_gain: 4.0,
        torque_damping: 2e-3,
        ..plain
    };
    // Semi-implicit Euler is first order: its position runs ahead by about
    // dt·v/2, with v ≤ F t / (m + B) = 0.25 m/s here. RK4's error goes as
    // (ω dt)⁵: about 1e-12 at ω dt = 0.015, and 2⁵ times more with the loop
    // (the motor's mode at √((1 + k_τ) K / B) = 316 rad/s).
    for (joint, integrator, dt, tol) in [
        (plain, Integrator::Rk4, 1e-4, 1e-11),
        (plain, Integrator::SemiImplicitEuler, 1e-5, 1e-5 * 0.25),
        (looped, Integrator::Rk4, 1e-4, 5e-11),
        (looped, Integrator::SemiImplicitEuler, 1e-5, 1e-5 * 0.25),
    ] {
        let plant = PlantSettings {
            elasticity: vec![joint],
            ..PlantSettings::default()
        };
        let mut sim = cart(plant, dt, integrator);
        assert_eq!(
            sim.motor_state(),
            (&[0.0][..], &[0.0][..]),
            "at rest, no gravity along the rail"
        );
        let (mut worst_q, mut worst_theta, mut deflection) = (0.0f64, 0.0f64, 0.0f64);
        for tick in 1..=500 {
            sim.step_plant(&[force]).unwrap();
            let exact = cart_exact(&joint, force, tick as f64 * 1e-3);
            worst_q = worst_q.max((sim.q()[0] - exact[0]).abs());
            worst_theta = worst_theta.max((sim.motor_state().0[0] - exact[1]).abs());
            deflection = deflection.max((exact[1] - exact[0]).abs());
        }
        // The spring's deflection peaks near 2 F m / (K (m + B)) = 0.95 mm
        // without the loop; the loop's damping keeps it nearer F m / (K (m
        // + B)).
        assert!(deflection > 4e-4, "{deflection}");
        assert!(
            worst_q < tol && worst_theta < tol,
            "{integrator:?} at {dt} s, {joint:?}: link {worst_q:.2e} m, motor {worst_theta:.2e} m off the exact solution"
        );
    }
}

fn elastic_ur5e() -> Scenario {
    Scenario::load(common::root().join("scenarios/polish_ur5e_elastic.toml")).unwrap()
}

#[test]
fn a_ur5e_held_at_its_gravity_torque_stays_still_in_its_springs() {
    let s = elastic_ur5e();
    let mut cell = s.build().unwrap();
    let model = cell.model().clone();
    let sim = cell.simulator_mut();
    sim.start_plant().unwrap();
    let q0 = sim.q().to_vec();
    let mut data = delayref::Data::new(&model);
    let g = delayref::dynamics::gravity_torques(&model, &mut data, &q0)
        .unwrap()
        .clone();
    // The motors start deflected by g/K: the wrists' springs, the softest,
    // by up to |g|/K.
    let (theta, _) = sim.motor_state();
    let stiffness: Vec<f64> = sim.elastic_joints().iter().map(|e| e.stiffness).collect();
    for i in 0..6 {
        assert!((theta[i] - q0[i] - g[i] / stiffness[i]).abs() < 1e-15);
    }
    let mut drift = 0.0f64;
    for _ in 0..500 {
        sim.step_plant(g.as_slice()).unwrap();
        let q = sim.q();
        drift = drift.max(
            q.iter()
                .zip(&q0)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
    }
    assert!(drift < 1e-9, "drift {drift:.2e} rad over 0.5 s");
    // Mutation check: a motor that started undeflected lets the arm sag.
    let sim = cell.simulator_mut();
    sim.set_state(0.0, &q0, &[0.0; 6]).unwrap();
    sim.start_plant().unwrap();
    let mut sag = 0.0f64;
    for _ in 0..50 {
        sim.step_plant(&[0.0; 6]).unwrap();
        let q = sim.q();
        sag = sag.max(
            q.iter()
                .zip(&q0)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
        );
    }
    assert!(
        sag > 1e-4,
        "with no torque the arm falls: {sag:.2e} rad in 50 ms; g = {g:?}, θ = {:?}",
        cell.simulator().motor_state()
    );
}

/// The error `text` gives for the polishing scenario with `table` added.
fn refused(table: &str) -> String {
    let path = common::root().join("scenarios/polish_ur5e.toml");
    let text = std::fs::read_to_string(&path).unwrap() + table;
    match Scenario::from_str_at(&text, path).and_then(|s| s.build().map(|_| ())) {
        Ok(()) => panic!("accepted:\n{table}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_elasticity_is_refused_naming_the_joint_and_field() {
    let joint = |body: &str| format!("\n[plant.elasticity.wrist_1_joint]\n{body}\n");
    for (table, field, says) in [
        (
            joint("stiffness = -1.0\nmotor_inertia = 0.2"),
            "plant.elasticity.wrist_1_joint.stiffness",
            "must be finite and > 0",
        ),
        (
            joint("stiffness = nan\nmotor_inertia = 0.2"),
            "plant.elasticity.wrist_1_joint.stiffness",
            "NaN",
        ),
        (
            joint("stiffness = 1e4\nmotor_inertia = 0.0"),
            "plant.elasticity.wrist_1_joint.motor_inertia",
            "> 0",
        ),
        (
            joint("stiffness = 1e4\ndamping = -2.0\nmotor_inertia = 0.2"),
            "plant.elasticity.wrist_1_joint.damping",
            "≥ 0",
        ),
        (
            joint("stiffness = 1e4\nmotor_inertia = 0.2\ntorque_gain = -0.5"),
            "plant.elasticity.wrist_1_joint.torque_gain",
            "-0.5 must be finite and ≥ 0",
        ),
        (
            joint("stiffness = 1e4\nmotor_inertia = 0.2\ntorque_damping = inf"),
            "plant.elasticity.wrist_1_joint.torque_damping",
            "inf must be finite",
        ),
        (
            "\n[plant.elasticity.wrist_9_joint]\nstiffness = 1e4\nmotor_inertia = 0.2\n".into(),
            "plant.elasticity.wrist_9_joint",
            "wrist_9_joint",
        ),
        (
            joint("stiffness = 1e4\nmotor_inertia = 0.2\ninertia = 1.0"),
            "inertia",
            "unknown field",
        ),
    ] {
        let e = refused(&table);
        assert!(e.contains(field) && e.contains(says), "{table}\n→ {e}");
    }
}

#[test]
fn elasticity_and_armature_cannot_count_the_rotor_twice() {
    let sim_plant = |plant: PlantSettings| {
        let model = delayref::robots::PAPER_SDOF.model().unwrap();
        let mut sim = common::paper_cart(&model, 1e-3, Integrator::SemiImplicitEuler);
        sim.set_plant(plant).map(|_| ()).unwrap_err().to_string()
    };
    let e = sim_plant(PlantSettings {
        armature: vec![0.1],
        ..spring(1e4, 0.0, 1.0)
    });
    assert!(e.contains("armature") && e.contains("once"), "{e}");
    let mut twice = spring(1e4, 0.0, 1.0);
    twice.elasticity.push(twice.elasticity[0]);
    let e = sim_plant(twice);
    assert!(e.contains("elasticity") && e.contains("twice"), "{e}");
    let e = sim_plant(PlantSettings {
        elasticity: vec![ElasticJoint {
            joint: 3,
            ..ElasticJoint::new(0, 1e4, 0.0, 1.0)
        }],
        ..PlantSettings::default()
    });
    assert!(
        e.contains("elasticity: joint 3") && e.contains("1 joints"),
        "{e}"
    );
}

#[test]
fn a_step_too_long_for_the_springs_is_refused_with_the_step_that_passes() {
    let mut s = elastic_ur5e();
    s.set("sim.dt", "1e-3").unwrap();
    let mut cell = s.build().unwrap();
    let e = cell.simulator_mut().start_plant().unwrap_err().to_string();
    assert!(
        e.contains("elasticity") && e.contains("a step of at most"),
        "{e}"
    );
}

/// A constant torque (the gravity torque at the operating point): the arm
/// free of any feedback.
struct HoldTorque(DVector<f64>);

impl delayref::control::Controller for HoldTorque {
    fn update(
        &mut self,
        _input: &delayref::control::ControlInput,
        _state: &[f64],
        tau: &mut DVector<f64>,
        _state_rate: &mut [f64],
    ) -> Result<(), delayref::control::ControlError> {
        tau.copy_from(&self.0);
        Ok(())
    }
}

/// The oscillatory modes' frequencies, Hz, ascending, of continuous
/// eigenvalues `s` (one per conjugate pair; real ones left out).
fn frequencies(s: impl Iterator<Item = nalgebra::Complex<f64>>) -> Vec<f64> {
    let mut f: Vec<f64> = s
        .filter(|z| z.im > 1e-3)
        .map(|z| z.im / (2.0 * std::f64::consts::PI))
        .collect();
    f.sort_by(f64::total_cmp);
    f
}

/// The free arm's resonances, Hz: the tick map's and the eigen-analysis's
/// (see the test below), and the control period.
fn resonances(mut s: Scenario) -> (Vec<f64>, Vec<f64>, f64) {
    // The table out of the way: the free arm.
    s.set("environment[0].active", "[100.0, 200.0]").unwrap();
    let mut cell = s.build().unwrap();
    let model = cell.model().clone();
    let mut base = cell.simulator_mut().clone();
    let q0 = base.q().to_vec();
    let nv = model.nv();
    let mut data = delayref::Data::new(&model);
    let g0 = delayref::dynamics::gravity_torques(&model, &mut data, &q0)
        .unwrap()
        .clone();
    let mut hold = HoldTorque(g0.clone());
    base.start(&mut hold).unwrap();
    let mut w0 = Vec::new();
    base.read_tick_state(&mut hold, &mut w0);
    let n = w0.len();
    assert_eq!(n, 4 * nv, "q, q̇, θ, θ̇: no other state");
    let period = base.control_period();
    let map = |w: &[f64]| {
        let mut sim = base.clone();
        let mut c = HoldTorque(g0.clone());
        sim.write_tick_state(&mut c, w);
        sim.run_tick(&mut c).unwrap();
        sim.advance_to_tick(&mut c).unwrap();
        let mut out = Vec::new();
        sim.read_tick_state(&mut c, &mut out);
        out
    };
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        let h = 1e-7;
        let (mut wp, mut wm) = (w0.clone(), w0.clone());
        wp[j] += h;
        wm[j] -= h;
        let (fp, fm) = (map(&wp), map(&wm));
        for i in 0..n {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let sampled = frequencies(a.complex_eigenvalues().iter().map(|z| z.ln() / period));
    // The plant by hand.
    let m = delayref::dynamics::crba(&model, &mut data, &q0)
        .unwrap()
        .clone();
    let mut gq = DMatrix::zeros(nv, nv);
    for j in 0..nv {
        let (mut qp, mut qm) = (q0.clone(), q0.clone());
        qp[j] += 1e-6;
        qm[j] -= 1e-6;
        let gp = delayref::dynamics::gravity_torques(&model, &mut data, &qp)
            .unwrap()
            .clone();
        let gm = delayref::dynamics::gravity_torques(&model, &mut data, &qm)
            .unwrap()
            .clone();
        gq.set_column(j, &((gp - gm) / 2e-6));
    }
    let joints = base.elastic_joints().to_vec();
    let (k, d, b) = (
        DMatrix::from_diagonal(&DVector::from_iterator(
            nv,
            joints.iter().map(|e| e.stiffness),
        )),
        DMatrix::from_diagonal(&DVector::from_iterator(
            nv,
            joints.iter().map(|e| e.damping),
        )),
        DVector::from_iterator(nv, joints.iter().map(|e| e.motor_inertia)),
    );
    let mut mass = DMatrix::zeros(2 * nv, 2 * nv);
    mass.view_mut((0, 0), (nv, nv)).copy_from(&m);
    for i in 0..nv {
        mass[(nv + i, nv + i)] = b[i];
    }
    // The drive's loop scales the motor's rows: (1 + k_τ) K, D + d_τ K.
    let (k_motor, d_motor) = (
        DMatrix::from_diagonal(&DVector::from_iterator(
            nv,
            joints.iter().map(|e| (1.0 + e.torque_gain) * e.stiffness),
        )),
        DMatrix::from_diagonal(&DVector::from_iterator(
            nv,
            joints
                .iter()
                .map(|e| e.damping + e.torque_damping * e.stiffness),
        )),
    );
    let block = |link: &DMatrix<f64>, motor: &DMatrix<f64>| {
        let mut o = DMatrix::zeros(2 * nv, 2 * nv);
        o.view_mut((0, 0), (nv, nv)).copy_from(link);
        o.view_mut((0, nv), (nv, nv)).copy_from(&-link);
        o.view_mut((nv, 0), (nv, nv)).copy_from(&-motor);
        o.view_mut((nv, nv), (nv, nv)).copy_from(motor);
        o
    };
    let mut stiff = block(&k, &k_motor);
    let mut top = stiff.view_mut((0, 0), (nv, nv));
    top += &gq;
    let damp = block(&d, &d_motor);
    let mi = mass.try_inverse().unwrap();
    let mut ac = DMatrix::zeros(4 * nv, 4 * nv);
    for i in 0..2 * nv {
        ac[(i, 2 * nv + i)] = 1.0;
    }
    ac.view_mut((2 * nv, 0), (2 * nv, 2 * nv))
        .copy_from(&(-&mi * stiff));
    ac.view_mut((2 * nv, 2 * nv), (2 * nv, 2 * nv))
        .copy_from(&(-&mi * damp));
    let eigen = frequencies(ac.complex_eigenvalues().iter().copied());
    (sampled, eigen, period)
}

#[test]
fn the_tick_map_has_the_free_arms_resonances_of_the_plants_eigen_analysis() {
    // The UR5e with its joints' springs, held by the constant gravity
    // torque at its start: the one-period map the sampled analysis
    // linearises (Simulator::{write,read}_tick_state around a tick),
    // differentiated, against an eigen-analysis of the plant linearised by
    // hand: M δq̈ = K (δθ − δq) + D (δθ̇ − δq̇) − G δq, B δθ̈ = −(1 + k_τ) K
    // (δθ − δq) − (D + d_τ K) (δθ̇ − δq̇), with G = ∂g/∂q by central
    // differences. Once with the scenario's drives (their torque loops) and
    // once with bare drives (k_τ = d_τ = 0), whose first resonance is a
    // cobot's 10–30 Hz.
    let mut bare = elastic_ur5e();
    let model = bare.build().unwrap().model().clone();
    for j in model.joint_names() {
        bare.set(&format!("plant.elasticity.{j}.torque_gain"), "0")
            .unwrap();
        bare.set(&format!("plant.elasticity.{j}.torque_damping"), "0")
            .unwrap();
    }
    let mut firsts = Vec::new();
    for s in [bare, elastic_ur5e()] {
        let (sampled, eigen, period) = resonances(s);
        check_resonances(&sampled, &eigen, period);
        firsts.push(eigen[eigen.iter().position(|f| *f > 1.0).unwrap()]);
    }
    assert!((10.0..30.0).contains(&firsts[0]), "{firsts:?}");
    // The loop lightens the motors seen through the springs: the first
    // resonance rises.
    assert!(firsts[1] > 1.1 * firsts[0], "{firsts:?}");
}

fn check_resonances(sampled: &[f64], eigen: &[f64], period: f64) {
    // Below 1 Hz the arm swings as a pendulum on the constant torque (the
    // gravity stiffness G), and near-zero real pairs may split off the real
    // axis by the map's finite differences; above a tenth of the sampling
    // rate the map aliases. The springs' resonances lie between: the same
    // modes in both, the first of them the first resonance.
    let band = |f: &[f64]| -> Vec<f64> {
        f.iter()
            .copied()
            .filter(|f| *f > 1.0 && *f < 0.1 / period)
            .collect()
    };
    let (sampled, eigen) = (band(sampled), band(eigen));
    assert!(!eigen.is_empty());
    assert_eq!(sampled.len(), eigen.len(), "{sampled:?} vs {eigen:?}");
    assert!(
        (sampled[0] - eigen[0]).abs() < 0.02 * eigen[0],
        "first resonance: the tick map's {:.3} Hz, the eigen-analysis's {:.3} Hz",
        sampled[0],
        eigen[0]
    );
    for (fs, fe) in sampled.iter().zip(&eigen) {
        assert!((fs - fe).abs() < 0.02 * fe, "{fs:.3} Hz vs {fe:.3} Hz");
    }
}
