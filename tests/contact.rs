//! Contact geometry and forces against closed forms: penetration depth,
//! normal direction, spring-damper force, friction and the generalised force.

use delayref::contact::{ContactModel, EnvObject, EnvShape, RobotShapes, FRICTION_VELOCITY};
use delayref::spatial::Se3;
use delayref::{Data, Model};
use nalgebra::{DVector, Matrix3, Vector3};

fn rig() -> (Model, delayref::model::FrameId) {
    let m = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    let tool = m.frame_id("tool").unwrap();
    (m, tool)
}

#[test]
fn sphere_against_plane_gives_depth_normal_and_spring_force() {
    let (model, tool) = rig();
    let wall = EnvObject::new(
        "wall",
        EnvShape::Plane {
            normal: -Vector3::x(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.5, 0.0, 0.0)),
        200.0,
    )
    .with_damping(3.0);
    let mut cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![wall]).unwrap();
    let mut data = Data::new(&model);
    for (x, v) in [(0.4, 0.0), (0.495, 1.0), (0.52, 0.2), (0.6, -0.5)] {
        let mut tau = DVector::zeros(1);
        cm.evaluate(&model, &mut data, 0.0, &[x], &[v], &mut tau)
            .unwrap();
        let s = cm.states()[0];
        // The tool is a 1 cm sphere at the cart origin: depth = x + r − 0.5.
        let depth = (x + 0.01 - 0.5f64).max(0.0);
        assert!(
            (s.depth - depth).abs() < 1e-12,
            "x {x}: depth {} vs {depth}",
            s.depth
        );
        if depth > 0.0 {
            assert!((s.normal - (-Vector3::x())).norm() < 1e-12);
            let f = (200.0 * depth + 3.0 * v).max(0.0); // ḋ = v along +x
            assert!(
                (s.normal_force - f).abs() < 1e-9,
                "x {x} v {v}: {} vs {f}",
                s.normal_force
            );
            assert!(
                (tau[0] + f).abs() < 1e-9,
                "generalised force −F on the prismatic joint"
            );
            assert!(
                (s.point.x - (x + 0.01)).abs() < 1e-12,
                "deepest point of the sphere"
            );
        } else {
            assert!(!s.active && tau[0] == 0.0);
        }
    }
}

#[test]
fn the_robot_shape_order_bug_in_parry_is_avoided() {
    // parry 0.31: contact(ball, half-space) reports the wrong side; the
    // contact model queries (object, robot) instead. A ball well inside the
    // solid side must be in contact, one well outside must not.
    let (model, tool) = rig();
    let floor = EnvObject::new(
        "floor",
        EnvShape::Plane {
            normal: -Vector3::x(),
        },
        Se3::identity(),
        1.0,
    );
    let mut cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![floor]).unwrap();
    let mut data = Data::new(&model);
    let mut tau = DVector::zeros(1);
    cm.evaluate(&model, &mut data, 0.0, &[0.3], &[0.0], &mut tau)
        .unwrap();
    assert!(cm.states()[0].active && (cm.states()[0].depth - 0.31).abs() < 1e-12);
    cm.evaluate(&model, &mut data, 0.0, &[-0.3], &[0.0], &mut tau)
        .unwrap();
    assert!(!cm.states()[0].active);
}

#[test]
fn friction_opposes_slip_and_saturates_at_mu_times_normal_force() {
    // The planar arm's tip sphere pressed into a floor while sliding along x.
    let model = Model::from_urdf_str(delayref::robots::PLANAR_2LINK_URDF).unwrap();
    let tip = model.frame_id("tip").unwrap();
    let floor = EnvObject::new(
        "floor",
        EnvShape::Plane {
            normal: Vector3::z(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, -0.3)),
        1e4,
    )
    .with_friction(0.5);
    let mut cm = ContactModel::new(&model, RobotShapes::Tool(tip), vec![floor]).unwrap();
    let mut data = Data::new(&model);
    // q such that the tip is near z = −0.3: shoulder down.
    let q = [0.7, 0.0];
    let mut tau = DVector::zeros(2);
    for qd in [[0.0, 0.5], [0.0, -0.5], [0.0, 1e-5]] {
        tau.fill(0.0);
        cm.evaluate(&model, &mut data, 0.0, &q, &qd, &mut tau)
            .unwrap();
        let s = cm.states()[0];
        assert!(s.active, "tip should touch the floor");
        let ft = s.force - s.normal * s.normal_force;
        assert!(ft.dot(&s.slip) <= 0.0, "friction opposes slip");
        let slip = s.slip.norm();
        let expect = 0.5 * s.normal_force * slip
            / (slip * slip + FRICTION_VELOCITY * FRICTION_VELOCITY).sqrt();
        assert!(
            (ft.norm() - expect).abs() <= 1e-9 * (1.0 + expect),
            "{} vs {expect}",
            ft.norm()
        );
        assert!(ft.norm() <= 0.5 * s.normal_force + 1e-12);
    }
}

#[test]
fn environment_objects_are_validated() {
    let (model, tool) = rig();
    let bad = [
        EnvObject::new("a", EnvShape::Sphere { radius: -1.0 }, Se3::identity(), 1.0),
        EnvObject::new(
            "b",
            EnvShape::Plane {
                normal: Vector3::zeros(),
            },
            Se3::identity(),
            1.0,
        ),
        EnvObject::new(
            "c",
            EnvShape::Box {
                half_extents: Vector3::new(1.0, f64::NAN, 1.0),
            },
            Se3::identity(),
            1.0,
        ),
        EnvObject::new("d", EnvShape::Sphere { radius: 1.0 }, Se3::identity(), 1.0)
            .with_friction(-0.1),
        EnvObject::new("e", EnvShape::Sphere { radius: 1.0 }, Se3::identity(), 1.0)
            .active_between(2.0, 1.0),
    ];
    for o in bad {
        let name = o.name.clone();
        let e = ContactModel::new(&model, RobotShapes::Tool(tool), vec![o]).unwrap_err();
        assert!(e.to_string().contains(&format!("'{name}'")), "{e}");
    }
    let twice = vec![
        EnvObject::new("x", EnvShape::Sphere { radius: 1.0 }, Se3::identity(), 1.0),
        EnvObject::new("x", EnvShape::Sphere { radius: 1.0 }, Se3::identity(), 1.0),
    ];
    assert!(ContactModel::new(&model, RobotShapes::Tool(tool), twice).is_err());
}

/// The paper rig (a cart along x) with `geometry` at its tool, placed by
/// `pose`, against a wall at x = 0.5 with outward normal −x, stiffness 1000.
fn shaped_rig(geometry: delayref::model::Geometry, pose: Se3) -> (Model, ContactModel) {
    let (mut model, tool) = rig();
    model.set_frame_collisions(tool, &[(pose, geometry)]);
    let wall = EnvObject::new(
        "wall",
        EnvShape::Plane {
            normal: -Vector3::x(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.5, 0.0, 0.0)),
        1000.0,
    );
    let cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![wall]).unwrap();
    (model, cm)
}

#[test]
fn a_cylinder_on_its_side_touches_a_plane_along_a_line_at_its_radius() {
    // Axis along y (URDF cylinders run along z: rotated about x), radius 3 cm.
    let pose = Se3::from_rpy_xyz([std::f64::consts::FRAC_PI_2, 0.0, 0.0], [0.0; 3]);
    let (model, mut cm) = shaped_rig(
        delayref::model::Geometry::Cylinder {
            radius: 0.03,
            length: 0.2,
        },
        pose,
    );
    let mut data = Data::new(&model);
    for x in [0.46, 0.471, 0.475, 0.48] {
        let mut tau = DVector::zeros(1);
        cm.evaluate(&model, &mut data, 0.0, &[x], &[0.0], &mut tau)
            .unwrap();
        let s = cm.states()[0];
        let depth = (x + 0.03 - 0.5f64).max(0.0);
        assert!(
            (s.depth - depth).abs() < 1e-9,
            "x {x}: depth {} vs {depth}",
            s.depth
        );
        if depth > 0.0 {
            assert!((s.normal + Vector3::x()).norm() < 1e-9);
            assert!((s.normal_force - 1000.0 * depth).abs() < 1e-6);
            // The deepest points form the line x = x + r, z = 0, |y| ≤ 0.1.
            assert!((s.point.x - (x + 0.03)).abs() < 1e-9 && s.point.z.abs() < 1e-9);
            assert!(s.point.y.abs() <= 0.1 + 1e-9);
        }
    }
}

#[test]
fn a_tilted_disc_touches_a_plane_at_its_rim() {
    // A 5 cm disc, 1 cm thick, its axis tilted 10° from the wall's normal:
    // it reaches h cos θ + r sin θ past its centre, at the rim.
    let (r, h, theta) = (0.05, 0.005, 10f64.to_radians());
    let pose = Se3::from_rpy_xyz([0.0, std::f64::consts::FRAC_PI_2 + theta, 0.0], [0.0; 3]);
    let (model, mut cm) = shaped_rig(
        delayref::model::Geometry::Cylinder {
            radius: r,
            length: 2.0 * h,
        },
        pose,
    );
    let reach = h * theta.cos() + r * theta.sin();
    let mut data = Data::new(&model);
    for depth in [0.0005, 0.001, 0.002] {
        let x = 0.5 - reach + depth;
        let mut tau = DVector::zeros(1);
        cm.evaluate(&model, &mut data, 0.0, &[x], &[0.0], &mut tau)
            .unwrap();
        let s = cm.states()[0];
        assert!(
            (s.depth - depth).abs() < 1e-9,
            "depth {} vs {depth}",
            s.depth
        );
        assert!((s.normal + Vector3::x()).norm() < 1e-9);
        // The rim point: the face's edge on the side tilted towards the wall.
        let axis = pose.rotation * Vector3::z();
        let radial = (Vector3::x() - axis * axis.x).normalize();
        let rim = Vector3::new(x, 0.0, 0.0) + axis * (h * axis.x.signum()) + radial * r;
        assert!(
            (s.point - rim).norm() < 1e-9,
            "point {:?} vs rim {rim:?}",
            s.point
        );
    }
}

/// The paper rig's cart with a 3 cm disc pad (1 cm thick) facing +x, its
/// face at x + 5 mm, against `object`.
fn pad_rig(object: EnvObject) -> (Model, ContactModel) {
    let (mut model, tool) = rig();
    let pose = Se3::from_rpy_xyz([0.0, std::f64::consts::FRAC_PI_2, 0.0], [0.0; 3]);
    let disc = delayref::model::Geometry::Cylinder {
        radius: 0.03,
        length: 0.01,
    };
    model.set_frame_collisions(tool, &[(pose, disc)]);
    let cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![object]).unwrap();
    (model, cm)
}

#[test]
fn a_pad_pressed_evenly_feels_the_contacts_total_stiffness_whatever_its_point_count() {
    let k = 1000.0;
    let wall = EnvObject::new(
        "wall",
        EnvShape::Plane {
            normal: -Vector3::x(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.5, 0.0, 0.0)),
        k,
    );
    // A horizontal workpiece cylinder (axis z, radius 0.15) whose near
    // side is the line x = 0.5: the flat face touches it along a chord.
    let drum = EnvObject::new(
        "drum",
        EnvShape::Cylinder {
            radius: 0.15,
            length: 0.6,
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.65, 0.0, 0.0)),
        k,
    );
    let mut counts = Vec::new();
    for object in [wall, drum] {
        let (model, mut cm) = pad_rig(object);
        let mut data = Data::new(&model);
        for depth in [0.0005, 0.001, 0.003] {
            let x = 0.5 - 0.005 + depth;
            let mut tau = DVector::zeros(1);
            cm.evaluate(&model, &mut data, 0.0, &[x], &[0.0], &mut tau)
                .unwrap();
            let s = cm.states()[0];
            assert!(s.points >= 2, "{}: {} points", cm.names()[0], s.points);
            assert!((s.depth - depth).abs() < 1e-7, "depth {}", s.depth);
            assert!(
                (s.normal_force - k * depth).abs() < 1e-6 * k * depth.max(1e-3),
                "{} with {} points: {} N vs k d = {} N",
                cm.names()[0],
                s.points,
                s.normal_force,
                k * depth
            );
            assert!((tau[0] + k * depth).abs() < 1e-6, "τ = −F on the cart");
            assert!((s.normal + Vector3::x()).norm() < 1e-7);
            // Pressed evenly: the pressure centre is the face's centre.
            let face = Vector3::new(x + 0.005, 0.0, 0.0);
            assert!(
                (s.point - face).norm() < 1e-7,
                "pressure centre {:?} vs face centre {face:?}",
                s.point
            );
            assert!(s.tilt().unwrap() < 1e-7 && s.centre_offset().unwrap() < 1e-7);
            counts.push(s.points);
        }
    }
    // Four points on the plane (the cap's square), two on the chord.
    assert!(counts[..3].iter().all(|&c| c == 4) && counts[3..].iter().all(|&c| c == 2));
}

#[test]
fn a_tilted_pad_shifts_its_pressure_centre_and_its_moment_reaches_the_joints() {
    // The planar arm (joints about y) with a 3 cm pad at the tip facing
    // −z, on a floor with outward normal +z. At q = (q1, q2) the pad is
    // tilted by θ = q1 + q2 about y. Parry's four cap points lie on the
    // rim at ±r along two orthogonal face directions u_i, so with d_i =
    // d_c − (R u_i)·n at face-centre depth d_c (all four in touch):
    //   Σ F_i = (k/4) Σ d_i = k d_c,
    //   pressure centre = face centre − (r² / (2 d_c)) P n,  |P n| = sin θ,
    // and the joints feel J_linᵀ F + J_angᵀ ((c − o) × F).
    let mut model = Model::from_urdf_str(delayref::robots::PLANAR_2LINK_URDF).unwrap();
    let tip = model.frame_id("tip").unwrap();
    let (r, h, k) = (0.03, 0.005, 2000.0);
    // Axis along the tip's −z: rotate z by π about x.
    let pose = Se3::from_rpy_xyz([std::f64::consts::PI, 0.0, 0.0], [0.0; 3]);
    model.set_frame_collisions(
        tip,
        &[(
            pose,
            delayref::model::Geometry::Cylinder {
                radius: r,
                length: 2.0 * h,
            },
        )],
    );
    let (q1, q2) = (0.3, -0.3 + 2f64.to_radians());
    let mut data = Data::new(&model);
    delayref::dynamics::forward_kinematics(&model, &mut data, &[q1, q2]).unwrap();
    let x_tip = delayref::dynamics::frame_placement(&model, &data, tip).unwrap();
    let axis = x_tip.rotation * -Vector3::z();
    let face = x_tip.translation + axis * h;
    let d_c = 0.002;
    let floor = EnvObject::new(
        "floor",
        EnvShape::Plane {
            normal: Vector3::z(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, face.z + d_c)),
        k,
    );
    let mut cm = ContactModel::new(&model, RobotShapes::Tool(tip), vec![floor]).unwrap();
    let mut tau = DVector::zeros(2);
    cm.evaluate(&model, &mut data, 0.0, &[q1, q2], &[0.0, 0.0], &mut tau)
        .unwrap();
    let s = cm.states()[0];
    let n = Vector3::z();
    let theta = axis.dot(&-n).acos();
    assert!((theta - 2f64.to_radians()).abs() < 1e-9);
    assert_eq!(s.points, 4);
    assert!(
        (s.normal_force - k * d_c).abs() < 1e-9,
        "{}",
        s.normal_force
    );
    let pn = n - axis * axis.dot(&n);
    let centre = face - pn * (r * r / (2.0 * d_c));
    assert!(
        (s.point - centre).norm() < 1e-9,
        "pressure centre {:?} vs {centre:?}",
        s.point
    );
    assert!((s.centre_offset().unwrap() - r * r / (2.0 * d_c) * theta.sin()).abs() < 1e-9);
    assert!((s.tilt().unwrap() - theta).abs() < 1e-9);
    let force = n * (k * d_c);
    let moment = (centre - x_tip.translation).cross(&force);
    let mut j = nalgebra::Matrix6xX::zeros(2);
    delayref::dynamics::frame_jacobian(&model, &data, tip, &mut j).unwrap();
    let wrench = nalgebra::Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z);
    let expected = j.transpose() * wrench;
    assert!(
        (tau.clone() - expected.clone()).norm() < 1e-9,
        "τ {tau:?} vs Jᵀ w {expected:?}"
    );
    // The moment matters: the force alone, at the tip, gives other torques.
    let force_only = j.fixed_rows::<3>(0).transpose() * force;
    assert!(
        (expected - force_only).norm() > 1e-2,
        "the pressure centre's moment reaches the joints"
    );
}

#[test]
fn a_rolled_pad_on_a_cylinder_bears_on_the_chord_through_the_tangent_point() {
    // The pad of `pad_rig` rolled by φ about the drum's axis (z): its face
    // normal a = (cos φ, sin φ, 0). A flat face on a cylinder touches along
    // the chord through the drum's tangent point D − R a; both chord ends
    // are equally deep, depth = (F − (D − R a))·a with F the face centre,
    // and the pressure centre is that point pushed back onto the face. No
    // shift along the chord (z), whatever the roll.
    let (r_drum, k, x) = (0.15, 1e4, 0.496);
    for phi in [0.5f64, 1.0, 2.0, 4.0] {
        let phi = phi.to_radians();
        let (mut model, tool) = rig();
        let pose = Se3::from_rpy_xyz([0.0, 0.0, phi], [0.0; 3]).compose(&Se3::from_rpy_xyz(
            [0.0, std::f64::consts::FRAC_PI_2, 0.0],
            [0.0; 3],
        ));
        model.set_frame_collisions(
            tool,
            &[(
                pose,
                delayref::model::Geometry::Cylinder {
                    radius: 0.025,
                    length: 0.01,
                },
            )],
        );
        let d = Vector3::new(0.65, 0.0, 0.0);
        let drum = EnvObject::new(
            "drum",
            EnvShape::Cylinder {
                radius: r_drum,
                length: 0.6,
            },
            Se3::new(Matrix3::identity(), d),
            k,
        );
        let mut cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![drum]).unwrap();
        let mut data = Data::new(&model);
        let mut tau = DVector::zeros(1);
        cm.evaluate(&model, &mut data, 0.0, &[x], &[0.0], &mut tau)
            .unwrap();
        let s = cm.states()[0];
        let a = Vector3::new(phi.cos(), phi.sin(), 0.0);
        let face = Vector3::new(x, 0.0, 0.0) + a * 0.005;
        let tangent = d - a * r_drum;
        let depth = (face - tangent).dot(&a);
        let centre = tangent + a * depth;
        assert_eq!(s.points, 2);
        assert!(
            (s.depth - depth).abs() < 1e-7,
            "depth {} vs {depth}",
            s.depth
        );
        assert!(
            (s.normal_force - k * depth).abs() < 1e-4,
            "{} vs {}",
            s.normal_force,
            k * depth
        );
        assert!(
            (s.point - centre).norm() < 1e-7,
            "φ {:.1}°: pressure centre {:?} vs {centre:?}",
            phi.to_degrees(),
            s.point
        );
        assert!(s.tilt().unwrap() < 1e-6);
    }
}
