//! The `Cell` builder: a cell from library objects equals the scenario
//! file's, runs are deterministic and repeatable, clones behave as the
//! original, setters change what they say, and the record rate leaves the
//! summary alone.

use crate::common;

use delayref::cell::{Cell, CellBuilder, OutputSettings};
use delayref::contact::{EnvObject, EnvShape};
use delayref::control::{InnerLoopConfig, OperationalSpaceGains};
use delayref::drc::{DelayMode, LawConfig};
use delayref::path::{Curve, TimedPath, Trapezoidal};
use delayref::scenario::Scenario;
use delayref::sim::SimSettings;
use delayref::spatial::Se3;
use delayref::Model;
use nalgebra::{Matrix3, Vector3, Vector6};

fn scenario_cell(name: &str) -> Cell {
    Scenario::load(common::root().join(format!("scenarios/{name}.toml")))
        .unwrap()
        .build()
        .unwrap()
}

fn sha_of_csv(cell: &mut Cell, tag: &str) -> String {
    let dir = std::env::temp_dir().join(format!("delayref-cell-{tag}-{}", std::process::id()));
    let out = cell.run().unwrap();
    let files = out
        .write(
            &dir,
            &OutputSettings {
                plots: false,
                ..OutputSettings::default()
            },
        )
        .unwrap();
    assert!(files.iter().any(|f| f.ends_with("signals.csv")));
    let sha = common::legacy_csv_sha(&dir.join("signals.csv"));
    let _ = std::fs::remove_dir_all(&dir);
    sha
}

fn baseline(name: &str) -> String {
    std::fs::read_to_string(common::root().join("tests/baseline/signals_sha256.txt"))
        .unwrap()
        .lines()
        .find_map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
            [n, hash] if n == name => Some(hash.to_string()),
            _ => None,
        })
        .unwrap()
}

/// `scenarios/polish_ur5e.toml`, written out in Rust (`filter`: the force
/// filter's cut-off, `Some(50.0)` being the file's default).
fn polishing_in_rust(filter: Option<f64>) -> Cell {
    let model = Model::from_urdf_file(common::root().join("robots/ur5e.urdf")).unwrap();
    let tool = model.frame_id("tool0").unwrap();
    let h = std::f64::consts::FRAC_PI_2;
    let q0 = [0.0, -h, h, -h, -h, 0.0];
    let builder = CellBuilder::new(model, tool, &q0);
    let start = builder.tool_start_pose().unwrap();
    // The file's table: a 30 × 30 × 4 cm plate, its top at 0.40 m.
    let table = EnvObject::new(
        "table",
        EnvShape::Box {
            half_extents: Vector3::new(0.15, 0.15, 0.02),
        },
        Se3::new(Matrix3::identity(), Vector3::new(-0.49, -0.175, 0.38)),
        1e4,
    )
    .with_damping(50.0)
    .with_friction(0.3);
    // The raster of the file: passes along +x 2.5 cm apart, reached from
    // the tool through a point 3 cm above the patch's first corner.
    let origin = Vector3::new(-0.55, -0.20, 0.40);
    let (corners, step) =
        Curve::raster_waypoints(origin, Vector3::x(), Vector3::y(), 0.12, 0.05, 0.025).unwrap();
    let mut points = vec![start.translation, origin + Vector3::z() * 0.03];
    points.extend(corners);
    let blend = (0.5 * step * (1.0 - 1e-9)).min(0.5 * 0.03);
    let curve = Curve::polyline(&points, blend).unwrap();
    let timing = Trapezoidal::new(curve.length(), 0.05, 0.5).unwrap();
    let path = TimedPath::new(curve, Box::new(timing), start.rotation, start.rotation).unwrap();
    builder
        .object(table)
        .path(Box::new(path), 0.0)
        .law("table", LawConfig::Linear { alpha: 0.1 })
        .delay_mode(DelayMode::Directional {
            normal: Vector3::z(),
        })
        .inner_loop(InnerLoopConfig::Osc(OperationalSpaceGains {
            kp: Vector6::repeat(1600.0),
            kd: Vector6::repeat(80.0),
            ..OperationalSpaceGains::default()
        }))
        .sim(SimSettings {
            duration: 16.0,
            ..SimSettings::default()
        })
        .force_filter(filter)
        .approach(
            // The raster's plane, as the file's `[drc.approach]` plans it.
            EnvObject::new(
                "planned",
                EnvShape::Plane {
                    normal: Vector3::z(),
                },
                Se3::new(Matrix3::identity(), origin),
                1.0,
            ),
            "table",
            delayref::drc::approach::ApproachSettings::default(),
        )
        .auto_rate_filter()
        .build()
        .unwrap()
}

#[test]
fn polishing_built_in_rust_is_bit_identical_to_the_scenario_file() {
    let mut rust = polishing_in_rust(None);
    assert_eq!(
        rust.controller().path().duration(),
        scenario_cell("polish_ur5e").path_duration()
    );
    let mut file = scenario_cell("polish_ur5e");
    let a = sha_of_csv(&mut rust, "rust");
    let b = sha_of_csv(&mut file, "file");
    assert_eq!(a, b, "the Rust-built cell and the scenario file differ");
    assert_eq!(a, baseline("polish_ur5e"), "and both match the baseline");
    // With the force filter, from Rust and from the file alike.
    let mut filtered = polishing_in_rust(Some(delayref::drc::RECOMMENDED_FORCE_FILTER_HZ));
    let mut s = Scenario::load(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    s.set("drc.force_filter", "50").unwrap();
    let c = sha_of_csv(&mut filtered, "rust50");
    assert_eq!(c, sha_of_csv(&mut s.build().unwrap(), "file50"));
    assert_ne!(a, c, "the filter changes the signals");
}

#[test]
fn runs_repeat_bit_for_bit_and_a_clone_runs_as_the_original() {
    // The torque-limited cell: the QP's default deadline counts iterations,
    // so nothing depends on the machine's speed.
    let mut cell = scenario_cell("heavy_fast_panda");
    let first = cell.run().unwrap();
    let second = cell.run().unwrap();
    let mut copy = cell.clone();
    let third = copy.run().unwrap();
    for other in [&second, &third] {
        assert_eq!(first.recorder.len(), other.recorder.len());
        for k in 0..first.recorder.len() {
            assert_eq!(first.recorder.row(k), other.recorder.row(k), "row {k}");
        }
    }
    let (s1, s3) = (first.summary.qp.unwrap(), third.summary.qp.unwrap());
    assert_eq!((s1.solves, s1.fallbacks), (s3.solves, s3.fallbacks));
    assert_eq!(s1.solves, first.recorder.len() as u64, "one solve a tick");
    assert_eq!(baseline("heavy_fast_panda"), sha_of_csv(&mut copy, "heavy"));
}

#[test]
fn setters_change_alpha_and_stiffness_and_back() {
    let mut cell = scenario_cell("polish_ur5e");
    let base = cell.summary().unwrap();
    let f = |s: &delayref::cell::Summary| s.contacts["table"].steady_normal_force.unwrap();
    assert!((f(&base) - 10.0).abs() < 0.3, "{}", f(&base));
    cell.set_alpha("table", 0.2).unwrap();
    let half = cell.summary().unwrap();
    assert!((f(&half) - 5.0).abs() < 0.15, "1/α = 5 N: {}", f(&half));
    cell.set_stiffness("table", 3e4).unwrap();
    let stiff = cell.summary().unwrap();
    assert!(
        (f(&stiff) - 5.0).abs() < 0.15,
        "whatever the stiffness: {}",
        f(&stiff)
    );
    assert_ne!(f(&stiff), f(&half));
    cell.set_alpha("table", 0.1).unwrap();
    cell.set_stiffness("table", 1e4).unwrap();
    assert_eq!(cell.summary().unwrap(), base, "back to the start exactly");
    // Unknown names are errors that list the known ones.
    let e = cell.set_alpha("tabel", 0.1).unwrap_err().to_string();
    assert!(e.contains("tabel") && e.contains("table"), "{e}");
    let e = cell.set_stiffness("wall", 1.0).unwrap_err().to_string();
    assert!(e.contains("wall") && e.contains("table"), "{e}");
    assert!(cell.set_stiffness("table", -1.0).is_err());
    assert!(cell.set_alpha("table", f64::NAN).is_err());
    assert_eq!(cell.laws()[0].1, LawConfig::Linear { alpha: 0.1 });
}

#[test]
fn the_record_rate_thins_the_record_but_not_the_summary() {
    let mut cell = scenario_cell("polish_ur5e");
    let full = cell.run().unwrap();
    cell.set_output(OutputSettings {
        record_every: 10,
        ..cell.output().clone()
    })
    .unwrap();
    let thin = cell.run().unwrap();
    assert_eq!(thin.recorder.len(), full.recorder.len().div_ceil(10));
    for k in 0..thin.recorder.len() {
        assert_eq!(thin.recorder.row(k), full.recorder.row(10 * k));
    }
    assert_eq!(thin.summary, full.summary);
    // The summary is that of every tick: the steady force is the mean over
    // the last 10 % of the ticks in contact, recomputed here from the full record.
    let f = full.recorder.force("table").unwrap();
    let touching: Vec<f64> = f.into_iter().filter(|x| *x > 0.0).collect();
    let tail = &touching[touching.len() - touching.len() / 10..];
    let mean = tail.iter().sum::<f64>() / tail.len() as f64;
    assert_eq!(
        full.summary.contacts["table"].steady_normal_force,
        Some(mean)
    );
    assert!(
        full.recorder.force("tabel").is_none(),
        "a typo is not an empty series"
    );
}

#[test]
fn builder_errors_name_the_part() {
    let model = Model::from_urdf_file(common::root().join("robots/ur5e.urdf")).unwrap();
    let tool = model.frame_id("tool0").unwrap();
    let e = CellBuilder::new(model.clone(), tool, &[0.0; 5])
        .build()
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("has 5 values but the model has 6 joints"),
        "{e}"
    );
    let bad = EnvObject::new(
        "table",
        EnvShape::Plane {
            normal: Vector3::z(),
        },
        Se3::identity(),
        -1.0,
    );
    let e = CellBuilder::new(model.clone(), tool, &[0.0; 6])
        .object(bad)
        .build()
        .unwrap_err();
    // The setting by its typed path, and the cell's own rule as the cause.
    assert_eq!(
        e.field().map(|f| f.to_string()).as_deref(),
        Some("environment[0].stiffness"),
        "{e:?}"
    );
    let delayref::cell::CellError::Setting { source, .. } = &e else {
        panic!("{e:?}");
    };
    // The contact model owns the check, and its typed fault comes through.
    assert!(
        matches!(
            &**source,
            delayref::cell::Fault::Contact(delayref::contact::ContactError::Object {
                field: "stiffness",
                fault: delayref::contact::ObjectFault::Negative(v),
                ..
            }) if *v == -1.0
        ),
        "{e:?}"
    );
    let e = CellBuilder::new(model, tool, &[0.0; 6])
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("no path"), "{e}");
}

#[test]
fn the_force_filter_is_a_first_order_lag_and_keeps_the_equilibrium() {
    use delayref::control::{ContactMeasurement, ControlInput, Controller};
    let mut cell = scenario_cell("polish_ur5e");
    let plain = cell.summary().unwrap();
    let mut s = Scenario::load(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    s.set("drc.force_filter", "50").unwrap();
    let mut filtered = s.build().unwrap();
    // One state more per contact, after the delay.
    assert_eq!(
        filtered.controller().state_len(),
        cell.controller().state_len() + 1
    );
    let tau = 1.0 / (2.0 * std::f64::consts::PI * 50.0);
    assert_eq!(
        filtered.controller().force_filter_time_constant(),
        Some(tau)
    );
    // dF̄/dt = (F − F̄)/τ, and the law sees F̄.
    let q0 = filtered.initial_q().to_vec();
    let drc = filtered.controller_mut();
    let n = drc.state_len();
    let mut state = vec![0.0; n];
    drc.initial_state(&q0, &mut state);
    state[1] = 4.0; // F̄ of the table
    let meas = [ContactMeasurement {
        contact: 0,
        normal_force: 10.0,
        normal: nalgebra::Vector3::z(),
        point: nalgebra::Vector3::zeros(),
        force: nalgebra::Vector3::zeros(),
    }];
    let mut torque = nalgebra::DVector::zeros(6);
    let mut rate = vec![0.0; n];
    drc.update(
        &ControlInput {
            t: 3.0,
            q: &q0,
            v: &[0.0; 6],
            contacts: &meas,
            wrench: None,
            joint_torque: None,
        },
        &state,
        &mut torque,
        &mut rate,
    )
    .unwrap();
    assert!((rate[1] - (10.0 - 4.0) / tau).abs() < 1e-9, "{}", rate[1]);
    assert!((rate[0] - 0.1 * 4.0).abs() < 1e-15, "Ṫ = α F̄: {}", rate[0]);
    // The steady force is still 1/α.
    let f = filtered.summary().unwrap();
    let steady = |x: &delayref::cell::Summary| x.contacts["table"].steady_normal_force.unwrap();
    assert!((steady(&f) - 10.0).abs() < 0.3, "{}", steady(&f));
    assert!((steady(&f) - steady(&plain)).abs() < 0.1);
    // A cut-off the control rate cannot carry is refused.
    s.set("drc.force_filter", "400").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("drc.force_filter") && e.contains("too high"),
        "{e}"
    );
    s.set("drc.force_filter", "-1").unwrap();
    assert!(s
        .build()
        .unwrap_err()
        .to_string()
        .contains("drc.force_filter"));
}

#[test]
fn the_rate_filter_keeps_the_measured_force_out_of_the_ticks_torque() {
    use delayref::control::{ContactMeasurement, ControlInput, Controller};
    // The polishing scenario runs with the rate filter (`"auto"`: 3 × the
    // approach's regulated force loop's rate of 9 s⁻¹, over 2π).
    let mut cell = scenario_cell("polish_ur5e");
    let fc = cell.approach().unwrap().auto_rate_filter().unwrap();
    assert!(
        (fc - 27.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12,
        "{fc} Hz"
    );
    let tau = 1.0 / (2.0 * std::f64::consts::PI * fc);
    assert_eq!(cell.controller().rate_filter_time_constant(), Some(tau));
    let q0 = cell.initial_q().to_vec();
    // A time on the approach's descent, where the delayed (normal) part of
    // the reference moves: l = t − t₀ with T = 0.
    let t0 = cell.controller().start_time();
    let t = (1..400)
        .map(|i| t0 + 0.01 * f64::from(i))
        .find(|t| cell.controller().path().sample(t - t0).velocity.z.abs() > 1e-3)
        .expect("a descent");
    // One tick at (t, q0, rest) with `force` measured on the table, and,
    // with the rate filter, its state ρ̄ set to `rho`: the torque and the
    // state rates.
    let tick = |drc: &mut delayref::drc::DrcController, force: f64, rho: Option<f64>| {
        let n = drc.state_len();
        let mut state = vec![0.0; n];
        drc.initial_state(&q0, &mut state);
        if let Some(rho) = rho {
            let at = drc.rate_filter_state().unwrap();
            assert_eq!(state[at], 1.0, "ρ̄ starts at the free-air rate");
            state[at] = rho;
        }
        let meas = [ContactMeasurement {
            contact: 0,
            normal_force: force,
            normal: nalgebra::Vector3::z(),
            point: nalgebra::Vector3::zeros(),
            force: nalgebra::Vector3::zeros(),
        }];
        let mut torque = nalgebra::DVector::zeros(6);
        let mut rate = vec![0.0; n];
        let input = ControlInput {
            t,
            q: &q0,
            v: &[0.0; 6],
            contacts: &meas,
            wrench: None,
            joint_torque: None,
        };
        drc.update(&input, &state, &mut torque, &mut rate).unwrap();
        (torque, rate)
    };
    let at = cell.controller().rate_filter_state().unwrap();
    let drc = cell.controller_mut();
    let (t5, rate5) = tick(drc, 5.0, Some(0.3));
    let (t15, rate15) = tick(drc, 15.0, Some(0.3));
    let (tdot5, r5, tdot15, r15) = (rate5[0], rate5[at], rate15[0], rate15[at]);
    // The force moves T and the filter, not this tick's torque.
    assert_eq!(t5, t15);
    assert!((tdot5 - 0.5).abs() < 1e-15 && (tdot15 - 1.5).abs() < 1e-15);
    assert!((r5 - (0.5 - 0.3) / tau).abs() < 1e-9, "dρ̄/dt {r5}");
    assert!((r15 - (-0.5 - 0.3) / tau).abs() < 1e-9, "dρ̄/dt {r15}");
    // ρ̄ moves the torque.
    let (t_other, _) = tick(drc, 5.0, Some(0.6));
    assert_ne!(t5, t_other);
    // Without the filter the same two forces give two torques.
    let mut s = Scenario::load(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    s.set("drc.rate_filter", "0").unwrap();
    let mut plain = s.build().unwrap();
    assert_eq!(plain.controller().rate_filter_state(), None);
    assert_eq!(
        plain.controller().state_len() + 1,
        cell.controller().state_len()
    );
    let drc = plain.controller_mut();
    assert_ne!(tick(drc, 5.0, None).0, tick(drc, 15.0, None).0);
    // Cut-offs the control rate cannot carry, or that are not cut-offs.
    s.set("drc.rate_filter", "400").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("drc.rate_filter") && e.contains("too high"),
        "{e}"
    );
    s.set("drc.rate_filter", "-1").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("drc.rate_filter") && e.contains("cut-off"),
        "{e}"
    );
}

#[test]
fn output_signals_keep_only_their_columns_and_leave_the_summary() {
    // `output.signals` through `--set`'s path: the record keeps `t` and the
    // listed groups, with the full record's values, and the summary is the
    // same as without it (it is taken from every signal of every tick).
    let mut s = common::bundled("polish_ur5e");
    s.set("sim.duration", "2").unwrap();
    let (full, full_summary) = common::run(&s);
    s.set("output.signals", r#"["q", "F"]"#).unwrap();
    let (thin, thin_summary) = common::run(&s);
    assert_eq!(
        thin.header(),
        ["t", "q0", "q1", "q2", "q3", "q4", "q5", "F_table"]
    );
    assert_eq!(thin.len(), full.len());
    for name in thin.header() {
        assert_eq!(thin.column(&name), full.column(&name), "{name}");
    }
    assert_eq!(thin.column("tau0"), None);
    assert_eq!(thin_summary, full_summary);
    // The plots of dropped signals are not drawn; the others are.
    let dir = std::env::temp_dir().join(format!("delayref-cell-signals-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let files = delayref::cell::write_plots(&thin, &dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["contact_forces.png"]);
    // A group listed twice is refused at its index, with the file's line;
    // a name that is not a group by the parser, with the names there are.
    s.set("output.signals", r#"["q", "F", "q"]"#).unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("output.signals[2]: 'q' is listed twice"), "{e}");
    let e = s
        .set("output.signals", r#"["q", "forces"]"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown variant `forces`") && e.contains("`tau`"),
        "{e}"
    );
}
