"""Dynamics from Python against Pinocchio 4.1's reference values in
../shared/golden (independent of delayref), to 1e-9."""

import json

import numpy as np
import pytest

import delayref

TOL = 1e-9


def close(got, want, what):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, f"{what}: shape {got.shape} vs {want.shape}"
    err = np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want)))
    assert err <= TOL, f"{what}: relative error {err:.3e}"


@pytest.mark.parametrize("name", ["panda", "ur5_robot"])
def test_every_quantity_matches_pinocchio(shared, name):
    golden = json.loads((shared / "golden" / f"{name}.json").read_text())
    model = delayref.Model.from_urdf(shared / "robots" / f"{name}.urdf")
    assert model.joint_names == golden["joint_names"]
    assert len(golden["samples"]) >= 5
    for k, s in enumerate(golden["samples"]):
        q, v, a = s["q"], s["v"], s["a"]
        close(delayref.rnea(model, q, v, a), s["tau"], f"{name}[{k}] rnea")
        close(delayref.crba(model, q), s["M"], f"{name}[{k}] crba")
        close(delayref.gravity_torques(model, q), s["g"], f"{name}[{k}] g")
        close(delayref.nonlinear_effects(model, q, v), s["h"], f"{name}[{k}] h")
        close(delayref.aba(model, q, v, s["tau_in"]), s["ddq"], f"{name}[{k}] aba")
        close(delayref.kinetic_energy(model, q, v), s["kinetic_energy"], f"{name}[{k}] T")
        close(delayref.potential_energy(model, q), s["potential_energy"], f"{name}[{k}] V")
        for link, ref in s["links"].items():
            x = delayref.frame_placement(model, q, link)
            close(x[:3, 3], ref["translation"], f"{name}[{k}] {link} translation")
            close(x[:3, :3], np.reshape(ref["rotation"], (3, 3)), f"{name}[{k}] {link} rotation")
            close(x[3], [0, 0, 0, 1], f"{name}[{k}] {link} last row")
            close(delayref.frame_jacobian(model, q, link), ref["jacobian"], f"{name}[{k}] {link} J")
            close(
                delayref.frame_bias_acceleration(model, q, v, link),
                ref["bias_acceleration"],
                f"{name}[{k}] {link} Jdot qdot",
            )


def test_point_jacobian_is_the_frame_jacobian_shifted(shared):
    # v_p = v_o + ω × r (r in world): an identity, checked against the frame Jacobian.
    model = delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf")
    q = [0.3, -1.1, 1.2, -0.4, 0.9, 0.2]
    p_local = np.array([0.01, -0.02, 0.05])
    j0 = delayref.frame_jacobian(model, q, "tool0")
    jp = delayref.point_jacobian(model, q, "tool0", p_local)
    r = delayref.frame_placement(model, q, "tool0")[:3, :3] @ p_local
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    close(jp[:3], j0[:3] - skew @ j0[3:], "linear rows")
    close(jp[3:], j0[3:], "angular rows")


def test_inputs_are_anything_numpy_converts(shared):
    model = delayref.Model.from_urdf(shared / "robots" / "ur5_robot.urdf")
    want = delayref.gravity_torques(model, np.zeros(6))
    for q in ([0, 0, 0, 0, 0, 0], (0.0,) * 6, np.zeros(6, dtype=np.float32), np.zeros(12)[::2]):
        assert np.array_equal(delayref.gravity_torques(model, q), want)
    assert isinstance(want, np.ndarray) and want.dtype == np.float64


def test_model_attributes_and_locks(shared):
    panda = delayref.Model.from_urdf(
        shared / "robots" / "panda.urdf",
        lock={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
    )
    assert panda.nv == 7 and len(panda.joint_names) == 7
    assert "panda_hand_tcp" in panda.frame_names
    assert panda.effort_limits.shape == (7,) and np.all(panda.effort_limits > 0)
    assert np.all(panda.lower_limits < panda.upper_limits)
    text = (shared / "robots" / "ur5_robot.urdf").read_text()
    assert delayref.Model.from_urdf_string(text).nv == 6
