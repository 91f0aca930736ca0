//! The node's own work per tick, message in → command out, without DDS:
//! the joint state and the wrench decoded from CDR, taken by the
//! [`NodeCore`], its tick (the DRC: sensor chain, delay, OSC), and the
//! torque command encoded to CDR. The robot is delayref's simulator on
//! the ROS 2 node's polishing scenario, in lockstep at the node's 1 kHz,
//! for the whole polish; each tick's work is timed alone (the plant's
//! step, and the encoding of what the robot sends, are not in it).
//! Prints p50, p99 and the longest; `docs/ros2.md` gives the figures.
//!
//! `cargo run --release -p delayref-ros2 --example node_tick`

use std::time::Instant;

use byteorder::LittleEndian;
use delayref::robot_interface::{RobotInterface, RobotState, SimulatedRobot};
use delayref::ros2_msgs::{
    Float64MultiArray, Header, JointState, Time, Vector3, Wrench, WrenchStamped,
};
use delayref::scenario::Scenario;
use delayref_ros2::node::percentile;
use delayref_ros2::{NodeCore, Operator};

fn stamp(t: f64) -> Time {
    Time {
        sec: t.floor() as i32,
        nanosec: ((t - t.floor()) * 1e9).round() as u32,
    }
}

fn main() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/polish_ur5e_ros2.toml"
    );
    let scenario = Scenario::load(path).expect("the scenario loads");
    let settings = scenario.ros2().expect("its [ros2]");
    let cell = scenario.build().expect("the cell builds");
    let mut core = NodeCore::from_cell(&cell, settings.stale_after).expect("a sensor cell");
    let joints = core.joint_names().to_vec();
    let mut robot = SimulatedRobot::from_cell(&cell).expect("the simulated robot");
    let mut state = RobotState::new(cell.model().nv(), robot.contact_count());
    core.operator(Operator::Start);
    let ticks = 9000;
    let mut work = Vec::with_capacity(ticks);
    let mut command_bytes = 0;
    for k in 0..ticks {
        let t = k as f64 * 1e-3;
        robot.read(t, &mut state).expect("the plant steps");
        // What the robot sends, encoded outside the timing.
        let js = cdr_encoding::to_vec::<_, LittleEndian>(&JointState {
            header: Header {
                stamp: stamp(t),
                frame_id: "world".into(),
            },
            name: joints.clone(),
            position: state.q.clone(),
            velocity: state.v.clone(),
            effort: Vec::new(),
        })
        .unwrap();
        let w = state.wrench.expect("the scenario has a wrist sensor");
        let a = w.wrench.to_array();
        let v = |i: usize| Vector3 {
            x: a[i],
            y: a[i + 1],
            z: a[i + 2],
        };
        let wr = cdr_encoding::to_vec::<_, LittleEndian>(&WrenchStamped {
            header: Header {
                stamp: stamp(w.time),
                frame_id: "tool0".into(),
            },
            wrench: Wrench {
                force: v(0),
                torque: v(3),
            },
        })
        .unwrap();

        let begin = Instant::now();
        let (m, _) = cdr_encoding::from_bytes::<JointState, LittleEndian>(&js).unwrap();
        core.joint_state(&m, t);
        let (m, _) = cdr_encoding::from_bytes::<WrenchStamped, LittleEndian>(&wr).unwrap();
        core.wrench(&m, w.time);
        let command = core.tick(t).map(|c| {
            cdr_encoding::to_vec::<_, LittleEndian>(&Float64MultiArray {
                layout: Default::default(),
                data: c.to_vec(),
            })
            .unwrap()
        });
        work.push(begin.elapsed().as_secs_f64());

        if let Some(bytes) = command {
            command_bytes += bytes.len();
            let (c, _) =
                cdr_encoding::from_bytes::<Float64MultiArray, LittleEndian>(&bytes).unwrap();
            robot.write(&c.data).expect("the plant takes it");
        }
    }
    let force = core
        .controller()
        .contact_delays()
        .first()
        .map_or(0.0, |d| d.force);
    work.sort_by(f64::total_cmp);
    println!(
        "{ticks} ticks ({} updates, held {}), {command_bytes} command bytes; the force at the end {force:.2} N",
        core.counts().updates,
        core.counts().held
    );
    println!(
        "message in → command out: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        percentile(&work, 0.5) * 1e6,
        percentile(&work, 0.99) * 1e6,
        work.last().unwrap() * 1e6
    );
}
