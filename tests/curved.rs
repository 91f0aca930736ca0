//! Polishing a curved part: `polish_cylinder_ur5e.toml`, a raster planned
//! on a cylinder's surface (`path.type = "surface_raster"`) with the delay
//! along the local normal (`drc.mode = "surface_normal"`), against the same
//! path with the fixed-normal directional delay; the surface path's
//! analytic derivatives against finite differences; and the same raster
//! projected onto the cylinder as a primitive and as a tessellated mesh
//! (`surface = { type = "projected", … }`).

use crate::common;

use common::passes::col;
use delayref::path::{Curve, Path, Surface, SurfacePath, TimedPath, Trapezoidal};
use delayref::sim::Recorder;
use nalgebra::{Matrix3, Vector3};

const R: f64 = 0.15;
const CENTRE: [f64; 3] = [-0.5, -0.175, 0.25];

/// The bundled cylinder's and dome's surfaces (as their scenarios give them).
fn cylinder() -> Surface {
    Surface::cylinder(Vector3::from(CENTRE), Vector3::x(), Vector3::z(), R).unwrap()
}

fn dome() -> Surface {
    let axis = Vector3::new(-0.706825, -0.707388, 0.0);
    Surface::sphere(Vector3::new(0.4635, 0.0, 0.2562), axis, Vector3::z(), 0.2).unwrap()
}

/// Surface coordinates `(u, v)` of a recorded point (`prefix_x/y/z`), and
/// the speed over the surface of its foot point (the metric of the
/// surface: `cos ψ` on the sphere's longitude).
fn surface_motion(rec: &Recorder, prefix: &str, surface: &Surface) -> (Vec<f64>, Vec<f64>) {
    let t = col(rec, "t");
    let (x, y, z) = (
        col(rec, &format!("{prefix}_x")),
        col(rec, &format!("{prefix}_y")),
        col(rec, &format!("{prefix}_z")),
    );
    let q: Vec<Vector3<f64>> = (0..t.len())
        .map(|k| surface.coordinates(&Vector3::new(x[k], y[k], z[k])))
        .collect();
    let metric = |q: &Vector3<f64>| match surface {
        // A projected part's coordinates are the plane's: its plan's speed
        // is the speed in the plane.
        Surface::Cylinder { .. } | Surface::Projected(_) => 1.0,
        Surface::Sphere { radius, .. } => (q.y / radius).cos(),
    };
    let (mut speed, mut v_rate) = (vec![0.0; t.len()], vec![0.0; t.len()]);
    for k in 1..t.len() - 1 {
        let dt = t[k + 1] - t[k - 1];
        let du = (q[k + 1].x - q[k - 1].x) / dt * metric(&q[k]);
        let dv = (q[k + 1].y - q[k - 1].y) / dt;
        speed[k] = du.hypot(dv);
        v_rate[k] = dv;
    }
    (speed, v_rate)
}

/// On the passes (the plan cruising at 5 cm/s along `u`, not stepping
/// along `v`, in contact, after the first 0.3 s of each): the largest
/// normal-force error relative to 1/α = 10 N, the largest tangential speed
/// error, and how many samples.
fn on_passes(rec: &Recorder, contact: &str, surface: &Surface) -> (f64, f64, usize) {
    let (plan, stepping) = surface_motion(rec, "xd", surface);
    let (tool, _) = surface_motion(rec, "x", surface);
    let (t, f) = (col(rec, "t"), col(rec, &format!("F_{contact}")));
    let (mut run, mut force, mut speed, mut n) = (0, 0.0f64, 0.0f64, 0);
    for k in 1..t.len() - 1 {
        let cruising = plan[k] > 0.99 * 0.05 && f[k] > 0.0 && stepping[k].abs() < 1e-6;
        run = if cruising { run + 1 } else { 0 };
        if run > 300 {
            force = force.max((f[k] - 10.0).abs() / 10.0);
            speed = speed.max((tool[k] - plan[k]).abs() / plan[k]);
            n += 1;
        }
    }
    (force, speed, n)
}

/// The largest |F − 10 N| / 10 N from 0.5 s after the first contact to the
/// path's completion (corners between passes included).
fn force_error(rec: &Recorder, contact: &str, completion: f64) -> f64 {
    let (t, f) = (col(rec, "t"), col(rec, &format!("F_{contact}")));
    let first = t[f.iter().position(|x| *x > 0.0).expect("it touches")];
    t.iter()
        .zip(&f)
        .filter(|(t, _)| **t > first + 0.5 && **t < completion)
        .map(|(_, f)| (f - 10.0).abs() / 10.0)
        .fold(0.0, f64::max)
}

#[test]
fn the_cylinder_and_the_dome_are_polished_at_one_over_alpha_along_their_normals_and_on_time() {
    for (name, contact, surface) in [
        ("polish_cylinder_ur5e", "cylinder", cylinder()),
        ("polish_dome_panda", "dome", dome()),
    ] {
        let (rec, summary) = common::run(&common::bundled(name));
        let completion = summary.completion_time.expect("the raster completes");
        let (force, speed, n) = on_passes(&rec, contact, &surface);
        assert!(
            n > 3000,
            "{name}: the passes cruise in contact ({n} samples)"
        );
        assert!(
            force <= 0.10,
            "{name}: normal force within 10 % of 1/α on the passes: {force:.4}"
        );
        assert!(
            speed <= 0.05,
            "{name}: tangential speed within 5 % of the plan: {speed:.4}"
        );
        let everywhere = force_error(&rec, contact, completion);
        assert!(
            everywhere <= 0.10,
            "{name}: and through the corners: {everywhere:.4}"
        );
        eprintln!("{name}: force error {force:.4} on the passes, {everywhere:.4} with the corners; speed error {speed:.4}");
    }
}

#[test]
fn a_fixed_normal_on_the_same_cylinder_does_at_least_twice_worse() {
    let (rec, summary) = common::run(&common::bundled("polish_cylinder_ur5e"));
    let local = force_error(&rec, "cylinder", summary.completion_time.unwrap());
    let mut fixed = common::bundled("polish_cylinder_ur5e");
    fixed.set("drc.mode", "directional").unwrap();
    fixed.set("drc.normal", "[0.0, 0.0, 1.0]").unwrap();
    let (rec, summary) = common::run(&fixed);
    let world = force_error(&rec, "cylinder", summary.completion_time.unwrap());
    assert!(
        world >= 2.0 * local,
        "fixed normal {world:.4} vs local normal {local:.4}: at least twice the force error"
    );
    eprintln!(
        "fixed normal: force error {world:.4} (local normal {local:.4}, {:.1}×)",
        world / local
    );
}

#[test]
fn the_surface_paths_derivatives_are_its_finite_differences() {
    let axis = Vector3::new(1.0, 1.0, 0.0);
    for surface in [
        cylinder(),
        Surface::sphere(Vector3::from(CENTRE), axis, Vector3::z(), 0.2).unwrap(),
        dome(),
        projected(None),
        projected(Some(256)),
    ] {
        check_derivatives(surface);
    }
}

/// The bundled cylinder as a closed mesh of `n` facets around (and its two
/// caps), written as OBJ into a fresh folder: its path.
fn cylinder_mesh(n: usize) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("delayref-curved-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (c, half) = (Vector3::from(CENTRE), 0.3);
    let mut text = String::new();
    for end in [-half, half] {
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            let p = c + Vector3::new(end, R * a.cos(), R * a.sin());
            text += &format!("v {:.12} {:.12} {:.12}\n", p.x, p.y, p.z);
        }
    }
    for end in [-half, half] {
        text += &format!("v {:.12} {:.12} {:.12}\n", c.x + end, c.y, c.z);
    }
    // OBJ indices from 1; counter-clockwise seen from outside.
    let (first, last) = (2 * n + 1, 2 * n + 2);
    for k in 0..n {
        let (a, b) = (k + 1, (k + 1) % n + 1);
        text += &format!("f {a} {} {}\nf {a} {b} {}\n", n + b, n + a, n + b);
        text += &format!("f {first} {b} {a}\nf {last} {} {}\n", n + a, n + b);
    }
    // One file per call: tests run in parallel.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.join(format!("cylinder_{n}_{k}.obj"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The bundled cylinder projected from above its top (u along −y, v along
/// x: the surface raster's directions there), as a primitive or as a mesh
/// of `facets` around.
fn projected(facets: Option<usize>) -> Surface {
    use delayref::contact::{EnvObject, EnvShape};
    use delayref::path::Projection;
    use delayref::spatial::Se3;
    let shape = if let Some(n) = facets {
        let m =
            delayref::contact::mesh::read_mesh(&cylinder_mesh(n), &Vector3::repeat(1.0)).unwrap();
        EnvShape::Mesh {
            mesh: std::sync::Arc::new(m),
            source: "cylinder".into(),
            solid: true,
        }
    } else {
        EnvShape::Cylinder {
            radius: R,
            length: 0.6,
        }
    };
    let pose = if facets.is_some() {
        Se3::identity()
    } else {
        Se3::from_rpy_xyz([0.0, std::f64::consts::FRAC_PI_2, 0.0], CENTRE)
    };
    let object = EnvObject::new("cylinder", shape, pose, 1e4);
    let top = Vector3::from(CENTRE) + Vector3::z() * R;
    let plane = Projection::new(top, -Vector3::y(), Vector3::x()).unwrap();
    object
        .projected(plane, ([-0.07, 0.07], [-0.06, 0.06]), 0.002)
        .unwrap()
}

#[test]
fn a_projected_cylinder_is_the_cylinder_within_its_samplings_resolution() {
    // The plane point (u, v) projects onto the cylinder at
    // (x, y, z) = centre + (v, −u, √(R² − u²)), its normal radial from the
    // axis. The B-spline of the samples departs from it by Δ² s″/6
    // (≤ 6 µm here); the 256-facet mesh adds its facets' sag, R (1 − cos π/256)
    // = 11 µm, and its normal its facets' 1.4° steps, smoothed.
    for (mesh, position, angle) in [(None, 7e-6, 0.01f64), (Some(256), 20e-6, 0.35)] {
        let surface = projected(mesh);
        let (mut worst_p, mut worst_n) = (0.0f64, 0.0f64);
        for i in 0..=24 {
            for j in 0..=10 {
                let (u, v) = (-0.06 + 0.005 * i as f64, -0.05 + 0.01 * j as f64);
                let q = Vector3::new(u, v, 0.0);
                let path = SurfacePath::new(surface.clone(), still(q));
                let p = path.sample(0.0);
                let want = Vector3::from(CENTRE) + Vector3::new(v, -u, (R * R - u * u).sqrt());
                let radial = (want - Vector3::from(CENTRE) - Vector3::x() * v) / R;
                worst_p = worst_p.max((p.position - want).norm());
                let n = -p.rotation.column(2);
                worst_n = worst_n.max(n.dot(&radial).min(1.0).acos().to_degrees());
            }
        }
        eprintln!("projected cylinder (mesh {mesh:?}): position within {:.2} µm, normal within {worst_n:.3}°", worst_p * 1e6);
        assert!(
            worst_p < position,
            "mesh {mesh:?}: position off by {worst_p}"
        );
        assert!(worst_n < angle, "mesh {mesh:?}: normal off by {worst_n}°");
    }
}

/// A plan that stays at `q`.
fn still(q: Vector3<f64>) -> TimedPath {
    let curve = Curve::line(q, q + Vector3::new(1e-9, 0.0, 0.0)).unwrap();
    let timing = Trapezoidal::new(curve.length(), 0.05, 0.5).unwrap();
    TimedPath::new(
        curve,
        Box::new(timing),
        Matrix3::identity(),
        Matrix3::identity(),
    )
    .unwrap()
}

#[test]
fn the_raster_projected_onto_a_mesh_polishes_as_on_the_primitive() {
    // polish_cylinder_ur5e with a 1 cm ball, its raster projected onto the
    // cylinder: as a primitive, and as a 1024-facet mesh. (At 256 facets,
    // 1.4° apart, the ball feels each facet's normal: the tool's speed
    // ripples at the facets' 13.5 Hz, up to 10 % at its peaks. The path
    // itself is as smooth on either.)
    const FACETS: usize = 1024;
    let mesh = cylinder_mesh(FACETS);
    let text = std::fs::read_to_string(common::scenario_path("polish_cylinder_ur5e")).unwrap();
    let ball = text.replace(
        "shape = { type = \"disc\", radius = 0.025, thickness = 0.01 }\nposition = [0.0, 0.0, 0.005]",
        "shape = { type = \"sphere\", radius = 0.01 }",
    );
    let onto = ball.replace(
        "surface = { type = \"cylinder\", centre = [-0.5, -0.175, 0.25], axis = [1.0, 0.0, 0.0], radius = 0.15 }",
        "surface = { type = \"projected\", object = \"cylinder\", origin = [-0.5, -0.175, 0.4], u = [0.0, -1.0, 0.0], v = [1.0, 0.0, 0.0] }",
    );
    let on_mesh = onto.replace(
        "shape = { type = \"cylinder\", radius = 0.15, length = 0.6 }\nposition = [-0.5, -0.175, 0.25]\nrpy = [0.0, 1.5707963267948966, 0.0]",
        &format!("shape = {{ type = \"mesh\", file = \"{}\" }}", mesh.display()),
    );
    assert!(ball != text && onto != ball && on_mesh != onto);
    let mut steady = Vec::new();
    for (what, text) in [("primitive", &onto), ("mesh", &on_mesh)] {
        let s = delayref::scenario::Scenario::from_str_at(
            text,
            common::scenario_path("polish_cylinder_ur5e"),
        )
        .unwrap();
        let (rec, summary) = common::run(&s);
        // Measured in the projection plane's coordinates, on the part.
        let part = (what == "mesh").then_some(FACETS);
        let (force, speed, n) = on_passes(&rec, "cylinder", &projected(part));
        eprintln!("projected onto the {what}: force error {force:.4} on the passes, speed error {speed:.4} ({n} samples)");
        assert!(n > 3000, "{what}: {n} samples on the passes");
        assert!(force <= 0.10, "{what}: force error {force:.4}");
        assert!(speed <= 0.05, "{what}: speed error {speed:.4}");
        steady.push(summary.contacts["cylinder"].steady_normal_force.unwrap());
    }
    assert!(
        (steady[0] - steady[1]).abs() < 0.005 * steady[0],
        "steady force on the primitive {} vs the mesh {}",
        steady[0],
        steady[1]
    );
}

/// A diagonal move in (u, v, h): around, along and down at once.
fn diagonal() -> TimedPath {
    let curve = Curve::line(
        Vector3::new(-0.05, -0.02, 0.03),
        Vector3::new(0.06, 0.04, -0.01),
    )
    .unwrap();
    let timing = Trapezoidal::new(curve.length(), 0.05, 0.5).unwrap();
    TimedPath::new(
        curve,
        Box::new(timing),
        Matrix3::identity(),
        Matrix3::identity(),
    )
    .unwrap()
}

fn check_derivatives(surface: Surface) {
    let path = SurfacePath::new(surface.clone(), diagonal());
    let h = 1e-5;
    for l in [0.3, 1.0, 1.7] {
        let (a, m, b) = (path.sample(l - h), path.sample(l), path.sample(l + h));
        let v = (b.position - a.position) / (2.0 * h);
        let acc = (b.velocity - a.velocity) / (2.0 * h);
        assert!(
            (v - m.velocity).norm() < 1e-7,
            "l {l}: velocity {} vs {v}",
            m.velocity
        );
        assert!(
            (acc - m.acceleration).norm() < 1e-5,
            "l {l}: acceleration {} vs {acc}",
            m.acceleration
        );
        // dR/dl = [ω]× R.
        let dr = (b.rotation - a.rotation) / (2.0 * h);
        let w = m.angular_velocity;
        let skew = Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0);
        assert!(
            (dr - skew * m.rotation).norm() < 1e-7,
            "l {l}: angular velocity"
        );
        let dw = (b.angular_velocity - a.angular_velocity) / (2.0 * h);
        assert!(
            (dw - m.angular_acceleration).norm() < 1e-4,
            "l {l}: angular acceleration {} vs {dw}",
            m.angular_acceleration
        );
        // The tool axis is the inward normal at the point's surface
        // coordinates (found by Newton's method on a projected part).
        let q = surface.coordinates(&m.position);
        assert!((m.rotation.column(2) + surface.normal(&q)).norm() < 1e-9);
    }
    // The split reference: on time on the surface, delayed in height.
    let s = path.split(1.7, 0.3, 0.5).unwrap();
    let (on, late) = (
        surface.coordinates(&path.sample(1.7).position),
        surface.coordinates(&path.sample(0.3).position),
    );
    let q = surface.coordinates(&s.position);
    assert!(
        (q.x - on.x).abs() < 1e-10 && (q.y - on.y).abs() < 1e-10 && (q.z - late.z).abs() < 1e-10,
        "{q} vs {on} and {late}"
    );
}

#[test]
fn the_pad_stays_within_two_degrees_of_the_cylinders_normal_while_in_contact() {
    // Independently of the contact model's own tilt figure: the pad's axis
    // is tool0's z (forward kinematics of the recorded q), and the
    // cylinder's normal at the pad is radial from its axis (x) through
    // tool0, which lies on the pad's axis.
    let (rec, summary) = common::run(&common::bundled("polish_cylinder_ur5e"));
    let model = delayref::Model::from_urdf_str(delayref::robots::UR5E_URDF).unwrap();
    let tool = model.frame_id("tool0").unwrap();
    let mut data = delayref::Data::new(&model);
    let f = col(&rec, "F_cylinder");
    let qs: Vec<Vec<f64>> = (0..6).map(|j| col(&rec, &format!("q{j}"))).collect();
    let (mut worst, mut n) = (0.0f64, 0);
    for k in 0..f.len() {
        if f[k] <= 0.0 {
            continue;
        }
        let q: Vec<f64> = qs.iter().map(|c| c[k]).collect();
        delayref::dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
        let x = delayref::dynamics::frame_placement(&model, &data, tool).unwrap();
        let axis = x.rotation * Vector3::z();
        let mut radial = x.translation - Vector3::from(CENTRE);
        radial.x = 0.0;
        let normal = radial.normalize();
        // The pad faces the surface: its axis points into it.
        let tilt = (-axis.dot(&normal)).clamp(-1.0, 1.0).acos().to_degrees();
        worst = worst.max(tilt);
        n += 1;
    }
    assert!(n > 5000, "in contact for {n} ticks");
    assert!(
        worst < 2.0,
        "the pad tilts up to {worst:.3}° from the normal"
    );
    let pad = summary.contacts["cylinder"].pad.clone().expect("a pad");
    assert_eq!(
        pad.max_points, 2,
        "the flat face touches the cylinder along a chord"
    );
    // The summary's tilt is the angle to the contact normal, at the chord
    // the face bears on; a flat face may also roll on the cylinder (the
    // chord moves across the face, the normal there still the face's), so
    // the angle to the normal through tool0 bounds it.
    assert!(
        pad.max_tilt_deg > 0.0 && pad.max_tilt_deg <= worst + 1e-3,
        "the summary's tilt {:.3}° within the kinematics' {worst:.3}°",
        pad.max_tilt_deg
    );
    assert!(
        pad.max_centre_offset < 0.025,
        "the pressure centre stays on the face"
    );
    eprintln!(
        "pad: tilt ≤ {worst:.3}° (summary {:.3}°, mean {:.3}°), pressure centre ≤ {:.1} mm off the axis (mean {:.1} mm)",
        pad.max_tilt_deg,
        pad.mean_tilt_deg,
        pad.max_centre_offset * 1e3,
        pad.mean_centre_offset * 1e3
    );
}

#[test]
fn a_projection_onto_nothing_or_off_the_part_is_refused_naming_the_path() {
    let text = std::fs::read_to_string(common::scenario_path("polish_cylinder_ur5e")).unwrap();
    let cylinder = "surface = { type = \"cylinder\", centre = [-0.5, -0.175, 0.25], axis = [1.0, 0.0, 0.0], radius = 0.15 }";
    for (surface, want) in [
        (
            "surface = { type = \"projected\", object = \"table\", origin = [-0.5, -0.175, 0.4], u = [0.0, -1.0, 0.0], v = [1.0, 0.0, 0.0] }",
            "no environment object named 'table' (objects: cylinder)",
        ),
        (
            // 0.5 m beside the cylinder: the rays miss it.
            "surface = { type = \"projected\", object = \"cylinder\", origin = [-0.5, 0.325, 0.4], u = [0.0, -1.0, 0.0], v = [1.0, 0.0, 0.0] }",
            "the projection misses the part at u = ",
        ),
        (
            "surface = { type = \"projected\", object = \"cylinder\", origin = [-0.5, -0.175, 0.4], u = [0.0, -1.0, 0.0], v = [0.0, -2.0, 0.0] }",
            "path parameter v is invalid: must be finite and not along u",
        ),
    ] {
        let edited = text.replace(cylinder, surface);
        assert_ne!(edited, text);
        let e = delayref::scenario::Scenario::from_str_at(
            &edited,
            common::scenario_path("polish_cylinder_ur5e"),
        )
        .and_then(|s| s.build().map(|_| ()))
        .unwrap_err()
        .to_string();
        assert!(e.contains("path.surface") && e.contains(want), "{e}\nwants: {want}");
    }
}

#[test]
fn a_tilted_tool_keeps_its_angle_to_the_normal_and_its_rates() {
    // A 5° lead: the tool frame turned about its y by β. The position and
    // the rates are those of the untilted path; the frame is R · Ry(β), so
    // the tool's axis stays β from the inward normal, leaning towards x
    // (along the passes), and dR/dl = [ω]× R still holds.
    let beta = 5f64.to_radians();
    let tilt = delayref::spatial::Se3::from_rpy_xyz([0.0, beta, 0.0], [0.0; 3]).rotation;
    for surface in [cylinder(), dome(), projected(None)] {
        let plan = diagonal();
        let plain = SurfacePath::new(surface.clone(), plan.clone());
        let tilted = SurfacePath::new(surface.clone(), plan).with_tilt(tilt);
        let h = 1e-5;
        for l in [0.3, 1.0, 1.7] {
            let (a, b) = (plain.sample(l), tilted.sample(l));
            assert_eq!(a.position, b.position);
            assert_eq!(a.angular_velocity, b.angular_velocity);
            assert!((b.rotation - a.rotation * tilt).norm() < 1e-15);
            let lean = b.rotation.column(2).dot(&a.rotation.column(2));
            assert!((lean - beta.cos()).abs() < 1e-12, "l {l}: cos {lean}");
            // Leaning towards the surface frame's x.
            assert!(b.rotation.column(2).dot(&a.rotation.column(0)) > 0.0);
            let (m, p) = (tilted.sample(l - h), tilted.sample(l + h));
            let dr = (p.rotation - m.rotation) / (2.0 * h);
            let w = b.angular_velocity;
            let skew = Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0);
            assert!(
                (dr - skew * b.rotation).norm() < 1e-7,
                "l {l}: angular velocity"
            );
            let split = tilted.split(l, 0.5 * l, 0.5).unwrap();
            let plain_split = plain.split(l, 0.5 * l, 0.5).unwrap();
            assert!((split.rotation - plain_split.rotation * tilt).norm() < 1e-15);
        }
    }
}

#[test]
fn the_dome_is_polished_at_one_over_alpha_with_the_tool_leaning_5_degrees() {
    let mut s = common::bundled("polish_dome_panda");
    s.set("path.tool_tilt", "[0.0, 0.0873, 0.0]").unwrap();
    let (rec, summary) = common::run(&s);
    let (force, speed, n) = on_passes(&rec, "dome", &dome());
    eprintln!(
        "dome, tool leaning 5°: force error {force:.4}, speed error {speed:.4} ({n} samples)"
    );
    assert!(summary.completion_time.is_some());
    assert!(
        n > 3000 && force <= 0.10 && speed <= 0.05,
        "{force} {speed} {n}"
    );
    let bad = common::try_edited("polish_dome_panda", |t| {
        t.replace(
            "approach_height = ",
            "tool_tilt = [0.0, nan, 0.0]\napproach_height = ",
        )
    })
    .and_then(|s| s.build().map(|_| ()))
    .unwrap_err()
    .to_string();
    assert!(
        bad.contains("path.tool_tilt") && bad.contains("must be finite"),
        "{bad}"
    );
}

#[test]
fn a_polyline_on_the_cylinder_is_polished_at_one_over_alpha() {
    // polish_cylinder_ur5e's raster replaced by a polyline in surface
    // coordinates: a diagonal across the top and back along the axis.
    let text = std::fs::read_to_string(common::scenario_path("polish_cylinder_ur5e")).unwrap();
    let start = text.find("[path]").unwrap();
    let end = text[start..].find("\n[drc]").unwrap() + start;
    let path = r#"[path]
type = "surface_polyline"
surface = { type = "cylinder", centre = [-0.5, -0.175, 0.25], axis = [1.0, 0.0, 0.0], radius = 0.15 }
waypoints = [[-0.06, -0.05], [0.06, 0.0], [0.06, -0.05]]
blend_radius = 0.005
depth = 0.0
approach_height = 0.03
timing = { type = "trapezoidal", v_max = 0.05, a_max = 0.5 }
"#;
    let edited = format!("{}{}{}", &text[..start], path, &text[end..]);
    let s = delayref::scenario::Scenario::from_str_at(
        &edited,
        common::scenario_path("polish_cylinder_ur5e"),
    )
    .unwrap();
    let (rec, summary) = common::run(&s);
    let completion = summary.completion_time.expect("the polyline completes");
    let error = force_error(&rec, "cylinder", completion);
    eprintln!("polyline on the cylinder: force error {error:.4} from 0.5 s after contact");
    assert!(error <= 0.10, "{error}");
    // Through its waypoints: the reference passes over (u, v) = (0.06, 0).
    let plan = cylinder();
    let (x, y, z) = (col(&rec, "xd_x"), col(&rec, "xd_y"), col(&rec, "xd_z"));
    let nearest = (0..x.len())
        .map(|k| {
            let q = plan.coordinates(&Vector3::new(x[k], y[k], z[k]));
            (q.x - 0.06).hypot(q.y)
        })
        .fold(f64::INFINITY, f64::min);
    assert!(nearest < 0.006, "{nearest}");
    // Too few waypoints are refused.
    let one = edited.replace(
        "waypoints = [[-0.06, -0.05], [0.06, 0.0], [0.06, -0.05]]",
        "waypoints = [[-0.06, -0.05]]",
    );
    let e = delayref::scenario::Scenario::from_str_at(
        &one,
        common::scenario_path("polish_cylinder_ur5e"),
    )
    .and_then(|s| s.build().map(|_| ()))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("path.waypoints") && e.contains("needs at least 2 entries, got 1"),
        "{e}"
    );
}
