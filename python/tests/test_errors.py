"""Bad input of every kind reaches a typed Python error, never a crash."""

import math

import numpy as np
import pytest

import delayref
from conftest import ROOT


def test_the_library_errors_are_value_errors():
    for e in (delayref.ModelError, delayref.ScenarioError, delayref.ControlError):
        assert issubclass(e, ValueError)
    assert issubclass(delayref.SimulationError, RuntimeError)


def test_bad_urdfs_and_names(shared, tmp_path):
    with pytest.raises(delayref.ModelError, match="nope.urdf"):
        delayref.Model.from_urdf(tmp_path / "nope.urdf")
    with pytest.raises(delayref.ModelError):
        delayref.Model.from_urdf_string("<robot name='x'><link name='a'/><joint/></robot>")
    with pytest.raises(delayref.ModelError, match="panda_joint99"):
        delayref.Model.from_urdf(shared / "robots" / "panda.urdf", lock={"panda_joint99": 0.0})
    with pytest.raises(delayref.ModelError, match="finite"):
        delayref.Model.from_urdf(shared / "robots" / "panda.urdf", lock={"panda_joint1": math.nan})
    m = delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf")
    with pytest.raises(delayref.ModelError, match="tool9"):
        delayref.frame_jacobian(m, np.zeros(6), "tool9")


def test_wrong_lengths_name_the_argument(shared):
    m = delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf")
    with pytest.raises(ValueError, match="v has length 5, expected 6"):
        delayref.rnea(m, np.zeros(6), np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="tau has length 7, expected 6"):
        delayref.aba(m, np.zeros(6), np.zeros(6), np.zeros(7))
    with pytest.raises(ValueError, match="point has length 2, expected 3"):
        delayref.point_jacobian(m, np.zeros(6), "tool0", [0.0, 0.0])
    with pytest.raises((ValueError, TypeError)):
        delayref.crba(m, np.zeros((2, 3)))
    with pytest.raises((ValueError, TypeError)):
        delayref.crba(m, ["a"] * 6)


def test_scenario_errors_keep_file_line_field_reason(tmp_path):
    text = (ROOT / "scenarios" / "polish_ur5e.toml").read_text().replace(
        "stiffness = 10000.0", "stiffness = -1.0")
    s = delayref.Scenario.from_toml(text, ROOT / "scenarios")
    with pytest.raises(delayref.ScenarioError, match=r"\.toml:\d+: environment\[0\]\.stiffness: -1 must be finite"):
        s.run()
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    with pytest.raises(delayref.ScenarioError, match=r"drc\.law\[0\]\.alfa.*unknown field"):
        s.set("drc.law[0].alfa", 0.2)
    with pytest.raises(delayref.ScenarioError, match="invalid type"):
        s.set("environment[0].stiffness", "stiff")
    # A non-finite float is refused by the entry's own path, and the
    # scenario is left as it was.
    with pytest.raises(delayref.ScenarioError, match=r"environment\[0\]\.position\[1\]: NaN must be finite"):
        s.set("environment[0].position[1]", math.nan)
    with pytest.raises(delayref.ScenarioError, match=r"inner\.kd\[0\]: -inf must be finite"):
        s.set("inner.kd", [-math.inf] + [100.0] * 5)
    assert all(math.isfinite(x) for x in s.get("environment[0].position"))
    # A value out of the owner's range names its entry when the cell is built.
    s.set("inner.kp", [4000.0, 4000.0, -1.0, 100.0, 100.0, 100.0])
    with pytest.raises(delayref.ScenarioError, match=r"inner\.kp\[2\]: kp = -1 must be finite and non-negative"):
        s.run()
    with pytest.raises(ValueError, match="cannot set a field"):
        s.set("environment[0].stiffness", {"a": 1})
    with pytest.raises(delayref.ScenarioError, match="cannot read scenario"):
        delayref.Scenario.load(tmp_path / "missing.toml")
    with pytest.raises(delayref.ScenarioError, match="TOML parse error|expected"):
        delayref.Scenario.from_toml("[robot\n")


def test_controller_inputs():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    c = s.controller()
    q0 = s.get("robot.initial_q")
    c.reset(q0)
    good = c.step(0.0, q0, np.zeros(6), {"table": 0.0})
    with pytest.raises(ValueError, match="q has length 5, expected 6"):
        c.step(0.001, q0[:5], np.zeros(6))
    with pytest.raises(ValueError, match=r"no contact named 'tabel' \(contacts: table, shoulder_link/table, "):
        c.step(0.001, q0, np.zeros(6), {"tabel": 1.0})
    with pytest.raises(ValueError, match="must be a number"):
        c.step(0.001, q0, np.zeros(6), {"table": "x"})
    with pytest.raises(ValueError, match="dt"):
        c.step(0.001, q0, np.zeros(6), dt=-1.0)
    delay = c.delay
    for bad in ({"v": [math.nan] + [0.0] * 5}, {"forces": {"table": math.inf}}, {"t": math.nan}):
        args = {"t": 0.001, "q": q0, "v": np.zeros(6), "forces": {"table": 1.0}} | bad
        with pytest.raises(delayref.ControlError) as e:
            c.step(**args)
        assert np.array_equal(e.value.safe_torque, good), "the last valid torque is held"
        assert c.delay == delay, "the states do not move on a bad input"
    # The next good step goes on.
    tau = c.step(0.001, q0, np.zeros(6), {"table": 5.0})
    assert np.all(np.isfinite(tau)) and c.delay > delay
    with pytest.raises(ValueError):
        c.reset(q0, t=math.nan)


def test_simulator_inputs():
    s = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    sim = s.simulator()
    with pytest.raises(ValueError, match="tau has length 2, expected 1"):
        sim.step([0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        sim.step([math.nan])
    sim.step([1.0])
    assert sim.t == pytest.approx(sim.control_period)
    sim.reset()
    assert sim.t == 0.0 and sim.q[0] == 0.0
    cont = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    cont.set("sim.control_period", "continuous")
    with pytest.raises(delayref.ScenarioError, match="continuous"):
        cont.simulator()


def test_a_diverging_run_is_a_simulation_error():
    s = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    s.set("inner.kp", 1e12)
    # The plant's joint stops (the rail's ±10 m) hold the runaway cart, and
    # the summary says so; without them the run diverges.
    stops = s.run().summary["joint_stops"]
    assert stops["slide"]["hits"] >= 1, stops
    s.set("plant.joint_stops", False)
    with pytest.raises(delayref.SimulationError, match="diverged"):
        s.run()


def test_stability_arguments():
    s = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    with pytest.raises(ValueError, match="alpha_range"):
        s.stability(alpha_range=(2.0, 1.0))
    with pytest.raises(ValueError, match="at"):
        s.stability(at=-1.0)
    with pytest.raises(delayref.ScenarioError, match="before the requested time"):
        s.stability(at=1000.0)
