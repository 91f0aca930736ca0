//! The preflight: the messages the ROS 2 node will take and send, each
//! way between delayref-ros2 (RustDDS, through ros2-client) and Cyclone
//! DDS (PyPI's `cyclonedds`, as `rmw_cyclonedds` uses it), over loopback
//! only, bounded in time: `sensor_msgs/msg/JointState` (the robot's
//! state), `geometry_msgs/msg/WrenchStamped` (a force/torque sensor
//! broadcaster's) and `std_msgs/msg/Float64MultiArray` (a forward command
//! controller's). The peer (`peers/echo.py`) decodes what this side sent
//! and sends it back changed; this side checks the change, so both
//! encoders and both decoders took part. A failure says it is
//! discovery's, not a control failure.

use crate::common::{crate_dir, python};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use delayref::ros2_msgs::{
    Float64MultiArray, Header, JointState, MultiArrayDimension, MultiArrayLayout, Time, Vector3,
    Wrench, WrenchStamped,
};
use delayref_ros2::{publisher, reliable, subscription};
use ros2_client::{Context, NodeName, NodeOptions};

#[test]
fn the_nodes_messages_go_to_cyclone_dds_and_back() {
    let _turn = crate::dds_turn();
    let config = crate_dir().join("cyclonedds-loopback.xml");
    let mut peer = Command::new(python())
        .arg(crate_dir().join("peers/echo.py"))
        .args(["--echoes", "1", "--seconds", "40"])
        .env("CYCLONEDDS_URI", format!("file://{}", config.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the Cyclone DDS peer starts");

    let context = Context::new().expect("a DDS participant");
    let mut node = context
        .new_node(
            NodeName::new("/delayref", "preflight").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let topic = |kind: &str, dir: &str| format!("/delayref/preflight/{kind}/{dir}");
    let js_out =
        publisher::<JointState>(&mut node, &topic("joint_states", "out"), reliable()).unwrap();
    let js_in =
        subscription::<JointState>(&mut node, &topic("joint_states", "in"), reliable()).unwrap();
    let w_out = publisher::<WrenchStamped>(&mut node, &topic("wrench", "out"), reliable()).unwrap();
    let w_in =
        subscription::<WrenchStamped>(&mut node, &topic("wrench", "in"), reliable()).unwrap();
    let c_out =
        publisher::<Float64MultiArray>(&mut node, &topic("command", "out"), reliable()).unwrap();
    let c_in =
        subscription::<Float64MultiArray>(&mut node, &topic("command", "in"), reliable()).unwrap();
    let header = Header {
        stamp: Time {
            sec: 12,
            nanosec: 345_678_901,
        },
        frame_id: "world".into(),
    };
    let joints = JointState {
        header: header.clone(),
        name: vec!["shoulder_pan_joint".into(), "elbow_joint".into()],
        position: vec![0.1, -std::f64::consts::FRAC_PI_2],
        velocity: vec![1e-300, f64::MAX],
        effort: vec![-20.264266845, 0.0],
    };
    let v = |x, y, z| Vector3 { x, y, z };
    let wrench = WrenchStamped {
        header: Header {
            frame_id: "tool0".into(),
            ..header.clone()
        },
        wrench: Wrench {
            force: v(0.5, -0.25, 10.0),
            torque: v(0.01, -0.02, 0.003),
        },
    };
    let command = Float64MultiArray {
        layout: MultiArrayLayout::default(),
        data: vec![1.5, -2.25, 3.0, 0.0, -0.0, 6.5],
    };
    let start = Instant::now();
    let (mut js, mut w, mut c) = (None, None, None);
    while (js.is_none() || w.is_none() || c.is_none()) && start.elapsed() < Duration::from_secs(40)
    {
        js_out.publish(joints.clone()).unwrap();
        w_out.publish(wrench.clone()).unwrap();
        c_out.publish(command.clone()).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some((m, _))) = js_in.take() {
            js = Some(m);
        }
        while let Ok(Some((m, _))) = w_in.take() {
            w = Some(m);
        }
        while let Ok(Some((m, _))) = c_in.take() {
            c = Some(m);
        }
    }
    let status = peer.wait().unwrap();
    let output = peer.wait_with_output().unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let lost = |what: &str| -> String {
        format!(
            "no {what} echo from the Cyclone DDS peer within 40 s: discovery or the type between RustDDS and Cyclone over loopback failed (peer exited {status}: {said})"
        )
    };
    let js = js.unwrap_or_else(|| panic!("{}", lost("JointState")));
    let w = w.unwrap_or_else(|| panic!("{}", lost("WrenchStamped")));
    let c = c.unwrap_or_else(|| panic!("{}", lost("Float64MultiArray")));
    eprintln!("echoes after {:?}; the peer said: {said}", start.elapsed());

    assert_eq!(js.header.frame_id, "echo:world");
    assert_eq!(
        js.header.stamp,
        Time {
            sec: 12,
            nanosec: 345_678_902
        }
    );
    assert_eq!(js.name, joints.name);
    assert_eq!(js.position, vec![0.2, -std::f64::consts::PI]);
    assert_eq!(js.velocity, joints.velocity);
    assert_eq!(js.effort, joints.effort);

    assert_eq!(w.header.frame_id, "echo:tool0");
    assert_eq!(w.header.stamp, header.stamp);
    assert_eq!(w.wrench.force, v(-0.5, 0.25, -10.0));
    assert_eq!(w.wrench.torque, wrench.wrench.torque);

    let mut reversed = command.data.clone();
    reversed.reverse();
    assert_eq!(c.data, reversed);
    assert_eq!(
        c.layout.dim,
        vec![MultiArrayDimension {
            label: "joints".into(),
            size: 6,
            stride: 1
        }]
    );
    assert_eq!(c.layout.data_offset, 0);
}
