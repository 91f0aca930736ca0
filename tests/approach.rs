//! `[drc.approach]` (`drc::approach`): the polishing raster's approach is
//! slowed over the band where the real table may be, at the speed whose
//! impact on the stiffness bound is 1.3 times the force limit, and on a
//! 3·10⁶ N/m table the first contact then peaks below 2/α where it peaked
//! at 40/α, wherever the table is within the band; after the touch the
//! force loop's rate is the same on every table (the stiffness estimated),
//! and `drc.rate_filter = "auto"` follows it.

use crate::common;

#[path = "../examples/polish_grid/bars.rs"]
#[allow(dead_code)]
mod bars;

use delayref::scenario::Scenario;

/// examples/polish_grid's cell: `polish_ur5e` with the table's stiffness
/// `k` (b at ζ = 0.1 for 3 kg), friction `mu`, 1/α = `force`, the table
/// `shift` m above where the plan expects it, as committed (with its
/// `[drc.approach]`), or as before issue 21 without `approach`.
fn grid_cell(k: f64, mu: f64, force: f64, shift: f64, approach: bool) -> Scenario {
    let c = bars::GridCell {
        k,
        mu,
        force,
        shift,
    };
    bars::scenario(&common::root(), &c, approach)
}

#[test]
fn the_band_is_where_the_ball_is_within_the_uncertainty_of_the_planned_plane() {
    let cell = grid_cell(1e4, 0.3, 10.0, 0.0, true).build().unwrap();
    let plan = *cell.approach().expect("the raster touches its plane");
    // tool0 carries the 2 cm ball at its origin: the ball touches the plane
    // z = 0.40 when tool0 is at 0.42, and the band is tool0 in
    // [0.4125, 0.425] (+ 5 mm, − 7.5 mm). The original path, without the approach:
    let plain = common::bundled("polish_ur5e").build().unwrap();
    let z = |l: f64| plain.controller().path().sample(l).position.z;
    assert!(
        (z(plan.expected) - 0.42).abs() < 5e-5,
        "{}",
        z(plan.expected)
    );
    assert!(
        (z(plan.cap.start) - 0.425).abs() < 5e-5,
        "{}",
        z(plan.cap.start)
    );
    assert!(
        (z(plan.cap.end) - 0.4125).abs() < 5e-5,
        "{}",
        z(plan.cap.end)
    );
    // The effective mass along the normal, independently: the ABA's
    // acceleration of the ball's bottom under a unit force along z there,
    // gravity and velocity off (M⁻¹ Jᵀ n by articulated bodies, not CRBA).
    let model = {
        let mut m = cell.model().clone();
        m.set_gravity(nalgebra::Vector3::zeros()).unwrap();
        m
    };
    let tool = model.frame_id("tool0").unwrap();
    let q = ik_at(&model, tool, plain.initial_q(), &plain, plan.expected);
    let mut data = delayref::Data::new(&model);
    delayref::dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
    let x = delayref::dynamics::frame_placement(&model, &data, tool).unwrap();
    let bottom =
        x.inverse_transform_point(&(x.translation - nalgebra::Vector3::new(0.0, 0.0, 0.02)));
    let mut j = nalgebra::Matrix6xX::zeros(model.nv());
    delayref::dynamics::point_jacobian(&model, &data, tool, &bottom, &mut j).unwrap();
    let tau: Vec<f64> = (0..model.nv()).map(|i| j[(2, i)]).collect();
    let zero = vec![0.0; model.nv()];
    let qdd = delayref::dynamics::aba(&model, &mut data, &q, &zero, &tau)
        .unwrap()
        .clone();
    let accel: f64 = (0..model.nv()).map(|i| j[(2, i)] * qdd[i]).sum();
    assert!(
        (plan.effective_mass * accel - 1.0).abs() < 1e-6,
        "{} kg vs 1/{accel}",
        plan.effective_mass
    );
    // The cap: the impact at the bound is 1.3 times the budget, 1/α = 10 N.
    assert!((plan.budget - 10.0).abs() < 1e-9);
    assert!((plan.cap.speed * (3e6 * plan.effective_mass).sqrt() - 13.0).abs() < 1e-9);
    // The reference is at most that fast over the band until the touch
    // (the recorded x_d, 1 ms apart).
    let run = grid_cell(1e4, 0.3, 10.0, -0.004, true)
        .build()
        .unwrap()
        .run()
        .unwrap();
    let col = |n: &str| run.recorder.column(n).unwrap();
    let (t, x, y, zs) = (col("t"), col("xd_x"), col("xd_y"), col("xd_z"));
    let f = run.recorder.force("table").unwrap();
    let touch = f.iter().position(|v| *v > 0.0).unwrap();
    let mut in_band = 0;
    for k in 1..touch {
        let v =
            ((x[k] - x[k - 1]).powi(2) + (y[k] - y[k - 1]).powi(2) + (zs[k] - zs[k - 1]).powi(2))
                .sqrt()
                / (t[k] - t[k - 1]);
        if (0.4125..=0.425).contains(&zs[k]) {
            assert!(v <= plan.cap.speed * 1.001, "{v} m/s at t = {}", t[k]);
            in_band += 1;
        }
    }
    assert!(
        in_band > 1000,
        "{in_band} ticks in the band before the touch"
    );
}

fn ik_at(
    model: &delayref::Model,
    tool: delayref::model::FrameId,
    q0: &[f64],
    cell: &delayref::scenario::Cell,
    l: f64,
) -> Vec<f64> {
    let mut data = delayref::Data::new(model);
    let mut q = q0.to_vec();
    for k in 1..=20 {
        let g = cell.controller().path().sample(l * k as f64 / 20.0);
        let target = delayref::spatial::Se3::new(g.rotation, g.position);
        let opts = delayref::control::IkOptions {
            orientation_weight: 1.0,
            tolerance: 1e-10,
            max_iter: 500,
        };
        q = delayref::control::inverse_kinematics(model, &mut data, tool, &target, &q, &opts)
            .unwrap()
            .q;
    }
    q
}

#[test]
fn on_a_three_million_newton_per_metre_table_the_first_touch_stays_below_twice_the_limit() {
    // 5 N on μ = 0.6: the worst cell. Without the approach the
    // first touch peaks at about 40/α and the tool bounces off for most of
    // the run; with it, wherever the table is within ± 5 mm.
    let root = common::root();
    let cell = |shift| bars::GridCell {
        k: 3e6,
        mu: 0.6,
        force: 5.0,
        shift,
    };
    let without = bars::run(&root, &cell(0.0), false).unwrap();
    assert!(
        without.touch_peak > 10.0 && without.out_of_contact > 0.1,
        "without: {without:?}"
    );
    for shift in [-0.005, 0.0, 0.005] {
        let f = bars::run(&root, &cell(shift), true).unwrap();
        assert!(f.touch_peak <= 2.0, "table {shift:+} m: {f:?}");
        assert!(f.out_of_contact == 0.0, "table {shift:+} m: {f:?}");
    }
}

#[test]
fn an_approach_needs_a_raster_and_sane_settings() {
    let mut s = common::bundled("heavy_fast_panda");
    s.set("drc.approach.stiffness_bound", "3e6").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(e.contains("drc.approach") && e.contains("raster"), "{e}");
    // An insertion plans on its contact's object, which must exist.
    // The refusal lists the objects there are, the hole's parts among them.
    let mut s = common::bundled("peg_insert_panda");
    s.set("drc.approach.contact", "hole_floor").unwrap();
    match s.build().err() {
        Some(delayref::scenario::ScenarioError::Field {
            field,
            reason: delayref::scenario::Reason::Rule(r),
            ..
        }) => {
            assert_eq!(field, "drc.approach");
            match *r {
                delayref::scenario::Rule::NoObject { name, known } => {
                    assert_eq!(name, "hole_floor");
                    assert!(known.iter().any(|k| k == "hole_bottom"), "{known:?}");
                    assert!(known.iter().any(|k| k == "hole_wall_px"), "{known:?}");
                }
                other => panic!("{other:?}"),
            }
        }
        other => panic!("{other:?}"),
    }
    let mut s = common::bundled("polish_ur5e");
    s.set("drc.approach.surface_uncertainty", "-0.001").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("drc.approach") && e.contains("surface_uncertainty"),
        "{e}"
    );
}

#[test]
fn a_table_farther_than_the_band_holds_the_path_with_the_reason_no_contact() {
    // 1 cm lower than planned, twice the uncertainty: the approach goes on
    // at the slow speed to the band's end, and holds there untouched.
    let mut held = grid_cell(3e6, 0.6, 5.0, -0.01, true).build().unwrap();
    let plan = *held.approach().unwrap();
    let run = held.run().unwrap();
    let f = run.recorder.force("table").unwrap();
    assert!(f.iter().all(|x| *x == 0.0), "it never touches");
    let report = held.controller().safety();
    let (t, reason) = report.watchdog.trip.expect("held");
    assert!(
        matches!(reason, delayref::drc::HoldReason::NoContact { band_end } if band_end == plan.cap.end),
        "{reason:?}"
    );
    let json = serde_json::to_value(reason).unwrap();
    assert_eq!(json["trigger"], "no_contact");
    // It held where the band ends: the delayed path variable there.
    let l = run.recorder.column("l").unwrap();
    let ts = run.recorder.column("t").unwrap();
    let k = ts.iter().position(|x| *x >= t).unwrap();
    assert!(
        (l[k] - plan.cap.end).abs() < 2e-3,
        "{} vs {}",
        l[k],
        plan.cap.end
    );
    // Within the band it touches, early or late, and is not held.
    for shift in [-0.005, 0.005] {
        let mut within = grid_cell(3e6, 0.6, 5.0, shift, true).build().unwrap();
        within.run().unwrap();
        assert!(
            within.controller().safety().watchdog.trip.is_none(),
            "{shift}"
        );
    }
}

#[test]
fn the_committed_grid_is_reproduced_on_its_worst_cell_of_every_stiffness() {
    // docs/stiff_contacts/polish_grid.json (examples/polish_grid, 84 cells):
    // for every k its worst cell is run again and must give the committed
    // figures (the simulation is deterministic) and misses; and no cell of
    // the committed grid misses a bar (docs/stiff_contacts.md).
    let root = common::root();
    let text = std::fs::read_to_string(root.join("docs/stiff_contacts/polish_grid.json")).unwrap();
    let rows: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(rows.len(), 84);
    for row in &rows {
        assert_eq!(row["misses"].as_array().unwrap().len(), 0, "{row}");
    }
    // The worst cell of every stiffness (the rows are sorted worst first),
    // and the worst of every bar.
    let names: Vec<&str> = bars::BARS.iter().map(|(bar, _)| *bar).collect();
    let picked = worst_rows(&rows, &[1e3, 1e4, 1e5, 1e6, 3e6], &names);
    for worst in picked {
        assert_reruns_as_committed(&root, worst, false);
    }
    // Without the approach a stiff cell fails at its first touch.
    let c = bars::GridCell {
        k: 1e6,
        mu: 0.6,
        force: 5.0,
        shift: 0.0,
    };
    let f = bars::run(&root, &c, false).unwrap();
    assert!(
        f.touch_peak > 10.0 && f.misses().contains(&"touch_peak"),
        "{f:?}"
    );
}

#[test]
fn the_stiff_polishing_study_succeeds_with_the_approach_and_not_without() {
    // The first 24 runs of scenarios/studies/polish_ur5e_stiff.toml (the
    // 200-run study is docs/stiff_contacts/montecarlo/: 200/200 as
    // committed, 138/200 as before issue 21): stiffness log-uniform 10³–3·10⁶ N/m, μ
    // 0.1–0.6, the table ± 5 mm; force within 2 %, completion within 1.5×.
    use delayref::analysis::montecarlo::{self, Shard, Study};
    let root = common::root();
    let study = Study::load(&root.join("scenarios/studies/polish_ur5e_stiff.toml")).unwrap();
    let scenario = |approach: bool| {
        let mut s = common::bundled("polish_ur5e");
        if !approach {
            s.unset("drc.approach").unwrap();
            s.set("drc.rate_filter", "20").unwrap();
        }
        s
    };
    let failures = |s: &Scenario| {
        let mc = montecarlo::run(s, &study, (24, 1, Shard::ALL), &|| {});
        mc.rows
            .iter()
            .filter(|r| r.judge(&mc.success).is_err())
            .map(|r| r.run)
            .collect::<Vec<_>>()
    };
    assert_eq!(failures(&scenario(true)), Vec::<usize>::new());
    let without = failures(&scenario(false));
    assert!(without.len() >= 5, "without the approach: {without:?}");
}

/// `1/(nᵀ J M⁻¹ Jᵀ n)` at tool0 along world z, by the ABA's response to a
/// unit force (not the CRBA `plan` uses).
fn aba_mass_along_z(model: &delayref::Model, tool: delayref::model::FrameId, q: &[f64]) -> f64 {
    let mut model = model.clone();
    model.set_gravity(nalgebra::Vector3::zeros()).unwrap();
    let mut data = delayref::Data::new(&model);
    delayref::dynamics::forward_kinematics(&model, &mut data, q).unwrap();
    let mut j = nalgebra::Matrix6xX::zeros(model.nv());
    let origin = nalgebra::Vector3::zeros();
    delayref::dynamics::point_jacobian(&model, &data, tool, &origin, &mut j).unwrap();
    let tau: Vec<f64> = (0..model.nv()).map(|i| j[(2, i)]).collect();
    let zero = vec![0.0; model.nv()];
    let qdd = delayref::dynamics::aba(&model, &mut data, q, &zero, &tau)
        .unwrap()
        .clone();
    1.0 / (0..model.nv()).map(|i| j[(2, i)] * qdd[i]).sum::<f64>()
}

#[test]
fn the_inner_loops_stiffness_along_the_normal_is_what_a_steady_press_shows() {
    // The scheduling's K (InnerLoopConfig::normal_stiffness, kp m for the
    // OSC) against the arm itself: on a frictionless 10³ N/m table, once
    // the path has ended and the press has settled, the tool sits F/K
    // above the reference (the ball's contact is straight below tool0, so
    // the table's force is a pure force along z there).
    let mut s = grid_cell(1e3, 0.0, 5.0, 0.0, true);
    s.set("sim.duration", "20.0").unwrap();
    let mut cell = s.build().unwrap();
    let run = cell.run().unwrap();
    let rec = &run.recorder;
    let last = |n: &str| *rec.column(n).unwrap().last().unwrap();
    let f = *rec.force("table").unwrap().last().unwrap();
    assert!((f - 5.0).abs() < 0.01, "settled at {f} N");
    assert!(last("v2").abs() < 1e-6, "at rest");
    let measured = f / (last("x_z") - last("xd_z"));
    let q: Vec<f64> = (0..6).map(|i| last(&format!("q{i}"))).collect();
    let tool = cell.model().frame_id("tool0").unwrap();
    let m = aba_mass_along_z(cell.model(), tool, &q);
    let inner = delayref::control::InnerLoopConfig::Osc(delayref::control::OperationalSpaceGains {
        kp: nalgebra::Vector6::repeat(1600.0),
        kd: nalgebra::Vector6::repeat(80.0),
        ..Default::default()
    });
    let k = inner.normal_stiffness(m, &nalgebra::Vector3::z()).unwrap();
    assert!(
        (measured / k - 1.0).abs() < 2e-3,
        "{measured} N/m measured, {k} N/m"
    );
    // The plan's K is the same formula at the planned touch.
    let plan = cell.approach().unwrap();
    let k_plan = plan.servo_stiffness.unwrap();
    assert!((k_plan - 1600.0 * plan.effective_mass).abs() < 1e-9);
    // And "auto" chose its rate filter from it.
    let fc = plan.auto_rate_filter().unwrap();
    let expected = 3.0 * 9.0 / (2.0 * std::f64::consts::PI);
    assert!((fc - expected).abs() < 1e-12, "{fc} vs {expected}");
}

#[test]
fn the_curved_parts_at_a_million_newtons_per_metre_are_reproduced_and_meet_every_bar() {
    // docs/stiff_contacts/other_cells.json (examples/polish_grid): the
    // cylinder and the dome, as committed, at 10⁶ N/m, the part 5 mm
    // either way; the worst of each scenario run again.
    let root = common::root();
    let text = std::fs::read_to_string(root.join("docs/stiff_contacts/other_cells.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = doc["cells"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for row in rows {
        assert_eq!(row["misses"].as_array().unwrap().len(), 0, "{row}");
    }
    for (scenario, contact) in [
        ("polish_cylinder_ur5e", "cylinder"),
        ("polish_dome_panda", "dome"),
    ] {
        let figures = |r: &serde_json::Value| {
            let f = &r["figures"];
            COMPARED
                .map(|n| f[n].as_f64().unwrap() / bars::BARS.iter().find(|b| b.0 == n).unwrap().1)
                .into_iter()
                .fold(0.0, f64::max)
        };
        let worst = rows
            .iter()
            .filter(|r| r["cell"]["scenario"] == scenario)
            .max_by(|a, b| figures(a).total_cmp(&figures(b)))
            .unwrap();
        let c = bars::OtherCell {
            scenario,
            contact,
            k: worst["cell"]["k"].as_f64().unwrap(),
            shift: worst["cell"]["shift"].as_f64().unwrap(),
        };
        let f = bars::run_other(&root, &c).unwrap();
        let names = ["passes", "touch_peak", "late_peak", "completion"];
        assert_as_committed(&format!("{c:?}"), &worst["figures"], &f, &names);
        assert!(f.misses().is_empty(), "{c:?}: {f:?}");
    }
}

#[test]
fn the_sampled_analysis_predicts_every_grid_cell_stable_and_the_loop_made_to_ring_unstable() {
    // docs/stiff_contacts/polish_grid_stability.json (`examples/polish_grid
    // -- --stability`): every one of the 84 cells predicted stable; the
    // smallest margin of each stiffness analysed again; and the cell whose
    // regulated loop's gain is tripled predicted unstable, which its run is.
    let root = common::root();
    let text = std::fs::read_to_string(root.join("docs/stiff_contacts/polish_grid_stability.json"))
        .unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cells = json["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 84);
    assert!(cells.iter().all(|c| c["predicted"]["stable"] == true));
    for k in [1e3, 1e4, 1e5, 1e6, 3e6] {
        let worst = cells
            .iter()
            .filter(|c| c["cell"]["k"].as_f64() == Some(k))
            .min_by(|a, b| {
                let m = |c: &serde_json::Value| {
                    c["predicted"]["margin"].as_f64().unwrap_or(f64::INFINITY)
                };
                m(a).total_cmp(&m(b))
            })
            .unwrap();
        let c = &worst["cell"];
        let cell = bars::GridCell {
            k,
            mu: c["mu"].as_f64().unwrap(),
            force: c["force"].as_f64().unwrap(),
            shift: c["shift"].as_f64().unwrap(),
        };
        let p = bars::predict(&bars::scenario(&root, &cell, true)).unwrap();
        assert!(p.stable, "{cell:?}: {p:?}");
        let committed = worst["predicted"]["margin"].as_f64();
        match (p.margin, committed) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-9 * b, "{cell:?}: {a} vs {b}"),
            (a, b) => assert_eq!(a, b, "{cell:?}"),
        }
    }
    // G × 3 on 10⁶ N/m, μ = 0.6, 5 N: predicted unstable, and the run
    // loses the table.
    let s = bars::purpose_scenario(&root, 1);
    let p = bars::predict(&s).unwrap();
    assert!(!p.stable && p.margin.unwrap() < 1.0, "{p:?}");
    let f = bars::measure(s, "table", 0.2).unwrap();
    assert!(f.out_of_contact > 0.05 && f.late_peak > 2.0, "{f:?}");
}

#[test]
fn the_peg_seats_on_a_stiff_hole_with_the_approach_on_its_bottom() {
    // docs/stiff_contacts/other_cells.md: the bundled peg at 10⁶ N/m.
    // Only the bottom's force ends its band: the wall the peg grazes on
    // its way in (the hole is 3 mm off) no longer does, which let the
    // bottom be met at the plan's speed (47 N against its 10 N).
    let root = common::root();
    let f = bars::run_peg(&root, 1e6).unwrap();
    assert!(f.passes(), "{f:?}");
    assert!(f.bottom_peak <= 2.0 * 10.0, "{f:?}");
    let text = std::fs::read_to_string(root.join("docs/stiff_contacts/other_cells.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let committed = doc["pegs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["k"].as_f64() == Some(1e6))
        .unwrap();
    for (name, value) in [
        ("seated", f.seated),
        ("bottom_peak", f.bottom_peak),
        ("bottom", f.bottom),
    ] {
        let c0 = committed[name].as_f64().unwrap();
        assert!(
            (value - c0).abs() <= 1e-9 * c0.abs().max(1.0),
            "{name}: {value} vs {c0}"
        );
    }
    assert_eq!(committed["peak"][0].as_f64(), Some(f.peak.0));
}

/// Re-runs a committed row of the polishing grid (on a sticking table with
/// `sticking`) and checks its figures to 1e-9 and its misses.
fn assert_reruns_as_committed(root: &std::path::Path, row: &serde_json::Value, sticking: bool) {
    let cell = &row["cell"];
    let c = bars::GridCell {
        k: cell["k"].as_f64().unwrap(),
        mu: cell["mu"].as_f64().unwrap(),
        force: cell["force"].as_f64().unwrap(),
        shift: cell["shift"].as_f64().unwrap(),
    };
    let f = if sticking {
        bars::run_sticking(root, &c)
    } else {
        bars::run(root, &c, true)
    }
    .unwrap();
    assert_as_committed(&format!("{c:?}"), &row["figures"], &f, &COMPARED);
    let misses = committed_misses(row);
    assert_eq!(f.misses(), misses, "{c:?}");
}

#[test]
fn the_grid_on_a_sticking_table_meets_every_bar() {
    // MuJoCo's misses on stiff frictional tables (docs/stiff_contacts.md,
    // "Under MuJoCo") are not friction that sticks as such: delayref's
    // contact with stiction meets every bar on the 84 cells
    // (`polish_grid -- --stiction`). Re-run: the two stiffest tables'
    // worst cells and the worst first touch.
    let root = common::root();
    let text = std::fs::read_to_string(root.join("docs/stiff_contacts/polish_grid_stiction.json"))
        .unwrap();
    let rows: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(rows.len(), 84);
    assert!(rows
        .iter()
        .all(|r| r["misses"].as_array().unwrap().is_empty()));
    let picked = worst_rows(&rows, &[1e6, 3e6], &["touch_peak"]);
    for row in picked {
        assert_reruns_as_committed(&root, row, true);
    }
}

/// `f`'s figures `names` against `committed`'s, to 1e-9 (relative, or
/// absolute below 1).
fn assert_as_committed(
    cell: &str,
    committed: &serde_json::Value,
    f: &bars::CellFigures,
    names: &[&str],
) {
    let ran = serde_json::to_value(f).unwrap();
    for name in names {
        let value = ran[*name].as_f64().unwrap();
        let c0 = committed[*name].as_f64().unwrap();
        assert!(
            (value - c0).abs() <= 1e-9 * c0.abs().max(1.0),
            "{cell} {name}: {value} vs {c0}"
        );
    }
}

/// Of a committed grid's rows (sorted worst first): the worst of every
/// stiffness in `ks`, then the worst of each figure in `bars` not picked
/// yet.
fn worst_rows<'a>(
    rows: &'a [serde_json::Value],
    ks: &[f64],
    bars: &[&str],
) -> Vec<&'a serde_json::Value> {
    let mut picked: Vec<&serde_json::Value> = ks
        .iter()
        .map(|k| {
            rows.iter()
                .find(|r| r["cell"]["k"].as_f64() == Some(*k))
                .unwrap()
        })
        .collect();
    for bar in bars {
        let worst = rows
            .iter()
            .max_by(|a, b| {
                let v = |r: &serde_json::Value| r["figures"][*bar].as_f64().unwrap();
                v(a).total_cmp(&v(b))
            })
            .unwrap();
        if !picked.iter().any(|p| p["cell"] == worst["cell"]) {
            picked.push(worst);
        }
    }
    picked
}

/// The figures a re-run is held to its committed row by, to 1e-9 (the
/// time out of contact is checked through the misses).
const COMPARED: [&str; 6] = [
    "passes",
    "last_half",
    "touch_peak",
    "late_peak",
    "chatter",
    "completion",
];

fn elastic_rows(name: &str) -> Vec<serde_json::Value> {
    let root = common::root();
    let text =
        std::fs::read_to_string(root.join(format!("docs/stiff_contacts/{name}.json"))).unwrap();
    let rows: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(rows.len(), 28);
    rows
}

fn elastic_cell(r: &serde_json::Value) -> bars::GridCell {
    bars::GridCell {
        k: r["cell"]["k"].as_f64().unwrap(),
        mu: r["cell"]["mu"].as_f64().unwrap(),
        force: r["cell"]["force"].as_f64().unwrap(),
        shift: 0.0,
    }
}

fn predicted_stable(r: &serde_json::Value) -> bool {
    r["predicted"]["stable"].as_bool().unwrap()
}

fn predicted_radius(r: &serde_json::Value) -> f64 {
    r["predicted"]["radius"].as_f64().unwrap_or(f64::INFINITY)
}

/// Re-runs the worst committed cell of every stiffness of an elastic grid
/// and holds it to its row.
fn rerun_worst_elastic(rows: &[serde_json::Value], bare: bool) {
    let root = common::root();
    for row in worst_rows(rows, &[1e3, 1e4, 1e5, 1e6, 3e6], &[]) {
        let c = elastic_cell(row);
        let f = bars::run_elastic(&root, &c, bare).unwrap();
        // A failing cell's `passes` may be infinite (JSON null): the finite ones.
        let finite: Vec<&str> = COMPARED
            .iter()
            .copied()
            .filter(|n| row["figures"][*n].is_f64())
            .collect();
        assert_as_committed(&format!("{c:?}"), &row["figures"], &f, &finite);
        let want = committed_misses(row);
        assert_eq!(f.misses(), want, "{c:?}");
    }
}

/// Re-analyses a committed elastic cell: its verdict and spectral radius.
fn reanalyse_elastic(row: &serde_json::Value, bare: bool, want: bool) {
    let root = common::root();
    let c = elastic_cell(row);
    let p = bars::predict(&bars::elastic_scenario(&root, &c, bare)).unwrap();
    assert_eq!(p.stable, want, "{c:?}");
    let r = p.radius.unwrap();
    assert!(
        (r - predicted_radius(row)).abs() < 1e-3,
        "{c:?}: radius {r} vs {}",
        predicted_radius(row)
    );
}

#[test]
fn with_torque_controlled_drives_every_elastic_cell_meets_every_bar() {
    // docs/stiff_contacts/polish_grid_elastic.json (`polish_grid --
    // --elastic`, issue 31): polish_ur5e_elastic.toml as committed, each
    // drive closing its loop on the joint's torque, the force loop at the
    // approach's default rate, over 28 cells. Every cell meets every bar and
    // is predicted stable. Re-run: the worst cell of every stiffness;
    // re-analysed: the cell nearest the unit circle.
    let rows = elastic_rows("polish_grid_elastic");
    for r in &rows {
        assert!(r["misses"].as_array().unwrap().is_empty(), "{}", r["cell"]);
        assert!(predicted_stable(r), "{}", r["cell"]);
    }
    rerun_worst_elastic(&rows, false);
    let nearest = rows
        .iter()
        .max_by(|a, b| predicted_radius(a).total_cmp(&predicted_radius(b)))
        .unwrap();
    reanalyse_elastic(nearest, false, true);
}

#[test]
fn on_bare_elastic_drives_the_analysis_calls_every_cell_that_loses_contact() {
    // docs/stiff_contacts/polish_grid_elastic_bare.json (`polish_grid --
    // --elastic-bare`): the same grid with no torque loop in the drives and
    // the force loop at 4.5 s⁻¹. The sampled-loop analysis predicts
    // unstable exactly the cells that lose contact (more than 1 % of the
    // time); the others miss at most the later-peak bar, by transients.
    // Re-run: the worst cell of every stiffness; re-analysed: the worst
    // stable cell and the unstable cell nearest the unit circle.
    let rows = elastic_rows("polish_grid_elastic_bare");
    let loses = |r: &serde_json::Value| r["figures"]["out_of_contact"].as_f64().unwrap() > 0.01;
    for r in &rows {
        assert_eq!(predicted_stable(r), !loses(r), "{}", r["cell"]);
        if predicted_stable(r) {
            let misses = r["misses"].as_array().unwrap();
            assert!(misses.iter().all(|m| m == "late_peak"), "{}", r["cell"]);
        }
    }
    assert_eq!(rows.iter().filter(|r| loses(r)).count(), 6);
    rerun_worst_elastic(&rows, true);
    let worst_stable = rows.iter().find(|r| predicted_stable(r)).unwrap();
    let nearest_unstable = rows
        .iter()
        .filter(|r| !predicted_stable(r))
        .min_by(|a, b| predicted_radius(a).total_cmp(&predicted_radius(b)))
        .unwrap();
    reanalyse_elastic(worst_stable, true, true);
    reanalyse_elastic(nearest_unstable, true, false);
}

#[test]
fn the_elastic_polishing_study_reproduces_its_committed_rows() {
    // docs/elastic_joints/montecarlo/ (scenarios/studies/polish_ur5e_elastic.toml,
    // 200 runs, seed 1): 200/200 by the study's success (force within 2 %
    // over the last half of the contact, completion within 1.5×), and no
    // run peaks above 2/α (10 N here), the grid's first-contact bar: with
    // bare drives 7 runs did, at up to 67 N. Re-run: the first 6 runs and
    // the highest peak.
    use delayref::analysis::montecarlo::{self, Outcome, Shard, Study};
    let root = common::root();
    let text =
        std::fs::read_to_string(root.join("docs/elastic_joints/montecarlo/rows.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows.len(), 200);
    let num = |r: &Vec<String>, name: &str| r[col(name)].parse::<f64>().unwrap();
    assert!(rows.iter().all(|r| r[col("status")] == "finished"));
    let high: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| num(r, "peak_force") > 20.0)
        .collect();
    assert!(high.is_empty(), "{high:?}");
    let study = Study::load(&root.join("scenarios/studies/polish_ur5e_elastic.toml")).unwrap();
    let scenario = common::bundled("polish_ur5e_elastic");
    let worst = rows
        .iter()
        .max_by(|a, b| num(a, "peak_force").total_cmp(&num(b, "peak_force")))
        .unwrap();
    let worst_run = num(worst, "run") as usize;
    let first = montecarlo::run(&scenario, &study, (6, 1, Shard::ALL), &|| {});
    // The worst run alone: the one shard of `worst_run + 1` that holds it.
    let shard = Shard {
        index: worst_run + 1,
        count: worst_run + 1,
    };
    let alone = montecarlo::run(&scenario, &study, (worst_run + 1, 1, shard), &|| {});
    assert_eq!(alone.rows.len(), 1);
    for (row, mc) in first
        .rows
        .iter()
        .map(|r| (r, &first))
        .chain(alone.rows.iter().map(|r| (r, &alone)))
    {
        let committed = &rows[row.run];
        let Outcome::Finished(f) = &row.outcome else {
            panic!("run {}: {:?}", row.run, row.outcome)
        };
        assert!(row.judge(&mc.success).is_ok(), "run {}", row.run);
        for (name, value) in [
            ("peak_force", f.peak_force),
            ("force_error", f.force_error.unwrap()),
        ] {
            let c = num(committed, name);
            assert!(
                (value - c).abs() <= 1e-9 * c.abs().max(1.0),
                "run {} {name}: {value} vs {c}",
                row.run
            );
        }
    }
}

#[test]
fn the_position_streaming_cells_meet_every_bar_on_stiff_tables_with_either_servo() {
    // docs/stiff_contacts/polish_grid_servo.json (`polish_grid -- --servo`,
    // issue 31): polish_ur5e_servo.toml as committed (issue 21's approach,
    // its regulation through the servo's stiffness) at 10⁴–10⁶ N/m with the
    // 500 Hz / 2 ms and 125 Hz / 8 ms servos, all six re-run; and the
    // latency sweep of the 500 Hz servo on 10⁶ N/m: the bars hold to 128 ms
    // and fail from 192 ms, the sampled analysis calls 64 ms stable and
    // 96 ms unstable (a margin on the safe side of the simulated one).
    let root = common::root();
    let json = servo_grid_json();
    let cells = json["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 6);
    let servo_cell = |r: &serde_json::Value| bars::ServoCell {
        k: r["cell"]["k"].as_f64().unwrap(),
        rate: r["cell"]["rate"].as_f64().unwrap(),
        latency: r["cell"]["latency"].as_f64().unwrap(),
    };
    let at = |ms: f64| sweep_row(&json, ms);
    let first_failing = at(192.0);
    for row in cells.iter().chain([first_failing]) {
        let c = servo_cell(row);
        let f = bars::run_servo(&root, &c).unwrap();
        assert_as_committed(&format!("{c:?}"), &row["figures"], &f, &COMPARED);
        let misses = f.misses();
        let want = committed_misses(row);
        assert_eq!(misses, want, "{c:?}");
    }
    assert!(cells
        .iter()
        .all(|r| r["misses"].as_array().unwrap().is_empty()));
    assert!(at(128.0)["misses"].as_array().unwrap().is_empty());
    assert!(!first_failing["misses"].as_array().unwrap().is_empty());
    assert_eq!(at(64.0)["predicted"]["stable"].as_bool(), Some(true));
    assert_eq!(at(96.0)["predicted"]["stable"].as_bool(), Some(false));
}

#[test]
fn position_streaming_on_elastic_joints_needs_the_drives_torque_loops() {
    // docs/stiff_contacts/polish_grid_servo_elastic.json (`polish_grid --
    // --servo-elastic`, issue 31): the six servo cells on the elastic UR5e.
    // With the drives' joint-torque loops every cell meets every bar and
    // the analysed one is stable; with bare drives every cell at 10⁵ N/m
    // and stiffer bounces (more than a third of the time out of contact)
    // and the analysed one is unstable. Re-run: the 500 Hz servo on 10⁶ N/m,
    // both drives, and the bare 125 Hz servo on 10⁵ N/m.
    let root = common::root();
    let text =
        std::fs::read_to_string(root.join("docs/stiff_contacts/polish_grid_servo_elastic.json"))
            .unwrap();
    let rows: Vec<serde_json::Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(rows.len(), 12);
    let bare = |r: &serde_json::Value| r["bare"].as_bool().unwrap();
    let k = |r: &serde_json::Value| r["cell"]["k"].as_f64().unwrap();
    let rate = |r: &serde_json::Value| r["cell"]["rate"].as_f64().unwrap();
    let out = |r: &serde_json::Value| r["figures"]["out_of_contact"].as_f64().unwrap();
    for r in &rows {
        if !bare(r) {
            assert!(r["misses"].as_array().unwrap().is_empty(), "{}", r["cell"]);
        } else if k(r) >= 1e5 {
            assert!(out(r) > 0.33, "{}", r["cell"]);
        }
    }
    // The analysed pair: the looped cell stable, the bare one not (its run
    // never settles: no operating point to linearise about).
    let analysed: Vec<_> = rows.iter().filter(|r| r["predicted"].is_object()).collect();
    assert_eq!(analysed.len(), 2);
    for r in analysed {
        assert_eq!(
            r["predicted"]["stable"].as_bool(),
            Some(!bare(r)),
            "{}",
            r["cell"]
        );
        assert_eq!(r["predicted"]["run_settles"].as_bool(), Some(!bare(r)));
    }
    for row in rows.iter().filter(|r| {
        (k(r) == 1e6 && rate(r) == 500.0) || (bare(r) && k(r) == 1e5 && rate(r) == 125.0)
    }) {
        let c = bars::ServoCell {
            k: k(row),
            rate: rate(row),
            latency: row["cell"]["latency"].as_f64().unwrap(),
        };
        let f = bars::run_servo_elastic(&root, &c, bare(row)).unwrap();
        let finite: Vec<&str> = COMPARED
            .iter()
            .copied()
            .filter(|n| row["figures"][*n].is_f64())
            .collect();
        assert_as_committed(
            &format!("{c:?}, bare {}", bare(row)),
            &row["figures"],
            &f,
            &finite,
        );
        assert_eq!(f.misses(), committed_misses(row), "{c:?}");
    }
}

#[test]
fn a_servo_cells_latency_margin_lies_between_the_committed_analyses_that_bracket_it() {
    // The sampled analysis's own latency search on a position-streaming
    // cell (the servo's latency raised, each latency analysed from a run of
    // its own). polish_grid_servo.json's full analyses of the 500 Hz servo
    // on 10⁶ N/m call 64 ms stable and 96 ms unstable; from 84 ms, with the
    // search capped at 96 ms, the margin must fall in between: above 84 ms
    // would contradict the unstable 96 ms, none found likewise.
    use delayref::analysis::sampled::{analyze, SampledOptions};
    let root = common::root();
    let json = servo_grid_json();
    let stable_at = |ms: f64| {
        sweep_row(&json, ms)["predicted"]["stable"]
            .as_bool()
            .unwrap()
    };
    assert!(stable_at(64.0) && !stable_at(96.0));
    let c = bars::ServoCell {
        k: 1e6,
        rate: 500.0,
        latency: 0.084,
    };
    let cell = bars::servo_scenario(&root, &c).build().unwrap();
    let period = cell.simulator().control_period();
    let options = SampledOptions {
        latency_cap: 6,
        ..SampledOptions::default()
    };
    let r = analyze(&cell, &options).unwrap();
    let m = r.latency_margin.expect("a servo cell's margin");
    assert_eq!(m.cap, 6);
    let d = m
        .periods
        .expect("unstable by 96 ms, as the committed analysis");
    let total = c.latency + d as f64 * period;
    assert!(
        d == 0 || r.stable,
        "a margin above zero only for a stable cell"
    );
    assert!(
        total > 0.064 && total <= 0.096 + 1e-12,
        "the margin's latency {total} s outside (64, 96] ms"
    );
    assert!(m.spectral_radius >= 1.0, "{m:?}");
}

/// docs/stiff_contacts/polish_grid_servo.json.
fn servo_grid_json() -> serde_json::Value {
    let path = common::root().join("docs/stiff_contacts/polish_grid_servo.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The latency sweep's row at `ms` milliseconds.
fn sweep_row(json: &serde_json::Value, ms: f64) -> &serde_json::Value {
    json["sweep"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| (r["cell"]["latency"].as_f64().unwrap() - ms * 1e-3).abs() < 1e-9)
        .unwrap()
}

/// A committed grid row's misses.
fn committed_misses(row: &serde_json::Value) -> Vec<&str> {
    row["misses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect()
}
