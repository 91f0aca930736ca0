#!/usr/bin/env python3
"""Pinocchio's reading of the shared UR5 and Panda URDFs with their meshes
resolved from the example-robot-data package (issue 37).

For each robot it records what `buildModelFromUrdf(urdf, package_dirs)`
and `buildGeomFromUrdf(..., COLLISION / VISUAL, package_dirs)` give:
- every collision and visual geometry object: its link, its parent joint,
  the mesh file relative to the package prefix's `share/` (null for a
  primitive), its triangles as coal reads them (assimp), and its placement
  in the parent joint's frame;
- the dynamics (tau, M, g) at three states.

Writes python/tests/data/packages_pinocchio.json, committed, which
python/tests/test_packages.py checks delayref against. Run from the
repository root, with Pinocchio and example-robot-data installed:

    pip install pin example-robot-data
    python3 scripts/pinocchio_packages.py
"""
import json
import os
import sys

import numpy as np
import pinocchio as pin

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
SHARED = os.path.join(ROOT, "..", "shared", "robots")
PREFIX = os.path.join(sys.prefix, "lib", f"python{sys.version_info.major}.{sys.version_info.minor}",
                      "site-packages", "cmeel.prefix")
SHARE = os.path.join(PREFIX, "share")
ROBOTS = {"ur5": "ur5_robot.urdf", "panda": "panda.urdf"}


def geometry(model, urdf, kind):
    geom = pin.buildGeomFromUrdf(model, urdf, kind, package_dirs=[SHARE])
    out = []
    for g in geom.geometryObjects:
        # A primitive's meshPath is its kind ("BOX"): no file.
        is_mesh = os.path.splitext(g.meshPath)[1].lower() in (".stl", ".dae", ".obj")
        path = os.path.realpath(g.meshPath) if is_mesh else None
        out.append({
            # Pinocchio names a link's geometries <link>_<index>.
            "link": g.name.rsplit("_", 1)[0],
            "parent_joint": model.names[g.parentJoint],
            "mesh": os.path.relpath(path, os.path.realpath(SHARE)) if path else None,
            # Triangles as coal (hpp-fcl) reads the file, through assimp.
            "triangles": int(g.geometry.num_tris) if is_mesh else None,
            "translation": g.placement.translation.tolist(),
            "rotation": g.placement.rotation.tolist(),
        })
    return out


def dynamics(model, rng):
    data = model.createData()
    samples = []
    for k in range(3):
        q = pin.randomConfiguration(model) if k else pin.neutral(model)
        v = rng.uniform(-1.0, 1.0, model.nv)
        a = rng.uniform(-1.0, 1.0, model.nv)
        samples.append({
            "q": q.tolist(), "v": v.tolist(), "a": a.tolist(),
            "tau": pin.rnea(model, data, q, v, a).tolist(),
            "M": pin.crba(model, data, q).tolist(),
            "g": pin.computeGeneralizedGravity(model, data, q).tolist(),
        })
    return samples


def main():
    rng = np.random.default_rng(37)
    np.random.seed(37)
    out = {"pinocchio": pin.__version__, "robots": {}}
    for name, file in ROBOTS.items():
        urdf = os.path.join(SHARED, file)
        model = pin.buildModelFromUrdf(urdf)
        # Joint placements: Pinocchio's names are the URDF's joints.
        out["robots"][name] = {
            "urdf": file,
            "joint_names": list(model.names[1:]),
            "collision": geometry(model, urdf, pin.GeometryType.COLLISION),
            "visual": geometry(model, urdf, pin.GeometryType.VISUAL),
            "samples": dynamics(model, rng),
        }
    dest = os.path.join(ROOT, "python", "tests", "data", "packages_pinocchio.json")
    os.makedirs(os.path.dirname(dest), exist_ok=True)
    with open(dest, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print("wrote", dest)


if __name__ == "__main__":
    main()
