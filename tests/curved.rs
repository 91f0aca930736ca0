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

/// Speed over the cylinder's surface of a recorded point (`prefix_x/y/z`):
/// the angle about the axis (world x) times R, and the axial rate.
fn surface_speed(rec: &Recorder, prefix: &str) -> Vec<f64> {
    let t = col(rec, "t");
    let (x, y, z) = (
        col(rec, &format!("{prefix}_x")),
        col(rec, &format!("{prefix}_y")),
        col(rec, &format!("{prefix}_z")),
    );
    let theta: Vec<f64> = (0..t.len())
        .map(|k| (-(y[k] - CENTRE[1])).atan2(z[k] - CENTRE[2]))
        .collect();
    let mut s = vec![0.0; t.len()];
    for k in 1..t.len() - 1 {
        let dt = t[k + 1] - t[k - 1];
        let around = R * (theta[k + 1] - theta[k - 1]) / dt;
        let along = (x[k + 1] - x[k - 1]) / dt;
        s[k] = around.hypot(along);
    }
    s
}

/// The largest |F − 10 N| / 10 N from 0.5 s after the first contact to the
/// path's completion.
fn force_error(rec: &Recorder, completion: f64) -> f64 {
    let (t, f) = (col(rec, "t"), col(rec, "F_cylinder"));
    let first = t[f.iter().position(|x| *x > 0.0).expect("it touches")];
    t.iter()
        .zip(&f)
        .filter(|(t, _)| **t > first + 0.5 && **t < completion)
        .map(|(_, f)| (f - 10.0).abs() / 10.0)
        .fold(0.0, f64::max)
}

#[test]
fn the_cylinder_is_polished_at_one_over_alpha_along_its_normal_and_on_time() {
    let (rec, summary) = common::run(&common::bundled("polish_cylinder_ur5e"));
    let completion = summary.completion_time.expect("the raster completes");
    let err = force_error(&rec, completion);
    assert!(
        err <= 0.10,
        "normal force within 10 % of 1/α over the passes: worst {err:.4}"
    );
    // The tangential speed over the surface on the passes (cruising at the
    // plan's 5 cm/s, in contact, after the first 0.3 s of each): the speed
    // of the tool's foot point on the surface (its angle about the axis
    // times R, and its axial rate), whatever height the ball's centre rides
    // at.
    let (plan, tool) = (surface_speed(&rec, "xd"), surface_speed(&rec, "x"));
    let (t, f) = (col(&rec, "t"), col(&rec, "F_cylinder"));
    // Along a pass the plan does not move along the axis (the steps between
    // passes, with their blended corners, are not part of one).
    let xd = col(&rec, "xd_x");
    let mut run = 0;
    let mut worst = 0.0f64;
    let mut checked = 0;
    for k in 1..t.len() - 1 {
        let axial = (xd[k + 1] - xd[k - 1]) / (t[k + 1] - t[k - 1]);
        let cruising = plan[k] > 0.999 * 0.05 && f[k] > 0.0 && axial.abs() < 1e-6;
        run = if cruising { run + 1 } else { 0 };
        if run > 300 {
            worst = worst.max((tool[k] - plan[k]).abs() / plan[k]);
            checked += 1;
        }
    }
    assert!(
        checked > 3000,
        "the passes cruise in contact ({checked} samples)"
    );
    assert!(
        worst <= 0.05,
        "tangential speed within 5 % of the plan: worst {worst:.4}"
    );
    eprintln!("surface normal: force error {err:.4}, speed error {worst:.4}");
}

#[test]
fn a_fixed_normal_on_the_same_cylinder_does_at_least_twice_worse() {
    let (rec, summary) = common::run(&common::bundled("polish_cylinder_ur5e"));
    let local = force_error(&rec, summary.completion_time.unwrap());
    let mut fixed = common::bundled("polish_cylinder_ur5e");
    fixed.set("drc.mode", "directional").unwrap();
    fixed.set("drc.normal", "[0.0, 0.0, 1.0]").unwrap();
    let (rec, summary) = common::run(&fixed);
    let world = force_error(&rec, summary.completion_time.unwrap());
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
    let surface = Surface::cylinder(Vector3::from(CENTRE), Vector3::x(), Vector3::z(), R).unwrap();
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
