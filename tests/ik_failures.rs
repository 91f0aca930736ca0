//! Differential-IK failures and bad sensor values: damped behaviour or
//! typed errors, never NaN torques.

use crate::common;

use common::arms::*;
use delayref::control::{ContactMeasurement, ControlError, ControlInput, Controller, PathTracker};
use delayref::drc::{DrcController, Linear};
use delayref::path::{Curve, MinimumJerk, TimedPath};
use delayref::sim::{Recorder, SimSettings, Simulator};
use nalgebra::{DVector, Vector3};

fn run_to(arm: Arm, target: Vector3<f64>, duration: f64) -> Recorder {
    let model = arm.model();
    let x = home_pose(&model, arm);
    let curve = Curve::line(x.translation, target).unwrap();
    let path = TimedPath::new(
        curve.clone(),
        Box::new(MinimumJerk::new(curve.length(), 1.5).unwrap()),
        x.rotation,
        x.rotation,
    )
    .unwrap();
    let contacts = delayref::contact::ContactModel::new(
        &model,
        delayref::contact::RobotShapes::Tool(model.frame_id(arm.tool()).unwrap()),
        vec![],
    )
    .unwrap();
    let mut sim = Simulator::new(
        &model,
        contacts,
        SimSettings {
            duration,
            integrator: delayref::sim::Integrator::Rk4,
            ..SimSettings::default()
        },
    )
    .unwrap();
    sim.set_state(0.0, &arm.home(), &vec![0.0; model.nv()])
        .unwrap();
    let mut c = PathTracker::new(
        &model,
        Box::new(path),
        inner(&model, arm, Loop::JointCt),
        0.0,
    );
    let mut rec = Recorder::new(model.nv(), &[]);
    sim.run(&mut c, &mut rec)
        .expect("the damped IK keeps the simulation finite");
    rec
}

#[test]
fn unreachable_pose_gives_damped_ik_with_finite_torques_and_a_reported_residual() {
    for arm in ARMS {
        // 3 m away: far outside either arm's reach (≈ 0.85 m).
        let target = Vector3::new(3.0, 0.0, 0.5);
        let rec = run_to(arm, target, 3.0);
        let nv = arm.model().nv();
        for j in 0..nv {
            let tau = rec.column(&format!("tau{j}")).unwrap();
            assert!(
                tau.iter().all(|t| t.is_finite()),
                "{arm:?}: torque {j} not finite"
            );
        }
        let residual = rec.column("ik_residual").unwrap();
        let last = *residual.last().unwrap();
        assert!(
            last > 1.5,
            "{arm:?}: the IK residual reports the unreachable target ({last} m)"
        );
        let x = [
            mean(&rec, "x_x", 2.9, 3.0),
            mean(&rec, "x_y", 2.9, 3.0),
            mean(&rec, "x_z", 2.9, 3.0),
        ];
        let reach = (x[0] * x[0] + x[1] * x[1]).sqrt();
        assert!(
            reach < 1.1,
            "{arm:?}: the tool stops at the edge of the workspace ({reach} m)"
        );
    }
}

#[test]
fn passing_through_a_singularity_keeps_torques_finite() {
    // Straight up over the base: the UR5e's shoulder singularity (wrist centre on the base axis).
    let rec = run_to(Arm::Ur5e, Vector3::new(0.0, -0.1333, 0.6), 3.0);
    for j in 0..6 {
        let tau = rec.column(&format!("tau{j}")).unwrap();
        assert!(
            tau.iter().all(|t| t.is_finite() && t.abs() < 1e5),
            "torque {j} blew up"
        );
    }
}

#[test]
fn nan_sensor_values_are_typed_errors_and_the_last_torque_is_held() {
    let arm = Arm::Ur5e;
    let model = arm.model();
    let p = Press::new(arm, Loop::Osc, 1e4, 0.1);
    let mut drc = DrcController::builder(
        &model,
        Box::new(p.path(&model)),
        inner(&model, arm, Loop::Osc),
    )
    .contacts(["table"])
    .law("table", Box::new(Linear::new(0.1).unwrap()))
    .build()
    .unwrap();
    let q = arm.home();
    let v = vec![0.0; 6];
    let mut state = vec![0.0; drc.state_len()];
    drc.initial_state(&q, &mut state);
    let mut rate = vec![0.0; drc.state_len()];
    let mut tau = DVector::zeros(6);
    drc.update(
        &ControlInput {
            t: 0.1,
            q: &q,
            v: &v,
            contacts: &[],
            wrench: None,
            joint_torque: None,
        },
        &state,
        &mut tau,
        &mut rate,
    )
    .unwrap();
    let good = tau.clone();
    assert!(good.iter().all(|t| t.is_finite()) && good.norm() > 1.0);
    let mut bad_q = q.clone();
    bad_q[2] = f64::NAN;
    let e = drc
        .update(
            &ControlInput {
                t: 0.2,
                q: &bad_q,
                v: &v,
                contacts: &[],
                wrench: None,
                joint_torque: None,
            },
            &state,
            &mut tau,
            &mut rate,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::NonFiniteInput {
                what: "q",
                index: 2,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(tau, good, "the last valid torque is held");
    assert!(rate.iter().all(|r| *r == 0.0));
    let touch = [ContactMeasurement {
        contact: 0,
        normal_force: f64::NAN,
        normal: Vector3::z(),
        point: Vector3::zeros(),
        force: Vector3::zeros(),
    }];
    let e = drc
        .update(
            &ControlInput {
                t: 0.2,
                q: &q,
                v: &v,
                contacts: &touch,
                wrench: None,
                joint_torque: None,
            },
            &state,
            &mut tau,
            &mut rate,
        )
        .unwrap_err();
    assert!(
        matches!(
            e,
            ControlError::NonFiniteInput {
                what: "contact force",
                ..
            }
        ),
        "{e}"
    );
    let touch = [ContactMeasurement {
        contact: 7,
        normal_force: 1.0,
        normal: Vector3::z(),
        point: Vector3::zeros(),
        force: Vector3::zeros(),
    }];
    let e = drc
        .update(
            &ControlInput {
                t: 0.2,
                q: &q,
                v: &v,
                contacts: &touch,
                wrench: None,
                joint_torque: None,
            },
            &state,
            &mut tau,
            &mut rate,
        )
        .unwrap_err();
    assert!(
        matches!(e, ControlError::UnknownContact { index: 7, count: 1 }),
        "{e}"
    );
    // A wrong-length input is an error, not a panic.
    assert!(drc
        .update(
            &ControlInput {
                t: 0.2,
                q: &q[..5],
                v: &v,
                contacts: &[],
                wrench: None,
                joint_torque: None,
            },
            &state,
            &mut tau,
            &mut rate
        )
        .is_err());
}
