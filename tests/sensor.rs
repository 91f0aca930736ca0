//! The force/torque sensor chain (`delayref::sensor_processing`) against closed forms:
//! the tool's weight rotated with the wrist, the tare, the payload found by
//! least squares, the Butterworth low-pass's gain, and the normal force.

use delayref::sensor_processing::{identify_payload, ForceChain, SensorError, ToolLoad, Wrench};
use nalgebra::{Matrix3, Rotation3, Vector3};

const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

fn rot(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(r, p, y).matrix()
}

/// What the sensor reads at rotation `r`: the tool's weight, a contact
/// force `f_c` (world) acting at the tool's point `at` (sensor frame), and
/// the bias.
fn reading(
    load: &ToolLoad,
    r: &Matrix3<f64>,
    f_c: Vector3<f64>,
    at: Vector3<f64>,
    bias: &Wrench,
) -> Wrench {
    let w = load.weight(r, &G);
    let fc = r.transpose() * f_c;
    Wrench {
        force: w.force + fc + bias.force,
        torque: w.torque + at.cross(&fc) + bias.torque,
    }
}

fn load() -> ToolLoad {
    ToolLoad {
        mass: 1.3,
        com: Vector3::new(0.01, -0.02, 0.06),
    }
}

fn bias() -> Wrench {
    Wrench {
        force: Vector3::new(0.7, -1.1, 2.3),
        torque: Vector3::new(0.05, 0.02, -0.03),
    }
}

#[test]
fn the_chain_returns_the_contact_wrench_whatever_the_wrist_orientation() {
    let mut chain = ForceChain::new(load(), G, 50, None).unwrap();
    let r0 = rot(0.1, -0.2, 0.3);
    // Tare at rest, out of contact, at one pose.
    for k in 0..50 {
        let done = chain
            .tare(
                &reading(&load(), &r0, Vector3::zeros(), Vector3::zeros(), &bias()),
                &r0,
            )
            .unwrap();
        assert_eq!(done, k == 49);
    }
    // Pressing a table (normal +z) with 10 N at another orientation.
    let at = Vector3::new(0.0, 0.0, 0.1);
    let f_c = Vector3::new(1.5, -0.5, 10.0);
    for (roll, pitch, yaw) in [(3.0, 0.2, -1.0), (2.8, -0.4, 0.5), (0.3, 0.1, 2.0)] {
        let r = rot(roll, pitch, yaw);
        let out = *chain
            .process(&reading(&load(), &r, f_c, at, &bias()), &r)
            .unwrap();
        let want = r.transpose() * f_c;
        assert!(
            (out.force - want).norm() < 1e-12,
            "{:?} vs {want:?}",
            out.force
        );
        assert!((out.torque - at.cross(&want)).norm() < 1e-12);
        assert!((chain.world_force(&r) - f_c).norm() < 1e-12);
        assert!((chain.normal_force(&r, Some(&Vector3::z())) - 10.0).abs() < 1e-12);
        assert!((chain.normal_force(&r, None) - f_c.norm()).abs() < 1e-12);
    }
}

#[test]
fn the_payload_and_bias_are_identified_from_static_poses() {
    let poses: Vec<Matrix3<f64>> = [
        (0.0, 0.0, 0.0),
        (1.2, 0.0, 0.3),
        (0.0, 1.1, -0.4),
        (2.5, -0.7, 1.0),
        (-1.0, 0.5, 2.2),
    ]
    .iter()
    .map(|(r, p, y)| rot(*r, *p, *y))
    .collect();
    let samples: Vec<(Matrix3<f64>, Wrench)> = poses
        .iter()
        .map(|r| {
            (
                *r,
                reading(&load(), r, Vector3::zeros(), Vector3::zeros(), &bias()),
            )
        })
        .collect();
    let (found, b) = identify_payload(&samples, &G).unwrap();
    assert!((found.mass - 1.3).abs() < 1e-9, "{found:?}");
    assert!((found.com - load().com).norm() < 1e-9, "{found:?}");
    assert!((b.force - bias().force).norm() < 1e-9 && (b.torque - bias().torque).norm() < 1e-9);
    // Poses about one axis only leave the problem underdetermined.
    let about_z: Vec<(Matrix3<f64>, Wrench)> = [0.0, 1.0, 2.0, 3.0]
        .iter()
        .map(|y| {
            let r = rot(0.0, 0.0, *y);
            (
                r,
                reading(&load(), &r, Vector3::zeros(), Vector3::zeros(), &bias()),
            )
        })
        .collect();
    assert!(matches!(
        identify_payload(&about_z, &G),
        Err(SensorError::Identification(_))
    ));
    assert!(identify_payload(&samples[..2], &G).is_err());
}

#[test]
fn the_butterworth_low_pass_passes_dc_and_halves_the_power_at_its_cut_off() {
    let (fc, fs) = (50.0, 1000.0);
    let none = ToolLoad {
        mass: 0.0,
        com: Vector3::zeros(),
    };
    let amplitude = |f: f64| {
        let mut chain = ForceChain::new(none, G, 1, Some((fc, fs))).unwrap();
        chain
            .tare(&Wrench::default(), &Matrix3::identity())
            .unwrap();
        let mut peak = 0.0f64;
        for k in 0..4000 {
            let x = (2.0 * std::f64::consts::PI * f * k as f64 / fs).sin();
            let w = Wrench {
                force: Vector3::new(0.0, 0.0, x),
                torque: Vector3::zeros(),
            };
            let out = chain.process(&w, &Matrix3::identity()).unwrap().force.z;
            if k >= 2000 {
                peak = peak.max(out.abs());
            }
        }
        peak
    };
    // −3 dB at the cut-off; about −40 dB a decade above it (second order,
    // bilinear: a little more).
    assert!(
        (amplitude(fc) - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.01,
        "{}",
        amplitude(fc)
    );
    assert!(amplitude(5.0) > 0.999);
    assert!(amplitude(400.0) < 0.02, "{}", amplitude(400.0));
    // A step settles at its value (unit DC gain).
    let mut chain = ForceChain::new(none, G, 1, Some((fc, fs))).unwrap();
    chain
        .tare(&Wrench::default(), &Matrix3::identity())
        .unwrap();
    let step = Wrench {
        force: Vector3::new(5.0, 0.0, 0.0),
        torque: Vector3::zeros(),
    };
    let mut last = 0.0;
    for _ in 0..500 {
        last = chain.process(&step, &Matrix3::identity()).unwrap().force.x;
    }
    assert!((last - 5.0).abs() < 1e-9);
}

#[test]
fn bad_readings_and_settings_are_refused() {
    let mut chain = ForceChain::new(load(), G, 2, None).unwrap();
    let r = Matrix3::identity();
    let ok = reading(&load(), &r, Vector3::zeros(), Vector3::zeros(), &bias());
    assert!(matches!(
        chain.process(&ok, &r),
        Err(SensorError::TareIncomplete { have: 0, need: 2 })
    ));
    chain.tare(&ok, &r).unwrap();
    chain.tare(&ok, &r).unwrap();
    let mut nan = ok;
    nan.force.y = f64::NAN;
    assert!(matches!(
        chain.process(&nan, &r),
        Err(SensorError::NotFinite(_))
    ));
    assert!(chain.process(&ok, &r).unwrap().force.norm() < 1e-12);
    assert!(matches!(
        ForceChain::new(load(), G, 1, Some((600.0, 1000.0))),
        Err(SensorError::Filter { .. })
    ));
    assert!(matches!(
        ForceChain::new(load(), G, 1, Some((-1.0, 1000.0))),
        Err(SensorError::Filter { .. })
    ));
}
