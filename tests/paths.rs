//! Task-space paths: analytic derivatives against finite differences,
//! proper rotations, raster coverage and timing-law limits.

use crate::common;

use common::Lcg;
use delayref::path::{
    ConstantSpeed, Curve, MinimumJerk, Path, StraightLine, TimedPath, TimingLaw, Trapezoidal,
};
use nalgebra::{Matrix3, Rotation3, Vector3};

fn rot(rpy: [f64; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).matrix()
}

fn paths() -> Vec<(&'static str, Box<dyn Path>)> {
    let r0 = rot([0.1, -0.2, 0.3]);
    let r1 = rot([-0.4, 0.5, 2.0]);
    let mk = |c: Curve, t: Box<dyn TimingLaw>, a: Matrix3<f64>, b: Matrix3<f64>| -> Box<dyn Path> {
        Box::new(TimedPath::new(c, t, a, b).unwrap())
    };
    // A pose list turning by up to 2.3 rad from its first pose: by its
    // stamps, and by a timing law over its chord length.
    let poses: Vec<delayref::path::Pose> = (0..15)
        .map(|k| {
            let s = k as f64 / 14.0;
            delayref::path::Pose {
                position: Vector3::new(0.4 + 0.2 * s, 0.1 * (5.0 * s).sin(), 0.3 + 0.05 * s * s),
                rotation: rot([0.1 + 1.5 * s, -0.2 + 0.8 * s * s, 0.3 - 1.2 * s]),
            }
        })
        .collect();
    let stamped = delayref::path::PoseList {
        times: Some(
            (0..15)
                .map(|k| 0.3 * k as f64 + 0.02 * (k * k) as f64)
                .collect(),
        ),
        lines: (2..17).collect(),
        poses,
    };
    let unstamped = delayref::path::PoseList {
        times: None,
        ..stamped.clone()
    };
    let chord = delayref::path::PosePath::chord_length(&unstamped);
    let law: Box<dyn TimingLaw> = Box::new(MinimumJerk::new(chord, 4.0).unwrap());
    let line = Curve::line(Vector3::new(0.3, 0.1, 0.5), Vector3::new(0.5, -0.2, 0.2)).unwrap();
    let arc = Curve::arc(
        Vector3::new(0.4, 0.0, 0.3),
        Vector3::new(0.0, 0.3, 1.0),
        Vector3::new(0.55, 0.05, 0.3),
        2.5,
    )
    .unwrap();
    let poly = Curve::polyline(
        &[
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.3, 0.0, 0.0),
            Vector3::new(0.3, 0.2, 0.1),
            Vector3::new(0.0, 0.4, 0.1),
        ],
        0.05,
    )
    .unwrap();
    let raster = Curve::raster(
        Vector3::new(0.3, -0.1, 0.2),
        Vector3::x(),
        Vector3::y(),
        0.2,
        0.1,
        0.02,
    )
    .unwrap();
    let insert = Curve::approach_insert(
        Vector3::new(0.3, 0.2, 0.4),
        Vector3::new(0.5, 0.0, 0.1),
        -Vector3::z(),
        0.05,
        0.04,
        0.02,
    )
    .unwrap();
    vec![
        (
            "poses, stamped",
            Box::new(delayref::path::PosePath::new(&stamped, None).unwrap()),
        ),
        (
            "poses, min jerk",
            Box::new(delayref::path::PosePath::new(&unstamped, Some(law)).unwrap()),
        ),
        (
            "straight line (paper)",
            Box::new(StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, r0).unwrap())
                as Box<dyn Path>,
        ),
        (
            "line, min-jerk",
            mk(
                line.clone(),
                Box::new(MinimumJerk::new(line.length(), 2.0).unwrap()),
                r0,
                r1,
            ),
        ),
        (
            "arc, trapezoid",
            mk(
                arc.clone(),
                Box::new(Trapezoidal::new(arc.length(), 0.2, 0.5).unwrap()),
                r0,
                r1,
            ),
        ),
        (
            "polyline, min-jerk",
            mk(
                poly.clone(),
                Box::new(MinimumJerk::with_limits(poly.length(), 0.3, 1.0).unwrap()),
                r1,
                r0,
            ),
        ),
        (
            "raster, trapezoid",
            mk(
                raster.clone(),
                Box::new(Trapezoidal::new(raster.length(), 0.05, 0.5).unwrap()),
                r0,
                r0,
            ),
        ),
        (
            "insert, constant",
            mk(
                insert.clone(),
                Box::new(ConstantSpeed::new(insert.length(), 3.0).unwrap()),
                r0,
                r1,
            ),
        ),
    ]
}

fn vee_log(r: &Matrix3<f64>) -> Vector3<f64> {
    delayref::spatial::rotation_log(r)
}

#[test]
fn path_derivatives_match_finite_differences() {
    let h = 1e-5;
    for (name, p) in paths() {
        let mut rng = Lcg(3);
        for _ in 0..200 {
            let l = rng.uniform(0.01, p.duration() - 0.01);
            let (a, b, c) = (p.sample(l - h), p.sample(l), p.sample(l + h));
            let dv = (c.position - a.position) / (2.0 * h);
            assert!(
                (dv - b.velocity).norm() <= 1e-6 * (1.0 + b.velocity.norm()),
                "{name} l {l}: dp/dl {dv} vs {}",
                b.velocity
            );
            let w = vee_log(&(c.rotation * a.rotation.transpose())) / (2.0 * h);
            assert!(
                (w - b.angular_velocity).norm() <= 1e-6 * (1.0 + w.norm()),
                "{name}: ω {w} vs {}",
                b.angular_velocity
            );
            let da = (c.velocity - a.velocity) / (2.0 * h);
            let dal = (c.angular_velocity - a.angular_velocity) / (2.0 * h);
            // Curvature and timing jump at segment joints: skip samples straddling one.
            if (da - b.acceleration).norm() > 1e-4 * (1.0 + b.acceleration.norm()) {
                let jump = (c.acceleration - a.acceleration).norm();
                assert!(
                    jump > 1e-3,
                    "{name} l {l}: d²p/dl² {da} vs {} with no joint nearby",
                    b.acceleration
                );
                continue;
            }
            assert!(
                (dal - b.angular_acceleration).norm() <= 1e-4 * (1.0 + dal.norm()),
                "{name}: α"
            );
        }
    }
}

#[test]
fn orientations_stay_proper_rotations_and_ends_hold() {
    for (name, p) in paths() {
        for k in 0..=400 {
            let l = p.duration() * (k as f64 / 400.0) * 1.1 - 0.05 * p.duration();
            let r = p.sample(l).rotation;
            assert!(
                (r.transpose() * r - Matrix3::identity()).abs().max() < 1e-12,
                "{name}: RᵀR ≠ I at {l}"
            );
            assert!((r.determinant() - 1.0).abs() < 1e-12, "{name}: det R ≠ 1");
        }
        let before = p.sample(-1.0);
        let after = p.sample(p.duration() + 1.0);
        assert_eq!(before.velocity, Vector3::zeros());
        assert_eq!(after.velocity, Vector3::zeros());
        assert_eq!(before.position, p.sample(0.0).position, "{name}");
        assert!(
            (after.position - p.sample(p.duration()).position).norm() < 1e-12,
            "{name}"
        );
    }
}

#[test]
fn slerp_reaches_the_end_orientation() {
    let (r0, r1) = (rot([0.1, -0.2, 0.3]), rot([-0.4, 0.5, 2.0]));
    let line = Curve::line(Vector3::zeros(), Vector3::x()).unwrap();
    let p = TimedPath::new(line, Box::new(MinimumJerk::new(1.0, 1.0).unwrap()), r0, r1).unwrap();
    assert!((p.sample(1.0).rotation - r1).abs().max() < 1e-12);
    assert!((p.sample(0.0).rotation - r0).abs().max() < 1e-12);
}

#[test]
fn raster_covers_its_patch() {
    let (w, hgt, spacing) = (0.2, 0.1, 0.02);
    let c = Curve::raster(
        Vector3::new(0.3, -0.1, 0.2),
        Vector3::x(),
        Vector3::y(),
        w,
        hgt,
        spacing,
    )
    .unwrap();
    let samples: Vec<Vector3<f64>> = (0..=20000)
        .map(|k| c.eval(c.length() * k as f64 / 20000.0).0)
        .collect();
    let mut worst = 0.0f64;
    for i in 0..=40 {
        for j in 0..=20 {
            let p = Vector3::new(0.3 + w * i as f64 / 40.0, -0.1 + hgt * j as f64 / 20.0, 0.2);
            let d = samples
                .iter()
                .map(|s| (s - p).norm())
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    // Every point of the patch is within half a pass spacing (plus the corner blends) of the path.
    assert!(
        worst <= 0.5 * spacing + 0.3 * spacing,
        "worst distance {worst}"
    );
    // and the raster stays in its plane and patch
    for s in &samples {
        assert!((s.z - 0.2).abs() < 1e-12);
        assert!(s.x >= 0.3 - 1e-12 && s.x <= 0.5 + 1e-12 && s.y >= -0.1 - 1e-12 && s.y <= 1e-12);
    }
}

#[test]
fn timing_laws_respect_their_limits_and_end_at_rest() {
    for (len, v, a) in [(0.5, 0.2, 1.0), (0.01, 0.2, 1.0), (2.0, 1.5, 0.3)] {
        let laws: Vec<Box<dyn TimingLaw>> = vec![
            Box::new(Trapezoidal::new(len, v, a).unwrap()),
            Box::new(MinimumJerk::with_limits(len, v, a).unwrap()),
        ];
        for law in laws {
            let d = law.duration();
            let mut prev = -1.0;
            for k in 0..=10000 {
                let (s, sd, sdd) = law.eval(d * k as f64 / 10000.0);
                assert!(
                    sd <= v * (1.0 + 1e-9) && sd >= -1e-12,
                    "{law:?}: speed {sd}"
                );
                assert!(sdd.abs() <= a * (1.0 + 1e-9), "{law:?}: acceleration {sdd}");
                assert!(s >= prev - 1e-15, "monotone");
                prev = s;
            }
            let (s, sd, _) = law.eval(d);
            assert!(
                (s - len).abs() < 1e-12 && sd.abs() < 1e-9,
                "{law:?} ends at rest at L"
            );
        }
    }
    assert!(Trapezoidal::new(1.0, 0.0, 1.0).is_err());
    assert!(MinimumJerk::new(-1.0, 1.0).is_err());
}

#[test]
fn bad_path_parameters_are_errors() {
    assert!(Curve::polyline(&[Vector3::zeros()], 0.1).is_err());
    assert!(Curve::polyline(&[Vector3::zeros(), Vector3::zeros()], 0.1).is_err());
    assert!(
        Curve::polyline(&[Vector3::zeros(), Vector3::x(), Vector3::zeros()], 0.1).is_err(),
        "reversal"
    );
    assert!(Curve::line(Vector3::zeros(), Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    assert!(Curve::raster(Vector3::zeros(), Vector3::x(), Vector3::x(), 1.0, 1.0, 0.1).is_err());
    let c = Curve::line(Vector3::zeros(), Vector3::x()).unwrap();
    assert!(
        TimedPath::new(
            c.clone(),
            Box::new(MinimumJerk::new(2.0, 1.0).unwrap()),
            Matrix3::identity(),
            Matrix3::identity()
        )
        .is_err(),
        "length mismatch"
    );
    assert!(
        TimedPath::new(
            c,
            Box::new(MinimumJerk::new(1.0, 1.0).unwrap()),
            Matrix3::identity() * 2.0,
            Matrix3::identity()
        )
        .is_err(),
        "not a rotation"
    );
}

#[test]
fn rotation_log_is_exact_near_zero_and_pi() {
    let mut rng = Lcg(5);
    for _ in 0..1000 {
        let axis = Vector3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        )
        .normalize();
        for angle in [0.0, 1e-12, 1e-6, 0.3, 2.0, 3.1, std::f64::consts::PI - 1e-9] {
            let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle);
            let w = vee_log(r.matrix());
            assert!(w.iter().all(|x| x.is_finite()));
            let back = Rotation3::new(w);
            assert!(
                (back.matrix() - r.matrix()).abs().max() < 1e-9,
                "angle {angle}: {w}"
            );
        }
    }
}
