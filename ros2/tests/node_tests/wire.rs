//! The ROS 2 node (`RosNode`, what `delayref ros2` runs) against a
//! Cyclone DDS peer that plays delayref's simulated robot
//! (`peers/robot.py`: PyPI's `cyclonedds`, as `rmw_cyclonedds` uses it),
//! over loopback only, bounded in time. The peer publishes the polishing
//! cell's joint states and wrist wrench at 500 Hz and applies the node's
//! torques in lockstep; before the polish it plays the faults. This test
//! checks, from both sides:
//! * the node starts held, and starts on its `start` Trigger service
//!   (rmw_cyclonedds's mapping); the first fault resumes by the service,
//!   the others by the String commands, the fallback;
//! * a wrong joint name, a NaN, a truncated and a malformed message are
//!   each reported with their reason, the path holds, and `resume` goes on
//!   from where it held;
//! * silence longer than `stale_after` holds within it, saying why;
//! * the polish's force over the pass interiors is within 2 % of 1/α;
//! * the latency (joint state in → the tick's answer back) on the wall
//!   clock, and the node's own work per tick, printed (not asserted: a
//!   benchmark's claim, `benches/node_tick.rs`).

use crate::common::{crate_dir, python};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use delayref::scenario::Scenario;
use delayref_ros2::node::percentile;
use delayref_ros2::{RosNode, RunFor};

fn number(s: &Scenario, path: &str) -> f64 {
    s.get(path)
        .and_then(|v| v.as_float())
        .unwrap_or_else(|| panic!("{path} is a number"))
}

#[test]
fn the_node_polishes_holds_and_resumes_against_a_cyclone_dds_robot() {
    let _turn = crate::dds_turn();
    let path = crate_dir().join("scenarios/polish_ur5e_ros2.toml");
    let scenario = Scenario::load(&path).unwrap();
    let settings = scenario.ros2().unwrap();
    let stale_after = settings.stale_after;
    let mut node = RosNode::new(&scenario, settings).unwrap();
    let log_file =
        std::env::temp_dir().join(format!("delayref_ros2_session_{}.mcap", std::process::id()));
    node.record(&log_file).unwrap();
    let joints = node.core().joint_names().to_vec();
    let stop = AtomicBool::new(false);
    let report_file =
        std::env::temp_dir().join(format!("delayref_ros2_peer_{}.json", std::process::id()));
    let config = crate_dir().join("cyclonedds-loopback.xml");

    let (node_report, recording, peer_status, said) = std::thread::scope(|s| {
        let runner = s.spawn(|| {
            let report = node.run(RunFor {
                duration: Some(Duration::from_secs(120)),
                stop: &stop,
            });
            (report, node.finish_recording())
        });
        let mut peer = Command::new(python())
            .arg(crate_dir().join("peers/robot.py"))
            .arg("--scenario")
            .arg(&path)
            .arg("--report")
            .arg(&report_file)
            .args(["--polish-seconds", "8.5", "--discovery-seconds", "30"])
            .env("CYCLONEDDS_URI", format!("file://{}", config.display()))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the Cyclone DDS peer starts");
        let begin = Instant::now();
        let status = loop {
            if let Some(status) = peer.try_wait().unwrap() {
                break status;
            }
            if begin.elapsed() > Duration::from_secs(110) {
                let _ = peer.kill();
                break peer.wait().unwrap();
            }
            std::thread::sleep(Duration::from_millis(100));
        };
        stop.store(true, Ordering::Relaxed);
        let out = peer.wait_with_output().unwrap();
        let said = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        let (report, recording) = runner.join().unwrap();
        (report, recording, status, said)
    });
    eprintln!("the peer said: {said}");
    let text = std::fs::read_to_string(&report_file)
        .unwrap_or_else(|e| panic!("no peer report ({e}); the peer exited {peer_status}: {said}"));
    let _ = std::fs::remove_file(&report_file);
    let peer: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        peer["discovered"], true,
        "discovery between RustDDS and Cyclone failed (not a control failure): {said}"
    );
    assert!(peer_status.success(), "the peer failed: {said}");

    // Started held, then started by the String command.
    let first = peer["first_reason"].as_str().unwrap();
    assert!(first.contains("not started"), "{first}");
    assert_eq!(peer["started"], true);
    // The Trigger services, in rmw_cyclonedds's mapping: resume before the
    // start is refused; start, and the first fault's resume, are taken.
    let said_by = |v: &serde_json::Value| -> (bool, String) {
        assert!(v.is_array(), "the Trigger service did not answer: {v}");
        (v[0].as_bool().unwrap(), v[1].as_str().unwrap().to_string())
    };
    assert_eq!(
        said_by(&peer["early_resume"]),
        (false, "not started: send start first".into())
    );
    assert_eq!(said_by(&peer["start_service"]), (true, "started".into()));
    assert_eq!(
        said_by(&peer["faults"][0]["service"]),
        (true, "resumed".into())
    );

    // Each fault: reported, the path held, and resumed from where it held.
    let faults = peer["faults"].as_array().unwrap();
    let expect = [
        ("joint_name", format!("it has no '{}'", joints[2])),
        ("nan", format!("value for '{}' is NaN", joints[1])),
        ("truncated", "could not be decoded".to_string()),
        ("malformed", "could not be decoded".to_string()),
        ("silence", "joint state is stale".to_string()),
    ];
    assert_eq!(faults.len(), expect.len(), "{faults:?}");
    for (f, (kind, words)) in faults.iter().zip(&expect) {
        assert_eq!(f["kind"], *kind);
        assert_eq!(f["held"], true, "{kind}: no hold: {f}");
        let reason = f["reason"].as_str().unwrap();
        assert!(
            reason.contains(words.as_str()),
            "{kind}: '{reason}' lacks '{words}'"
        );
        assert_eq!(f["resumed"], true, "{kind}: did not resume: {f}");
        let held: Vec<f64> = f["l_held"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let (lo, hi) = held
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        assert!(
            hi - lo < 1e-12,
            "{kind}: the path moved while held: {held:?}"
        );
        // Resumed from where it held: within a few ticks of the path.
        let after = f["l_after"].as_f64().unwrap();
        assert!(
            (after - hi).abs() < 0.02,
            "{kind}: held at l = {hi}, resumed at {after}"
        );
    }
    let silence = faults[4]["after"].as_f64().unwrap();
    eprintln!(
        "silence: the node said it held {:.1} ms after the last joint state (stale_after {:.0} ms)",
        silence * 1e3,
        stale_after * 1e3
    );
    // Within stale_after, plus a tick of the node and a tick of the peer's listening.
    assert!(
        silence <= stale_after + 0.005,
        "held {silence} s after the silence began"
    );

    // The polish: the force over the pass interiors within 2 % of 1/α.
    let alpha = number(&scenario, "drc.law[0].alpha");
    let origin = scenario.get("path.origin").unwrap();
    let origin: Vec<f64> = origin
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_float().unwrap())
        .collect();
    let width = number(&scenario, "path.width");
    let spacing = number(&scenario, "path.spacing");
    let from = peer["polish_from"].as_f64().unwrap();
    let forces: Vec<(f64, f64)> = peer["forces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r[0].as_f64().unwrap(), r[1].as_f64().unwrap()))
        .collect();
    let mut interior = Vec::new();
    for (row, &(t, f)) in peer["states"].as_array().unwrap().iter().zip(&forces) {
        let x = row[3].as_array().unwrap();
        let (x, y) = (x[0].as_f64().unwrap(), x[1].as_f64().unwrap());
        let on_pass =
            ((y - origin[1]) / spacing - ((y - origin[1]) / spacing).round()).abs() < 1e-3;
        let inside = x > origin[0] + 0.2 * width && x < origin[0] + 0.8 * width;
        if t > from && on_pass && inside && row[2] == false {
            interior.push(f);
        }
    }
    assert!(interior.len() > 500, "{} interior samples", interior.len());
    let mean = interior.iter().sum::<f64>() / interior.len() as f64;
    eprintln!(
        "pass interiors: {} samples, mean force {mean:.3} N (1/α = {:.1} N)",
        interior.len(),
        1.0 / alpha
    );
    assert!(
        (mean * alpha - 1.0).abs() <= 0.02,
        "mean force {mean} N over the pass interiors, 1/α = {}",
        1.0 / alpha
    );

    // Latency on the wall clock, and the node's own work per tick.
    let mut lat: Vec<f64> = peer["latency"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    lat.sort_by(f64::total_cmp);
    let steps = peer["steps"].as_u64().unwrap();
    let unanswered = peer["unanswered"].as_u64().unwrap();
    eprintln!(
        "latency (joint state out → the tick's state back, wall clock, {} steps, {unanswered} unanswered): p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        steps,
        percentile(&lat, 0.5) * 1e3,
        percentile(&lat, 0.99) * 1e3,
        lat.last().unwrap() * 1e3
    );
    eprintln!(
        "node: {:?}; message in → command out p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; whole tick (the state sent too) p50 {:.1} µs, p99 {:.1} µs; {} missed deadlines",
        node_report.counts,
        node_report.command_p50 * 1e6,
        node_report.command_p99 * 1e6,
        node_report.command_max * 1e6,
        node_report.tick_p50 * 1e6,
        node_report.tick_p99 * 1e6,
        node_report.missed
    );
    // The faults' own messages are not answered (they are refused), and
    // the peer's silence is none of its steps; every other step is.
    assert!(
        (unanswered as f64) < 0.02 * steps as f64,
        "{unanswered} of {steps} steps unanswered"
    );
    let c = node_report.counts;
    assert!(c.refused >= 4, "{c:?}");
    assert!(c.updates > 8000, "{c:?}");
    check_session_log(&log_file, recording, &node_report);

    // The node's own record of its holds names every reason the peer saw.
    for (_, words) in &expect {
        assert!(
            node_report
                .holds
                .iter()
                .any(|h| h.reason.contains(words.as_str())),
            "the node's report lacks '{words}': {:?}",
            node_report.holds
        );
    }
}

/// The session's MCAP log, read back with the mcap crate: every message the
/// node took and sent, none dropped, each decoding as its type.
fn check_session_log(
    path: &std::path::Path,
    recording: Option<Result<delayref_ros2::node::Recording, delayref::mcap::McapError>>,
    report: &delayref_ros2::NodeReport,
) {
    use byteorder::LittleEndian;
    use delayref::ros2_msgs::{DrcState, Float64MultiArray, JointState, Text};
    let r = recording.expect("recording").expect("the log is written");
    let bytes = std::fs::read(path).unwrap();
    let _ = std::fs::remove_file(path);
    assert_eq!(r.dropped, 0, "{r:?}");
    let mut count = std::collections::BTreeMap::<String, u64>::new();
    let (mut last_state, mut texts, mut refused_names) = (None, Vec::new(), false);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        *count.entry(topic.clone()).or_default() += 1;
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(m.channel.message_encoding, "cdr");
        assert_eq!(schema.encoding, "ros2msg");
        let body = &m.data[4..];
        match schema.name.as_str() {
            "sensor_msgs/msg/JointState" => {
                let (js, _) = cdr_encoding::from_bytes::<JointState, LittleEndian>(body).unwrap();
                let stamp =
                    js.header.stamp.sec as u64 * 1_000_000_000 + js.header.stamp.nanosec as u64;
                assert_eq!(m.publish_time, stamp);
                refused_names |= js.name.iter().any(|n| n.ends_with("_x"));
            }
            "std_msgs/msg/Float64MultiArray" => {
                let (c, _) =
                    cdr_encoding::from_bytes::<Float64MultiArray, LittleEndian>(body).unwrap();
                assert_eq!(c.data.len(), 6);
                assert!(c.data.iter().all(|x| x.is_finite()));
            }
            "std_msgs/msg/String" => {
                texts.push(
                    cdr_encoding::from_bytes::<Text, LittleEndian>(body)
                        .unwrap()
                        .0
                        .data,
                );
            }
            "delayref_msgs/msg/DrcState" => {
                last_state = Some(
                    cdr_encoding::from_bytes::<DrcState, LittleEndian>(body)
                        .unwrap()
                        .0,
                );
            }
            _ => {}
        }
    }
    eprintln!("session log: {} bytes, {count:?}", bytes.len());
    assert_eq!(count.values().sum::<u64>(), r.messages);
    let c = report.counts;
    // The valid and the refused joint states (the truncated and malformed
    // ones never decoded, so there was nothing to log).
    assert_eq!(count["/joint_states"], c.joint_states);
    assert_eq!(count["/force_torque_sensor_broadcaster/wrench"], c.wrenches);
    assert_eq!(count["/delayref/state"], c.ticks);
    assert!(count["/forward_effort_controller/commands"] >= c.updates);
    assert!(refused_names, "the wrong joint name is in the log");
    assert!(
        texts.iter().filter(|t| *t == "resume").count() >= 4 && texts.contains(&"hold".to_string()),
        "{texts:?}"
    );
    let last = last_state.unwrap();
    assert!(
        last.held && last.hold_reason.contains("held by the operator"),
        "{last:?}"
    );
}
