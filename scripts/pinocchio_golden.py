#!/usr/bin/env python3
"""Reference dynamics from Pinocchio for the URDFs bundled with delayref.

Writes tests/golden/<robot>.json in the layout of ../shared/golden (see
../shared/README.md): joint_names, gravity, links, samples of q, v, a -> tau,
M, g, h, tau_in -> ddq, energies and per-link pose, world-aligned Jacobian and
classical bias acceleration. Run from the repository root:

    pip install pin        # Pinocchio's Python bindings
    python3 scripts/pinocchio_golden.py

The JSON is committed, so the Rust tests need no Python.
"""
import json
import os

import numpy as np
import pinocchio as pin

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")

# (URDF path, links to record)
ROBOTS = {
    "paper_sdof": ("robots/paper_sdof.urdf", ["cart", "tool"]),
    "planar_2link": ("robots/planar_2link.urdf", ["link1", "link2", "tip"]),
    "ur5e": ("robots/ur5e.urdf", ["tool0", "wrist_3_link", "forearm_link"]),
    "panda_arm": ("robots/panda_arm.urdf", ["panda_flange", "panda_link7", "panda_link4"]),
    "branched": ("tests/data/branched.urdf", ["head", "left_hand", "right_slider", "torso"]),
}
SAMPLES = 12


def to_pin_q(model, q):
    """Our q (one value per joint) -> Pinocchio's (cos, sin) for continuous joints."""
    out = []
    for j, x in zip(model.joints[1:], q):
        if j.nq == 2:
            out += [np.cos(x), np.sin(x)]
        else:
            out.append(x)
    return np.array(out)


def sample(model, rng, k):
    nv = model.nv
    if k == 0:
        return np.zeros(nv), np.zeros(nv), np.zeros(nv), np.zeros(nv)
    lo, hi = [], []
    for j in model.joints[1:]:
        if j.nq == 2:
            lo.append(-np.pi), hi.append(np.pi)
        else:
            lo.append(max(model.lowerPositionLimit[j.idx_q], -np.pi))
            hi.append(min(model.upperPositionLimit[j.idx_q], np.pi))
    q = rng.uniform(lo, hi)
    return q, rng.uniform(-1.5, 1.5, nv), rng.uniform(-2.0, 2.0, nv), rng.uniform(-10.0, 10.0, nv)


def golden(name, urdf, links):
    model = pin.buildModelFromUrdf(os.path.join(ROOT, urdf))
    data = model.createData()
    rng = np.random.default_rng(20261212 + sum(map(ord, name)))
    out = {
        "urdf": urdf,
        "reference": f"Pinocchio {pin.__version__}",
        "gravity": list(model.gravity.linear),
        "joint_names": list(model.names[1:]),
        "joint_kinds": [j.shortname() for j in model.joints[1:]],
        "conventions": {
            "q": "one angle or position per joint, velocity order",
            "jacobian": "world-aligned, at the link frame origin, rows vx vy vz wx wy wz",
            "bias_acceleration": "classical acceleration of the link origin with ddq=0, rows as jacobian",
            "M": "full symmetric mass matrix",
        },
        "links": links,
        "samples": [],
    }
    for k in range(SAMPLES):
        q, v, a, tau_in = sample(model, rng, k)
        qp = to_pin_q(model, q)
        tau = pin.rnea(model, data, qp, v, a).copy()
        M = np.asarray(pin.crba(model, data, qp)).reshape(model.nv, model.nv).copy()
        M = np.triu(M) + np.triu(M, 1).T
        g = pin.computeGeneralizedGravity(model, data, qp).copy()
        h = pin.nonLinearEffects(model, data, qp, v).copy()
        ddq = pin.aba(model, data, qp, v, tau_in).copy()
        ke = pin.computeKineticEnergy(model, data, qp, v)
        pe = pin.computePotentialEnergy(model, data, qp)
        pin.forwardKinematics(model, data, qp, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, qp)
        per_link = {}
        for ln in links:
            fid = model.getFrameId(ln, pin.BODY)
            assert fid < model.nframes, ln
            x = data.oMf[fid]
            jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            per_link[ln] = {
                "translation": list(x.translation),
                "rotation": x.rotation.tolist(),
                "jacobian": np.asarray(jac).reshape(6, model.nv).tolist(),
                "bias_acceleration": list(acc.vector),
            }
        out["samples"].append({
            "q": list(q), "v": list(v), "a": list(a), "tau": list(tau), "M": M.tolist(),
            "g": list(g), "h": list(h), "tau_in": list(tau_in), "ddq": list(ddq),
            "kinetic_energy": float(ke), "potential_energy": float(pe), "links": per_link,
        })
    path = os.path.join(ROOT, "tests", "golden", f"{name}.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print("wrote", os.path.relpath(path, ROOT), out["joint_names"])


def main():
    for name, (urdf, links) in ROBOTS.items():
        golden(name, urdf, links)


if __name__ == "__main__":
    main()
