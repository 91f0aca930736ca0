"""run.mcap read back with Foxglove's own readers (PyPI's mcap and
mcap-ros2-support, which decode the CDR by the schemas the file carries):
every channel's values are signals.csv's, exactly, at the recorded rate,
and the new columns they carry (orientations, the plan's pose, the
contacts' wrenches) are checked against the model's kinematics and the
contact's geometry."""

import csv
import json
import subprocess

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import delayref

from conftest import ROOT, delayref_binary


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    # float() reads Rust's shortest form back to the same double.
    return {name: np.array([float(r[i]) for r in rows[1:]]) for i, name in enumerate(rows[0])}


def read_mcap(path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        encodings = {c.topic: c.message_encoding for c in summary.channels.values()}
        messages = {}
        for _schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            messages.setdefault(channel.topic, []).append((message, msg))
        f.seek(0)
        metadata = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    return schemas, encodings, messages, metadata, summary.statistics


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def rotation(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def check_round_trip(run_dir, scenario, every):
    sig = read_csv(run_dir / "signals.csv")
    schemas, encodings, messages, metadata, stats = read_mcap(run_dir / "run.mcap")
    robot = scenario.robot()
    model = delayref.Model.from_urdf(robot["urdf"], lock=robot["locked"] or None)
    contacts = [c[2:] for c in sig if c.startswith("F_")]
    n = len(sig["t"])
    # At the recorded rate: one message per row on every channel, every
    # `every`-th control tick.
    assert n > 10
    period = robot["control_period"] or robot["dt"]
    assert np.allclose(np.diff(sig["t"]), every * period, rtol=0, atol=1e-12)
    want = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/delayref/tool_pose": "geometry_msgs/msg/PoseStamped",
        "/delayref/reference_pose": "geometry_msgs/msg/PoseStamped",
        "/delayref/planned_pose": "geometry_msgs/msg/PoseStamped",
        "/delayref/state": "delayref_msgs/msg/DrcState",
    }
    for c in contacts:
        want[f"/delayref/contacts/{c}/wrench"] = "geometry_msgs/msg/WrenchStamped"
    assert schemas == want
    assert set(encodings.values()) == {"cdr"}
    for topic in want:
        got = messages[topic]
        assert len(got) == n, topic
        ns = np.array([m.log_time for m, _ in got])
        assert np.array_equal(ns, np.round(sig["t"] * 1e9).astype(np.int64)), topic
        assert np.array_equal(ns, [stamp_ns(d.header) for _, d in got]), topic
        assert [m.sequence for m, _ in got] == list(range(n))
    assert set(stats.channel_message_counts.values()) == {n}

    col = lambda *names: np.stack([sig[c] for c in names], axis=1)  # noqa: E731
    msgs = lambda topic: [d for _, d in messages[topic]]  # noqa: E731
    nv = model.nv
    js = msgs("/joint_states")
    assert all(d.name == model.joint_names for d in js)
    assert np.array_equal([d.position for d in js], col(*[f"q{j}" for j in range(nv)]))
    assert np.array_equal([d.velocity for d in js], col(*[f"v{j}" for j in range(nv)]))
    assert np.array_equal([d.effort for d in js], col(*[f"tau{j}" for j in range(nv)]))

    def poses(topic):
        d = msgs(topic)
        assert {m.header.frame_id for m in d} == {"world"}
        p = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in d])
        o = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                       m.pose.orientation.w] for m in d])
        return p, o

    for topic, pos, quat in [
        ("/delayref/tool_pose", ["x_x", "x_y", "x_z"], ["x_qx", "x_qy", "x_qz", "x_qw"]),
        ("/delayref/reference_pose", ["xd_x", "xd_y", "xd_z"], ["xd_qx", "xd_qy", "xd_qz", "xd_qw"]),
        ("/delayref/planned_pose", ["xp_x", "xp_y", "xp_z"], ["xp_qx", "xp_qy", "xp_qz", "xp_qw"]),
    ]:
        p, o = poses(topic)
        assert np.array_equal(p, col(*pos)), topic
        assert np.array_equal(o, col(*quat)), topic
        assert np.allclose(np.linalg.norm(o, axis=1), 1.0, atol=1e-12) and (o[:, 3] >= 0).all()

    for c in contacts:
        d = msgs(f"/delayref/contacts/{c}/wrench")
        assert {m.header.frame_id for m in d} == {"world"}
        w = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                       m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in d])
        assert np.array_equal(w, col(*[f"{a}_{c}" for a in ("fx", "fy", "fz", "mx", "my", "mz")]))

    st = msgs("/delayref/state")
    summary_hold = (json.loads((run_dir / "summary.json").read_text()).get("safety") or {}).get("hold")
    assert all(m.contacts == contacts for m in st)
    for field, column in [("time", "t"), ("path_variable", "l"), ("delay", "T"),
                          ("delay_rate", "delay_rate"), ("ik_residual", "ik_residual")]:
        assert np.array_equal([getattr(m, field) for m in st], sig[column]), field
    assert np.array_equal([m.path_rate for m in st], 1.0 - sig["delay_rate"])
    assert np.array_equal([m.normal_force for m in st], col(*[f"F_{c}" for c in contacts]))
    assert np.array_equal([m.depth for m in st], col(*[f"depth_{c}" for c in contacts]))
    rp = np.array([[m.reference_pose.position.x, m.reference_pose.position.y,
                    m.reference_pose.position.z, m.reference_pose.orientation.x,
                    m.reference_pose.orientation.y, m.reference_pose.orientation.z,
                    m.reference_pose.orientation.w] for m in st])
    assert np.array_equal(rp, col("xd_x", "xd_y", "xd_z", "xd_qx", "xd_qy", "xd_qz", "xd_qw"))
    # Not in signals.csv, so not in the recording; no hold in these runs.
    assert all(len(m.contact_delay_rate) == 0 for m in st)
    assert summary_hold is None and not any(m.held or m.hold_reason for m in st)

    # The summary as metadata: every key of summary.json, its value as JSON.
    summary = json.loads((run_dir / "summary.json").read_text())
    assert {k: json.loads(v) for k, v in metadata["summary"].items()} == summary

    # The new columns against independent sources: the tool's pose is the
    # model's forward kinematics at the recorded q, and each contact's
    # moment is its force's about the world origin (so at right angles
    # to it), its force's normal part the recorded normal force.
    q = col(*[f"q{j}" for j in range(nv)])
    tool_p, tool_o = poses("/delayref/tool_pose")
    for k in range(0, n, max(1, n // 25)):
        placement = delayref.frame_placement(model, q[k], robot["tool"])
        assert np.allclose(rotation(tool_o[k]), placement[:3, :3], atol=1e-12)
        assert np.allclose(tool_p[k], placement[:3, 3], atol=1e-12)
    return sig


def test_delayref_run_mcap_is_signals_csv_exactly(tmp_path):
    every = 4
    out = tmp_path / "polish"
    subprocess.run(
        [str(delayref_binary()), "run", str(ROOT / "scenarios" / "polish_ur5e.toml"), "--mcap",
         "--out", str(out), "--set", "sim.duration=4.0", "--set", f"output.record_every={every}",
         "--set", "output.plots=false"],
        check=True, capture_output=True,
    )
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    sig = check_round_trip(out, s, every)
    # The table: normal +z, friction along it. The force's z part is the
    # normal force; its moment about the origin is at right angles to it.
    f = np.stack([sig["fx_table"], sig["fy_table"], sig["fz_table"]], axis=1)
    m = np.stack([sig["mx_table"], sig["my_table"], sig["mz_table"]], axis=1)
    touching = sig["F_table"] > 1.0
    assert touching.sum() > 100
    assert np.allclose(f[:, 2], sig["F_table"], rtol=1e-12, atol=1e-12)
    assert np.allclose(np.einsum("ij,ij->i", f, m), 0.0, atol=1e-9)
    # Directional delay along z: the reference keeps the plan's x and y
    # exactly, and in contact the plan is deeper than the reference (the
    # delayed motion along the normal is what holds the force).
    assert np.array_equal(sig["xd_x"], sig["xp_x"]) and np.array_equal(sig["xd_y"], sig["xp_y"])
    assert (sig["xp_z"][touching] < sig["xd_z"][touching]).mean() > 0.95


def test_run_result_writes_mcap_of_a_cell_with_several_contacts(tmp_path):
    # The peg: five contacts with laws, the scalar delay (the reference is
    # the plan at the delayed l), written from Python.
    s = delayref.Scenario.load(ROOT / "scenarios" / "peg_insert_panda.toml")
    s.set("sim.duration", 3.0)
    s.set("output.record_every", 5)
    s.set("output.plots", False)
    result = s.run()
    files = result.write(tmp_path, mcap=True)
    assert str(tmp_path / "run.mcap") in files
    sig = check_round_trip(tmp_path, s, 5)
    assert len([c for c in sig if c.startswith("F_")]) >= 5
    # Before any delay the plan and the reference agree; once delayed, the
    # reference lags the plan.
    early = sig["T"] == 0.0
    assert early.any() and np.array_equal(sig["xp_z"][early], sig["xd_z"][early])
    # The same record from RunResult.write_mcap, byte for byte.
    other = tmp_path / "again.mcap"
    assert result.write_mcap(other) == str(other)
    assert other.read_bytes() == (tmp_path / "run.mcap").read_bytes()


def test_mcap_leaves_out_what_the_record_does_not_keep(tmp_path):
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("sim.duration", 0.5)
    s.set("output.signals", ["q", "v", "tau", "F"])
    s.run().write_mcap(tmp_path / "thin.mcap")
    schemas, _, messages, _, _ = read_mcap(tmp_path / "thin.mcap")
    assert list(schemas) == ["/joint_states"]
    assert len(messages["/joint_states"]) == 501
    with pytest.raises(OSError, match="no_such_dir"):
        s.run().write_mcap(tmp_path / "no_such_dir" / "x.mcap")
