"""delayref against MuJoCo (the pinned version): the model MuJoCo builds is
delayref's, the passive swing agrees, the stiffness mapping gives the
scenario's N/m, and the DRC regulates 1/α on a frictionless table.
(The chatter on a frictional table, issue 14's open part, is measured in
docs/validation.md, not asserted here.)"""

import numpy as np
import pytest

import mujoco  # a hard requirement of the test environment (scripts/test.sh installs it)

import delayref
import delayref.mujoco as dm
from conftest import ROOT


def polishing(sets=()):
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    for k, v in dict(sets).items():
        s.set(k, v)
    return s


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
    # Only the tool's sphere can touch the table.
    env = [g for g in plant.objects]
    colliding = [g for g in range(plant.model.ngeom) if plant.model.geom_contype[g] and g not in env]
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


def _path_error(sig, samples):
    tool = np.stack([sig["x_x"], sig["x_y"], sig["x_z"]], axis=1)
    a, b = samples[:-1], samples[1:]
    ab = b - a
    worst = 0.0
    for p in tool[::10]:
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        worst = max(worst, np.min(np.linalg.norm(a + ab * t[:, None] - p, axis=1)))
    return worst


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

    def completion(sig):
        done = np.flatnonzero(sig["l"] >= robot["path_duration"])
        return sig["t"][done[0]] if len(done) else None

    ours, theirs = own.summary["completion_time"], completion(r.signals)
    assert ours is not None and theirs is not None
    assert abs(theirs - ours) <= 0.1 * ours, f"completion {theirs} vs {ours} s"
    samples = np.asarray(robot["path_samples"])
    assert _path_error(r.signals, samples) <= 2.0 * _path_error(own.signals, samples) + 1e-6
