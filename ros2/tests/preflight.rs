//! The preflight: one `sensor_msgs/msg/JointState` each way between
//! delayref-ros2 (RustDDS, through ros2-client) and Cyclone DDS (PyPI's
//! `cyclonedds`, as `rmw_cyclonedds` uses it), over loopback only, bounded
//! in time. The peer (`peers/echo.py`) decodes what this side sent and
//! sends it back changed; this side checks the change, so both encoders
//! and both decoders took part. A failure says it is discovery's, not a
//! control failure.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use delayref::ros2_msgs::{Header, JointState, Time};
use delayref_ros2::{publisher, reliable, subscription};
use ros2_client::{Context, NodeName, NodeOptions};

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The test command's Python (`$DELAYREF_VENV`, else the workspace's `.venv`).
fn python() -> PathBuf {
    let venv = std::env::var_os("DELAYREF_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| crate_dir().join("../.venv"));
    let py = venv.join("bin/python");
    assert!(
        py.is_file(),
        "{} is missing: scripts/test.sh creates it, with cyclonedds",
        py.display()
    );
    py
}

#[test]
fn a_joint_state_goes_to_cyclone_dds_and_back() {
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
    let out = publisher::<JointState>(&mut node, "/delayref/preflight/out", reliable()).unwrap();
    let back = subscription::<JointState>(&mut node, "/delayref/preflight/in", reliable()).unwrap();
    let sent = JointState {
        header: Header {
            stamp: Time {
                sec: 12,
                nanosec: 345_678_901,
            },
            frame_id: "world".into(),
        },
        name: vec!["shoulder_pan_joint".into(), "elbow_joint".into()],
        position: vec![0.1, -std::f64::consts::FRAC_PI_2],
        velocity: vec![1e-300, f64::MAX],
        effort: vec![-20.264266845, 0.0],
    };
    let start = Instant::now();
    let mut echo = None;
    while echo.is_none() && start.elapsed() < Duration::from_secs(40) {
        out.publish(sent.clone()).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        while let Ok(Some((m, _))) = back.take() {
            echo = Some(m);
        }
    }
    let status = peer.wait().unwrap();
    let output = peer.wait_with_output().unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    let echo = echo.unwrap_or_else(|| {
        panic!(
            "no echo from the Cyclone DDS peer within 40 s: discovery between RustDDS and Cyclone over loopback failed (peer exited {status}: {said})"
        )
    });
    eprintln!("echo after {:?}; the peer said: {said}", start.elapsed());
    assert_eq!(echo.header.frame_id, "echo:world");
    assert_eq!(
        echo.header.stamp,
        Time {
            sec: 12,
            nanosec: 345_678_902
        }
    );
    assert_eq!(echo.name, sent.name);
    assert_eq!(echo.position, vec![0.2, -std::f64::consts::PI]);
    assert_eq!(echo.velocity, sent.velocity);
    assert_eq!(echo.effort, sent.effort);
}
