//! `path::Retimed`: a path slowed over stretches. The speed cap holds, the
//! added time is the integral of `1/r − 1` computed here independently,
//! the derivatives are those of the sampled positions (finite
//! differences), and a surface path's two-time split is retimed in both
//! of its times.

use delayref::path::{
    ConstantSpeed, Curve, MinimumJerk, Path, PathPoint, Retimed, SpeedCap, TimedPath,
};
use nalgebra::{Matrix3, Vector3};

/// 5 cm at 5 cm/s along x: 1 s.
fn line() -> Box<dyn Path> {
    let c = Curve::line(Vector3::zeros(), Vector3::new(0.05, 0.0, 0.0)).unwrap();
    let t = ConstantSpeed::new(c.length(), 1.0).unwrap();
    Box::new(TimedPath::new(c, Box::new(t), Matrix3::identity(), Matrix3::identity()).unwrap())
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

#[test]
fn the_cap_holds_and_the_added_time_is_the_integral_of_one_over_the_rate() {
    let (cap, ramp) = (0.01, 0.05);
    let p = Retimed::new(
        line(),
        vec![SpeedCap {
            start: 0.4,
            end: 0.6,
            speed: cap,
        }],
        ramp,
    )
    .unwrap();
    // Independently: r = 1 − w (1 − cap/v) with v = 0.05 m/s, integrated
    // by the midpoint rule on a fine grid.
    let n = 200_000;
    let added: f64 = (0..n)
        .map(|k| {
            let s = (k as f64 + 0.5) / n as f64;
            let w = if s < 0.4 {
                smoothstep(1.0 - (0.4 - s) / ramp)
            } else if s > 0.6 {
                smoothstep(1.0 - (s - 0.6) / ramp)
            } else {
                1.0
            };
            let r = 1.0 - w * (1.0 - cap / 0.05);
            (1.0 / r - 1.0) / n as f64
        })
        .sum();
    assert!(
        (p.duration() - 1.0 - added).abs() < 1e-8,
        "{} vs {}",
        p.duration(),
        1.0 + added
    );
    assert!(added > 0.8, "0.2 s at a fifth of the speed, and the ramps");
    // The cap, over the stretch; the inner speed well away from it.
    let mut worst: f64 = 0.0;
    let mut l = 0.0;
    while l < p.duration() {
        let (s, _, _) = p.inner_time(l);
        let v = p.sample(l).velocity.norm();
        if (0.4..=0.6).contains(&s) {
            worst = worst.max(v);
        }
        if !(0.4 - ramp..=0.6 + ramp).contains(&s) && s > 0.0 && s < 1.0 {
            assert!((v - 0.05).abs() < 1e-9, "{v} at l = {l}");
        }
        l += 1e-3;
    }
    assert!(worst <= cap * (1.0 + 1e-6), "{worst} m/s in the stretch");
    // The ends: the same path before, shifted after.
    let inner = line();
    assert_eq!(p.sample(0.2).position, inner.sample(0.2).position);
    let shift = p.duration() - 1.0;
    assert!((p.sample(0.9 + shift).position - inner.sample(0.9).position).norm() < 1e-12);
}

#[test]
fn the_derivatives_are_the_sampled_positions_finite_differences() {
    // A minimum-jerk line, so that the inner speed varies under the cap.
    let c = Curve::line(Vector3::zeros(), Vector3::new(0.1, 0.05, -0.02)).unwrap();
    let t = MinimumJerk::new(c.length(), 2.0).unwrap();
    let inner = TimedPath::new(c, Box::new(t), Matrix3::identity(), Matrix3::identity()).unwrap();
    let p = Retimed::new(
        Box::new(inner),
        vec![SpeedCap {
            start: 0.7,
            end: 1.1,
            speed: 0.01,
        }],
        0.1,
    )
    .unwrap();
    let h = 1e-5;
    let mut worst_v: f64 = 0.0;
    let mut worst_a: f64 = 0.0;
    let mut l = 0.05;
    while l < p.duration() - 0.05 {
        let (a, b, m) = (p.sample(l - h), p.sample(l + h), p.sample(l));
        let v = (b.position - a.position) / (2.0 * h);
        let acc = (b.velocity - a.velocity) / (2.0 * h);
        worst_v = worst_v.max((v - m.velocity).norm());
        worst_a = worst_a.max((acc - m.acceleration).norm());
        l += 0.0037;
    }
    assert!(worst_v < 1e-7, "velocity {worst_v}");
    // σ'' is the Hermite's: piecewise linear between 1 ms nodes.
    assert!(worst_a < 2e-3, "acceleration {worst_a}");
}

/// A path with a two-time split: the position on the surface moves with
/// `on`, the height with `del`; exact derivatives for on-rate 1 and
/// delayed-rate ρ.
#[derive(Clone, Debug)]
struct TwoTime;

impl TwoTime {
    fn position(on: f64, del: f64) -> Vector3<f64> {
        Vector3::new(on.sin(), on * on, (2.0 * del).cos() * on)
    }
}

impl Path for TwoTime {
    fn duration(&self) -> f64 {
        3.0
    }
    fn sample(&self, l: f64) -> PathPoint {
        self.split(l, l, 1.0).unwrap()
    }
    fn split(&self, on: f64, del: f64, rho: f64) -> Option<PathPoint> {
        let (c, s) = ((2.0 * del).cos(), (2.0 * del).sin());
        let velocity = Vector3::new(on.cos(), 2.0 * on, c - 2.0 * s * on * rho);
        let acceleration = Vector3::new(
            -on.sin(),
            2.0,
            -2.0 * s * rho - 2.0 * s * rho - 4.0 * c * on * rho * rho,
        );
        Some(PathPoint {
            position: Self::position(on, del),
            rotation: Matrix3::identity(),
            velocity,
            angular_velocity: Vector3::zeros(),
            acceleration,
            angular_acceleration: Vector3::zeros(),
        })
    }
}

#[test]
fn a_split_is_retimed_in_both_of_its_times() {
    let p = Retimed::new(
        Box::new(TwoTime),
        vec![SpeedCap {
            start: 1.0,
            end: 1.5,
            speed: 0.3,
        }],
        0.2,
    )
    .unwrap();
    // on = t, delayed = 0.6 t: the split's time derivatives against finite
    // differences of its positions along t.
    let rate = 0.6;
    let at = |t: f64| p.split(t, rate * t, rate).unwrap();
    let h = 1e-5;
    let mut worst_v: f64 = 0.0;
    let mut worst_a: f64 = 0.0;
    let mut t = 0.3;
    while t < 2.6 {
        let (a, b, m) = (at(t - h), at(t + h), at(t));
        worst_v = worst_v.max(((b.position - a.position) / (2.0 * h) - m.velocity).norm());
        worst_a = worst_a.max(((b.velocity - a.velocity) / (2.0 * h) - m.acceleration).norm());
        t += 0.0131;
    }
    assert!(worst_v < 1e-6, "velocity {worst_v}");
    assert!(worst_a < 2e-2, "acceleration {worst_a}");
    // Outside the table it is the inner split itself.
    let (q, r) = (
        p.split(0.2, 0.1, rate).unwrap(),
        TwoTime.split(0.2, 0.1, rate).unwrap(),
    );
    assert_eq!(q.position, r.position);
    assert!((q.velocity - r.velocity).norm() < 1e-15);
}

#[test]
fn bad_caps_are_refused() {
    let cap = |start, end, speed| SpeedCap { start, end, speed };
    for caps in [
        vec![cap(0.5, 0.4, 0.01)],
        vec![cap(0.1, 0.3, 0.0)],
        vec![cap(0.1, 0.3, 0.01), cap(0.2, 0.4, 0.01)],
        vec![cap(f64::NAN, 0.3, 0.01)],
    ] {
        assert!(
            Retimed::new(line(), caps.clone(), 0.05).is_err(),
            "{caps:?}"
        );
    }
    assert!(Retimed::new(line(), vec![], -1.0).is_err());
}
