"""Elastic joints (`[plant.elasticity]`, delayref's `sim::elastic`) against
MuJoCo: the UR5e with its joints' springs swinging freely.

MuJoCo's model is built here from the URDF and the elasticity values, not
by `delayref.mujoco` (whose `cosimulate` drives the links): delayref's plant
from `dm.build` (the arm, rigid), then per elastic joint a rotor body on the
world with a hinge whose armature is the motor's inertia, and a fixed
tendon `L = θ − q` whose stiffness and damping are the joint's spring and
damper. The tendon's force `−K L − D L̇` is then `K (θ − q) + D (θ̇ − q̇)` on
the link and its opposite on the rotor: delayref's equations, which leave
the rotor's coupling to the links' rotation out (Spong's model), as a
rotor on the world does.

The scenario's drives close a loop on each joint's torque `K (θ − q)`:
with no command the motor gets `−k_τ K (θ − q) − d_τ K (θ̇ − q̇)`, which
this test adds to the rotor's passive force in MuJoCo's `mjcb_passive`
callback, from MuJoCo's own state at every stage of its RK4 step, as its
springs' forces are."""

import pathlib
import tempfile

import numpy as np
import pytest

import mujoco  # a hard requirement of the test environment (scripts/test.sh installs it)

import delayref
import delayref.mujoco as dm
from conftest import ROOT

DT = 5e-5


JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]


def elastic_scenario(bare=False):
    """The elastic UR5e, free; with `bare` drives (no torque loops)."""
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e_elastic.toml")
    if bare:
        for j in JOINTS:
            s.set(f"plant.elasticity.{j}.torque_gain", 0.0)
            s.set(f"plant.elasticity.{j}.torque_damping", 0.0)
    s.set("environment[0].active", [100.0, 200.0])
    s.set("robot.initial_q", [0.3, -1.2, 1.0, -1.0, -1.2, 0.4])
    for k, v in {"sim.dt": DT, "sim.control_period": DT, "sim.integrator": "rk4"}.items():
        s.set(k, v)
    return s


def mujoco_elastic(s, folder):
    """MuJoCo's elastic arm (module docs) and the rotor joints' qpos/qvel
    addresses, by joint."""
    rigid = elastic_scenario()
    rigid.unset("plant.elasticity")
    xml = folder / "rigid.xml"
    dm.build(rigid, save_xml=str(xml))
    spec = mujoco.MjSpec.from_file(str(xml))
    # A free swing: nothing collides (delayref's table is out of its window;
    # MuJoCo's `Plant` would switch it, raw mj_step does not).
    for body in spec.bodies:
        for geom in body.geoms:
            geom.contype, geom.conaffinity = 0, 0
    elastic = s.get("plant.elasticity")
    mass, inertia = 1e-3, 1e-6
    for name, e in elastic.items():
        body = spec.worldbody.add_body()
        body.name = f"rotor_{name}"
        body.mass = mass
        body.inertia = [inertia, inertia, inertia]
        body.explicitinertial = True
        j = body.add_joint()
        j.name = f"motor_{name}"
        j.type = mujoco.mjtJoint.mjJNT_HINGE
        j.axis = [0.0, 0.0, 1.0]
        # The rotor's own inertia about its axis is part of B.
        j.armature = e["motor_inertia"] - inertia
        t = spec.add_tendon()
        t.name = f"spring_{name}"
        # MuJoCo 4 takes polynomial coefficients (linear first).
        t.stiffness = [e["stiffness"], 0.0, 0.0]
        t.damping = [e.get("damping", 0.0), 0.0, 0.0]
        t.springlength = [0.0, 0.0]
        t.wrap_joint(f"motor_{name}", 1.0)
        t.wrap_joint(name, -1.0)
    model = spec.compile()
    return model, elastic


@pytest.mark.parametrize("bare", [False, True], ids=["drive_loops", "bare_drives"])
def test_the_elastic_arm_swings_as_mujocos_motor_and_spring_model(bare):
    s = elastic_scenario(bare)
    sim = s.simulator()
    robot = delayref.Model.from_urdf(ROOT / "robots" / "ur5e.urdf")
    names = robot.joint_names
    with tempfile.TemporaryDirectory() as d:
        model, elastic = mujoco_elastic(s, pathlib.Path(d))
    data = mujoco.MjData(model)
    q0 = np.array(s.get("robot.initial_q"))
    # delayref starts each motor at rest in its spring's static deflection.
    g = delayref.nonlinear_effects(robot, q0, np.zeros(6))
    link = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names]
    motor = {n: model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"motor_{n}")] for n in elastic}
    data.qpos[link] = q0
    for i, n in enumerate(names):
        data.qpos[motor[n]] = q0[i] + g[i] / elastic[n]["stiffness"]
    mujoco.mj_forward(model, data)
    theta, _ = sim.motor_state()
    assert np.allclose(theta, [data.qpos[motor[n]] for n in names], atol=1e-15)
    # No torque on the motors: the arm falls through its springs.
    worst, swing = 0.0, 0.0
    dof = {n: model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"motor_{n}")] for n in elastic}
    link_dof = [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in names]
    gains = [elastic[n].get("torque_gain", 0.0) for n in names]
    assert (max(gains) == 0.0) if bare else (min(gains) > 0.0), gains

    def drive_loops(m, d):
        # The drives' loops with no command (module docs), on the rotors.
        for i, n in enumerate(names):
            e = elastic[n]
            deflection = d.qpos[motor[n]] - d.qpos[link[i]]
            rate = d.qvel[dof[n]] - d.qvel[link_dof[i]]
            d.qfrc_passive[dof[n]] -= e["stiffness"] * (
                e.get("torque_gain", 0.0) * deflection + e.get("torque_damping", 0.0) * rate
            )

    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    mujoco.set_mjcb_passive(drive_loops)
    try:
        for _ in range(int(round(0.5 / DT))):
            sim.step(np.zeros(6))
            mujoco.mj_step(model, data)
            worst = max(worst, np.abs(sim.q - data.qpos[link]).max())
            swing = max(swing, np.abs(sim.q - q0).max())
    finally:
        mujoco.set_mjcb_passive(None)
    theta, omega = sim.motor_state()
    motor_gap = np.abs(np.asarray(theta) - [data.qpos[motor[n]] for n in names]).max()
    assert swing > 0.1, f"the arm moved only {swing:.3f} rad: no swing to compare"
    assert worst < 1e-6, f"largest link-angle difference over 0.5 s: {worst:.2e} rad"
    assert motor_gap < 1e-6, f"largest motor-angle difference at 0.5 s: {motor_gap:.2e} rad"
