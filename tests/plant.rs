//! The plant where it is not the controller's model (`[plant]`,
//! `delayref::sim::plant`): closed forms for each effect on the paper's
//! 1-DOF cart, the joint stops on a free-swinging UR5e, and the bundled
//! tasks against a plant the controller does not know.

use crate::common;

use delayref::scenario::Scenario;
use delayref::sim::{
    ControlRate, Integrator, Payload, PlantModel, PlantSettings, SimSettings, Simulator,
};
use nalgebra::{Matrix3, Vector3};

/// The paper's cart (19 kg on a rail, 20 N·s/m of damping), no contact.
fn cart(model: &delayref::Model, plant: PlantSettings, dt: f64) -> Simulator {
    let mut sim = common::paper_cart(model, dt, Integrator::Rk4);
    sim.set_plant(plant).unwrap();
    sim.set_state(0.0, &[0.0], &[0.0]).unwrap();
    sim.start_plant().unwrap();
    sim
}

const MASS: f64 = 19.0;
const DAMPING: f64 = 20.0;

/// `m v̇ = F − b v` from rest: `v(t) = F/b (1 − e^{−b t/m})`.
fn sliding_velocity(force: f64, t: f64, mass: f64) -> f64 {
    force / DAMPING * (1.0 - (-DAMPING * t / mass).exp())
}

#[test]
fn dry_friction_holds_below_breakaway_and_slides_at_the_coulomb_level() {
    let model = delayref::robots::PAPER_SDOF.model().unwrap();
    let plant = PlantSettings {
        coulomb: vec![5.0],
        stiction: 1.5,
        ..PlantSettings::default()
    };
    // 7 N < 1.5 × 5 N: it does not move at all.
    let mut sim = cart(&model, plant.clone(), 1e-4);
    for _ in 0..500 {
        sim.step_plant(&[7.0]).unwrap();
    }
    assert_eq!((sim.q()[0], sim.v()[0]), (0.0, 0.0), "held by stiction");
    // 8 N > 7.5 N: it breaks away and slides against 5 N of Coulomb
    // friction, m v̇ = 8 − 5 − b v.
    let mut sim = cart(&model, plant, 1e-4);
    for _ in 0..500 {
        sim.step_plant(&[8.0]).unwrap();
    }
    let want = sliding_velocity(3.0, 0.5, MASS);
    assert!(
        (sim.v()[0] - want).abs() < 1e-3 * want,
        "v {} vs {want}",
        sim.v()[0]
    );
    // Pushed back to zero, it sticks again and stays (its velocity is
    // exactly zero, not a creep).
    for _ in 0..3000 {
        sim.step_plant(&[0.0]).unwrap();
    }
    let q = sim.q()[0];
    assert_eq!(sim.v()[0], 0.0);
    for _ in 0..100 {
        sim.step_plant(&[6.0]).unwrap();
    }
    assert_eq!(sim.q()[0], q, "stuck again below breakaway");
}

#[test]
fn viscous_friction_armature_and_payload_enter_the_equations_of_motion() {
    let model = delayref::robots::PAPER_SDOF.model().unwrap();
    // Viscous friction adds to the URDF's damping: b = 20 + 30.
    let mut sim = cart(
        &model,
        PlantSettings {
            viscous: vec![30.0],
            ..PlantSettings::default()
        },
        1e-4,
    );
    for _ in 0..1000 {
        sim.step_plant(&[10.0]).unwrap();
    }
    let b = DAMPING + 30.0;
    let want = 10.0 / b * (1.0 - (-b * 1.0 / MASS).exp());
    assert!(
        (sim.v()[0] - want).abs() < 1e-6 * want,
        "{} vs {want}",
        sim.v()[0]
    );
    // Armature and a payload both add to the moving mass.
    let heavier = |sim: &mut Simulator| {
        for _ in 0..1000 {
            sim.step_plant(&[10.0]).unwrap();
        }
        sim.v()[0]
    };
    let with_armature = heavier(&mut cart(
        &model,
        PlantSettings {
            armature: vec![6.0],
            ..PlantSettings::default()
        },
        1e-4,
    ));
    let want = sliding_velocity(10.0, 1.0, MASS + 6.0);
    assert!(
        (with_armature - want).abs() < 1e-6 * want,
        "{with_armature} vs {want}"
    );
    let loaded = PlantModel {
        payload: Some(Payload {
            frame: model.frame_id("tool").unwrap(),
            mass: 6.0,
            com: Vector3::new(0.0, 0.0, 0.05),
            inertia: Matrix3::zeros(),
        }),
        ..PlantModel::default()
    }
    .apply(&model)
    .unwrap();
    assert!((loaded.moving_mass() - (MASS + 6.0)).abs() < 1e-12);
    let with_payload = heavier(&mut cart(&loaded, PlantSettings::default(), 1e-4));
    assert!(
        (with_payload - want).abs() < 1e-6 * want,
        "{with_payload} vs {want}"
    );
    // Scaled links.
    let scaled = PlantModel {
        mass_scale: 1.5,
        ..PlantModel::default()
    }
    .apply(&model)
    .unwrap();
    assert!((scaled.moving_mass() - 1.5 * MASS).abs() < 1e-12);
    // One link's body scaled on top.
    let cart_scaled = PlantModel {
        mass_scale: 1.5,
        link_scales: vec![(model.frame_id("cart").unwrap(), 2.0)],
        ..PlantModel::default()
    }
    .apply(&model)
    .unwrap();
    assert!((cart_scaled.moving_mass() - 3.0 * MASS).abs() < 1e-12);
    let on_base = PlantModel {
        link_scales: vec![(model.frame_id("rail").unwrap(), 2.0)],
        ..PlantModel::default()
    }
    .apply(&model);
    assert!(on_base.unwrap_err().to_string().contains("rail"));
}

#[test]
fn the_actuators_delay_lag_and_add_seeded_noise() {
    let model = delayref::robots::PAPER_SDOF.model().unwrap();
    // 2 ms of latency at 1 ms steps: a command given at tick 10 moves the
    // cart from tick 12 on, as the same command given at tick 12 without it.
    let run_at = |plant: PlantSettings, start: usize, dt: f64| {
        let mut sim = cart(&model, plant, dt);
        let mut v = Vec::new();
        for k in 0..30 {
            sim.step_plant(&[if k >= start { 10.0 } else { 0.0 }])
                .unwrap();
            v.push(sim.v()[0]);
        }
        v
    };
    let run = |plant: PlantSettings, start: usize| run_at(plant, start, 1e-3);
    let late = run(
        PlantSettings {
            torque_latency: 2e-3,
            ..PlantSettings::default()
        },
        10,
    );
    assert_eq!(late, run(PlantSettings::default(), 12));
    // A 10 Hz bandwidth on a 10 N step at tick 5 (the actuators start at
    // the first command, 0): the delivered force is 10 (1 − e^{−s/τ}),
    // τ = 1/(2π·10), and m v̇ = f − b v gives, 25 ms after the step,
    // v = ∫₀ᵀ e^{−b(T−s)/m} f(s)/m ds (by quadrature), at 0.1 ms steps.
    let lagged = run_at(
        PlantSettings {
            torque_bandwidth: Some(10.0),
            ..PlantSettings::default()
        },
        5,
        1e-4,
    );
    let tau = 1.0 / (2.0 * std::f64::consts::PI * 10.0);
    let horizon = 0.025;
    let n = 100_000;
    let want: f64 = (0..n)
        .map(|i| {
            let s = (i as f64 + 0.5) * horizon / n as f64;
            (-DAMPING * (horizon - s) / MASS).exp() * 10.0 * (1.0 - (-s / tau).exp()) / MASS
        })
        .sum::<f64>()
        * horizon
        / n as f64;
    assert!(
        (lagged[29] - want).abs() < 0.01 * want,
        "{} vs {want}",
        lagged[29]
    );
    let ideal = run(PlantSettings::default(), 5);
    // Noise: the same seed repeats bit for bit, another one does not.
    let noisy = |seed| {
        run(
            PlantSettings {
                torque_noise: 1.0,
                seed,
                ..PlantSettings::default()
            },
            0,
        )
    };
    assert_eq!(noisy(7), noisy(7));
    assert_ne!(noisy(7), noisy(8));
    assert_ne!(noisy(7), ideal);
}

#[test]
fn joint_stops_hold_a_free_swinging_ur5e_inside_its_ranges() {
    // From this state wrist 1 swings past its ±2π range within a second
    // (docs/validation.md compares it with MuJoCo, which stops it there).
    let model = delayref::robots::UR5E.model().unwrap();
    let q0 = [0.3, -1.2, 1.0, -1.0, -1.2, 0.4];
    let swing = |plant: PlantSettings| {
        let contacts = delayref::contact::ContactModel::new(
            &model,
            delayref::contact::RobotShapes::Tool(model.frame_id("tool0").unwrap()),
            Vec::new(),
        )
        .unwrap();
        let settings = SimSettings {
            dt: 1e-4,
            control: ControlRate::Period(1e-3),
            integrator: Integrator::Rk4,
            duration: 2.0,
            ..SimSettings::default()
        };
        let mut sim = Simulator::new(&model, contacts, settings).unwrap();
        sim.set_plant(plant).unwrap();
        sim.set_state(0.0, &q0, &[0.0; 6]).unwrap();
        sim.start_plant().unwrap();
        let mut worst = 0.0f64;
        for _ in 0..2000 {
            sim.step_plant(&[0.0; 6]).unwrap();
            worst = worst.max(sim.q()[3].abs());
        }
        (worst, sim.stop_hits().clone())
    };
    let (free, hits) = swing(PlantSettings {
        joint_stops: false,
        ..PlantSettings::default()
    });
    let range = model.limits().position_upper[3];
    assert!(free > range, "without stops wrist 1 passes {range}: {free}");
    assert!(hits.count.iter().all(|c| *c == 0));
    let (held, hits) = swing(PlantSettings::default());
    assert!(held <= range, "with stops |q₃| ≤ {range}: {held}");
    assert!(hits.count[3] >= 1, "{hits:?}");
    assert!(
        hits.first[3].is_some_and(|t| t > 0.5 && t < 1.5),
        "{hits:?}"
    );
}

/// A bundled scenario with a plant the controller does not know: a
/// payload of 20 % of the arm's rated payload at the tool, dry friction of
/// 2 % of each joint's effort limit, 0.5 N·m·s/rad of viscous friction and
/// 2 ms of actuator latency.
fn unknown_plant(name: &str, payload: f64) -> Scenario {
    let mut s = Scenario::load(common::scenario_path(name)).unwrap();
    for (p, v) in [
        ("plant.payload.mass", payload.to_string()),
        ("plant.coulomb_of_effort", "0.02".into()),
        ("plant.viscous", "0.5".into()),
        ("plant.torque_latency", "0.002".into()),
    ] {
        s.set(p, &v).unwrap();
    }
    s
}

/// Σ αᵢ F̄ᵢ over the last half of the contact of `main`, with F̄ᵢ each
/// law's contact's mean force there.
fn settled_sum(s: &Scenario, main: &str) -> f64 {
    let run = s.build().unwrap().run().unwrap();
    let rec = &run.recorder;
    let f = rec.force(main).unwrap();
    let touching: Vec<usize> = (0..f.len()).filter(|&k| f[k] > 0.0).collect();
    let window = touching[touching.len() / 2]..=touching[touching.len() - 1];
    let mut sum = 0.0;
    for i in 0.. {
        let Some(contact) = s.get(&format!("drc.law[{i}].contact")) else {
            break;
        };
        let alpha = s
            .get(&format!("drc.law[{i}].alpha"))
            .unwrap()
            .as_float()
            .unwrap();
        let fi = rec.force(contact.as_str().unwrap()).unwrap();
        let mean = fi[window.clone()].iter().sum::<f64>() / window.clone().count() as f64;
        sum += alpha * mean;
    }
    sum
}

#[test]
fn the_bundled_tasks_settle_at_the_laws_force_on_a_plant_the_controller_does_not_know() {
    // UR5e: rated 5 kg; Panda: rated 3 kg.
    for (name, main, payload) in [
        ("polish_ur5e", "table", 1.0),
        ("peg_insert_panda", "hole_bottom", 0.6),
    ] {
        let s = unknown_plant(name, payload);
        let sum = settled_sum(&s, main);
        assert!((sum - 1.0).abs() < 0.02, "{name}: Σ αF = {sum}");
        // And the plant did differ: the same run on the ideal plant moves
        // differently.
        let plain = Scenario::load(common::scenario_path(name)).unwrap();
        let a = s
            .build()
            .unwrap()
            .run()
            .unwrap()
            .recorder
            .column("q1")
            .unwrap();
        let b = plain
            .build()
            .unwrap()
            .run()
            .unwrap()
            .recorder
            .column("q1")
            .unwrap();
        let gap = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(
            gap > 1e-4,
            "{name}: the unknown plant changed nothing ({gap})"
        );
    }
}

#[test]
fn bad_plant_fields_are_named() {
    let cases = [
        ("plant.stiction", "0.5", "plant.stiction"),
        ("plant.viscous", "[1.0, 2.0]", "plant.viscous"),
        ("plant.torque_latency", "-1.0", "plant.torque_latency"),
        ("plant.torque_bandwidth", "0.0", "plant.torque_bandwidth"),
        ("plant.payload.mass", "-1.0", "plant.payload"),
        ("plant.mass_scale", "0.0", "plant.mass_scale"),
    ];
    for (path, value, field) in cases {
        let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
        s.set(path, value).unwrap();
        let e = s.build().unwrap_err().to_string();
        assert!(e.contains(field), "{path} = {value}: {e}");
    }
    let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
    s.set("plant.payload.mass", "1.0").unwrap();
    s.set("plant.payload.frame", "\"no_such_link\"").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("plant.payload.frame") && e.contains("no_such_link"),
        "{e}"
    );
    let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
    s.set("plant.link_mass_scale.no_such_link", "1.2").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("plant.link_mass_scale.no_such_link"), "{e}");
    let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
    s.set("plant.link_mass_scale.wrist_3_link", "1.2").unwrap();
    s.build().unwrap();
    let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
    s.set("plant.coulomb", "1.0").unwrap();
    s.set("plant.coulomb_of_effort", "0.02").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("not both"), "{e}");
}

#[test]
fn a_latency_sweep_finds_the_delay_margin_of_the_papers_pd() {
    // The paper's PD on its 19 kg cart (b = 20 N·s/m, k_p = 4000 N/m,
    // k_D = 370 N·s/m) loses stability when the actuator latency τ
    // reaches the delay margin of m s² + b s + (k_D s + k_p) e^{−sτ}:
    // at the crossover ω (|k_D jω + k_p| = |−mω² + jbω|) the phase left to
    // −180°, over ω. The sampled control's zero-order hold adds half a
    // period, so the actuator latency at the margin is half a tick less.
    let (m, b, kp, kd) = (19.0f64, 20.0f64, 4000.0f64, 370.0f64);
    let a = kd * kd - b * b;
    let w = ((a + (a * a + 4.0 * m * m * kp * kp).sqrt()) / (2.0 * m * m)).sqrt();
    let phase = (kd * w).atan2(kp) - (b * w).atan2(-m * w * w);
    let margin = (std::f64::consts::PI + phase) / w - 0.5e-3;
    assert!(margin > 0.052 && margin < 0.054, "closed form {margin}");
    // The sweep judges by the force ripple (the paper's force at the
    // surface's removal is 1.12 N against 1/α = 1 N, so the tolerance on
    // the mean is opened here).
    use delayref::analysis::sweep::{sweep_fields, Axis, Measure};
    let s = Scenario::load(common::scenario_path("paper_sdof")).unwrap();
    let axis = Axis::parse("plant.torque_latency=0.048,0.050,0.052,0.054,0.056").unwrap();
    let all = delayref::analysis::montecarlo::Shard::ALL;
    let result = sweep_fields(&s, &[axis], (Measure::Runs, 0.3, all), &|| {});
    assert_eq!(result.points.len(), 5);
    assert_eq!(
        result.boundaries(),
        vec![(0.052, 0.054, false)],
        "{}",
        result.csv()
    );
}

#[test]
fn the_plant_can_have_a_urdf_of_its_own_matched_by_joint_name() {
    // The UR5e with every link 30 % heavier in its own URDF: the polishing
    // run differs from the ideal plant's and still settles at 1/α.
    let text = std::fs::read_to_string(common::root().join("robots/ur5e.urdf")).unwrap();
    let heavier = regex_free_scale_masses(&text, 1.3);
    let dir = std::env::temp_dir().join(format!("delayref-plant-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("ur5e_heavier.urdf");
    std::fs::write(&urdf, heavier).unwrap();
    let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
    s.set("plant.urdf", &format!("\"{}\"", urdf.display()))
        .unwrap();
    let cell = s.build().unwrap();
    let plant_mass = cell.simulator().model().moving_mass();
    assert!(
        (plant_mass / cell.model().moving_mass() - 1.3).abs() < 1e-9,
        "{plant_mass}"
    );
    let sum = settled_sum(&s, "table");
    assert!((sum - 1.0).abs() < 0.02, "Σ αF = {sum}");
    // The resolved scenario names the plant's URDF by its absolute path.
    assert!(s.resolved_toml().contains(&format!(
        "urdf = \"{}\"",
        urdf.canonicalize().unwrap().display()
    )));
    // Another arm's URDF is refused, naming the joints.
    let mut s = Scenario::load(common::scenario_path("polish_ur5e")).unwrap();
    let panda = common::root().join("robots/panda_arm.urdf");
    s.set("plant.urdf", &format!("\"{}\"", panda.display()))
        .unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("plant.urdf") && e.contains("shoulder_pan_joint"),
        "{e}"
    );
}

/// Every `<mass value="m"/>` of a URDF times `f`.
fn regex_free_scale_masses(text: &str, f: f64) -> String {
    let key = "<mass value=\"";
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find(key) {
        out.push_str(&rest[..i + key.len()]);
        rest = &rest[i + key.len()..];
        let j = rest.find('"').unwrap();
        let m: f64 = rest[..j].parse().unwrap();
        out.push_str(&(m * f).to_string());
        rest = &rest[j..];
    }
    out.push_str(rest);
    out
}

#[test]
fn a_bad_plant_model_names_its_field() {
    // `PlantModel::apply` owns these checks; its typed error names the field.
    for (path, value, want) in [
        (
            "plant.mass_scale",
            "-1.0",
            "plant.mass_scale: -1 must be finite and positive",
        ),
        (
            "plant.link_mass_scale",
            "{ wrist_3_link = 0.0 }",
            "plant.link_mass_scale: link 'wrist_3_link': 0 must be finite and positive",
        ),
        (
            "plant.link_mass_scale",
            "{ base_link = 2.0 }",
            "plant.link_mass_scale: link 'base_link' does not move (it is on the base)",
        ),
    ] {
        let mut s = common::bundled("polish_ur5e");
        s.set(path, value).unwrap();
        let e = s.build().unwrap_err().to_string();
        assert!(e.contains(want), "{path} = {value}: {e}");
    }
}
