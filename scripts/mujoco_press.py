"""Issue 21's MuJoCo misses without a force loop: a 3 kg point mass pressed
onto the polishing table with a constant force and dragged along it at the
raster's 5 cm/s, then stopped, in delayref's simulator and under MuJoCo
through `delayref.mujoco.build` (the plant `cosimulate` runs, with its
stiffness mapping). The same open-loop controller drives both: a constant
normal force (gravity compensated) and a tangential PD on a planned x(t).
No DRC, no delay, no filter. Whatever the normal force does beyond 1/α here
is the contact model's, and no force loop slower than the contact can take
it out. Writes markdown; about 20 s:

    .venv/bin/python scripts/mujoco_press.py > docs/stiff_contacts/mujoco_press.md

The cell: the table's stiffness k, its damping at ζ = 0.1 of the 3 kg
(b = 0.2 √(3 k), the grid's), friction μ, and the press F = 1/α.
"""

import math
import pathlib
import sys
import tempfile

import numpy as np

import delayref
import delayref.mujoco as dm

#: The point's mass, kg: about the UR5e's 3 kg along the table's normal at
#: the polishing cell's touch (docs/stiff_contacts.md).
MASS = 3.0
#: The tool sphere's radius, m.
RADIUS = 0.01
#: The drag: the raster's pass speed (m/s), how long it slides (s), the
#: smoothstep stop's length (s) and the run's (s).
SPEED, SLIDE, STOP, DURATION = 0.05, 1.5, 0.2, 3.0
#: The tangential PD, N/m and N·s/m: the polishing cell's OSC gains
#: (kp = 1600 s⁻², kd = 80 s⁻¹) times the mass.
KP, KD = 1600.0 * MASS, 80.0 * MASS
#: Measures start 0.5 s after the start, as the grid's do after the touch.
SETTLE = 0.5
GRAVITY = 9.81

URDF = f"""<?xml version="1.0"?>
<!-- A point mass on two slides (x along the table, z along its normal), for scripts/mujoco_press.py. -->
<robot name="press_xz">
  <link name="ground"/>
  <link name="carriage">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1e-6"/>
      <inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial>
  </link>
  <link name="tool">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{MASS}"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{RADIUS}"/></geometry></collision>
  </link>
  <joint name="x" type="prismatic">
    <parent link="ground"/><child link="carriage"/><origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="10000" velocity="10"/>
  </joint>
  <joint name="z" type="prismatic">
    <parent link="carriage"/><child link="tool"/><origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="10000" velocity="10"/>
  </joint>
</robot>
"""


def _scenario_toml(k, mu, force, urdf):
    z0 = RADIUS - force / k  # resting at the press's static penetration
    return f"""
description = "scripts/mujoco_press.py: a point mass pressed and dragged"
[robot]
urdf = "{urdf}"
tool = "tool"
initial_q = [0.0, {z0!r}]
[[environment]]
name = "table"
shape = {{ type = "plane", normal = [0.0, 0.0, 1.0] }}
position = [0.0, 0.0, 0.0]
stiffness = {k!r}
damping = {0.2 * math.sqrt(MASS * k)!r}
friction = {mu!r}
[path]
type = "line"
start = [0.0, 0.0, {RADIUS!r}]
end = [0.1, 0.0, {RADIUS!r}]
timing = {{ type = "constant", duration = {DURATION!r} }}
[drc]
mode = "scalar"
[[drc.law]]
contact = "table"
type = "linear"
alpha = {1.0 / force!r}
[inner]
type = "task_pd"
kp = 1000.0
kd = 100.0
[sim]
dt = 0.001
control_period = 0.001
duration = {DURATION!r}
"""


def planned_x(t):
    """The drag's x(t), ẋ(t): SPEED until SLIDE, a smoothstep stop over STOP."""
    if t < SLIDE:
        return SPEED * t, SPEED
    if t < SLIDE + STOP:
        s = (t - SLIDE) / STOP
        return SPEED * (SLIDE + STOP * (s - s**3 + s**4 / 2)), SPEED * (1 - s * s * (3 - 2 * s))
    return SPEED * (SLIDE + STOP / 2), 0.0


def press(k, mu, force, engine, workdir, impratio=None, friction=None, options=None):
    """The normal force per 1 ms tick over DURATION, N: `engine` is
    "delayref" or "mujoco". Under MuJoCo, `impratio` replaces
    `delayref.mujoco`'s 1, a list `friction` gets the tangential force's
    magnitude per tick, and `options` sets `mjOption` fields by name
    (`timestep` below 1 ms steps several times per tick, the torque held)."""
    d = pathlib.Path(workdir)
    urdf = d / "press_xz.urdf"
    urdf.write_text(URDF)
    path = d / "press.toml"
    path.write_text(_scenario_toml(k, mu, force, urdf))
    s = delayref.Scenario.load(path)
    if engine == "delayref":
        plant = s.simulator()
        q = lambda: plant.q  # noqa: E731
        v = lambda: plant.v  # noqa: E731
    else:
        plant = dm.build(s)
        if impratio is not None:
            plant.model.opt.impratio = impratio
        for name, value in (options or {}).items():
            setattr(plant.model.opt, name, value)
        plant.set_state(s.get("robot.initial_q"))
        q = lambda: plant.q  # noqa: E731
        v = lambda: plant.v  # noqa: E731
    ticks = round(DURATION / 1e-3)
    substeps = round(1e-3 / (options or {}).get("timestep", 1e-3))
    out = np.empty(ticks)
    for i in range(ticks):
        xr, vr = planned_x(i * 1e-3)
        qi, vi = q(), v()
        tau = np.array([KP * (xr - qi[0]) + KD * (vr - vi[0]), MASS * GRAVITY - force])
        for _ in range(substeps):
            plant.step(tau)
        out[i] = plant.contact_forces()["table"]
        if friction is not None:
            friction.append(_tangential(plant))
    return out


def _tangential(plant):
    """The MuJoCo contacts' tangential force magnitude, N."""
    import mujoco  # noqa: PLC0415

    f6, total = np.zeros(6), 0.0
    for i in range(plant.data.ncon):
        mujoco.mj_contactForce(plant.model, plant.data, i, f6)
        total += math.hypot(f6[1], f6[2])
    return total


def measures(f, force):
    """The grid's measures of a trace: time out of contact and the largest
    force (over 1/α) from SETTLE on, the chatter α·RMS(ΔF) over the last
    half, and the mean while sliding."""
    i0 = round(SETTLE / 1e-3)
    late = f[i0:]
    half = f[len(f) // 2 :]
    slide = f[i0 : round(SLIDE / 1e-3)]
    return dict(
        out_of_contact=float(np.mean(late <= 0.0)),
        late_peak=float(late.max() / force),
        chatter=float(np.sqrt(np.mean(np.diff(half) ** 2)) / force),
        sliding_mean=float(slide.mean() / force),
    )


def grid():
    for k in (1e3, 1e4, 1e5, 1e6, 3e6):
        for mu in (0.0, 0.3, 0.6):
            for force in (5.0, 10.0, 20.0):
                yield k, mu, force


def main():
    print("# A constant-force press under MuJoCo and in delayref (issue 21)\n")
    print(
        "Written by `scripts/mujoco_press.py`: a 3 kg point mass (two slides) pressed onto the table with a constant "
        "F = 1/α and dragged at 5 cm/s by a tangential PD, then stopped (smoothstep, 0.2 s) — no force loop. "
        "The table's b is at ζ = 0.1, as in the grid. Bars as the grid's: out of contact ≤ 1 %, the force "
        "≤ 1.3/α and chatter ≤ 0.02, all from 0.5 s.\n"
    )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, mu, force in grid():
            m = {e: measures(press(k, mu, force, e, tmp), force) for e in ("mujoco", "delayref")}
            rows.append((k, mu, force, m))
    fails = {e: sum(not ok(r[3][e]) for r in rows) for e in ("mujoco", "delayref")}
    print(
        f"**Within every bar: MuJoCo {len(rows) - fails['mujoco']}/{len(rows)}, "
        f"delayref {len(rows) - fails['delayref']}/{len(rows)}.**\n"
    )
    print("| k (N/m) | μ | 1/α (N) | MuJoCo: out | later peak | chatter | sliding mean | delayref: out | later peak | chatter | sliding mean |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for k, mu, force, m in rows:
        cells = []
        for e in ("mujoco", "delayref"):
            x = m[e]
            cells += [f"{100 * x['out_of_contact']:.2f} %", f"{x['late_peak']:.2f}", f"{x['chatter']:.4f}", f"{x['sliding_mean']:.4f}"]
        print(f"| {k:.0e} | {mu} | {force:g} | " + " | ".join(cells) + " |")
    print(
        "\n## MuJoCo's impratio\n\nThe same press, μ = 0.6, 1/α = 5 N, with MuJoCo's `impratio` (the friction "
        "rows' impedance over the normal's; `delayref.mujoco` uses 1) lowered: the tangential force while "
        "sliding (1–1.5 s) over μ·1/α, and the time out of contact.\n"
    )
    print("| k (N/m) | impratio | friction over μF | out |")
    print("| --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        for k in (1e4, 1e6, 3e6):
            for ratio in IMPRATIOS:
                x, friction = impratio_row(k, ratio, tmp)
                print(f"| {k:.0e} | {ratio:g} | {friction:.3f} | {100 * x['out_of_contact']:.2f} % |")
        print("\n## MuJoCo's other options\n\nThe same press on 10⁶ N/m, μ = 0.6, 1/α = 5 N.\n")
        print("| option | out | later peak | chatter |")
        print("| --- | --- | --- | --- |")
        for label, options in (("as `delayref.mujoco` builds it", {}),) + OPTIONS:
            x = measures(press(1e6, 0.6, 5.0, "mujoco", tmp, options=options), 5.0)
            print(f"| {label} | {100 * x['out_of_contact']:.2f} % | {x['late_peak']:.2f} | {x['chatter']:.4f} |")


#: MuJoCo's other options tried, by `mjOption` field.
OPTIONS = (
    ("timestep 0.1 ms", dict(timestep=1e-4)),
    ("pyramidal cone", dict(cone=0)),
    ("noslip_iterations 20", dict(noslip_iterations=20)),
    ("RK4", dict(integrator=1)),
)

#: The impratio table's values.
IMPRATIOS = (1.0, 0.3, 0.1, 0.01)


def impratio_row(k, ratio, workdir, mu=0.6, force=5.0):
    """The press under MuJoCo with `impratio` = ratio: its measures, and the
    mean tangential force while sliding (1 s to SLIDE) over μF."""
    friction = []
    x = measures(press(k, mu, force, "mujoco", workdir, impratio=ratio, friction=friction), force)
    sliding = np.asarray(friction)[round(1.0 / 1e-3) : round(SLIDE / 1e-3)]
    return x, float(sliding.mean() / (mu * force))


def ok(x):
    return x["out_of_contact"] <= 0.01 and x["late_peak"] <= 1.3 and x["chatter"] <= 0.02


if __name__ == "__main__":
    sys.exit(main())
