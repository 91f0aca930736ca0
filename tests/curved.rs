//! Polishing a curved part: `polish_cylinder_ur5e.toml`, a raster planned
//! on a cylinder's surface (`path.type = "surface_raster"`) with the delay
//! along the local normal (`drc.mode = "surface_normal"`), against the same
//! path with the fixed-normal directional delay; and the surface path's
//! analytic derivatives against finite differences.

mod common;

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
        Surface::Cylinder { .. } => 1.0,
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
    ] {
        check_derivatives(surface);
    }
}

fn check_derivatives(surface: Surface) {
    // A diagonal move in (u, v, h): around, along and down at once.
    let curve = Curve::line(
        Vector3::new(-0.05, -0.02, 0.03),
        Vector3::new(0.06, 0.04, -0.01),
    )
    .unwrap();
    let timing = Trapezoidal::new(curve.length(), 0.05, 0.5).unwrap();
    let plan = TimedPath::new(
        curve,
        Box::new(timing),
        Matrix3::identity(),
        Matrix3::identity(),
    )
    .unwrap();
    let path = SurfacePath::new(surface, plan);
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
        // The tool axis is the inward normal at the point's surface coordinates.
        let q = surface.coordinates(&m.position);
        assert!((m.rotation.column(2) + surface.normal(&q)).norm() < 1e-12);
    }
    // The split reference: on time on the surface, delayed in height.
    let s = path.split(1.7, 0.3, 0.5).unwrap();
    let (on, late) = (
        surface.coordinates(&path.sample(1.7).position),
        surface.coordinates(&path.sample(0.3).position),
    );
    let q = surface.coordinates(&s.position);
    assert!(
        (q.x - on.x).abs() < 1e-12 && (q.y - on.y).abs() < 1e-12 && (q.z - late.z).abs() < 1e-12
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
