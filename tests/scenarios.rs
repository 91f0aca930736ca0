//! Bundled scenarios through the same code as `delayref run`, asserted
//! against the DRC equilibrium; bad scenario files; `paper_sdof.toml`
//! against `delayref paper`.

use crate::common;

use delayref::sim::Recorder;

use common::passes::{col, planar_speed};
use common::scenario_path;

#[test]
fn polishing_with_directional_delay_keeps_speed_and_settles_the_force() {
    let (rec, summary) = common::run(&common::bundled("polish_ur5e"));
    let t = col(&rec, "t");
    let f = col(&rec, "F_table");
    let plan = planar_speed(&rec, "xd");
    let tool = planar_speed(&rec, "x");
    let yd = col(&rec, "xd_y");
    let v_max = 0.05;
    // The passes: planned motion along ±x at the cruise speed, with the tool
    // in contact (the corners between passes and the accelerations are not
    // part of a pass).
    let on_pass = |k: usize| {
        k > 0
            && k + 1 < t.len()
            && plan[k] > 0.999 * v_max
            && f[k] > 0.0
            && ((yd[k + 1] - yd[k - 1]) / (t[k + 1] - t[k - 1])).abs() < 1e-6
    };
    let mut checked = 0;
    let mut worst_speed = 0.0f64;
    let mut run = 0;
    let mut last_pass_end = 0;
    for k in 0..t.len() {
        if on_pass(k) {
            run += 1;
            last_pass_end = k;
        } else {
            run = 0;
        }
        // Skip the first 0.3 s of each pass (the lag built up in the corner decays).
        if run > 300 {
            worst_speed = worst_speed.max((tool[k] - plan[k]).abs() / plan[k]);
            checked += 1;
        }
    }
    assert!(
        checked > 3000,
        "the passes cruise in contact for several seconds ({checked} samples)"
    );
    assert!(
        worst_speed <= 0.05,
        "tangential speed within 5 % of plan: worst {worst_speed:.4}"
    );
    // The normal force settles at 1/α = 10 N: the last second of each long cruise.
    let steady = summary.contacts["table"].steady_normal_force.unwrap();
    assert!((steady - 10.0).abs() <= 0.5, "steady force {steady}");
    let window: Vec<f64> = (last_pass_end - 500..last_pass_end).map(|k| f[k]).collect();
    for v in &window {
        assert!(
            (v - 10.0).abs() <= 0.5,
            "normal force {v} N within 5 % of 10 N at the end of the last pass"
        );
    }
    // The pass completes on time.
    assert!(summary.completion_time.is_some());
}

#[test]
fn the_same_pass_with_scalar_drc_stalls() {
    let p = common::edited("polish_ur5e", |s| {
        s.replace("mode = \"directional\"", "mode = \"scalar\"")
    });
    let (rec, _) = common::run(&p);
    let (dir, _) = common::run(&common::bundled("polish_ur5e"));
    // Distance travelled along the table after first touch.
    let travelled = |r: &Recorder| {
        let (t, f, x, y) = (col(r, "t"), col(r, "F_table"), col(r, "x_x"), col(r, "x_y"));
        let k0 = f.iter().position(|v| *v > 0.0).unwrap();
        let mut d = 0.0;
        for k in k0 + 1..t.len() {
            d += ((x[k] - x[k - 1]).powi(2) + (y[k] - y[k - 1]).powi(2)).sqrt();
        }
        d
    };
    let (scalar, directional) = (travelled(&rec), travelled(&dir));
    assert!(
        directional > 0.3,
        "the directional pass covers the raster ({directional} m)"
    );
    assert!(
        scalar < 0.1 * directional,
        "scalar DRC stalls the pass: {scalar} m vs {directional} m"
    );
}

#[test]
fn peg_insertion_settles_where_the_delay_rates_sum_to_one() {
    let (_, summary) = common::run(&common::bundled("peg_insert_panda"));
    let sum: f64 = summary
        .contacts
        .iter()
        .map(|(name, c)| c.final_normal_force * if name.ends_with("bottom") { 0.1 } else { 0.05 })
        .sum();
    assert!((sum - 1.0).abs() <= 0.02, "Σ αᵢ Fᵢ = {sum}");
    let touched = summary
        .contacts
        .values()
        .filter(|c| c.max_normal_force > 0.5)
        .count();
    assert!(touched >= 2, "several contacts carry load");
    assert!(summary.contacts["hole_bottom"].final_normal_force > 1.0);
}

#[test]
fn paper_scenario_settles_at_one_over_alpha_with_a_longer_contact() {
    // As bundled the surface goes after 3 s, before the slow pole (1 s) has
    // settled; keep it 17 s instead.
    let p = common::edited("paper_sdof", |s| {
        s.replace("active = [3.0, 6.0]", "active = [3.0, 20.0]")
    });
    let (_, summary) = common::run(&p);
    let steady = summary.contacts["surface"].steady_normal_force.unwrap();
    assert!(
        (steady - 1.0).abs() <= 1e-3,
        "steady force {steady} vs 1/α = 1"
    );
}

#[test]
fn paper_scenario_gives_the_same_signals_as_delayref_paper() {
    let (rec, summary) = common::run(&common::bundled("paper_sdof"));
    let paper = delayref::paper::run(&delayref::paper::PaperParams::default()).unwrap();
    assert_eq!(rec.len(), paper.recorder.len());
    for name in ["t", "q0", "v0", "tau0", "l", "T", "xd_x", "F_surface"] {
        assert_eq!(
            col(&rec, name),
            col(&paper.recorder, name),
            "{name} differs"
        );
    }
    assert_eq!(summary.final_delay, paper.final_delay);
}

fn error_of(edit: impl Fn(String) -> String, base: &str, tag: &str) -> String {
    match common::try_edited(base, edit).and_then(|s| s.build().map(|_| ())) {
        Ok(()) => panic!("{tag}: expected an error"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_scenario_files_name_the_field() {
    let e = error_of(
        |s| s.replace("stiffness = 10000.0", "stiffness = 10000.0\nstifness = 3.0"),
        "polish_ur5e",
        "unknown",
    );
    assert!(
        e.contains("unknown field `stifness`") && e.contains("line"),
        "{e}"
    );
    let e = error_of(
        |s| s.replace("../robots/ur5e.urdf", "../robots/ur6.urdf"),
        "polish_ur5e",
        "urdf",
    );
    assert!(e.contains("robot.urdf") && e.contains("ur6.urdf"), "{e}");
    let e = error_of(
        |s| s.replace("tool = \"tool0\"", "tool = \"tool9\""),
        "polish_ur5e",
        "link",
    );
    assert!(
        e.contains("robot.tool") && e.contains("unknown frame 'tool9'"),
        "{e}"
    );
    let e = error_of(
        |s| s.replace("initial_q = [0.0, ", "initial_q = ["),
        "polish_ur5e",
        "len",
    );
    assert!(
        e.contains("robot.initial_q") && e.contains("has 5 values but the model has 6 joints"),
        "{e}"
    );
    let e = error_of(
        |s| s.replace("stiffness = 10000.0", "stiffness = -10000.0"),
        "polish_ur5e",
        "stiff",
    );
    // The error names the field and the line the file writes it on.
    let value_line = std::fs::read_to_string(scenario_path("polish_ur5e"))
        .unwrap()
        .lines()
        .position(|l| l.trim() == "stiffness = 10000.0")
        .unwrap()
        + 1;
    assert!(
        e.contains(&format!(
            "polish_ur5e.toml:{value_line}: environment[0].stiffness"
        )),
        "{e}"
    );
    assert!(e.contains("-10000 must be finite and non-negative"), "{e}");
    let e = error_of(
        |s| {
            s.replace(
                "origin = [-0.55, -0.20, 0.40]",
                "origin = [-1.55, -0.20, 0.40]",
            )
        },
        "polish_ur5e",
        "reach",
    );
    assert!(
        e.contains("path") && e.contains("leaves the workspace"),
        "{e}"
    );
    let e = error_of(
        |s| s.replace("contact = \"table\"", "contact = \"tabel\""),
        "polish_ur5e",
        "law",
    );
    assert!(
        e.contains("drc.law[0].contact") && e.contains("no contact named 'tabel'"),
        "{e}"
    );
    let e = error_of(
        |s| s.replace("alpha = 0.1", "alpha = -0.1"),
        "polish_ur5e",
        "alpha",
    );
    assert!(e.contains("drc.law[0].alpha"), "{e}");
    let e = error_of(
        |s| s.replace("duration = 16.0", "duration = 12.0\ndt = 0.0"),
        "polish_ur5e",
        "dt",
    );
    assert!(e.contains("sim.dt"), "{e}");
    let e = error_of(
        |s| s.replace("duration = 16.0", "duration = -1.0"),
        "polish_ur5e",
        "duration",
    );
    assert!(
        e.contains("sim.duration") && e.contains("finite and non-negative"),
        "{e}"
    );
    let e = error_of(
        |s| {
            s.replace(
                "duration = 16.0",
                "duration = 12.0\ncontrol_period = 0.0015",
            )
        },
        "polish_ur5e",
        "period",
    );
    assert!(
        e.contains("sim.control_period") && e.contains("whole multiple"),
        "{e}"
    );
    let e = error_of(
        |s| s.replace("type = \"osc\"", "type = \"pid\""),
        "polish_ur5e",
        "inner",
    );
    assert!(e.contains("unknown variant `pid`"), "{e}");
    let e = error_of(
        |s| {
            s.replace(
                "mode = \"directional\"\nnormal = [0.0, 0.0, 1.0]\n",
                "mode = \"directional\"\n",
            )
        },
        "polish_ur5e",
        "normal",
    );
    assert!(e.contains("drc.normal"), "{e}");
}

#[test]
fn bad_values_are_named_by_their_own_dotted_path() {
    // Each error names the field that was set, as `--set` names it, and
    // says the owner's rule once.
    for (name, path, value, want) in [
        ("polish_ur5e", "inner.kp", "nan", "inner.kp: NaN must be finite"),
        ("polish_ur5e", "inner.kp", "-1", "inner.kp: kp = -1 must be finite and non-negative"),
        (
            "polish_ur5e",
            "inner.kd",
            "[80.0, 80.0, -2.0, 8.0, 8.0, 8.0]",
            "inner.kd[2]: kd = -2 must be finite and non-negative",
        ),
        ("polish_ur5e", "inner.kd_null", "-1", "inner.kd_null: kd_null = -1 must be finite and non-negative"),
        (
            "polish_ur5e_servo",
            "inner.ik_damping",
            "0",
            "inner.ik_damping: ik_damping = 0 must be finite and positive",
        ),
        (
            "polish_ur5e",
            "drc.approach.stiffness_bound",
            "0",
            "drc.approach.stiffness_bound: approach setting stiffness_bound: 0 must be finite and > 0",
        ),
        ("polish_ur5e", "robot.initial_q[2]", "nan", "robot.initial_q[2]: NaN must be finite"),
        (
            "polish_ur5e",
            "robot.initial_q[5]",
            "7.0",
            ":6: robot.initial_q[5]: 7 is outside joint 'wrist_3_joint''s range [-6.283185307179586, 6.283185307179586]",
        ),
        (
            "polish_ur5e",
            "limits.effort",
            "[150.0, 150.0, 150.0, -5.0, 28.0, 28.0]",
            "limits.effort[3]: effort limit -5 must be positive",
        ),
        (
            "polish_ur5e",
            "path.width",
            "-0.1",
            "path.width: path parameter width is invalid: -0.1 must be finite and positive",
        ),
        (
            "polish_ur5e_servo",
            "sim.control_period",
            "-1",
            "sim.control_period: period = -1 must be finite and positive",
        ),
        (
            "polish_ur5e",
            "environment[0].shape",
            "{ type = \"box\", size = [0.5, -0.1, 0.2] }",
            "environment[0].shape.size[1]: box half extent = -0.05 must be finite and positive",
        ),
        (
            "polish_ur5e",
            "environment[0].friction",
            "-0.1",
            "environment[0].friction: -0.1 must be finite and non-negative",
        ),
        (
            "polish_ur5e",
            "drc.rate_filter",
            "-3",
            "drc.rate_filter: reference-rate filter cut-off -3 Hz must be finite and positive",
        ),
        (
            "polish_ur5e",
            "drc.approach.force_loop_rate",
            "400",
            "drc.rate_filter: \"auto\" chose 190.98593171027",
        ),
        (
            "polish_ur5e",
            "drc.force_filter",
            "400",
            "drc.force_filter: force filter cut-off 400 Hz is too high for the control period 0.001 s",
        ),
    ] {
        let e = common::refusal(common::bundled(name), &[(path, value)]);
        assert!(e.contains(want), "{name}: {path} = {value}: {e}");
        assert!(e.matches(" must ").count() <= 1, "one rule, once: {e}");
    }
}

#[test]
fn a_refusal_keeps_the_owners_error_typed() {
    use delayref::cell::Fault;
    use delayref::field::PathSyntax;
    use delayref::scenario::{Reason, Rule, ScenarioError};
    // The cell's fault, as the law's owner said it.
    let mut s = common::bundled("polish_ur5e");
    s.set("drc.law[0].alpha", "-1").unwrap();
    match s.build().err() {
        Some(ScenarioError::Field {
            field,
            reason: Reason::Cell(f),
            ..
        }) => {
            assert_eq!(field, "drc.law[0].alpha");
            assert!(matches!(*f, Fault::Law(_) | Fault::Drc(_)), "{f:?}");
        }
        other => panic!("{other:?}"),
    }
    // The model's, for a frame it does not have.
    let mut s = common::bundled("polish_ur5e");
    s.set("robot.tool", "no_such_frame").unwrap();
    match s.build().err() {
        Some(e @ ScenarioError::Field { .. }) => {
            let ScenarioError::Field { field, reason, .. } = &e else {
                unreachable!()
            };
            assert_eq!(field, "robot.tool");
            assert!(matches!(reason, Reason::Model(_)), "{reason:?}");
            assert!(e.to_string().contains("no_such_frame"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // The path's syntax.
    let e = common::bundled("polish_ur5e").set("a..b", "1").unwrap_err();
    match &e {
        ScenarioError::Field {
            reason: Reason::Syntax(p),
            ..
        } => assert!(matches!(**p, PathSyntax::NotAName(_)), "{p:?}"),
        other => panic!("{other:?}"),
    }
    // The file's own rules, each with its values.
    let refusal = |name: &str, path: &str, value: &str| {
        let mut s = common::bundled(name);
        match s.set(path, value).and_then(|_| s.build().map(|_| ())) {
            Err(ScenarioError::Field {
                field,
                reason: Reason::Rule(r),
                ..
            }) => (field, *r),
            other => panic!("{path} = {value}: {other:?}"),
        }
    };
    let (field, rule) = refusal("polish_ur5e", "inner.kp", "[1.0, 2.0]");
    assert_eq!(field, "inner.kp");
    assert_eq!(
        rule,
        Rule::Count {
            allowed: &[1, 6],
            got: 2
        }
    ); // OSC: one per task axis
    let (field, rule) = refusal("polish_ur5e", "robot.initial_q[9]", "0.0");
    assert_eq!(field, "robot.initial_q[9]");
    assert!(
        matches!(
            rule,
            Rule::NoEntry {
                len: 6,
                index: 9,
                ..
            }
        ),
        "{rule:?}"
    );
    let (field, rule) = refusal("polish_ur5e", "drc.law[0].alpha", "\"a\"");
    assert_eq!(field, "drc.law[0].alpha");
    assert!(matches!(rule, Rule::Schema(_)), "{rule:?}");
}
