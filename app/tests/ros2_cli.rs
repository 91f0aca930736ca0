//! `delayref ros2`: its help lists every topic with its default and type,
//! from the settings' one `Default`; a bad topic name and a cell with no
//! force a robot can measure are refused before any DDS starts. (The node
//! on the wire is tested in `ros2/tests/node_tests/wire.rs`.)

use crate::common::{delayref_cli, root};
use delayref::scenario::ros2::Ros2Settings;

#[test]
fn help_lists_the_topics_with_their_defaults() {
    let out = delayref_cli(&["ros2", "--help"]);
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    let t = Ros2Settings::default().topics;
    for (name, ty) in [
        (&t.joint_states, "sensor_msgs/msg/JointState"),
        (&t.wrench, "geometry_msgs/msg/WrenchStamped"),
        (&t.effort_commands, "std_msgs/msg/Float64MultiArray"),
        (&t.position_commands, "std_msgs/msg/Float64MultiArray"),
        (&t.state, "delayref_msgs/msg/DrcState"),
        (&t.command, "std_msgs/msg/String"),
    ] {
        let line = help
            .lines()
            .find(|l| l.split_whitespace().nth(1) == Some(name.as_str()))
            .unwrap_or_else(|| panic!("no line for {name} in:\n{help}"));
        assert!(line.contains(ty), "{line}");
    }
    assert_eq!(t.joint_states, "/joint_states");
    assert_eq!(t.wrench, "/force_torque_sensor_broadcaster/wrench");
    assert_eq!(t.effort_commands, "/forward_effort_controller/commands");
}

#[test]
fn bad_names_and_exact_force_cells_are_refused() {
    let scenario = root().join("ros2/scenarios/polish_ur5e_ros2.toml");
    let out = delayref_cli(&[
        "ros2",
        scenario.to_str().unwrap(),
        "--wrench",
        "wrench topic",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("ros2.topics.wrench: 'wrench topic' is not a ROS 2 name"),
        "{err}"
    );
    assert!(
        err.contains("polish_ur5e_ros2.toml:"),
        "names the file: {err}"
    );

    let exact = root().join("scenarios/polish_ur5e.toml");
    let out = delayref_cli(&["ros2", exact.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("only the simulator has"), "{err}");

    let out = delayref_cli(&[
        "ros2",
        scenario.to_str().unwrap(),
        "--set",
        "ros2.stale_after=-1",
    ]);
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("ros2.stale_after"), "{err}");
}
