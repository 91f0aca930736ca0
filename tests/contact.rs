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
