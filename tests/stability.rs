//! Stability analysis of scenarios: the 1-DOF bound against Appendix A,
//! the arms' bound against simulation, and the directions it moves in.

use crate::common;

use delayref::analysis::stability::{self, StabilityError, StabilityOptions};
use delayref::analysis::SdofDrc;
use delayref::cell::Cell;
use delayref::scenario::Scenario;

fn paper_variant(kd: f64) -> Cell {
    let text = std::fs::read_to_string(common::root().join("scenarios/paper_sdof.toml")).unwrap();
    let text = text
        .replace("active = [3.0, 6.0]", "active = [0.0, 1000.0]")
        .replace("kd = 370.0", &format!("kd = {kd}"))
        .replace("duration = 25.0", "duration = 30.0")
        .replace("end = [1.0, 0.0, 0.0]", "end = [10.0, 0.0, 0.0]")
        .replace("duration = 10.0 }", "duration = 100.0 }")
        .replace("control_period = 0.001", "control_period = \"continuous\"");
    Scenario::from_str_at(&text, common::root().join("scenarios/paper_sdof.toml"))
        .unwrap()
        .build()
        .unwrap()
}

/// `cell` with every law's α multiplied by `factor`.
fn scaled(cell: &Cell, factor: f64) -> Cell {
    let mut c = cell.clone();
    c.scale_alphas(factor).unwrap();
    c
}

#[test]
fn one_dof_bound_equals_appendix_a_and_is_absent_where_routh_hurwitz_says() {
    let closed = SdofDrc {
        m: 19.0,
        c: 20.0,
        ke: 10.0,
        kp: 4000.0,
        kd: 50.0,
        b: 0.1,
    };
    let report = stability::analyze(&paper_variant(50.0), &StabilityOptions::default()).unwrap();
    let want = closed.alpha_max().unwrap();
    let got = report.alpha_max.expect("a bound exists for k_D = 50");
    assert!(
        (got - want).abs() / want <= 1e-6,
        "α_max {got} vs Appendix A {want}"
    );
    assert!((report.min_force.unwrap() - 1.0 / want).abs() <= 1e-6 / want);
    assert!(
        (report.margin.unwrap() - want).abs() <= 1e-5 * want,
        "margin = α_max / α with α = 1"
    );
    // The equilibrium is the closed form's.
    assert!((report.equilibrium.forces[0].1 - 1.0).abs() < 1e-9);
    // The printed gains: no bound in the searched range (and none exists).
    let none = stability::analyze(&paper_variant(370.0), &StabilityOptions::default()).unwrap();
    assert_eq!(
        SdofDrc {
            kd: 370.0,
            ..closed
        }
        .alpha_max(),
        None
    );
    assert_eq!(none.alpha_max, None, "curve {:?}", none.curve);
    assert!(none.curve.iter().all(|(_, re)| *re < 0.0));
}

#[test]
fn no_contact_at_equilibrium_is_a_clear_error() {
    let text = std::fs::read_to_string(common::root().join("scenarios/paper_sdof.toml")).unwrap();
    // The surface never exists during the run. (The bundled file removes it
    // at 6 s; the analysis now takes the last state in contact there.)
    let text = text.replace("active = [3.0, 6.0]", "active = [100.0, 200.0]");
    let s = Scenario::from_str_at(&text, common::root().join("scenarios/paper_sdof.toml"))
        .unwrap()
        .build()
        .unwrap();
    let e = stability::analyze(&s, &StabilityOptions::default()).unwrap_err();
    assert!(matches!(e, StabilityError::NoContact { .. }), "{e}");
    assert!(e.to_string().contains("no contact is in touch"), "{e}");
}

/// A constant-speed press into a table, as a cell (continuous control).
fn press(arm: &str, inner: &str, stiffness: f64, alpha: f64) -> Cell {
    let (urdf, tool, q, z_tool) = match arm {
        "ur5e" => ("ur5e.urdf", "tool0", "[0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0.0]", 0.4879),
        _ => ("panda_arm.urdf", "panda_flange", "[0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]", 0.506193),
    };
    let top = z_tool - 0.02 - 0.01;
    let text = format!(
        r#"
[robot]
urdf = "../robots/{urdf}"
tool = "{tool}"
initial_q = {q}

[[environment]]
name = "table"
shape = {{ type = "plane", normal = [0.0, 0.0, 1.0] }}
position = [0.0, 0.0, {top}]
stiffness = {stiffness}

[path]
type = "polyline"
waypoints = ["tool", [0.0, 0.0, 0.0]]
timing = {{ type = "constant", duration = 4.0 }}

[drc]
[[drc.law]]
contact = "table"
type = "linear"
alpha = {alpha}

[inner]
{inner}

[sim]
duration = 6.0
integrator = "rk4"
control_period = "continuous"
"#
    );
    // The path goes from the tool straight down 8 cm at 2 cm/s.
    let text = text.replace(
        "waypoints = [\"tool\", [0.0, 0.0, 0.0]]",
        &format!(
            "waypoints = [\"tool\", [{x}, {y}, {z}]]",
            x = if arm == "ur5e" { -0.4919 } else { 0.463481 },
            y = if arm == "ur5e" { -0.1333 } else { 0.0 },
            z = z_tool - 0.08
        ),
    );
    Scenario::from_str_at(&text, common::root().join("scenarios/press_test.toml"))
        .unwrap()
        .build()
        .unwrap()
}

fn oscillation(rec: &delayref::sim::Recorder, from: f64, to: f64) -> f64 {
    let t = rec.column("t").unwrap();
    let f = rec.column("F_table").unwrap();
    let w: Vec<f64> = t
        .iter()
        .zip(&f)
        .filter(|(a, _)| **a >= from && **a < to)
        .map(|(_, x)| *x)
        .collect();
    w.iter().cloned().fold(f64::MIN, f64::max) - w.iter().cloned().fold(f64::MAX, f64::min)
}

fn simulate(cell: &Cell, duration: f64) -> Result<delayref::sim::Recorder, String> {
    let mut cell = cell.clone();
    cell.simulator_mut().set_duration(duration).unwrap();
    cell.run().map(|o| o.recorder).map_err(|e| e.to_string())
}

#[test]
fn arm_simulations_settle_below_alpha_max_and_not_above() {
    let mut bounds = Vec::new();
    for arm in ["ur5e", "panda"] {
        // Lightly damped inner loops (ζ = 0.25): as in 1-DOF, a bound on α exists
        // only when k_p exceeds k_D² per unit mass (critically damped loops have none).
        for inner in [
            "type = \"osc\"\nkp = 400.0\nkd = 10.0",
            "type = \"joint_ct\"\nkp = 400.0\nkd = 10.0",
        ] {
            for stiffness in [5e3, 2e4] {
                let s = press(arm, inner, stiffness, 0.05);
                let report = stability::analyze(&s, &StabilityOptions::default())
                    .unwrap_or_else(|e| panic!("{arm} {inner} {stiffness}: {e}"));
                let amax = report.alpha_max.unwrap_or_else(|| {
                    panic!(
                        "{arm} {inner} {stiffness}: no bound in range; curve {:?}",
                        report.curve
                    )
                });
                println!(
                    "{arm} {inner} k {stiffness}: α_max {amax:.4} (F_min {:.3} N), mode {:?}",
                    1.0 / amax,
                    report.dominant_mode
                );
                bounds.push((arm, inner, stiffness, amax));
                let below = simulate(&scaled(&s, 0.9 * amax / 0.05), 12.0).expect("0.9 α_max runs");
                let (early, late) = (
                    oscillation(&below, 6.0, 8.0),
                    oscillation(&below, 10.0, 12.0),
                );
                assert!(
                    late < 0.5 * early || late < 1e-3 * (0.05 / amax),
                    "{arm} {inner} {stiffness}: 0.9 α_max should settle ({early} → {late})"
                );
                match simulate(&scaled(&s, 1.1 * amax / 0.05), 12.0) {
                    Err(_) => {} // diverged
                    Ok(above) => {
                        let (early, late) = (
                            oscillation(&above, 6.0, 8.0),
                            oscillation(&above, 10.0, 12.0),
                        );
                        let f = above.column("F_table").unwrap();
                        let lost = f.iter().rev().take(4000).any(|x| *x == 0.0);
                        assert!(late > 1.5 * early || lost, "{arm} {inner} {stiffness}: 1.1 α_max should not settle ({early} → {late})");
                    }
                }
            }
        }
    }
    // A stiffer contact lowers the bound, as the closed form predicts
    // (∂α_max/∂k_e < 0 in 1-DOF).
    for w in bounds.chunks(2) {
        assert!(
            w[1].3 < w[0].3,
            "{}/{}: α_max should fall with stiffness: {} → {}",
            w[0].0,
            w[0].1,
            w[0].3,
            w[1].3
        );
    }
}

#[test]
fn alpha_max_moves_with_stiffness_and_damping_as_the_closed_form_predicts() {
    // 1-DOF closed form: α_max falls with k_e and rises with k_D.
    let base = SdofDrc {
        m: 19.0,
        c: 20.0,
        ke: 10.0,
        kp: 4000.0,
        kd: 50.0,
        b: 0.1,
    };
    assert!(SdofDrc { ke: 20.0, ..base }.alpha_max().unwrap() < base.alpha_max().unwrap());
    assert!(SdofDrc { kd: 60.0, ..base }.alpha_max().unwrap() > base.alpha_max().unwrap());
    // The same directions on the 6-DOF arm (operational-space loop).
    let amax = |stiffness: f64, kd: f64| {
        let inner = format!("type = \"osc\"\nkp = 400.0\nkd = {kd}");
        stability::analyze(
            &press("ur5e", &inner, stiffness, 0.05),
            &StabilityOptions::default(),
        )
        .unwrap()
        .alpha_max
        .unwrap()
    };
    let a0 = amax(5e3, 10.0);
    let stiffer = amax(1e4, 10.0);
    let damped = amax(5e3, 12.0);
    assert!(stiffer < a0, "stiffer contact: {a0} → {stiffer}");
    assert!(damped > a0, "more inner-loop damping: {a0} → {damped}");
}

#[test]
fn the_rigid_contact_gain_is_the_closed_form_for_the_operational_space_loop() {
    // G_sliding = α k_d |n·g′(l)| m_n with m_n = 1/(nᵀ J_p M⁻¹ J_pᵀ n) at the
    // equilibrium, for the OSC pressing along the path's descent.
    let mut s = common::before_issue_21("polish_ur5e");
    s.set("environment[0].friction", "0.0").unwrap();
    s.set("drc.rate_filter", "0").unwrap();
    let cell = s.build().unwrap();
    let report = stability::analyze(&cell, &StabilityOptions::default()).unwrap();
    let g = &report.rigid_contact_gains[0];
    assert_eq!(g.contact, "table");
    let eq = &report.equilibrium;
    let model = cell.model();
    let mut data = delayref::Data::new(model);
    let m = delayref::dynamics::crba(model, &mut data, &eq.q)
        .unwrap()
        .clone();
    delayref::dynamics::forward_kinematics(model, &mut data, &eq.q).unwrap();
    let mut jac = nalgebra::Matrix6xX::zeros(6);
    delayref::dynamics::frame_jacobian(model, &data, cell.tool(), &mut jac).unwrap();
    let jp = jac.rows(0, 3).into_owned();
    let a = &jp * m.try_inverse().unwrap() * jp.transpose();
    let m_n = 1.0 / a[(2, 2)];
    let slope = cell
        .controller()
        .path()
        .sample(eq.path_variable)
        .velocity
        .z
        .abs();
    let want = 0.1 * 80.0 * slope * m_n;
    assert!(
        (g.sliding_unfiltered - want).abs() < 1e-3 * want,
        "finite differences {} vs closed form {want}",
        g.sliding_unfiltered
    );
    // The delay's channel: T moves the reference back along the descent
    // by g′ per second of delay, which the OSC's k_p turns into a force
    // on m_n a tick later; T integrates α F. The force loop's multiplier
    // is the eigenvalue of [[−G, −k_p |g′| m_n], [P α, 1]] continued from −G.
    let (kp, period) = (1600.0, 1e-3);
    let m2 = nalgebra::Matrix2::new(-want, -kp * slope * m_n, period * 0.1, 1.0);
    let ev = m2.complex_eigenvalues();
    let closed = ev
        .iter()
        .min_by(|a, b| (*a + want).norm().total_cmp(&(*b + want).norm()))
        .unwrap()
        .norm();
    assert!(
        (g.sliding - closed).abs() < 1e-3 * closed,
        "multiplier {} vs the recursion's closed form {closed}",
        g.sliding
    );
    assert!(
        g.sticking_unfiltered > g.sliding_unfiltered,
        "holding the point stiffens the loop"
    );
    // Where G > 1 the bound is the cut-off at which the scalar form
    // 1 − a(1 + G) = −1.
    let g_max = g.sliding_unfiltered.max(g.sticking_unfiltered);
    let bound = g.rate_filter_bound_hz.expect("G > 1: a bound");
    let a = 2.0 * std::f64::consts::PI * bound * 1e-3;
    assert!(
        (1.0 - a * (1.0 + g_max) + 1.0).abs() < 1e-12,
        "bound {bound} Hz"
    );
    // The rate filter: the same G taken through its state (∂ρ/∂F ·
    // ∂F/∂ρ̄, another pair of finite differences), and the multiplier
    // 1 − a(1 + G) with a = period/τ.
    s.set("drc.rate_filter", "20").unwrap();
    let rated = stability::analyze(&s.build().unwrap(), &StabilityOptions::default()).unwrap();
    let r = &rated.rigid_contact_gains[0];
    assert!(
        (r.sliding_unfiltered - want).abs() < 1e-3 * want,
        "through the filter {} vs closed form {want}",
        r.sliding_unfiltered
    );
    // Through the filter (ρ = α F, a = P/τ): [[0, −G/α, −k_p |g′| m_n],
    // [a α, 1 − a, 0], [P α, 0, 1]], the force loop's multiplier continued
    // from the filter's pair.
    let tau = r_filter_tau(&s);
    let a = period / tau;
    let m3 = nalgebra::Matrix3::new(
        0.0,
        -want / 0.1,
        -kp * slope * m_n,
        a * 0.1,
        1.0 - a,
        0.0,
        period * 0.1,
        0.0,
        1.0,
    );
    let m2 = nalgebra::Matrix2::new(0.0, -want / 0.1, a * 0.1, 1.0 - a);
    let all = m3.complex_eigenvalues();
    let multiplier = m2
        .complex_eigenvalues()
        .iter()
        .map(|l0| {
            all.iter()
                .min_by(|x, y| (*x - l0).norm().total_cmp(&(*y - l0).norm()))
                .unwrap()
                .norm()
        })
        .fold(0.0, f64::max);
    assert!(
        (r.sliding - multiplier).abs() < 2e-3 * multiplier,
        "{} vs {multiplier}",
        r.sliding
    );
    assert!(r.sliding < 1.0 && r.sticking < 1.0);
    // The force filter alone opens the direct loop.
    s.set("drc.rate_filter", "0").unwrap();
    s.set("drc.force_filter", "50").unwrap();
    let filtered = stability::analyze(&s.build().unwrap(), &StabilityOptions::default()).unwrap();
    assert_eq!(filtered.rigid_contact_gains[0].sliding, 0.0);
}

/// The rate filter's time constant of the scenario's cell, s.
fn r_filter_tau(s: &Scenario) -> f64 {
    s.build()
        .unwrap()
        .controller()
        .rate_filter_time_constant()
        .expect("a rate filter")
}

#[test]
fn a_sweep_without_a_stiffness_grid_reports_the_named_objects_stiffness() {
    // A second object far from the tool, with its own stiffness.
    let s = common::edited("polish_ur5e", |t| {
        t.replace(
            "friction = 0.3\n",
            "friction = 0.3\n\n[[environment]]\nname = \"wall\"\nshape = { type = \"plane\", normal = [-1.0, 0.0, 0.0] }\nposition = [5.0, 0.0, 0.0]\nstiffness = 7000.0\n",
        )
    });
    let cell = s.build().unwrap().with_continuous_control();
    let alpha0 = stability::first_alpha(&cell).unwrap();
    for (object, k) in [("table", 1e4), ("wall", 7e3)] {
        let r = delayref::analysis::sweep::sweep(&cell, &[alpha0], (object, None), &|| {}).unwrap();
        assert_eq!(r.stiffnesses, vec![k], "{object}");
        assert_eq!(r.outcomes.len(), 1);
        assert!(
            matches!(r.outcomes[0][0], delayref::analysis::sweep::SweepOutcome::Equilibrium(re) if re < 0.0),
            "{:?}",
            r.outcomes[0][0]
        );
    }
}
