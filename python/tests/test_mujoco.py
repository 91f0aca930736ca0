"""delayref against MuJoCo (the pinned version): the model MuJoCo builds is
delayref's, the passive swing agrees, the stiffness mapping gives the
scenario's N/m, and the DRC regulates 1/α on a frictionless table.
The chatter on a stiff, frictional table without the rate filter, and its
removal by the polishing scenario's rate filter, are asserted for every
case of docs/validation.md's table."""

import pathlib

import numpy as np
import pytest

import mujoco  # a hard requirement of the test environment (scripts/test.sh installs it)

import delayref
import delayref.mujoco as dm
from conftest import ROOT


def polishing(sets=()):
    """polish_ur5e.toml as it was before issue 21 (no [drc.approach], the
    20 Hz rate filter, 12 s): the loop these tests and docs/validation.md's
    figures are about."""
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.unset("drc.approach")
    s.set("drc.rate_filter", 20.0)
    s.set("sim.duration", 12.0)
    for k, v in dict(sets).items():
        s.set(k, v)
    return s


def test_the_committed_polishing_does_not_chatter_under_mujoco_even_unfiltered():
    """polish_ur5e.toml as committed ([drc.approach], rate_filter "auto"),
    μ = 0.3: after the touch the regulated reference moves at most G per
    newton of force error, so the loop that chatters unfiltered above
    (test_polishing_with_friction_chatters_without_the_rate_filter_under_mujoco)
    does not, with or without the filter, and holds 1/α."""
    for rate_filter in ("auto", 0.0):
        s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
        s.set("drc.rate_filter", rate_filter)
        f = dm.cosimulate(s).signals["F_table"]
        chatter, mean = _chatter(f, 0.1)
        assert chatter < 0.02, f"{rate_filter}: chatter {chatter:.4f}"
        assert abs(mean - 1.0) < 0.01, f"{rate_filter}: {mean:.4f} × 1/α"


def test_the_pinned_mujoco_is_installed():
    assert mujoco.__version__ == dm.MUJOCO_VERSION


def test_mujocos_model_is_delayrefs():
    s = polishing()
    plant = dm.build(s)
    model = delayref.Model.from_urdf(ROOT / "robots" / "ur5e.urdf")
    assert plant.joint_names == model.joint_names
    rng = np.random.default_rng(3)
    m_full = np.zeros((plant.model.nv, plant.model.nv))
    for _ in range(5):
        q, v, tau = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
        plant.set_state(q, v)
        mujoco.mj_fullM(plant.model, plant.data, m_full)
        assert np.allclose(m_full[np.ix_(plant.dof, plant.dof)], delayref.crba(model, q), atol=1e-12)
        assert np.allclose(plant.data.qfrc_bias[plant.dof], delayref.nonlinear_effects(model, q, v), atol=1e-10)
    # Every link's geoms can touch the table (contact_links = "all", the
    # default), the tool's sphere among them; with "tool" only the sphere.
    env = [g for g in plant.objects]
    colliding = [g for g in range(plant.model.ngeom) if plant.model.geom_contype[g] and g not in env]
    bodies = {mujoco.mj_id2name(plant.model, mujoco.mjtObj.mjOBJ_BODY, plant.model.geom_bodyid[g]) for g in colliding}
    assert {"shoulder_link", "forearm_link", "wrist_3_link"} <= bodies, bodies
    assert plant.tool_body in {plant.model.geom_bodyid[g] for g in colliding}
    s.set("robot.contact_links", "tool")
    plant = dm.build(s)
    colliding = [g for g in range(plant.model.ngeom) if plant.model.geom_contype[g] and g not in plant.objects]
    assert len(colliding) == 1 and plant.model.geom_size[colliding[0]][0] == pytest.approx(0.02)


def test_the_passive_swing_agrees_until_mujoco_meets_a_joint_range():
    # No control, gravity only, RK4 at 0.1 ms in both engines, table out of the way.
    s = polishing({"sim.dt": 1e-4, "sim.control_period": 1e-4, "sim.integrator": "rk4"})
    s.set("environment[0].active", [100.0, 200.0])
    s.set("robot.initial_q", [0.3, -1.2, 1.0, -1.0, -1.2, 0.4])
    sim, plant = s.simulator(), dm.build(s)
    worst = 0.0
    for _ in range(8000):
        sim.step(np.zeros(6))
        plant.step()
        worst = max(worst, np.abs(sim.q - plant.q).max())
    assert worst < 1e-10, f"largest joint-angle difference over 0.8 s: {worst:.2e} rad"


def test_the_stiffness_mapping_gives_newtons_per_metre():
    s = polishing({"environment[0].friction": 0.0})
    ratio = dm.stiffness_check(s)
    assert abs(ratio - 1.0) < 0.05, f"penetration / (F/k) = {ratio:.4f}"


@pytest.mark.parametrize("alpha", [0.1, 0.05])
def test_polishing_a_frictionless_table_settles_at_one_over_alpha(alpha):
    s = polishing({"environment[0].friction": 0.0})
    s.set("drc.law[0].alpha", alpha)
    r = dm.cosimulate(s)
    f = r.signals["F_table"]
    touching = np.flatnonzero(f > 0)
    assert len(touching) * 0.001 > 9.0, "in contact for the whole raster"
    late = f[touching[len(touching) // 2:]]
    assert abs(late.mean() * alpha - 1.0) < 0.03, f"mean {late.mean():.4f} N, 1/α = {1 / alpha} N"
    # The passes keep their planned speed: the tool's path along the passes
    # is delayref's own simulator's, to a millimetre.
    own = s.run().signals
    assert np.abs(r.signals["x_x"] - own["x_x"]).max() < 1e-3
    assert np.abs(r.signals["x_y"] - own["x_y"]).max() < 1e-3


def test_the_peg_settles_where_the_delay_rates_sum_to_one():
    s = delayref.Scenario.load(ROOT / "scenarios" / "peg_insert_panda.toml")
    r = dm.cosimulate(s)
    laws, i = {}, 0
    while s.get(f"drc.law[{i}].contact") is not None:
        laws[s.get(f"drc.law[{i}].contact")] = s.get(f"drc.law[{i}].alpha")
        i += 1
    total = sum(alpha * r.signals[f"F_{c}"][-1] for c, alpha in laws.items())
    assert abs(total - 1.0) < 0.03, f"Σ α F = {total:.4f}"


def test_the_heavy_panda_keeps_its_torque_limits_under_mujoco():
    s = delayref.Scenario.load(ROOT / "scenarios" / "heavy_fast_panda.toml")
    robot = s.robot()
    r, own = dm.cosimulate(s), s.run()
    limits = np.asarray(robot["effort_limits"])
    for j, lim in enumerate(limits):
        assert np.abs(r.signals[f"tau{j}"]).max() <= lim + 1e-9, f"joint {j}"

    ours, theirs = own.summary, r.summary
    assert ours["completion_time"] is not None and theirs["completion_time"] is not None
    assert abs(theirs["completion_time"] - ours["completion_time"]) <= 0.1 * ours["completion_time"]
    # The co-simulation's path error (NumPy) against delayref's (Rust), both
    # computed from the same 2001 path points.
    assert theirs["max_path_error"] <= 2.0 * ours["max_path_error"]


def _chatter(f, alpha):
    """RMS of the tick-to-tick force change over the last half of the
    contact, relative to 1/α, and the mean there relative to 1/α."""
    touching = np.flatnonzero(f > 0)
    late = f[touching[len(touching) // 2]: touching[-1] + 1]
    return np.sqrt(np.mean(np.diff(late) ** 2)) * alpha, late.mean() * alpha


def _arc(x, y):
    return np.sum(np.hypot(np.diff(x), np.diff(y)))


def test_polishing_with_friction_chatters_without_the_rate_filter_under_mujoco():
    s = polishing({"drc.rate_filter": 0.0})  # μ = 0.3, α = 0.1, unfiltered
    raw = dm.cosimulate(s).signals["F_table"]
    chatter, _ = _chatter(raw, 0.1)
    assert chatter > 1.0, f"unfiltered, the loop chatters against MuJoCo's table ({chatter:.3f})"
    sig = dm.cosimulate(polishing()).signals  # the scenario: rate filter 20 Hz
    chatter, mean = _chatter(sig["F_table"], 0.1)
    assert chatter < 0.02 and abs(mean - 1.0) < 0.03, f"chatter {chatter:.4f}, mean {mean:.4f} × 1/α"
    # Tangential progress while in contact: the tool's arc length across
    # the table against the reference's, within 5 %.
    on = sig["F_table"] > 0
    tool = _arc(sig["x_x"][on], sig["x_y"][on])
    plan = _arc(sig["xd_x"][on], sig["xd_y"][on])
    assert abs(tool / plan - 1.0) < 0.05, f"{tool:.4f} m against {plan:.4f} m"


def press_scenario(alpha):
    """The UR5e pressing straight down into the table (μ = 0.3), 2 cm/s."""
    robots = (ROOT / "robots").as_posix()
    text = f"""
[robot]
urdf = "{robots}/ur5e.urdf"
tool = "tool0"
initial_q = [0.0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0.0]

[[environment]]
name = "table"
shape = {{ type = "plane", normal = [0.0, 0.0, 1.0] }}
position = [0.0, 0.0, 0.4579]
stiffness = 10000.0
damping = 50.0
friction = 0.3

[path]
type = "line"
start = "tool"
end = [-0.4919, -0.1333, 0.4079]
timing = {{ type = "constant", duration = 4.0 }}

[drc]
rate_filter = 20.0
[[drc.law]]
contact = "table"
type = "linear"
alpha = {alpha}

[inner]
type = "osc"
kp = 1600.0
kd = 80.0

[sim]
duration = 6.0
"""
    return delayref.Scenario.from_toml(text)


@pytest.mark.parametrize("force", [5.0, 20.0])
def test_a_press_settles_at_one_over_alpha_under_mujoco(force):
    s = press_scenario(1.0 / force)
    sig = dm.cosimulate(s).signals
    f, t = sig["F_table"], sig["t"]
    steady = f[t >= 5.0].mean()
    assert abs(steady / force - 1.0) < 0.02, f"{steady:.4f} N for 1/α = {force} N"
    own = s.run().signals
    assert abs(own["F_table"][own["t"] >= 5.0].mean() / force - 1.0) < 0.02


def test_the_example_writes_what_delayref_run_writes(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "mj"
    subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "mujoco_cosim.py"),
         str(ROOT / "scenarios" / "peg_insert_panda.toml"), "--out", str(out)],
        check=True, capture_output=True,
    )
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["signals.csv", "summary.json", "model.xml", "ee_position.png",
                            "path_variable.png", "contact_forces.png", "joint_torques.png",
                            "scenario.toml"])
    own = delayref.Scenario.load(ROOT / "scenarios" / "peg_insert_panda.toml").run()
    own.write(tmp_path / "own")
    header = lambda p: (p / "signals.csv").read_text().splitlines()[0].split(",")  # noqa: E731
    # MuJoCo's record leaves out the groups only delayref's own simulator
    # records (the orientations, the plan's pose, the contacts' wrenches).
    own_only = ("x_q", "xd_q", "xp_", "fx_", "fy_", "fz_", "mx_", "my_", "mz_")
    assert header(out) == [c for c in header(tmp_path / "own") if not c.startswith(own_only)]
    assert len(header(out)) < len(header(tmp_path / "own"))
    import json
    theirs = json.loads((out / "summary.json").read_text())
    ours = json.loads((tmp_path / "own" / "summary.json").read_text())
    # `numerics` is what the contacts asked of delayref's own integrator,
    # which does not step MuJoCo's plant (nor does the QP run there).
    assert set(theirs) == set(ours) - {"qp", "numerics"}
    assert abs(theirs["max_path_error"] - ours["max_path_error"]) < 2e-3


def test_write_run_names_a_missing_column(tmp_path):
    with pytest.raises(ValueError, match="no column 'q0'"):
        delayref.write_run(tmp_path, {"t": [0.0]}, {}, 6, ["table"])


@pytest.mark.parametrize("mu", [0.0, 0.3, 0.6])
def test_the_rigid_contact_gain_predicts_the_chatter_and_the_rate_filter_removes_it(mu):
    # delayref stability's sampled-data gain without the rate filter
    # (sliding without friction, sticking with it) above 1 ⇔ the unfiltered
    # loop chatters against MuJoCo; with the scenario's rate filter the
    # multiplier is below 1 and nothing chatters (docs/validation.md).
    for force in (5.0, 10.0, 20.0):
        s = polishing({"environment[0].friction": mu, "drc.law[0].alpha": 1.0 / force})
        g = s.stability(continuous=True)["rigid_contact_gains"][0]
        key = "sticking" if mu > 0 else "sliding"
        gain = g[key + "_unfiltered"]
        assert g[key] < 1.0, f"μ {mu}, {force} N: filtered multiplier {g[key]:.3f}"
        chatter, mean = _chatter(dm.cosimulate(s).signals["F_table"], 1.0 / force)
        assert chatter < 0.02 and abs(mean - 1.0) < 0.03, (
            f"μ {mu}, {force} N, rate filter: RMS {chatter:.4f}, mean {mean:.4f} × 1/α")
        s.set("drc.rate_filter", 0.0)
        chatter, _ = _chatter(dm.cosimulate(s).signals["F_table"], 1.0 / force)
        if gain > 1.1:
            assert chatter > 0.5, f"μ {mu}, {force} N: gain {gain:.2f}, RMS {chatter:.4f}"
        elif gain < 0.95:
            assert chatter < 0.02, f"μ {mu}, {force} N: gain {gain:.2f}, RMS {chatter:.4f}"
        else:
            pytest.fail(f"μ {mu}, {force} N: gain {gain:.2f} too close to 1 to test")


def test_the_papers_rig_agrees_with_mujoco_on_a_spring_mounted_plate():
    # The paper's 1-DOF rig: its 10 N/m surface, present from 3 s to 6 s,
    # is a spring-mounted plate in MuJoCo (delayref.mujoco's module docs).
    s = delayref.Scenario.load(ROOT / "scenarios" / "paper_sdof.toml")
    plant = dm.build(s)
    assert list(plant.plates) == ["surface"]
    r, own = dm.cosimulate(s), s.run()
    t = r.signals["t"]
    # The position and the delay over the whole run, within 0.5 % of their range.
    for key in ["q0", "T"]:
        theirs, ours = r.signals[key], own.signals[key]
        worst = np.abs(theirs - ours).max() / np.abs(ours).max()
        assert worst < 0.005, f"{key}: largest difference {worst:.4f} of its range"
    # The force while the surface is there, after MuJoCo's contact has engaged
    # (it is found at the step after the surface appears) and before it goes.
    inside = (t >= 3.05) & (t < 5.99)
    df = np.abs(r.signals["F_surface"] - own.signals["F_surface"])[inside].max()
    assert df < 0.01 * own.signals["F_surface"][inside].max(), f"force differs by {df:.4f} N"
    # The delay at the surface's removal, which the paper's T_ev formula gives.
    at = np.searchsorted(t, 6.0)
    assert r.signals["T"][at] == pytest.approx(own.signals["T"][at], rel=0.001)


def _scene_of(page):
    """The scene JSON a replay page carries."""
    import json

    html = pathlib.Path(page).read_text()
    start = html.index('<script type="application/json" id="scene">')
    start = html.index(">", start) + 1
    return json.loads(html[start:html.index("</script>", start)].replace("<\\/", "</"))


def test_a_cosimulation_replays_over_delayrefs_own_run(tmp_path):
    s = delayref.Scenario.load(ROOT / "scenarios" / "peg_insert_panda.toml")
    s.set("sim.duration", 2.0)
    own, mj = tmp_path / "own", tmp_path / "mujoco"
    files = s.run().write(own, replay=True)
    assert str(own / "replay.html") in files and str(own / "scenario.toml") in files
    dm.cosimulate(s).write(mj, plots=False)
    page = delayref.replay(own, mj, out=tmp_path / "both.html")
    scene = _scene_of(page)
    assert len(scene["runs"]) == 2
    assert [r["label"] for r in scene["runs"]] == [str(own), str(mj)]
    # 2 s at most 60 frames per second, in both runs.
    import base64

    frames = [len(base64.b64decode(r["t"])) // 4 for r in scene["runs"]]
    assert all(120 <= n <= 122 for n in frames), frames
    with pytest.raises(OSError, match="scenario.toml"):
        delayref.replay(tmp_path)


def test_a_sticking_table_is_refused_by_name():
    # A plane's stiction (static_friction, contact::stiction) has no MuJoCo
    # counterpart: its friction has one coefficient.
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("environment[0].static_friction", 0.4)
    with pytest.raises(ValueError, match=r"environment object 'table': cannot model environment\.static_friction = 0\.4"):
        dm.build(s)


def test_a_bore_has_no_mujoco_geom_and_is_refused_by_name():
    # delayref's bore is analytic (docs/tight_pegs.md); MuJoCo has no such
    # geom, so the plant refuses it naming the object, before any stepping.
    s = delayref.Scenario.load(ROOT / "scenarios" / "peg_tight_panda.toml")
    with pytest.raises(ValueError, match=r"environment object 'bore': environment.shape.type = bore has no MuJoCo geom"):
        dm.cosimulate(s)


def _press_script():
    """scripts/mujoco_press.py as a module (it is a script, not a package)."""
    import importlib.util  # noqa: PLC0415

    spec = importlib.util.spec_from_file_location("mujoco_press", ROOT / "scripts" / "mujoco_press.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_constant_press_that_slides_loses_contact_under_mujoco_and_not_in_delayref(tmp_path):
    """Issue 21's MuJoCo misses come from MuJoCo's contact, not from a force
    loop: a point mass pressed with a constant 5 N and dragged at 5 cm/s
    (scripts/mujoco_press.py, no DRC) keeps exactly 5 N on a frictionless
    3·10⁶ N/m table in both engines, and on a 10⁶ N/m table with μ = 0.6
    bounces under MuJoCo (its convex soft contact ties slip to motion along
    the normal) while delayref's Coulomb friction leaves the normal force
    alone (docs/stiff_contacts/mujoco_press.md)."""
    mp = _press_script()
    for engine in ("mujoco", "delayref"):
        x = mp.measures(mp.press(3e6, 0.0, 5.0, engine, tmp_path), 5.0)
        assert x["out_of_contact"] == 0.0 and abs(x["late_peak"] - 1.0) < 1e-3, (engine, x)
    m = mp.measures(mp.press(1e6, 0.6, 5.0, "mujoco", tmp_path), 5.0)
    d = mp.measures(mp.press(1e6, 0.6, 5.0, "delayref", tmp_path), 5.0)
    assert m["out_of_contact"] > 0.05 and m["chatter"] > 0.1 and m["late_peak"] > 1.3, m
    assert d["out_of_contact"] == 0.0 and d["chatter"] < 1e-3 and d["late_peak"] < 1.001, d


def test_mujocos_friction_stops_the_bounce_only_far_below_its_cone(tmp_path):
    """The impratio that removes the bounce of the press above (0.01) leaves
    MuJoCo's sliding friction at a tenth of μF or less; at 0.1 it still
    bounces on 10⁶ N/m (docs/stiff_contacts/mujoco_press.md)."""
    mp = _press_script()
    x, friction = mp.impratio_row(1e6, 0.01, tmp_path)
    assert x["out_of_contact"] == 0.0 and friction < 0.1, (x, friction)
    x, friction = mp.impratio_row(1e6, 0.1, tmp_path)
    assert x["out_of_contact"] > 0.05 and friction < 0.6, (x, friction)


def test_links_under_a_plane_table_collide_with_every_object_but_that_plane():
    # polish_ur5e with its table the half-space z < 0.40 m: the shoulder and
    # the upper arm start under it, and delayref sets those pairs aside; in
    # MuJoCo their geoms lack the plane's collision bit and keep bit 2 (any
    # other object), while the forearm's keep both.
    text = (ROOT / "scenarios" / "polish_ur5e.toml").read_text()
    old = 'shape = { type = "box", size = [0.3, 0.3, 0.04] }\nposition = [-0.49, -0.175, 0.38]'
    assert old in text
    text = text.replace(old, 'shape = { type = "plane", normal = [0.0, 0.0, 1.0] }\nposition = [0.0, 0.0, 0.40]')
    s = delayref.Scenario.from_toml(text, base_dir=ROOT / "scenarios")
    assert s.robot()["under_planes"] == [["shoulder_link", "table"], ["upper_arm_link", "table"]]
    plant = dm.build(s)
    table = next(g for g, name in plant.objects.items() if name == "table")
    bit = int(plant.model.geom_conaffinity[table])
    assert bit == 4 and plant.affinity == {"table": 4}
    def contype(body):
        b = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_BODY, body)
        types = {int(plant.model.geom_contype[g]) for g in range(plant.model.ngeom) if plant.model.geom_bodyid[g] == b}
        assert len(types) == 1, (body, types)
        return types.pop()
    assert contype("shoulder_link") == 2 and contype("upper_arm_link") == 2
    assert contype("forearm_link") == 2 | 4
    # Out of contact at the start: the plane's bit is the one that decides.
    plant.update_contacts(0.0)
    assert int(plant.model.geom_conaffinity[table]) == 4


def _pass_interiors(sig, speed=0.05, settle=0.5):
    """Normal forces over each raster pass along x, from `settle` s after
    it starts: the reference moving at the pass speed, in touch."""
    t, f = sig["t"], sig["F_table"]
    vx, vy = np.gradient(sig["xd_x"], t), np.gradient(sig["xd_y"], t)
    on = (np.abs(vx) > 0.999 * speed) & (np.abs(vy) < 1e-6) & (f > 0)
    out, k, n = [], 0, len(t)
    while k < n:
        if not on[k]:
            k += 1
            continue
        a = k
        while k < n and on[k]:
            k += 1
        if t[k - 1] - t[a] >= 1.0:
            out.append(f[a:k][t[a:k] >= t[a] + settle])
    return out


def test_the_sensorless_polish_holds_under_mujoco_from_the_torques_it_applies():
    """scenarios/polish_panda_sensorless.toml co-simulated: the controller's
    only force is its estimate from the torques MuJoCo is given
    (qfrc_applied, link side, with the scenario's 0.05 N·m of noise), on a
    plant with the payload and the viscous friction its model does not
    know. Every pass sample within 5 % of 1/α, nothing held; and without
    the tare the payload's weight (0.3 kg, 2.9 N) reads as a pull the law
    pushes against: MuJoCo's contact force is not what the law sees."""
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_panda_sensorless.toml")
    r = dm.cosimulate(s)
    assert r.summary["safety"]["hold"] is None, r.summary["safety"]
    passes = _pass_interiors(r.signals)
    assert len(passes) == 3, [len(p) for p in passes]
    for p in passes:
        assert 9.5 < p.min() and p.max() < 10.5, (p.min(), p.max())
    s.set("drc.force_estimate.tare_samples", 0)
    untared = _pass_interiors(dm.cosimulate(s).signals)
    for p in untared:
        assert abs(p.mean() - (10.0 + 0.3 * 9.81)) < 0.5, p.mean()


def test_the_torque_reading_is_the_applied_torque_less_damping_and_rotor():
    """dm._TorqueSensor against its definition, on the sensorless Panda's
    MuJoCo plant with armature: link side, the applied torque less
    dof_damping × q̇ and dof_armature × q̈ over the step; motor currents,
    the applied torque itself; with a bias and a 20 Hz lag, the lag's
    first-order step from the first reading."""
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_panda_sensorless.toml")
    # The cell's measurement: the scenario's; without one, the perfect
    # link-side sensor the estimate's cell gets; none without the estimate.
    bundled = s.plant()["torque_sensor"]
    assert (bundled["kind"], bundled["noise"], bundled["seed"]) == ("link", 0.05, 7)
    s.unset("plant.torque_sensor")
    perfect = s.plant()["torque_sensor"]
    assert (perfect["kind"], perfect["noise"], perfect["bandwidth"]) == ("link", 0.0, None)
    exact = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    assert exact.plant()["torque_sensor"] is None
    s.set("plant.armature", 0.2)
    plant = dm.build(s)
    nv = len(plant.dof)
    assert np.all(plant.model.dof_damping[plant.dof] >= 0.3)
    applied = np.linspace(1.0, 7.0, nv)
    v0, v1 = np.full(nv, 0.1), np.full(nv, 0.3)
    spec = {"kind": "link", "noise": 0.0, "bias": None, "bandwidth": None, "seed": 0}
    link = dm._TorqueSensor(spec, plant, 1e-3).read(applied, v1, v0, 1e-3)
    damping = plant.model.dof_damping[plant.dof]
    want = applied - damping * 0.3 - 0.2 * (0.2 / 1e-3)
    assert np.allclose(link, want, rtol=0, atol=1e-12)
    motor = dm._TorqueSensor({**spec, "kind": "motor_current"}, plant, 1e-3)
    assert np.array_equal(motor.read(applied, v1, v0, 1e-3), applied)
    lagged = dm._TorqueSensor({**spec, "kind": "motor_current", "bias": [0.5] * nv, "bandwidth": 20.0}, plant, 1e-3)
    first = lagged.read(applied, v1, v0, 1e-3)
    assert np.allclose(first, applied + 0.5, atol=1e-12)
    second = lagged.read(np.zeros(nv), v1, v0, 1e-3)
    g = 1.0 - np.exp(-2.0 * np.pi * 20.0 * 1e-3)
    assert np.allclose(second, (applied + 0.5) + g * (0.5 - (applied + 0.5)), atol=1e-12)
