//! What the URDF loader keeps: merged fixed links as frames, locked joints,
//! mimic warnings, limits, damping and collision geometry.

use crate::common;

use common::*;
use delayref::model::{Geometry, JointAxis, JointKind, LoadOptions, LoadWarning, Model};
use delayref::{dynamics, Data};

#[test]
fn panda_loads_with_mimic_warning_and_fingers_as_independent_joints() {
    let model = Model::from_urdf_file(shared().join("robots/panda.urdf")).unwrap();
    assert_eq!(model.nv(), 9);
    assert!(model.warnings().contains(&LoadWarning::MimicIgnored {
        joint: "panda_finger_joint2".into(),
        mimicked: "panda_finger_joint1".into()
    }));
    // Fixed links stay addressable.
    for name in ["panda_link8", "panda_hand", "panda_hand_tcp"] {
        let id = model.frame_id(name).unwrap();
        assert_eq!(model.frame(id).joint, 7, "{name} rides on joint 7");
    }
    let l = model.limits();
    assert_eq!(l.effort[0], 87.0);
    assert_eq!(l.effort[6], 12.0);
    assert_eq!(l.velocity[4], 2.61);
    assert_eq!(
        (l.position_lower[3], l.position_upper[3]),
        (-3.0718, -0.0698)
    );
    assert_eq!(l.damping[0], 0.003);
    assert_eq!(l.damping[7], 0.3);
    // joints()[0] is the universe: finger 1 is joints()[8], finger 2 joints()[9].
    assert_eq!(
        model.joints()[8].kind,
        JointKind::Prismatic { axis: JointAxis::Y }
    );
    // The negative finger axis is kept as an unaligned axis.
    assert_eq!(
        model.joints()[9].kind,
        JointKind::Prismatic {
            axis: JointAxis::Unaligned(nalgebra::Vector3::new(0.0, -1.0, 0.0))
        }
    );
}

#[test]
fn locking_the_fingers_gives_the_same_arm_dynamics() {
    let path = shared().join("robots/panda.urdf");
    let full = Model::from_urdf_file(&path).unwrap();
    let opts = LoadOptions::default()
        .lock("panda_finger_joint1", 0.03)
        .lock("panda_finger_joint2", 0.01);
    let arm = Model::from_urdf_file_with(&path, &opts).unwrap();
    assert_eq!(arm.nv(), 7);
    assert_eq!(arm.joint_names(), full.joint_names()[..7].to_vec());
    assert!((arm.moving_mass() - full.moving_mass()).abs() < 1e-12);
    let mut df = Data::new(&full);
    let mut da = Data::new(&arm);
    let mut rng = Lcg(9);
    for _ in 0..10 {
        let q7 = rng.vec(7, -1.5, 1.5);
        let v7 = rng.vec(7, -1.0, 1.0);
        let a7 = rng.vec(7, -1.0, 1.0);
        let mut q9 = q7.clone();
        q9.extend([0.03, 0.01]);
        let mut v9 = v7.clone();
        v9.extend([0.0, 0.0]);
        let mut a9 = a7.clone();
        a9.extend([0.0, 0.0]);
        let tf = dynamics::rnea(&full, &mut df, &q9, &v9, &a9)
            .unwrap()
            .clone();
        let ta = dynamics::rnea(&arm, &mut da, &q7, &v7, &a7)
            .unwrap()
            .clone();
        assert_close(
            "locked rnea",
            ta.as_slice(),
            &tf.as_slice()[..7],
            1e-12,
            1e-12,
        );
        let mf = dynamics::crba(&full, &mut df, &q9).unwrap().clone();
        let ma = dynamics::crba(&arm, &mut da, &q7).unwrap().clone();
        let sub = mf.view((0, 0), (7, 7)).clone_owned();
        assert_close("locked M", ma.as_slice(), sub.as_slice(), 1e-12, 1e-12);
        // The locked finger is still a frame, where the full model puts it.
        let id_f = full.frame_id("panda_leftfinger").unwrap();
        let id_a = arm.frame_id("panda_leftfinger").unwrap();
        let xf = dynamics::frame_placement(&full, &df, id_f).unwrap();
        let xa = dynamics::frame_placement(&arm, &da, id_a).unwrap();
        assert_close(
            "locked finger frame",
            xa.translation.as_slice(),
            xf.translation.as_slice(),
            0.0,
            1e-12,
        );
    }
}

#[test]
fn collision_geometry_is_kept_with_its_link_and_placement() {
    let model = Model::from_urdf_file(root().join("robots/paper_sdof.urdf")).unwrap();
    let cart: Vec<_> = model
        .collisions()
        .iter()
        .filter(|c| c.link == "cart")
        .collect();
    assert_eq!(cart.len(), 1);
    assert!(
        matches!(cart[0].geometry, Geometry::Box { half_extents } if (half_extents.x - 0.1).abs() < 1e-15)
    );
    let tool: Vec<_> = model
        .collisions()
        .iter()
        .filter(|c| c.link == "tool")
        .collect();
    assert!(matches!(tool[0].geometry, Geometry::Sphere { radius } if radius == 0.01));
    assert_eq!(tool[0].joint, 1);
    // The shared URDFs reference meshes through package:// URIs: warnings, no error.
    let ur5 = Model::from_urdf_file(shared().join("robots/ur5_robot.urdf")).unwrap();
    assert!(ur5
        .collisions()
        .iter()
        .any(|c| matches!(c.geometry, Geometry::Mesh { .. })));
    assert!(ur5
        .warnings()
        .iter()
        .any(|w| matches!(w, LoadWarning::MissingMesh { .. })));
}

#[test]
fn wrong_vector_lengths_are_errors_not_panics() {
    let model = Model::from_urdf_file(root().join("robots/ur5e.urdf")).unwrap();
    let mut data = Data::new(&model);
    let e = dynamics::rnea(&model, &mut data, &[0.0; 5], &[0.0; 6], &[0.0; 6]).unwrap_err();
    assert_eq!(
        e,
        dynamics::DynamicsError::Dimension {
            what: "q",
            expected: 6,
            got: 5
        }
    );
    assert!(dynamics::aba(&model, &mut data, &[0.0; 6], &[0.0; 7], &[0.0; 6]).is_err());
    let mut jac = nalgebra::Matrix6xX::zeros(3);
    let id = model.frame_id("tool0").unwrap();
    assert!(dynamics::frame_jacobian(&model, &data, id, &mut jac).is_err());
    assert!(model.frame_id("no_such_link").is_err());
}
