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
