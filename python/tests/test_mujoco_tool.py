"""The MuJoCo plant is the scenario's cell, `[tool]` and `[plant]` included:
every schema field is mapped or refused by name (the walk below), the
tool's mass and inertia give MuJoCo delayref's mass matrix and bias forces,
a vendor URDF with a `[tool]` ball presses at 1/α, and the pad of
`polish_cylinder_ur5e.toml` polishes at 1/α and stays on the normal."""

import copy
import math

import numpy as np
import pytest

import mujoco  # a hard requirement of the test environment (scripts/test.sh installs it)

import delayref
import delayref.mujoco as dm
import delayref.mujoco_fields as mf
from conftest import ROOT


def scenario(name, sets=()):
    s = delayref.Scenario.load(ROOT / "scenarios" / f"{name}.toml")
    for k, v in dict(sets).items():
        s.set(k, v)
    return s


# ----------------------------------------------------------------- the schema


def test_every_schema_field_is_mapped_or_refused():
    schema = delayref.scenario_schema()
    assert mf.unmapped(schema) == []
    paths = mf.fields(schema)
    # The walk reaches the leaves of tagged enums and optional tables.
    for p in ("tool.shape.thickness", "environment.shape.chamfer", "plant.payload.inertia",
              "sim.max_omega_h", "drc.law.alpha", "path.surface.radius"):
        assert p in paths, p
    assert all(f.kind in mf.KINDS for f in mf.FIELDS)


@pytest.mark.parametrize("definition, field", [("ToolSpec", "tool"), ("PlantSpec", "plant"), ("SimSpec", "sim"),
                                                ("ObjectSpec", "environment"), ("RobotSpec", "robot")])
def test_a_field_added_to_a_plant_section_is_reported_until_it_is_mapped(definition, field):
    schema = copy.deepcopy(delayref.scenario_schema())
    schema["$defs"][definition]["properties"]["new_option"] = {"type": "number"}
    assert mf.unmapped(schema) == [f"{field}.new_option"]
    # A new section is reported too; a field of the controller's sections
    # is the controller's (it runs unchanged on MuJoCo's state).
    schema["properties"]["new_section"] = {"type": "object", "properties": {"x": {"type": "number"}}}
    schema["$defs"]["DrcSpec"]["properties"]["new_gain"] = {"type": "number"}
    assert sorted(mf.unmapped(schema)) == sorted([f"{field}.new_option", "new_section.x"])


def test_a_stale_entry_is_reported():
    table = mf.FIELDS + (mf.Field("plant.gone", "plant", "an option that was removed"),)
    assert mf.unmapped(delayref.scenario_schema(), table) == ["plant.gone (stale)"]


#: A value for every refused field (or refused section) that the polishing
#: scenario can be given, and the path the message must name.
REFUSED_EXAMPLES = {
    "robot.lock": ("robot.lock.shoulder_pan_joint", 0.0),
    "drc.sensor": ("drc.sensor.lowpass", 100.0),
    "plant.coulomb": ("plant.coulomb", 0.5),
    "plant.coulomb_of_effort": ("plant.coulomb_of_effort", 0.01),
    "plant.stiction": ("plant.stiction", 1.5),
    "plant.torque_noise": ("plant.torque_noise", 0.1),
    "plant.servo": ("plant.servo.rate", 500.0),
    # A table by joint name, which Scenario.set does not take: the bundled
    # scenario that has one.
    "plant.elasticity": (None, "polish_ur5e_elastic"),
    "sensor": ("sensor.noise_force", 0.1),
}


def test_every_refused_field_is_refused_by_name():
    refused = {f.path for f in mf.FIELDS if f.kind == "refused" and not f.path.startswith("environment.")}
    assert refused == set(REFUSED_EXAMPLES), "give every refused field an example"
    for path, (field, value) in REFUSED_EXAMPLES.items():
        s = scenario("polish_ur5e", {field: value}) if field else scenario(value, {})
        with pytest.raises(ValueError, match=rf"cannot model {path.replace('.', '[.]')} = "):
            dm.build(s)
    s = scenario("polish_ur5e", {"sim.control_period": "continuous", "sim.integrator": "rk4"})
    with pytest.raises(ValueError, match=r"sim\.control_period = 'continuous' with sim\.integrator = 'rk4'"):
        dm.build(s)


def test_a_mesh_workpiece_is_refused_by_name(tmp_path):
    (tmp_path / "part.stl").write_text(
        "solid t\n" + "".join(
            f"facet normal 0 0 0\nouter loop\n{a}\n{b}\n{c}\nendloop\nendfacet\n"
            for a, b, c in [("vertex 0 0 0", "vertex 0 1 0", "vertex 1 0 0"),
                            ("vertex 0 0 0", "vertex 1 0 0", "vertex 0 0 1"),
                            ("vertex 0 0 0", "vertex 0 0 1", "vertex 0 1 0"),
                            ("vertex 1 0 0", "vertex 0 1 0", "vertex 0 0 1")]
        ) + "endsolid t\n")
    text = (ROOT / "scenarios" / "polish_ur5e.toml").read_text().replace(
        'urdf = "../robots/ur5e.urdf"', f'urdf = "{ROOT / "robots" / "ur5e.urdf"}"')
    text += ('\n[[environment]]\nname = "part"\nshape = { type = "mesh", file = "part.stl", scale = 0.01 }\n'
             'position = [1.0, 1.0, 0.0]\nstiffness = 10000.0\n')
    s = delayref.Scenario.from_toml(text, base_dir=tmp_path)
    with pytest.raises(ValueError, match=r"environment object 'part': environment\.shape\.type = mesh has no MuJoCo geom"):
        dm.build(s)


def test_the_docs_list_the_mapping():
    text = (ROOT / "docs" / "validation.md").read_text()
    missing = [f.path for f in mf.FIELDS if f"`{f.path}`" not in text]
    assert missing == [], f"docs/validation.md does not list {missing}"


# ------------------------------------------------------------------- the mass


def one_kilogram_tool(sets=()):
    s = scenario("polish_cylinder_ur5e", {
        "tool.mass": 1.0,
        "tool.position": [0.0, 0.0, 0.05],
        "tool.com": [0.0, 0.0, 0.05],
        **dict(sets),
    })
    return s


def assert_mujoco_dynamics_are_delayrefs(s, armature=None, states=5, seed=7):
    plant = dm.build(s)
    model = s.plant_model()
    rng = np.random.default_rng(seed)
    full = np.zeros((plant.model.nv, plant.model.nv))
    worst_m, worst_h = 0.0, 0.0
    for _ in range(states):
        q, v = rng.uniform(-2.5, 2.5, 6), rng.uniform(-2.0, 2.0, 6)
        plant.set_state(q, v)
        mujoco.mj_fullM(plant.model, plant.data, full)
        m = delayref.crba(model, q) + np.diag(armature if armature is not None else np.zeros(6))
        worst_m = max(worst_m, np.abs(full[np.ix_(plant.dof, plant.dof)] - m).max())
        worst_h = max(worst_h, np.abs(plant.data.qfrc_bias[plant.dof] - delayref.nonlinear_effects(model, q, v)).max())
    assert worst_m <= 1e-10 and worst_h <= 1e-10, (worst_m, worst_h)
    return plant


def test_a_one_kilogram_tool_five_centimetres_out_gives_delayrefs_mass_matrix_and_bias():
    bare = scenario("polish_cylinder_ur5e", {"tool.mass": 0.0})
    s = one_kilogram_tool()
    plant = assert_mujoco_dynamics_are_delayrefs(s)
    # The tool is in both: MuJoCo's arm is 1 kg heavier than the bare one,
    # and its mass matrix differs from the bare arm's by far more than 1e-10.
    assert sum(plant.model.body_mass) - sum(dm.build(bare).model.body_mass) == pytest.approx(1.0, abs=1e-12)
    q = np.array(s.robot()["initial_q"])
    assert np.abs(delayref.crba(s.plant_model(), q) - delayref.crba(bare.plant_model(), q)).max() > 1e-3


def test_the_tools_inertia_and_the_plants_scales_payload_and_armature_are_delayrefs_too():
    armature = [0.1, 0.1, 0.08, 0.05, 0.05, 0.04]
    s = one_kilogram_tool({
        "tool.position": [0.01, -0.02, 0.05],
        "tool.rpy": [0.3, -0.2, 0.5],
        "tool.inertia": [0.002, 0.003, 0.004],
        "plant.mass_scale": 1.1,
        "plant.link_mass_scale.wrist_2_link": 1.3,
        "plant.link_mass_scale.tool0": 0.8,  # tool0 is welded to wrist_3: its body, the tool's mass with it
        "plant.payload.mass": 0.5,
        "plant.payload.frame": "wrist_1_link",
        "plant.payload.com": [0.01, 0.02, 0.03],
        "plant.payload.inertia": [0.001, 0.001, 0.0015],
        "plant.armature": armature,
    })
    plant = assert_mujoco_dynamics_are_delayrefs(s, armature=armature)
    assert np.allclose(plant.model.dof_armature[plant.dof], armature)


def test_the_tool_replaces_the_tool_frames_geoms():
    # The bundled UR5e has a 2 cm ball at tool0; the pad replaces it.
    plant = dm.build(scenario("polish_cylinder_ur5e"))
    m = plant.model
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == plant.tool_body]
    assert len(geoms) == 1
    g = geoms[0]
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
    assert np.allclose(m.geom_size[g][:2], [0.025, 0.005])
    assert np.allclose(m.geom_pos[g], [0.0, 0.0, 0.005])
    assert m.geom_contype[g] != 0


def test_the_actuators_delay_then_lag_as_delayrefs():
    # 3 steps of latency, then 1 − (1 − a)^n towards a step command.
    act = dm._Actuators({"torque_latency": 0.003, "torque_bandwidth": 50.0}, 0.001)
    a = 1.0 - math.exp(-2.0 * math.pi * 50.0 * 0.001)
    out = [act.step([0.0])[0]] + [act.step([1.0])[0] for _ in range(10)]
    expected = [0.0] * 4 + [1.0 - (1.0 - a) ** n for n in range(1, 8)]
    assert np.allclose(out, expected, atol=1e-15)


# ------------------------------------------------------------ the vendor URDF


def vendor_polishing(shared):
    """tests/tool.rs's polishing task on UR's own ur5_robot.urdf (no
    collision shape at tool0) with a 2 cm ball as [tool]."""
    urdf = shared / "robots" / "ur5_robot.urdf"
    text = (ROOT / "scenarios" / "polish_ur5e.toml").read_text()
    for a, b in [('urdf = "../robots/ur5e.urdf"', f'urdf = "{urdf}"'),
                 ("position = [-0.49, -0.175, 0.38]", "position = [0.485, 0.151, 0.324]"),  # the plate under the raster, top at 0.344 m
                 ("origin = [-0.55, -0.20, 0.40]\nu = [1.0, 0.0, 0.0]\nv = [0.0, 1.0, 0.0]",
                  "origin = [0.545, 0.176, 0.344]\nu = [-1.0, 0.0, 0.0]\nv = [0.0, -1.0, 0.0]")]:
        assert a in text
        text = text.replace(a, b)
    text += '\n[tool]\nshape = { type = "sphere", radius = 0.02 }\nmass = 0.2\n'
    return delayref.Scenario.from_toml(text, base_dir=ROOT / "scenarios")


def test_a_ball_tool_on_the_vendors_ur5_polishes_at_one_over_alpha_under_mujoco(shared):
    s = vendor_polishing(shared)
    mine = s.run().summary["contacts"]["table"]
    res = dm.cosimulate(s)
    theirs = res.summary["contacts"]["table"]
    assert theirs["time_in_contact"] > 9.0, theirs
    for engine, c in (("delayref", mine), ("MuJoCo", theirs)):
        assert abs(c["steady_normal_force"] / 10.0 - 1.0) < 0.02, (engine, c)
    f = res.signals["F_table"]
    half = f[f > 0][len(f[f > 0]) // 2:]
    assert abs(half.mean() / 10.0 - 1.0) < 0.02, half.mean()


# -------------------------------------------------------------------- the pad

CENTRE = np.array([-0.5, -0.175, 0.25])


def on_the_passes(sig, after):
    """Samples cruising along a pass (the plan at 5 cm/s, not stepping along
    the cylinder's axis x, in contact, 0.3 s into the cruise), from `after` s
    on: tests/curved.rs's measure."""
    t = sig["t"]
    xd = np.stack([sig["xd_x"], sig["xd_y"], sig["xd_z"]], axis=1)
    v = np.gradient(xd, t[1] - t[0], axis=0)
    cruise = (np.linalg.norm(v, axis=1) > 0.99 * 0.05) & (sig["F_cylinder"] > 0) & (np.abs(v[:, 0]) < 1e-6)
    run, keep = 0, np.zeros(len(t), dtype=bool)
    for k in range(len(t)):
        run = run + 1 if cruise[k] else 0
        keep[k] = run > 300 and t[k] >= after
    return keep


def worst_tilt_deg(sig, model):
    """The pad's axis (tool0's z, forward kinematics of the recorded q)
    against the cylinder's normal through tool0, over the contact."""
    worst = 0.0
    for k in np.flatnonzero(sig["F_cylinder"] > 0):
        x = np.asarray(delayref.frame_placement(model, [sig[f"q{j}"][k] for j in range(6)], "tool0"))
        radial = x[:3, 3] - CENTRE
        radial[0] = 0.0
        cos = -x[:3, 2] @ (radial / np.linalg.norm(radial))
        worst = max(worst, math.degrees(math.acos(min(1.0, max(-1.0, cos)))))
    return worst


def test_the_pad_polishes_the_cylinder_at_one_over_alpha_on_its_normal_under_mujoco():
    s = scenario("polish_cylinder_ur5e")
    res = dm.cosimulate(s)
    sig = res.signals
    f = sig["F_cylinder"]
    first = sig["t"][np.flatnonzero(f > 0)[0]]
    # After the first touch's ring-down (MuJoCo's contact mode, module docs
    # of delayref.mujoco), on every pass: within 4 % of 1/α.
    settled = on_the_passes(sig, after=first + 1.5)
    assert settled.sum() > 3000, settled.sum()
    assert np.abs(f[settled] / 10.0 - 1.0).max() <= 0.04, np.abs(f[settled] / 10.0 - 1.0).max()
    half = f[f > 0][len(f[f > 0]) // 2:]
    assert abs(half.mean() / 10.0 - 1.0) < 0.005, half.mean()
    assert worst_tilt_deg(sig, s.model()) <= 2.0
    # delayref's own simulator, the same measures (tests/curved.rs has its bars).
    own = s.run().signals
    assert np.abs(own["F_cylinder"][on_the_passes(own, after=0.0)] / 10.0 - 1.0).max() <= 0.04
    assert worst_tilt_deg(own, s.model()) <= 2.0


# ------------------------------------------------------ the approach (issue 21)


def test_the_approach_bounds_the_first_touch_under_mujoco_too():
    # scripts/polish_grid_mujoco.py's worst stiff cell, as the grid runs it:
    # 3·10⁶ N/m, μ = 0.6, 1/α = 5 N. MuJoCo's bar for the first touch is
    # 3/α (its constraint takes an impact as a heavier tool would).
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import polish_grid_mujoco as grid

    cell = dict(k=3e6, mu=0.6, force=5.0, shift=0.0)
    measured = {}
    for approach in (True, False):
        s = grid.scenario(cell, approach)
        if not approach:
            s.set("sim.duration", 6.0)  # the first touch is at 2.3 s without it
        measured[approach] = grid.figures(dm.cosimulate(s), cell["force"], s.robot()["path_duration"])
    slowed, without = measured[True], measured[False]
    assert slowed["touch_peak"] <= 3.0, slowed
    assert without["touch_peak"] > 3.0, without


def _committed_mujoco_rows():
    """docs/stiff_contacts/polish_grid_mujoco.md's grid rows: (cell, figures as written, misses)."""
    rows = []
    for line in (ROOT / "docs" / "stiff_contacts" / "polish_grid_mujoco.md").read_text().splitlines():
        f = [x.strip() for x in line.strip().strip("|").split("|")]
        if len(f) != 12 or not f[0][:1].isdigit():
            continue
        cell = dict(k=float(f[0]), mu=float(f[1]), force=float(f[2]), shift=float(f[3]) * 1e-3)
        figs = dict(passes=float(f[4]), last_half=float(f[5]), out_of_contact=float(f[6].rstrip(" %")) / 100,
                    touch_peak=float(f[7]), late_peak=float(f[8]), chatter=float(f[9]), completion=float(f[10]))
        rows.append((cell, figs, [m.strip() for m in f[11].split(",") if m.strip()]))
    return rows


def test_the_committed_mujoco_grid_is_reproduced_on_the_worst_cell_of_every_stiffness():
    # scripts/polish_grid_mujoco.py's table, worst cells first: each
    # stiffness's worst cell co-simulated again gives the committed figures
    # (to their printed digits) and misses; the stated count is the rows'.
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import polish_grid_mujoco as grid

    rows = _committed_mujoco_rows()
    assert len(rows) == 84
    text = (ROOT / "docs" / "stiff_contacts" / "polish_grid_mujoco.md").read_text()
    assert f"**{sum(1 for r in rows if not r[2])}/84 cells meet every bar.**" in text
    for k in (1e3, 1e4, 1e5, 1e6, 3e6):
        cell, committed, misses = next(r for r in rows if r[0]["k"] == k)
        s = grid.scenario(cell)
        f = grid.figures(dm.cosimulate(s), cell["force"], s.robot()["path_duration"])
        for name in ("last_half", "touch_peak", "late_peak", "chatter", "completion"):
            digits = 4 if name in ("last_half", "chatter") else 2
            assert round(f[name], digits) == pytest.approx(committed[name], abs=1.01 * 10 ** -digits), (cell, name, f)
        assert f["out_of_contact"] == pytest.approx(committed["out_of_contact"], abs=1e-4), (cell, f)
        assert [m for m, bar in grid.BARS.items() if not f[m] <= bar] == misses, (cell, f)
