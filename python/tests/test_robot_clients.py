"""The robot-client examples with --simulate (their loops as written for
ur_rtde and pylibfranka, against delayref.SimulatedRobot), and the Python
side of the sensor and robot API: step with a wrench, SimulatedRobot,
identify_payload."""

import importlib.util

import numpy as np
import pytest

import delayref

from conftest import ROOT


def example(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "python" / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ur_rtde_polish_settles_at_one_over_alpha_through_servoj():
    r = example("ur_rtde_polish").main(["--simulate"])
    assert r["ended"] == "done"
    log = r["log"]
    assert len(log["t"]) == 6000, "12 s at 500 Hz"
    late = log["force"][log["t"] > 9.0]
    # The TCP force along z is the press (noise σ 0.3 N on each reading).
    assert abs(late.mean() - 10.0) < 0.3, late.mean()
    assert r["safety"]["hold"] is None
    assert r["safety"]["stream"]["joint_limit"] == 0


def test_ur_rtde_polish_ends_at_a_protective_stop():
    r = example("ur_rtde_polish").main(["--simulate", "--protective-stop-at", "3.0", "--seconds", "5"])
    assert r["ended"].startswith("protective stop at t = 3.00")
    assert abs(len(r["log"]["t"]) - 1500) <= 1, "the loop ends at the stop, 3 s of 5"


def test_franka_press_settles_within_the_torque_rate_limit():
    r = example("franka_press").main(["--simulate"])
    assert r["ended"] == "done"
    true_force = np.array(r["arm"].true_force)
    assert abs(true_force[-500:].mean() - 10.0) < 0.5, true_force[-500:].mean()
    assert r["log"]["tau_rate"].max() <= 1000.0 * (1 + 1e-9)
    assert r["safety"]["hold"] is None


def test_franka_press_with_delayrefs_own_observer_on_tau_j_settles_too():
    r = example("franka_press").main(["--simulate", "--force", "observer"])
    assert r["ended"] == "done"
    true_force = np.array(r["arm"].true_force)
    assert abs(true_force[-500:].mean() - 10.0) < 0.5, true_force[-500:].mean()
    # The law saw the observer's force, not Franka's: its mean is 1/α too.
    assert abs(r["log"]["force"][-500:].mean() - 10.0) < 0.5
    assert r["log"]["tau_rate"].max() <= 1000.0 * (1 + 1e-9)
    assert r["safety"]["hold"] is None and r["safety"]["tare_done"]


def test_franka_press_ends_at_a_reflex():
    r = example("franka_press").main(["--simulate", "--reflex-at", "1.0", "--seconds", "3"])
    assert r["ended"].startswith("stopped by the robot: cartesian_reflex")
    assert len(r["log"]["t"]) == 1000


def sensed_polish():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("sensor.bias", "[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]")
    s.set("drc.sensor.lowpass", "0")
    return s


def test_step_takes_a_wrench_in_place_of_forces():
    s = sensed_polish()
    c = s.controller()
    q = np.array(s.robot()["initial_q"])
    v = np.zeros(6)
    # tool0 points down: a reading of −8 N along its z is an 8 N press.
    c.step(0.0, q, v, wrench=[0.0, 0.0, -8.0, 0.0, 0.0, 0.0])
    assert c.signals()["delay_rate"] == pytest.approx(0.8, abs=1e-3)
    with pytest.raises(ValueError, match="wrench"):
        c.step(0.001, q, v, wrench=[0.0, 0.0, 1.0])
    with pytest.raises(delayref.ControlError, match="wrench"):
        c.step(0.002, q, v, wrench=[0.0, 0.0, float("nan"), 0.0, 0.0, 0.0])
    # No reading at all: the watchdog holds the path, and says why.
    c2 = s.controller()
    c2.step(0.0, q, v)
    hold = c2.safety()["hold"]
    assert hold["trigger"]["trigger"] == "stale_force" and "no force reading" in hold["reason"]


def test_simulated_robot_reads_its_sensor_and_takes_commands():
    s = sensed_polish()
    robot = s.simulated_robot()
    assert robot.command_kind == "torque"
    first = robot.read(0.0)
    # The bias is the only reading at rest without a tool mass.
    assert np.allclose(first["wrench"], [0.0, 0.0, 3.0, 0.0, 0.0, 0.0], atol=1e-12)
    c = s.controller()
    # Every contact's exact force, the other links' with the tool's.
    assert list(first["forces"]) == c.contact_names and c.contact_names[0] == "table"
    assert all(f == 0.0 for f in first["forces"].values())
    for k in range(50):
        state = robot.read(k * 1e-3)
        robot.write(c.step(k * 1e-3, state["q"], state["v"], wrench=state["wrench"]))
    assert robot.time == pytest.approx(0.049)
    with pytest.raises(ValueError, match="command"):
        robot.write([0.0])


def test_identify_payload_recovers_the_tool_and_the_bias():
    rng = np.random.default_rng(0)
    mass, com, bias = 0.8, np.array([0.01, -0.02, 0.06]), np.array([0.5, -0.3, 1.2, 0.02, 0.01, -0.03])
    g = np.array([0.0, 0.0, -9.81])
    rotations, wrenches = [], []
    for _ in range(6):
        a, b, c = rng.uniform(-np.pi, np.pi, 3)
        rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
        rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
        r = rz @ ry @ rx
        f = r.T @ g * mass
        rotations.append(r.tolist())
        wrenches.append(list(np.concatenate([f, np.cross(com, f)]) + bias))
    found = delayref.identify_payload(rotations, wrenches)
    assert found["mass"] == pytest.approx(mass, rel=1e-9)
    assert np.allclose(found["com"], com, atol=1e-9)
    assert np.allclose(found["bias"], bias, atol=1e-9)
    with pytest.raises(ValueError, match="at least 3"):
        delayref.identify_payload(rotations[:2], wrenches[:2])


def test_mujoco_cosimulation_refuses_what_its_plant_does_not_model():
    import delayref.mujoco as dm

    servo = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e_servo.toml")
    with pytest.raises(ValueError, match=r"plant\.servo = .*position-controlled arm's servo"):
        dm.cosimulate(servo, duration=0.01)
    with pytest.raises(ValueError, match=r"drc\.sensor = .*wrist sensor"):
        dm.cosimulate(sensed_polish(), duration=0.01)
