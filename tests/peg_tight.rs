//! The tight peg (issue 17): the analytic bore's contacts against
//! hand-computed cases and line integrals, its bad input, and
//! `peg_tight_panda` with its variants (the hole beside the chamfer's
//! reach, found by the spiral search; a bore narrower than the peg,
//! reported jammed; a hole beyond the search, reported as exhausted).

use crate::common;

use common::passes::col;
use delayref::contact::{Bore, ContactModel, EnvObject, EnvShape, RobotShapes};
use delayref::spatial::Se3;
use delayref::{Data, Model};
use nalgebra::{DVector, Vector3};
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, TAU};

const K: f64 = 5.0e6;
const PEG_RADIUS: f64 = 0.006;
/// The bundled bore: 0.3 mm radial clearance on the 6 mm peg.
const BORE: Bore = Bore {
    radius: 0.0063,
    depth: 0.025,
    chamfer: 0.0015,
    outer_radius: 0.03,
};

/// The bore's frame: its mouth at x = 0.5 shifted by `lateral`, its z
/// (out of the bore) along −x, so that the cart pushes the peg into it.
fn bore_pose(lateral: Vector3<f64>) -> Se3 {
    Se3::from_rpy_xyz(
        [0.0, -FRAC_PI_2, 0.0],
        [0.5 + lateral.x, lateral.y, lateral.z],
    )
}

/// The paper rig's cart (along x) carrying a 6 mm peg, 5 cm long, along +x
/// (its end face at the cart's x + 5 cm), and a bore at `pose`.
fn peg_rig(bore: Bore, pose: Se3) -> (Model, ContactModel) {
    let mut model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    let tool = model.frame_id("tool").unwrap();
    let peg = Se3::from_rpy_xyz([0.0, FRAC_PI_2, 0.0], [0.025, 0.0, 0.0]);
    let cylinder = delayref::model::Geometry::Cylinder {
        radius: PEG_RADIUS,
        length: 0.05,
    };
    model.set_frame_collisions(tool, &[(peg, cylinder)]);
    let object = EnvObject::new("bore", EnvShape::Bore(bore), pose, K);
    let cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![object]).unwrap();
    (model, cm)
}

/// Evaluates with the peg's end face at bore depth `-z_b` (bore frame z),
/// at rest; the generalised force (the cart's) and the contacts.
fn press(model: &Model, cm: &mut ContactModel, z_b: f64) -> f64 {
    let mut data = Data::new(model);
    let mut tau = DVector::zeros(1);
    let x = 0.5 - z_b - 0.05;
    cm.evaluate(model, &mut data, 0.0, &[x], &[0.0], &mut tau)
        .unwrap();
    tau[0]
}

fn state(cm: &ContactModel, name: &str) -> delayref::contact::ContactState {
    let k = cm.names().iter().position(|n| *n == name).unwrap();
    cm.states()[k]
}

#[test]
fn a_bore_makes_one_contact_per_surface() {
    let (_, cm) = peg_rig(BORE, bore_pose(Vector3::zeros()));
    assert_eq!(
        cm.names(),
        ["bore_top", "bore_chamfer", "bore_wall", "bore_bottom"]
    );
}

#[test]
fn a_centred_peg_on_a_narrow_chamfer_bears_evenly_all_round() {
    // A 5.8 mm bore under the 6 mm peg: the rim meets the 45° chamfer at
    // z0 = r − R − c; pushed a further d√2 it is d inside the cone at all
    // 64 samples, each 1/64 of the stiffness, along (−ρ̂ + ẑ)/√2.
    let narrow = Bore {
        radius: 0.0058,
        ..BORE
    };
    let (model, mut cm) = peg_rig(narrow, bore_pose(Vector3::zeros()));
    let z0 = PEG_RADIUS - narrow.radius - narrow.chamfer;
    for d in [1e-6, 2e-5, 1e-4] {
        let z_b = z0 - d * 2f64.sqrt();
        let tau = press(&model, &mut cm, z_b);
        let s = state(&cm, "bore_chamfer");
        assert_eq!(s.points, 64, "d {d}");
        assert!(
            (s.normal_force - K * d).abs() < 1e-6 * K * d,
            "d {d}: {}",
            s.normal_force
        );
        assert!((s.depth - d).abs() < 1e-12, "depth {} vs {d}", s.depth);
        // The radial parts cancel: the resultant is k d/√2 out of the bore.
        let want = Vector3::new(-K * d * FRAC_1_SQRT_2, 0.0, 0.0);
        assert!((s.force - want).norm() < 1e-9 * K * d, "{:?}", s.force);
        assert!((s.normal + Vector3::x()).norm() < 1e-12);
        assert!((tau - want.x).abs() < 1e-9 * K * d);
        // The pressure centre is the end face's centre.
        let centre = Vector3::new(0.5 - z_b, 0.0, 0.0);
        assert!((s.point - centre).norm() < 1e-12, "{:?}", s.point);
        for other in ["bore_top", "bore_wall", "bore_bottom"] {
            assert!(!state(&cm, other).active, "{other}");
        }
    }
}

/// `(k/2π) ∮ d(θ) n(θ) dθ` by a fine midpoint rule, for a point of depth
/// `depth(θ)` and normal `normal(θ)` around a circle.
fn line_integral(
    depth: impl Fn(f64) -> f64,
    normal: impl Fn(f64) -> Vector3<f64>,
) -> (Vector3<f64>, f64) {
    let n = 200_000;
    let (mut f, mut total) = (Vector3::zeros(), 0.0);
    for i in 0..n {
        let theta = TAU * (i as f64 + 0.5) / n as f64;
        let d = depth(theta).max(0.0);
        f += normal(theta) * (K * d / n as f64);
        total += K * d / n as f64;
    }
    (f, total)
}

/// The contact's resultant and summed normal force against a line
/// integral's, within `tol` (relative).
fn assert_integral(
    what: &str,
    s: &delayref::contact::ContactState,
    (want, total): (Vector3<f64>, f64),
    tol: f64,
) {
    let error = (s.force - want).norm() / want.norm();
    println!(
        "{what}: {} samples, F_n {:.4} N vs {total:.4} N, force error {:.3} %",
        s.points,
        s.normal_force,
        100.0 * error
    );
    assert!(
        (s.normal_force - total).abs() < tol * total,
        "{what}: normal force {} vs the line integral's {total}",
        s.normal_force
    );
    assert!(error < tol, "{what}: force {:?} vs {want:?}", s.force);
}

#[test]
fn an_offset_peg_at_the_chamfer_equals_the_rims_line_integral() {
    // The peg 1.5 mm off the bore's axis (along the bore's y, the world
    // y): its rim reaches ρ = r + e = 7.5 mm, inside the mouth (7.8 mm),
    // and meets the chamfer 0.3 mm down. With its end 0.5 mm down the rim
    // is up to 0.2/√2 mm into the cone over about 70° of its circle.
    let e = 1.5e-3;
    let (model, mut cm) = peg_rig(BORE, bore_pose(Vector3::new(0.0, -e, 0.0)));
    let z_b = -0.5e-3;
    press(&model, &mut cm, z_b);
    let s = state(&cm, "bore_chamfer");
    // In the bore frame the peg's centre is at y_b = e; world y = y_b,
    // world x = −z_b.
    let cone = |theta: f64| {
        let p = Vector3::new(PEG_RADIUS * theta.cos(), e + PEG_RADIUS * theta.sin(), 0.0);
        let rho = p.norm();
        let depth = (rho - (BORE.radius + BORE.chamfer + z_b)) * FRAC_1_SQRT_2;
        let radial = p / rho;
        // Force on the peg (bore frame): (−ρ̂ + ẑ)/√2; to world: x_w = −z_b, y_w = y_b, z_w = x_b.
        let n_b = (-radial + Vector3::z()) * FRAC_1_SQRT_2;
        (depth, Vector3::new(-n_b.z, n_b.y, n_b.x))
    };
    let (want, total) = line_integral(|t| cone(t).0, |t| cone(t).1);
    let peak = (PEG_RADIUS + e - (BORE.radius + BORE.chamfer + z_b)) * FRAC_1_SQRT_2;
    assert!(
        (s.depth - peak).abs() < 0.02 * peak,
        "depth {} vs {peak}",
        s.depth
    );
    assert_integral("chamfer", &s, (want, total), 0.02);
    // It pushes the peg out of the bore and back towards its axis (−y).
    assert!(s.force.x < 0.0 && s.force.y < 0.0 && s.force.z.abs() < 1e-9 * total);
    assert!(
        s.points > 5 && s.points < 20,
        "{} samples in touch",
        s.points
    );
}

#[test]
fn a_peg_pressed_against_the_wall_bears_on_its_rim_and_on_the_chamfers_lower_edge() {
    // Aligned, 0.35 mm off the axis (0.05 mm past the clearance), its end
    // 10 mm down: its end rim is up to 0.05 mm into the wall, and the
    // chamfer's lower edge is up to 0.05 mm into its side. Both push it
    // back towards the axis.
    let e = 0.35e-3;
    let (model, mut cm) = peg_rig(BORE, bore_pose(Vector3::new(0.0, -e, 0.0)));
    let z_b = -0.01;
    press(&model, &mut cm, z_b);
    let s = state(&cm, "bore_wall");
    let to_world = |v: Vector3<f64>| Vector3::new(-v.z, v.y, v.x);
    let rim = |theta: f64| {
        let p = Vector3::new(PEG_RADIUS * theta.cos(), e + PEG_RADIUS * theta.sin(), 0.0);
        (p.norm() - BORE.radius, to_world(-p / p.norm()))
    };
    let edge = |phi: f64| {
        let p = Vector3::new(BORE.radius * phi.cos(), BORE.radius * phi.sin(), 0.0);
        let from_axis = p - Vector3::new(0.0, e, 0.0);
        (
            PEG_RADIUS - from_axis.norm(),
            to_world(-from_axis / from_axis.norm()),
        )
    };
    let (f_rim, n_rim) = line_integral(|t| rim(t).0, |t| rim(t).1);
    let (f_edge, n_edge) = line_integral(|t| edge(t).0, |t| edge(t).1);
    let (want, total) = (f_rim + f_edge, n_rim + n_edge);
    assert_integral("wall", &s, (want, total), 0.03);
    assert!(s.force.y < 0.0 && s.force.x.abs() < 1e-9 * total);
    // Its pressure centre lies between the rim (10 mm down) and the edge
    // (1.5 mm down), on the wall's side.
    let depth_of_centre = s.point.x - 0.5;
    assert!(
        depth_of_centre > BORE.chamfer && depth_of_centre < 0.01,
        "{depth_of_centre}"
    );
    assert!((s.depth - 0.05e-3).abs() < 2e-6, "{}", s.depth);
    assert!(!state(&cm, "bore_chamfer").active && !state(&cm, "bore_bottom").active);
}

#[test]
fn a_seated_peg_feels_the_bottoms_whole_stiffness() {
    let (model, mut cm) = peg_rig(BORE, bore_pose(Vector3::zeros()));
    for d in [1e-6, 1e-5, 5e-5] {
        let tau = press(&model, &mut cm, -BORE.depth - d);
        let s = state(&cm, "bore_bottom");
        assert_eq!(s.points, 64);
        assert!((s.normal_force - K * d).abs() < 1e-9 * K * d);
        assert!((tau + K * d).abs() < 1e-6 * K * d, "{tau}");
        assert!((s.point - Vector3::new(0.5 + BORE.depth + d, 0.0, 0.0)).norm() < 1e-12);
        assert!(!state(&cm, "bore_wall").active);
    }
    // Just above the bottom, in the bore: nothing touches.
    press(&model, &mut cm, -BORE.depth + 1e-6);
    assert!(cm.states().iter().all(|s| !s.active));
}

#[test]
fn a_bore_refuses_bad_dimensions_and_a_tool_that_is_not_a_peg() {
    let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    let tool = model.frame_id("tool").unwrap();
    let make = |bore: Bore| EnvObject::new("bore", EnvShape::Bore(bore), Se3::identity(), K);
    for (bad, field) in [
        (
            Bore {
                radius: -1.0,
                ..BORE
            },
            "radius",
        ),
        (
            Bore {
                depth: f64::NAN,
                ..BORE
            },
            "depth",
        ),
        (
            Bore {
                chamfer: -1e-3,
                ..BORE
            },
            "chamfer",
        ),
        (
            Bore {
                outer_radius: 0.007,
                ..BORE
            },
            "outer_radius",
        ),
    ] {
        let e = ContactModel::new(&model, RobotShapes::Tool(tool), vec![make(bad)]).unwrap_err();
        let text = e.to_string();
        assert!(text.contains("'bore'") && text.contains(field), "{text}");
    }
    // The paper rig's tool is a ball: a bore needs a cylinder.
    let e = ContactModel::new(&model, RobotShapes::Tool(tool), vec![make(BORE)]).unwrap_err();
    assert!(e.to_string().contains("cylinder (a peg)"), "{e}");
    // Stiction on a plane is a point contact's (the ball sticks); a flat
    // face (the peg's cylinder) against it is refused; and μ_s ≥ μ.
    let plane = EnvObject::new(
        "table",
        EnvShape::Plane {
            normal: Vector3::z(),
        },
        Se3::identity(),
        K,
    )
    .with_static_friction(0.5);
    assert!(ContactModel::new(&model, RobotShapes::Tool(tool), vec![plane.clone()]).is_ok());
    let (peg_model, _) = peg_rig(BORE, Se3::identity());
    let tool = peg_model.frame_id("tool").unwrap();
    let e = ContactModel::new(&peg_model, RobotShapes::Tool(tool), vec![plane]).unwrap_err();
    assert!(
        e.to_string().contains("'table'")
            && e.to_string().contains("static_friction: stiction")
            && e.to_string().contains("flat face"),
        "{e}"
    );
    let low = make(BORE).with_friction(0.4).with_static_friction(0.3);
    let e = ContactModel::new(&peg_model, RobotShapes::Tool(tool), vec![low]).unwrap_err();
    assert!(e.to_string().contains("at least friction"), "{e}");
}

// ---- peg_tight_panda ------------------------------------------------------

/// The bundled scenario with `sets` applied.
fn scenario(sets: &[(&str, &str)]) -> delayref::scenario::Scenario {
    let mut s = common::bundled("peg_tight_panda");
    for (path, value) in sets {
        s.set(path, value).unwrap();
    }
    s
}

/// The bore's pose (world) as the scenario builds it.
fn bore_of(s: &delayref::scenario::Scenario) -> (Se3, Bore) {
    let cell = s.build().unwrap();
    let o = &cell.simulator().contacts().objects()[0];
    let EnvShape::Bore(b) = o.shape else {
        panic!("the scenario's first object is its bore")
    };
    (o.pose, b)
}

/// Where the peg's end is at the end of the run, in the bore's frame, by
/// forward kinematics of the recorded joints: its lowest rim point's
/// height (0 at the mouth, −depth at the bottom) and the end centre's
/// distance from the bore's axis.
fn peg_end(s: &delayref::scenario::Scenario, rec: &delayref::sim::Recorder) -> (f64, f64) {
    let cell = s.build().unwrap();
    let model = cell.model();
    let last = rec.len() - 1;
    let q: Vec<f64> = (0..model.nv())
        .map(|j| col(rec, &format!("q{j}"))[last])
        .collect();
    let mut data = Data::new(model);
    delayref::dynamics::forward_kinematics(model, &mut data, &q).unwrap();
    let flange = delayref::dynamics::frame_placement(model, &data, cell.tool()).unwrap();
    let (pose, _) = bore_of(s);
    let bore_from_flange = pose.inverse().compose(&flange);
    // The peg's end face is 5 cm along the flange's z.
    let end = bore_from_flange.transform_point(&Vector3::new(0.0, 0.0, 0.05));
    let axis = bore_from_flange.rotation * Vector3::z();
    let tilt_sin = (1.0 - axis.z * axis.z).max(0.0).sqrt();
    (end.z - PEG_RADIUS * tilt_sin, end.xy().norm())
}

/// The watchdog's hold: a failure must be reported.
fn hold_of(summary: &delayref::cell::Summary) -> &delayref::cell::HoldSummary {
    let safety = summary.safety.as_ref().expect("a safety section");
    safety.hold.as_ref().expect("a failure is reported")
}

/// The largest total normal force of the bore's four contacts, N.
fn peak_force(rec: &delayref::sim::Recorder) -> f64 {
    let cols: Vec<Vec<f64>> = ["top", "chamfer", "wall", "bottom"]
        .iter()
        .map(|k| col(rec, &format!("F_bore_{k}")))
        .collect();
    (0..rec.len())
        .map(|i| cols.iter().map(|c| c[i]).sum::<f64>())
        .fold(0.0, f64::max)
}

#[test]
fn the_tight_peg_seats_to_full_depth_below_30_n_and_reports_its_completion() {
    seats_to_full_depth(&[]);
}

/// The bundled bore at 5·10⁶ N/m with the simulator's default 1 ms step
/// (the scenario's own is 0.5 ms): the stiff contacts' substeps keep every
/// figure within the same bars.
#[test]
fn the_tight_peg_seats_the_same_at_the_default_1_ms_step() {
    seats_to_full_depth(&[("sim.dt", "0.001"), ("sim.control_period", "0.001")]);
}

fn seats_to_full_depth(sets: &[(&str, &str)]) {
    let s = scenario(sets);
    let (rec, summary) = common::run(&s);
    let (lowest, off_axis) = peg_end(&s, &rec);
    let (_, bore) = bore_of(&s);
    // Seated: the lowest rim point at the bottom, within its penetration.
    assert!(
        (lowest + bore.depth).abs() < 2e-5,
        "the peg's end is {:.4} mm from the bottom",
        (lowest + bore.depth) * 1e3
    );
    assert!(off_axis < bore.radius - PEG_RADIUS + 1e-5, "{off_axis}");
    let peak = peak_force(&rec);
    let done = summary
        .completion_time
        .expect("the completion time is reported");
    let wall = col(&rec, "depth_bore_wall");
    let deepest = wall.iter().cloned().fold(0.0, f64::max);
    println!(
        "{sets:?}: seated {:.4} mm from the bottom, {:.3} mm off the axis; peak {peak:.1} N; completed at {done:.3} s; wall penetration up to {:.4} mm",
        (lowest + bore.depth) * 1e3,
        off_axis * 1e3,
        deepest * 1e3
    );
    assert!(peak < 30.0, "peak contact force {peak:.1} N");
    assert!(done > 6.0 && done < 7.0, "completed at {done} s");
    // Penetration stays well below the 0.3 mm clearance.
    assert!(deepest < 0.03e-3, "wall penetration {deepest}");
    assert!(summary.safety.as_ref().unwrap().hold.is_none());
    // The chamfer brought it in: it touched the chamfer, never the top face.
    assert!(summary.contacts["bore_chamfer"].max_normal_force > 1.0);
    assert_eq!(summary.contacts["bore_top"].max_normal_force, 0.0);
    assert_eq!(summary.search.as_ref().unwrap().max_radius, 0.0);
}

#[test]
fn a_hole_3_mm_off_is_found_by_the_search_and_seated() {
    let base = [0.52, 0.0, 0.38];
    for (dx, dy) in [(3e-3, 0.0), (-3e-3, 0.0), (0.0, 3e-3), (0.0, -3e-3)] {
        let at = format!("[{}, {}, {}]", base[0] + dx, base[1] + dy, base[2]);
        let s = scenario(&[("environment[0].position", &at)]);
        let (rec, summary) = common::run(&s);
        let (lowest, off_axis) = peg_end(&s, &rec);
        let (_, bore) = bore_of(&s);
        println!(
            "hole off by ({dx}, {dy}): seated {:.4} mm from the bottom, {:.3} mm off the axis, completed at {:?} s, search radius {:.2} mm, peak {:.1} N",
            (lowest + bore.depth) * 1e3,
            off_axis * 1e3,
            summary.completion_time,
            summary.search.as_ref().map_or(0.0, |s| s.max_radius) * 1e3,
            peak_force(&rec)
        );
        assert!(
            (lowest + bore.depth).abs() < 2e-5 && off_axis < 0.31e-3,
            "({dx}, {dy}): end {lowest} at {off_axis} off the axis"
        );
        assert!(
            summary.completion_time.is_some(),
            "({dx}, {dy}) never completed"
        );
        // It landed on the top face, and the search moved the reference.
        assert!(summary.contacts["bore_top"].max_normal_force > 1.0);
        let search = summary.search.as_ref().unwrap();
        assert!(search.max_radius > 0.5e-3, "({dx}, {dy}): {search:?}");
        assert!(summary.safety.as_ref().unwrap().hold.is_none());
    }
    // Without the search (as good as: 1 nm/s) the same peg stays on the
    // top face: the search is what recovers it.
    let s = scenario(&[
        ("environment[0].position", "[0.517, 0.0, 0.38]"),
        ("drc.search.speed", "1e-9"),
    ]);
    let (rec, summary) = common::run(&s);
    assert!(summary.completion_time.is_none());
    assert_eq!(summary.contacts["bore_bottom"].max_normal_force, 0.0);
    assert!(*col(&rec, "F_bore_top").last().unwrap() > 1.0);
}

#[test]
fn a_bore_narrower_than_the_peg_is_reported_jammed() {
    let s = scenario(&[("environment[0].shape.radius", "0.0058")]);
    let (rec, summary) = common::run(&s);
    let hold = hold_of(&summary);
    let delayref::drc::HoldReason::Jammed { force, moved, .. } = hold.trigger else {
        panic!("held for {hold:?}")
    };
    assert!(force >= 15.0 && moved < 5e-4, "{force} N, {moved} m");
    assert!(hold.reason.starts_with("jammed"), "{}", hold.reason);
    assert!(summary.completion_time.is_none());
    assert_eq!(summary.contacts["bore_bottom"].max_normal_force, 0.0);
    // The recorded forces agree: the chamfer held it at its law's 20 N.
    let chamfer = col(&rec, "F_bore_chamfer");
    assert!((chamfer.last().unwrap() - 20.0).abs() < 0.5);
}

#[test]
fn a_hole_beyond_the_search_is_reported_as_not_found() {
    let s = scenario(&[("environment[0].position", "[0.52, -0.012, 0.38]")]);
    let (_, summary) = common::run(&s);
    let hold = hold_of(&summary);
    let delayref::drc::HoldReason::SearchExhausted { radius, searched } = hold.trigger else {
        panic!("held for {hold:?}")
    };
    assert_eq!(radius, 0.005);
    // π ρ²/pitch of spiral, to within its first turn.
    let planned = std::f64::consts::PI * radius * radius / 0.002;
    assert!(
        (searched - planned).abs() < 0.003,
        "{searched} m vs {planned} m"
    );
    assert!(summary.completion_time.is_none());
    assert!((summary.search.as_ref().unwrap().final_radius - radius).abs() < 1e-4);
}

#[test]
fn bad_bore_and_search_fields_are_refused_with_their_place() {
    for (from, to, want) in [
        (
            "chamfer = 0.0015",
            "chamfer = -0.0015",
            // The line of the value (the bore's shape, on line 24).
            ":24: environment[0].shape.chamfer: bore chamfer = -0.0015 must be finite and non-negative",
        ),
        (
            "static_friction = 0.3",
            "static_friction = 0.1",
            ":30: environment[0].static_friction: 0.1 must be finite and at least friction = 0.2",
        ),
        (
            "contacts = [\"bore_top\"]",
            "contacts = [\"bore_lid\"]",
            "drc.search.contacts: search contact: no contact named 'bore_lid'",
        ),
        (
            "pitch = 0.002",
            "pitch = 0.0",
            "drc.search.pitch: search pitch = 0 must be finite and positive",
        ),
        (
            "type = \"cylinder\", radius = 0.006, length = 0.05",
            "type = \"sphere\", radius = 0.006",
            "bore 'bore' needs the tool's one shape to be a cylinder (a peg)",
        ),
        (
            "depth = 0.025, chamfer",
            "depth = 0.025, depht = 1.0, chamfer",
            "unknown field `depht`",
        ),
    ] {
        let e = common::try_edited("peg_tight_panda", |s| s.replacen(from, to, 1))
            .and_then(|s| s.build().map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("peg_tight_panda.toml"), "{e}");
        assert!(e.contains(want), "{e}\nwants: {want}");
    }
}

#[test]
fn a_bore_tilted_3_degrees_jams_in_two_point_contact_and_is_reported() {
    // The peg's orientation loop holds it 3° off the bore's axis: deeper
    // than 0.6 mm / 3° = 11 mm it can only go on by turning, and the wall
    // takes it at two points on opposite sides (the end rim on one, the
    // chamfer's lower edge on the other). The DRC stalls at the wall's
    // 20 N and the jam trigger reports it; with friction or without.
    for mu in ["0.0", "0.5"] {
        let mut s = scenario(&[("environment[0].rpy", "[0.05236, 0.0, 0.0]")]);
        s.set("environment[0].friction", mu).unwrap();
        s.set("environment[0].static_friction", mu).unwrap();
        let mut cell = s.build().unwrap();
        let out = cell.run().unwrap();
        let hold = hold_of(&out.summary);
        assert!(
            matches!(hold.trigger, delayref::drc::HoldReason::Jammed { .. }),
            "μ {mu}: {hold:?}"
        );
        let k = cell
            .simulator()
            .contacts()
            .names()
            .iter()
            .position(|n| *n == "bore_wall")
            .unwrap();
        let wall = cell.simulator().contacts().states()[k];
        // Two points pushing against each other: the normal forces add to
        // the law's 20 N while their resultant across the bore nearly
        // cancels (a single contact's would equal its normal force).
        // (The bore's axis is 3° from z: world x and y are across it to 0.14 %.)
        let across = wall.force.xy().norm();
        println!(
            "μ {mu}: jammed with {:.1} N on the wall, {across:.2} N net across it",
            wall.normal_force
        );
        assert!(
            wall.normal_force > 19.0 && wall.normal_force < 23.0,
            "{}",
            wall.normal_force
        );
        assert!(across < 0.2 * wall.normal_force, "{across} N across");
        assert_eq!(out.summary.contacts["bore_bottom"].max_normal_force, 0.0);
    }
}

#[test]
fn every_hole_within_the_search_is_seated_or_its_failure_reported() {
    // Holes on rings of 0.5 to 4.5 mm around the planned axis, eight
    // directions each, 16 s to run: none may end silently stalled.
    let (mut seated, mut reported, mut peak) = (0, 0, 0.0f64);
    for r in [0.5e-3, 1.5e-3, 2.5e-3, 3.5e-3, 4.5e-3] {
        for k in 0..8 {
            let a = std::f64::consts::FRAC_PI_4 * k as f64;
            let at = format!("[{}, {}, 0.38]", 0.52 + r * a.cos(), r * a.sin());
            let s = scenario(&[("environment[0].position", &at), ("sim.duration", "16.0")]);
            let (rec, summary) = common::run(&s);
            let hold = summary.safety.as_ref().unwrap().hold.as_ref();
            match (summary.completion_time, hold) {
                (Some(_), None) => {
                    let (lowest, _) = peg_end(&s, &rec);
                    assert!((lowest + BORE.depth).abs() < 2e-5, "r {r}, {k}: {lowest}");
                    seated += 1;
                    peak = peak.max(peak_force(&rec));
                }
                (None, Some(h)) => {
                    assert!(
                        r > 3e-3,
                        "r {r}, {k}: held ({}) within the chamfer's reach",
                        h.reason
                    );
                    reported += 1;
                }
                (done, hold) => panic!("r {r}, {k}: completion {done:?}, hold {hold:?}"),
            }
        }
    }
    println!(
        "{seated} of 40 holes seated, {reported} reported failed; peak contact force {peak:.1} N"
    );
    assert_eq!(seated + reported, 40);
    assert!(seated >= 38, "{seated} seated");
}

#[test]
fn the_bundled_peg_study_runs_and_its_first_runs_succeed() {
    // scenarios/studies/peg_tight_panda.toml: the hole ±3 mm across, tilted
    // 0–1.5°, μ 0.1–0.3. Its 200-run figure (99 %, seed 1) is in
    // docs/tight_pegs.md; here its first 8 runs, each judged.
    use delayref::analysis::montecarlo::{self, Shard, Study};
    let study =
        Study::load(&common::root().join("scenarios/studies/peg_tight_panda.toml")).unwrap();
    let mc = montecarlo::run(&scenario(&[]), &study, (8, 1, Shard::ALL), &|| {});
    let judged: Vec<_> = mc.rows.iter().map(|r| r.judge(&mc.success)).collect();
    let ok = judged.iter().filter(|j| j.is_ok()).count();
    println!("{ok} of 8 study runs seated and completed: {judged:?}");
    assert_eq!(ok, 8, "{judged:?}");
}
