//! `Data` as a workspace: one result buffer per algorithm, and a workspace
//! of another model refused with a typed error instead of an index panic.

use delayref::dynamics::{self, DynamicsError};
use delayref::model::FrameId;
use delayref::{robots, Data};
use nalgebra::{Matrix6xX, Vector3};

#[test]
fn each_result_has_its_own_buffer() {
    let model = robots::UR5E.model().unwrap();
    let q = [0.3, -1.1, 1.2, -0.4, 0.9, 0.2];
    let v = [0.5, -0.2, 0.3, 0.8, -0.6, 0.4];
    let a = [1.0, 0.5, -0.7, 0.2, 0.3, -0.9];
    // Each result alone, in a fresh workspace.
    let alone = |f: &dyn Fn(&mut Data) -> Vec<f64>| f(&mut Data::new(&model));
    let tau = alone(&|d| {
        dynamics::rnea(&model, d, &q, &v, &a)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    let g = alone(&|d| {
        dynamics::gravity_torques(&model, d, &q)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    let h = alone(&|d| {
        dynamics::nonlinear_effects(&model, d, &q, &v)
            .unwrap()
            .as_slice()
            .to_vec()
    });
    // All three in one workspace, in the order that used to overwrite: the
    // last call must not change what the others left.
    let mut data = Data::new(&model);
    dynamics::rnea(&model, &mut data, &q, &v, &a).unwrap();
    dynamics::nonlinear_effects(&model, &mut data, &q, &v).unwrap();
    dynamics::gravity_torques(&model, &mut data, &q).unwrap();
    assert_eq!(data.tau().as_slice(), &tau[..]);
    assert_eq!(data.nle().as_slice(), &h[..]);
    assert_eq!(data.g().as_slice(), &g[..]);
    // And they are different quantities (a wrong buffer would show here).
    assert!(tau.iter().zip(&h).any(|(x, y)| (x - y).abs() > 1e-3));
    assert!(h.iter().zip(&g).any(|(x, y)| (x - y).abs() > 1e-3));
}

#[test]
fn a_workspace_of_another_model_is_a_typed_error() {
    let ur5e = robots::UR5E.model().unwrap();
    let planar = robots::PLANAR_2LINK.model().unwrap();
    let mut small = Data::new(&planar); // 2 joints; the UR5e has 6
    let q = robots::UR5E.home;
    let v = [0.0; 6];
    let want = DynamicsError::DataMismatch {
        model_joints: 7,
        data_joints: 3,
    };
    let tool = ur5e.frame_id("tool0").unwrap();
    let mut jac = Matrix6xX::zeros(6);
    let z = Vector3::zeros();
    let results: Vec<(&str, DynamicsError)> = vec![
        (
            "rnea",
            dynamics::rnea(&ur5e, &mut small, q, &v, &v).unwrap_err(),
        ),
        (
            "gravity_torques",
            dynamics::gravity_torques(&ur5e, &mut small, q).unwrap_err(),
        ),
        (
            "nonlinear_effects",
            dynamics::nonlinear_effects(&ur5e, &mut small, q, &v).unwrap_err(),
        ),
        ("crba", dynamics::crba(&ur5e, &mut small, q).unwrap_err()),
        (
            "aba",
            dynamics::aba(&ur5e, &mut small, q, &v, &v).unwrap_err(),
        ),
        (
            "forward_kinematics",
            dynamics::forward_kinematics(&ur5e, &mut small, q).unwrap_err(),
        ),
        (
            "forward_kinematics_acceleration",
            dynamics::forward_kinematics_acceleration(&ur5e, &mut small, q, &v, &v).unwrap_err(),
        ),
        (
            "frame_placement",
            dynamics::frame_placement(&ur5e, &small, tool).unwrap_err(),
        ),
        (
            "frame_jacobian",
            dynamics::frame_jacobian(&ur5e, &small, tool, &mut jac).unwrap_err(),
        ),
        (
            "point_velocity",
            dynamics::point_velocity(&ur5e, &small, tool, &z).unwrap_err(),
        ),
        (
            "point_bias_acceleration",
            dynamics::point_bias_acceleration(&ur5e, &small, tool, &z).unwrap_err(),
        ),
        (
            "frame_bias_acceleration",
            dynamics::frame_bias_acceleration(&ur5e, &mut small, q, &v, tool).unwrap_err(),
        ),
        (
            "kinetic_energy",
            dynamics::kinetic_energy(&ur5e, &mut small, q, &v).unwrap_err(),
        ),
        (
            "potential_energy",
            dynamics::potential_energy(&ur5e, &mut small, q).unwrap_err(),
        ),
    ];
    for (what, e) in results {
        assert_eq!(e, want, "{what}");
    }
    assert!(want.to_string().contains("Data::new(&model)"));
}

#[test]
fn a_frame_of_another_model_is_a_typed_error() {
    let planar = robots::PLANAR_2LINK.model().unwrap();
    let mut data = Data::new(&planar);
    dynamics::forward_kinematics(&planar, &mut data, &[0.1, 0.2]).unwrap();
    let beyond = FrameId(planar.frames().len() + 3);
    assert_eq!(
        dynamics::frame_placement(&planar, &data, beyond).unwrap_err(),
        DynamicsError::Frame(beyond.0)
    );
}

#[test]
fn bundled_homes_fit_their_robots() {
    for robot in robots::ALL {
        let model = robot.model().unwrap();
        assert_eq!(robot.home.len(), model.nv(), "{}", robot.name);
        let lim = model.limits();
        for (i, q) in robot.home.iter().enumerate() {
            assert!(
                lim.position_lower[i] <= *q && *q <= lim.position_upper[i],
                "{}: joint {i} at {q} outside [{}, {}]",
                robot.name,
                lim.position_lower[i],
                lim.position_upper[i]
            );
        }
        let tool = model.frame_id(robot.tool).unwrap();
        let mut data = Data::new(&model);
        dynamics::forward_kinematics(&model, &mut data, robot.home).unwrap();
        let x = dynamics::frame_placement(&model, &data, tool).unwrap();
        if model.nv() >= 6 {
            // The arms' homes point the tool's z axis straight down.
            let down = x.rotation.column(2).dot(&-Vector3::z());
            assert!(down > 0.999, "{}: tool z · (−z) = {down}", robot.name);
        }
    }
}
