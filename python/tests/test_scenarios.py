"""Scenarios from Python: the same summaries as the command line, the
controller stepped against the simulator reproduces a run bit for bit,
the 1-DOF rig's delay rate, pickling and overrides."""

import json
import pickle
import subprocess

import numpy as np
import pytest

import delayref
from conftest import ROOT, SCENARIOS, delayref_binary

# The QP's solve times are wall-clock measurements, not results.
TIMING = {"median_us", "p99_us", "max_us"}


def without_timing(summary):
    s = dict(summary)
    if "qp" in s:
        s["qp"] = {k: v for k, v in s["qp"].items() if k not in TIMING}
    return s


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_run_summary_equals_the_command_line(path, tmp_path):
    subprocess.run(
        [str(delayref_binary()), "run", str(path), "--out", str(tmp_path), "--set", "output.plots=false"],
        check=True,
        capture_output=True,
    )
    cli = json.loads((tmp_path / "summary.json").read_text())
    py = delayref.Scenario.load(path).run().summary
    assert set(py) == set(cli)
    assert without_timing(py) == without_timing(cli)


def python_loop(scenario):
    """The scenario's controller against its plant, stepped from Python (with
    the plant's measured joint torques, for a scenario that estimates its force)."""
    sim, ctrl = scenario.simulator(), scenario.controller()
    ctrl.reset(sim.q, t=0.0)
    ticks = round(scenario.get("sim.duration") / sim.control_period)
    rows = {"t": [], "q0": [], "v0": [], "tau0": [], "l": [], "T": []}

    def record(tau):
        s = ctrl.signals()
        for k, x in (("t", sim.t), ("q0", sim.q[0]), ("v0", sim.v[0]), ("tau0", tau[0]),
                     ("l", s["path_variable"]), ("T", s["delay"])):
            rows[k].append(x)

    def tick():
        return ctrl.step(sim.t, sim.q, sim.v, sim.contact_forces(), tau_measured=sim.measured_torques())

    tau = tick()
    record(tau)
    for _ in range(ticks):
        sim.step(tau)
        tau = tick()
        record(tau)
    return {k: np.array(v) for k, v in rows.items()}, sim


@pytest.mark.parametrize(
    "name", ["polish_ur5e", "peg_insert_panda", "heavy_fast_panda", "paper_sdof", "polish_panda_sensorless"]
)
def test_controller_against_simulator_reproduces_run_bit_for_bit(name):
    s = delayref.Scenario.load(ROOT / "scenarios" / f"{name}.toml")
    ours, sim = python_loop(s)
    ref = s.run().signals
    for k, v in ours.items():
        assert v.shape == ref[k].shape, k
        assert np.array_equal(v, ref[k]), f"{name}: {k} differs (max {np.max(np.abs(v - ref[k]))})"
    nv = len(sim.joint_names)
    assert np.array_equal(sim.q, [ref[f"q{j}"][-1] for j in range(nv)])


def test_a_nan_measured_torque_holds_the_estimating_controller_with_its_reason():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_panda_sensorless.toml")
    sim, ctrl = s.simulator(), s.controller()
    ctrl.reset(sim.q, t=0.0)
    assert sim.measured_torques() is not None and len(sim.measured_torques()) == 7
    tau = ctrl.step(sim.t, sim.q, sim.v, tau_measured=sim.measured_torques())
    for _ in range(20):
        sim.step(tau)
        measured = sim.measured_torques()
        measured[4] = float("nan")
        tau = ctrl.step(sim.t, sim.q, sim.v, tau_measured=measured)
    assert np.all(np.isfinite(tau))
    hold = ctrl.safety()["hold"]
    assert hold["trigger"]["trigger"] == "bad_torque" and hold["trigger"]["joint"] == 4, hold
    assert "joint 4" in hold["reason"]
    # No reading at all holds it too.
    ctrl.reset(sim.q, t=sim.t)
    ctrl.step(sim.t, sim.q, sim.v)
    assert ctrl.safety()["hold"]["trigger"]["trigger"] == "stale_force"


def test_the_one_dof_rig_delays_at_alpha_times_force():
    s = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    alpha = s.get("drc.law[0].alpha")
    ctrl = s.controller()
    # The tool's contact and the cart's box (every moving link touches).
    assert ctrl.contact_names == ["surface", "cart/surface"] and ctrl.nv == 1
    ctrl.reset([0.0])
    dt = ctrl.control_period
    t = 3.0
    for force in [0.0, 0.5, 1.0, 2.0]:
        before = ctrl.delay
        ctrl.step(t, [0.0], [0.0], {"surface": force})
        assert ctrl.signals()["delay_rate"] == pytest.approx(alpha * force, abs=1e-15)
        assert ctrl.delay - before == pytest.approx(alpha * force * dt, rel=1e-12, abs=1e-18)
        t += dt
    # No force, no delay: l = t − T.
    s2 = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    c2 = s2.controller()
    c2.step(1.0, [0.0], [0.0])
    assert c2.delay == 0.0 and c2.path_variable == 1.0


def test_a_scenario_pickles_with_its_overrides():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("drc.law[0].alpha", 0.2)
    s.set("environment[0].stiffness", 3e4)
    s.unset("drc.approach")
    s.set("drc.rate_filter", 20.0)  # "auto" needs the approach
    back = pickle.loads(pickle.dumps(s))
    assert back.overrides == s.overrides == [
        ("drc.law[0].alpha", "0.2"),
        ("environment[0].stiffness", "30000.0"),
        ("drc.approach", None),
        ("drc.rate_filter", "20.0"),
    ]
    # The unset is replayed too: the copy has no approach.
    assert back.get("drc.approach") is None and back.get("drc.law[0].alpha") == 0.2
    a, b = s.run().summary, back.run().summary
    assert without_timing(a) == without_timing(b)
    assert a["contacts"]["table"]["steady_normal_force"] == pytest.approx(5.0, abs=0.15)


def test_set_and_get_take_python_values():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("environment[0].position", np.array([-0.49, -0.175, 0.381]))
    s.set("sim.integrator", "rk4")
    s.set("output.record_every", 10)
    s.set("output.plots", False)
    assert s.get("environment[0].position") == [-0.49, -0.175, 0.381]
    assert s.get("sim.integrator") == "rk4"
    assert s.get("output.record_every") == 10 and s.get("output.plots") is False
    assert s.get("qp.max_iter") is None
    r = s.run()
    assert len(r.signals["t"]) == 1601  # 16 s every 10 ms, both ends


def test_run_writes_the_same_files_as_the_command_line(tmp_path):
    s = delayref.Scenario.load(ROOT / "scenarios" / "peg_insert_panda.toml")
    files = s.run().write(tmp_path)
    names = sorted(p.split("/")[-1] for p in files)
    assert names == sorted(["signals.csv", "summary.json", "ee_position.png", "path_variable.png",
                            "contact_forces.png", "joint_torques.png", "scenario.toml"])
    header = (tmp_path / "signals.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "F_hole_bottom" in header
    # The resolved scenario is the command line's, and builds alone.
    resolved = delayref.Scenario.load(tmp_path / "scenario.toml")
    assert resolved.get("drc.law[0].alpha") == s.get("drc.law[0].alpha")
    assert (tmp_path / "scenario.toml").read_text() == s.resolved_toml()


def test_stability_is_the_command_lines_dict():
    s = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    path = str(ROOT / "scenarios" / "paper_sdof.toml")
    j = s.stability(continuous=True)
    cli = json.loads(subprocess.run(
        [str(delayref_binary()), "stability", path, "--continuous", "--json"],
        check=True, capture_output=True).stdout)
    assert j == cli
    assert j["alpha_max"] is None and j["alpha_range"] == [0.01, 100.0]
    sampled = s.stability()
    cli = json.loads(subprocess.run(
        [str(delayref_binary()), "stability", path, "--json"], check=True, capture_output=True).stdout)
    assert sampled == cli
    assert sampled["analysis"] == "sampled" and sampled["points"][0]["operating_point"]["kind"] == "at_rest"


def test_check_is_the_command_lines_dict_and_its_exit_status():
    path = str(ROOT / "scenarios" / "polish_ur5e.toml")
    s = delayref.Scenario.load(path)
    ok = s.check()
    assert ok["violations"] == [] and ok["samples"] == len(ok["margins"]) > 100
    cli = subprocess.run([str(delayref_binary()), "check", path, "--json"], capture_output=True)
    assert cli.returncode == 0 and json.loads(cli.stdout) == ok
    # A sixth of the effort limits: the wrists' torques exceed them.
    effort = [25.0, 25.0, 25.0, 4.667, 4.667, 4.667]
    s.set("limits.effort", effort)
    bad = s.check()
    assert [v["finding"]["kind"] for v in bad["violations"]] == ["torque"]
    v = bad["violations"][0]
    assert v["finding"]["torque"] > v["finding"]["limit"] and v["pose"] == "planned" and len(v["q"]) == 6
    cli = subprocess.run(
        [str(delayref_binary()), "check", path, "--json", "--set", f"limits.effort={effort}"],
        capture_output=True)
    assert cli.returncode == 1 and json.loads(cli.stdout) == bad
    # `run` refuses the plan, unless told not to check.
    run = subprocess.run(
        [str(delayref_binary()), "run", path, "--set", f"limits.effort={effort}", "--set", "sim.duration=0.05",
         "--set", "output.plots=false", "--out", str(ROOT / "target" / "check_refused")],
        capture_output=True, text=True)
    assert run.returncode == 1 and "torque" in run.stderr and "--no-check" in run.stderr
    run = subprocess.run(
        [str(delayref_binary()), "run", path, "--no-check", "--set", f"limits.effort={effort}",
         "--set", "sim.duration=0.05", "--set", "output.plots=false", "--out", str(ROOT / "target" / "check_refused")],
        capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_output_signals_keep_only_their_groups():
    """`output.signals` from Python: the result's signals are `t` and the
    listed groups' columns, with the values of a full run, and a group
    listed twice is refused at its index."""
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("sim.duration", 1.0)
    full = s.run().signals
    s.set("output.signals", ["tau", "F"])
    thin = s.run().signals
    assert list(thin) == ["t"] + [f"tau{j}" for j in range(6)] + ["F_table"]
    for name, values in thin.items():
        np.testing.assert_array_equal(values, full[name])
    s.set("output.signals", ["tau", "tau"])
    with pytest.raises(delayref.ScenarioError, match=r"output\.signals\[1\]: 'tau' is listed twice"):
        s.run()
