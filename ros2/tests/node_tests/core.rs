//! `NodeCore` without DDS, on the paths the wire test does not reach:
//! the holding command against the simulator (a torque cell's gravity
//! torque keeps the arm still; a streaming cell holds its last target),
//! a field of the wrong length, a stale wrench, an out-of-order joint
//! state, the hold's exact threshold, and the operator's words.

use delayref::robot_interface::{RobotInterface, RobotState, SimulatedRobot};
use delayref::ros2_msgs::{Header, JointState, Time, Vector3, Wrench, WrenchStamped};
use delayref::scenario::Scenario;
use delayref_ros2::core::{Input, JointField, NodeHold, Operator};
use delayref_ros2::NodeCore;

fn ros2_scenario() -> Scenario {
    Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/polish_ur5e_ros2.toml"
    ))
    .unwrap()
}

fn joint_state(names: &[String], q: &[f64], v: &[f64]) -> JointState {
    JointState {
        header: Header::default(),
        name: names.to_vec(),
        position: q.to_vec(),
        velocity: v.to_vec(),
        effort: Vec::new(),
    }
}

fn wrench(a: [f64; 6]) -> WrenchStamped {
    let v = |i: usize| Vector3 {
        x: a[i],
        y: a[i + 1],
        z: a[i + 2],
    };
    WrenchStamped {
        header: Header {
            stamp: Time::default(),
            frame_id: "tool0".into(),
        },
        wrench: Wrench {
            force: v(0),
            torque: v(3),
        },
    }
}

#[test]
fn a_torque_cells_holding_command_keeps_the_simulated_arm_still() {
    let cell = ros2_scenario().build().unwrap();
    let mut core = NodeCore::from_cell(&cell, 0.02).unwrap();
    let names = core.joint_names().to_vec();
    let mut robot = SimulatedRobot::from_cell(&cell).unwrap();
    let mut state = RobotState::new(cell.model().nv(), robot.contact_count());
    robot.read(0.0, &mut state).unwrap();
    let q0 = state.q.clone();
    // No joint state yet: no holding command at all.
    assert_eq!(core.tick(0.0), None);
    assert_eq!(core.hold(), Some(NodeHold::NotStarted));
    // Held, not started, for 0.5 s: the simulator (ABA, its own
    // integrator) under the node's gravity torque at the measured q.
    for k in 0..500 {
        let t = k as f64 * 1e-3;
        robot.read(t, &mut state).unwrap();
        core.joint_state(&joint_state(&names, &state.q, &state.v), t);
        let command = core
            .tick(t)
            .expect("a holding command once q is known")
            .to_vec();
        robot.write(&command).unwrap();
    }
    let drift = state
        .q
        .iter()
        .zip(&q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        drift < 1e-6,
        "the arm drifted {drift} rad in 0.5 s under the gravity hold"
    );
    assert_eq!(core.counts().updates, 0);
    assert_eq!(core.hold(), Some(NodeHold::NotStarted));
}

#[test]
fn a_streaming_cell_holds_its_last_target() {
    let mut s = Scenario::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/polish_ur5e_servo.toml"
    ))
    .unwrap();
    // A wrist sensor for the DRC's force (the bundled file reads exact forces).
    let text = format!(
        "{}\n[tool]\nshape = {{ type = \"sphere\", radius = 0.02 }}\nmass = 0.5\ncom = [0.0, 0.0, 0.05]\n\n[sensor]\nrate = 500.0\n\n[drc.sensor]\ntare_samples = 10\n",
        s.source_text()
    );
    s = Scenario::from_str_at(&text, s.path.clone()).unwrap();
    let cell = s.build().unwrap();
    let mut core = NodeCore::from_cell(&cell, 0.02).unwrap();
    assert_eq!(
        core.command_kind(),
        delayref::control::CommandKind::JointPosition
    );
    let names = core.joint_names().to_vec();
    let mut robot = SimulatedRobot::from_cell(&cell).unwrap();
    let mut state = RobotState::new(cell.model().nv(), robot.contact_count());
    robot.read(0.0, &mut state).unwrap();
    // Before the start, the target is where the arm is.
    core.joint_state(&joint_state(&names, &state.q, &state.v), 0.0);
    core.wrench(&wrench(state.wrench.unwrap().wrench.to_array()), 0.0);
    assert_eq!(core.tick(0.0).unwrap(), state.q.as_slice());
    core.operator(Operator::Start);
    let mut last = Vec::new();
    for k in 1..1500 {
        let t = k as f64 * 1e-3;
        robot.read(t, &mut state).unwrap();
        core.joint_state(&joint_state(&names, &state.q, &state.v), t);
        let w = state.wrench.unwrap();
        core.wrench(&wrench(w.wrench.to_array()), w.time);
        last = core.tick(t).unwrap().to_vec();
        robot.write(&last).unwrap();
    }
    assert_eq!(core.hold(), None);
    assert!(
        last.iter().zip(&state.q).any(|(a, b)| (a - b).abs() > 1e-6),
        "the targets move on"
    );
    core.operator(Operator::Hold);
    for k in 1500..1600 {
        let t = k as f64 * 1e-3;
        robot.read(t, &mut state).unwrap();
        core.joint_state(&joint_state(&names, &state.q, &state.v), t);
        assert_eq!(
            core.tick(t).unwrap(),
            last.as_slice(),
            "held at the last target"
        );
    }
    assert_eq!(core.hold(), Some(NodeHold::Operator));
}

#[test]
fn bad_fields_stale_wrenches_and_old_stamps_are_each_told_apart() {
    let cell = ros2_scenario().build().unwrap();
    let q = cell.initial_q().to_vec();
    let v = vec![0.0; q.len()];
    let fresh = |stale_after| {
        let mut core = NodeCore::from_cell(&cell, stale_after).unwrap();
        let names = core.joint_names().to_vec();
        core.operator(Operator::Start);
        (core, names)
    };
    // A velocity field one short.
    let (mut core, names) = fresh(0.02);
    core.joint_state(&joint_state(&names, &q, &v[1..]), 0.0);
    assert_eq!(
        core.hold(),
        Some(NodeHold::FieldLength {
            field: JointField::Velocity,
            got: 5,
            names: 6
        })
    );
    assert!(core
        .hold_text()
        .unwrap()
        .to_string()
        .contains("velocity has 5 values for 6 names"));

    // The wrench goes stale after exactly stale_after; the joints stay fresh.
    let (mut core, names) = fresh(0.02);
    core.joint_state(&joint_state(&names, &q, &v), 0.0);
    core.wrench(&wrench([0.0; 6]), 0.0);
    for k in 0..=30 {
        let t = k as f64 * 1e-3;
        core.joint_state(&joint_state(&names, &q, &v), t);
        core.tick(t);
        let stale = t > 0.02 + 1e-12;
        assert_eq!(core.hold().is_some(), stale, "t = {t}: {:?}", core.hold());
    }
    match core.hold() {
        Some(NodeHold::StaleWrench { age }) => assert!((age - 0.021).abs() < 1e-9, "{age}"),
        other => panic!("{other:?}"),
    }
    // A wrench with an infinite torque is refused by component.
    core.operator(Operator::Resume);
    core.wrench(&wrench([0.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0]), 0.03);
    assert_eq!(
        core.hold(),
        Some(NodeHold::NotFinite {
            input: Input::Wrench,
            index: 4,
            value: f64::INFINITY
        })
    );
    assert!(core
        .hold_text()
        .unwrap()
        .to_string()
        .contains("wrench's ty is inf"));

    // An older joint state than the latest is ignored, not taken.
    let (mut core, names) = fresh(0.02);
    core.joint_state(&joint_state(&names, &q, &v), 0.010);
    let mut moved = q.clone();
    moved[0] += 0.1;
    core.joint_state(&joint_state(&names, &moved, &v), 0.005);
    assert_eq!(core.joint_state_stamp(), Some(0.010));
    assert_eq!(core.counts().refused, 0);

    // Joint names in another order are mapped by name.
    let (mut core, names) = fresh(0.02);
    let mut shuffled = names.clone();
    shuffled.reverse();
    let rq: Vec<f64> = q.iter().rev().copied().collect();
    core.joint_state(&joint_state(&shuffled, &rq, &v), 0.0);
    core.wrench(&wrench([0.0; 6]), 0.0);
    assert_eq!(core.hold(), None);
    assert!(core.tick(0.0).is_some());
    assert_eq!(core.counts().updates, 1);

    assert_eq!(Operator::parse(" resume\n"), Some(Operator::Resume));
    assert_eq!(Operator::parse("Start"), None);
}
