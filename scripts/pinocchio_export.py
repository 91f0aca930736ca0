#!/usr/bin/env python3
"""Exports a URDF as Pinocchio parses it (joints, placements, inertias, one
frame) to a plain text file that scripts/pinocchio_bench.cpp rebuilds with
Pinocchio's C++ API (its header-only URDF parser does not compile against
the pip package's headers).

usage: pinocchio_export.py URDF FRAME OUT
"""
import sys

import numpy as np
import pinocchio as pin

urdf, frame, out = sys.argv[1:4]
m = pin.buildModelFromUrdf(urdf)
lines = [f"{m.njoints - 1}"]
for j in range(1, m.njoints):
    jm = m.joints[j]
    kind = jm.shortname()
    axis = [0.0, 0.0, 0.0]
    if "Unaligned" in kind:
        axis = list(jm.extract().axis) if hasattr(jm.extract(), "axis") else axis
    x = m.jointPlacements[j]
    y = m.inertias[j]
    vals = list(np.asarray(x.rotation).flatten()) + list(x.translation)
    vals += [y.mass] + list(y.lever) + list(np.asarray(y.inertia).flatten()) + axis
    lines.append(f"{kind} {m.parents[j]} " + " ".join(repr(float(v)) for v in vals))
f = m.frames[m.getFrameId(frame, pin.BODY)]
lines.append(f"{f.parentJoint} " + " ".join(repr(float(v)) for v in list(np.asarray(f.placement.rotation).flatten()) + list(f.placement.translation)))
open(out, "w").write("\n".join(lines) + "\n")
