//! The node's own work allocates nothing after it is built: taking a joint
//! state and a wrench, the operator's commands, the tick (the DRC's update,
//! or a hold with its gravity torque) and a refused message, counted by a
//! counting allocator over a whole polish against delayref's simulator.
//! (The messages themselves are built outside the count: ros2-client
//! decodes each into a new one.)

#[path = "../../tests/common/counting.rs"]
mod counting;

use counting::{allocations, Counting};
use delayref::robot_interface::{RobotInterface, RobotState, SimulatedRobot};
use delayref::ros2_msgs::{Header, JointState, Vector3, Wrench, WrenchStamped};
use delayref::scenario::Scenario;
use delayref_ros2::{NodeCore, Operator};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_nodes_own_work_allocates_nothing() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/polish_ur5e_ros2.toml"
    );
    let scenario = Scenario::load(path).unwrap();
    let cell = scenario.build().unwrap();
    let mut core = NodeCore::from_cell(&cell, 0.02).unwrap();
    let joints = core.joint_names().to_vec();
    let mut robot = SimulatedRobot::from_cell(&cell).unwrap();
    let mut state = RobotState::new(cell.model().nv(), robot.contact_count());
    let mut wrong = joints.clone();
    wrong[0].push('x');
    let (mut updates, mut holds, mut force, mut n) = (0, 0, 0.0_f64, 0);
    for k in 0..8000 {
        let t = k as f64 * 1e-3;
        robot.read(t, &mut state).unwrap();
        let mut js = JointState {
            header: Header::default(),
            name: joints.clone(),
            position: state.q.clone(),
            velocity: state.v.clone(),
            effort: Vec::new(),
        };
        // Faults on the way: a wrong name at 1 s, resumed at 1.1 s; a
        // silence (no message) from 2 to 2.05 s, resumed after.
        if k == 1000 {
            js.name = wrong.clone();
        }
        let silent = (2000..2050).contains(&k);
        let a = state.wrench.unwrap().wrench.to_array();
        let w = WrenchStamped {
            header: Header::default(),
            wrench: Wrench {
                force: Vector3 {
                    x: a[0],
                    y: a[1],
                    z: a[2],
                },
                torque: Vector3 {
                    x: a[3],
                    y: a[4],
                    z: a[5],
                },
            },
        };
        let wrench_time = state.wrench.unwrap().time;
        let mut command = None;
        n += allocations(|| {
            if k == 0 {
                core.operator(Operator::Start);
            }
            if k == 1100 || k == 2100 {
                core.operator(Operator::Resume);
            }
            if !silent {
                core.joint_state(&js, t);
                core.wrench(&w, wrench_time);
            }
            command = core.tick(t).map(|c| c[0]);
        });
        if let Some(c) = command {
            assert!(c.is_finite());
        }
        if core.hold().is_some() {
            holds += 1;
        }
        if command.is_some() {
            robot.write(core.last_command()).unwrap();
        }
        updates = core.counts().updates;
        force = force.max(core.controller().contact_delays()[0].force);
    }
    assert!(
        holds >= 100 && updates > 7000,
        "holds {holds}, updates {updates}"
    );
    assert!(force > 5.0, "the polish reaches the table: {force} N");
    assert_eq!(
        n, 0,
        "{n} allocations in the node's own work over 8000 ticks"
    );
}
