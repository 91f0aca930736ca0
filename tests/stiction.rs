//! Stiction at a point contact (`contact::stiction`): a plane whose
//! `static_friction` is set holds a ball tool where the arm leaves it and
//! lets it slide at the kinetic level; the sampled analysis carries its
//! anchor in the map's state.

use crate::common;

use delayref::analysis::sampled;
use delayref::scenario::Scenario;

/// `polish_ur5e` on a 10⁵ N/m table (ζ ≈ 0.5 for 2.4 kg), μ = 0.3, with
/// `static_friction` if given.
fn polish(static_friction: Option<f64>) -> Scenario {
    let mut s = common::bundled("polish_ur5e");
    s.set("environment[0].stiffness", "1e5").unwrap();
    s.set("environment[0].damping", "500").unwrap();
    if let Some(mu_s) = static_friction {
        s.set("environment[0].static_friction", &mu_s.to_string())
            .unwrap();
    }
    s
}

/// What a run shows of the table's friction.
struct Figures {
    /// Least and largest `|f_t|/F_n` while the tool slides faster than 1 cm/s.
    sliding: [f64; 2],
    /// Over the last 0.5 s (the tool at rest at the path's end): the least
    /// tangential friction force, N, the largest `|f_t|/F_n`, and the
    /// largest slip, m/s.
    rest_force: f64,
    rest_ratio: f64,
    rest_slip: f64,
}

fn friction_figures(s: &Scenario) -> Figures {
    let mut cell = s.build().unwrap();
    let end = cell.simulator().settings().duration;
    let (sim, c) = cell.parts_mut();
    sim.start(c).unwrap();
    let mut f = Figures {
        sliding: [f64::INFINITY, 0.0],
        rest_force: f64::INFINITY,
        rest_ratio: 0.0,
        rest_slip: 0.0,
    };
    while sim.time() < end - 1e-9 {
        sim.step(c).unwrap();
        let st = sim.contacts().states()[0];
        if !st.active || st.normal_force <= 0.0 {
            continue;
        }
        let ft = (st.force - st.normal * st.normal_force).norm();
        let ratio = ft / st.normal_force;
        if st.slip.norm() > 0.01 {
            f.sliding = [f.sliding[0].min(ratio), f.sliding[1].max(ratio)];
        }
        if sim.time() > end - 0.5 {
            f.rest_force = f.rest_force.min(ft);
            f.rest_ratio = f.rest_ratio.max(ratio);
            f.rest_slip = f.rest_slip.max(st.slip.norm());
        }
    }
    f
}

#[test]
fn a_sticking_table_slides_at_the_kinetic_level_and_holds_the_tool_at_rest() {
    let stick = friction_figures(&polish(Some(0.4)));
    // Sliding, the force is μ F_n exactly (the regularised law's is
    // μ F_n |s|/√(|s|² + v_ε²), below it).
    for r in stick.sliding {
        assert!((r - 0.3).abs() < 1e-9, "{r}");
    }
    // At rest the table holds the tangential servo's pull (3 N here,
    // within μ_s F_n ≈ 4 N) with no creep at all.
    assert!(stick.rest_force > 1.0, "{}", stick.rest_force);
    assert!(stick.rest_ratio <= 0.4 + 1e-12, "{}", stick.rest_ratio);
    assert!(stick.rest_slip < 1e-9, "{}", stick.rest_slip);
    // The regularised law (no `static_friction`) at rest: the tool creeps
    // and friction fades.
    let plain = friction_figures(&polish(None));
    assert!(plain.sliding[1] < 0.3, "{:?}", plain.sliding);
    assert!(plain.rest_slip > 1e-5, "{}", plain.rest_slip);
    assert!(plain.rest_force < 0.5, "{}", plain.rest_force);
}

#[test]
fn static_friction_is_checked_and_a_flat_pad_is_refused_by_name() {
    // Named by field and line (`file:line: field: reason`), as every
    // scenario error is.
    for (value, want) in [
        ("0.2", "0.2 must be finite and at least friction = 0.3"),
        ("nan", "NaN must be finite"),
        ("-1", "-1 must be finite"),
    ] {
        let e = common::refusal(polish(None), &[("environment[0].static_friction", value)]);
        assert!(
            e.contains("environment[0].static_friction: ") && e.contains(want),
            "{e}"
        );
        // The file does not write `static_friction`: the line is that of
        // its object's table, whichever rule refuses the value.
        assert!(e.contains("polish_ur5e.toml:11: "), "{e}");
    }
    // The cylinder's flat pad touches through a manifold.
    let mut s = common::bundled("polish_cylinder_ur5e");
    s.set("environment[0].friction", "0.3").unwrap();
    s.set("environment[0].static_friction", "0.4").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("environment[0].static_friction: stiction") && e.contains("flat face"),
        "{e}"
    );
}

#[test]
fn the_sampled_map_carries_the_anchor_and_a_stuck_tool_has_a_neutral_family() {
    // The end at rest: the stuck positions are a family (any anchor with
    // the tool where its stretch balances the servo), one multiplier at
    // 1 per tangential direction the servo loads; every other one decides.
    let mut s = polish(Some(0.4));
    s.set("environment[0].stiffness", "1e6").unwrap();
    s.set("environment[0].damping", "1500").unwrap();
    let cell = s.build().unwrap();
    let plain = polish(None).build().unwrap();
    let len = |c: &delayref::cell::Cell| {
        let mut c = c.clone();
        let (sim, ctl) = c.parts_mut();
        sim.start(ctl).unwrap();
        sim.advance_to_tick(ctl).unwrap();
        sampled::TickMap::new(c, 1, 10).unwrap().len()
    };
    assert_eq!(len(&cell), len(&plain) + 3);
    let r = common::analyze_quick(&cell);
    let rest = common::at_rest(&r);
    assert!(
        rest.multipliers.iter().any(|m| m.neutral()),
        "{:?}",
        rest.multipliers
    );
    assert!(rest.stable && r.run_settles, "{r:?}");
}
