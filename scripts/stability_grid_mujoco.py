"""The sampled-stability grid of issue 20 under MuJoCo, for comparison
(not a bar): every cell of `docs/stability/grid.json` (run `cargo run
--release --example stability_grid` first), all of them torque cells, run
by `delayref.mujoco.cosimulate` at the grid's 0.1 ms step with 1 ms
control, judged by the same criterion (chatter above 0.02 or more than
1 % out of contact from 0.5 s after the first touch), beside the sampled
analysis's prediction and delayref's own simulation. MuJoCo's contact is
its own soft constraint (`docs/validation.md`: it answers part of a load
within a step, and the rest as if the tool were heavier), so this is a
figure to read, not a bar.

    .venv/bin/python scripts/stability_grid_mujoco.py > docs/stability/mujoco.md
"""

import json
import math
import multiprocessing
import pathlib

import numpy as np

import delayref
import delayref.mujoco

ROOT = pathlib.Path(__file__).resolve().parents[1]
# `[drc.approach]`'s default stiffness bound, N/m (ApproachSettings).
APPROACH_BOUND = 3e6


def verdict(t, f, alpha):
    """Issue 20's criterion (`analysis::trace`): (settles, chatter, out)."""
    t, f = np.asarray(t), np.asarray(f)
    touch = np.flatnonzero(f > 0)
    if touch.size == 0:
        return False, float("nan"), float("nan")
    i0 = touch[0]
    contact = f[i0:]
    half = contact[len(contact) // 2:]
    late = f[t >= t[i0] + 0.5]
    chatter = alpha * math.sqrt(np.mean(np.diff(half) ** 2)) if half.size > 1 else 0.0
    out = float(np.mean(late <= 0)) if late.size else 0.0
    return chatter <= 0.02 and out <= 0.01, chatter, out


def run(row):
    s = row["spec"]
    sc = delayref.Scenario.load(str(ROOT / "scenarios/polish_ur5e.toml"))
    if s["approach"]:
        # The grid's cells: the approach bounds the first impact, the force
        # loop after the touch is the law's own (examples/stability_grid).
        sc.set("drc.approach.regulate", False)
    else:
        sc.unset("drc.approach")  # as it was for issue 20 (before issue 21)
    for k, v in [
        ("drc.rate_filter", 20.0),
        ("sim.duration", 16.0 if s["approach"] else 12.0),
        ("sim.dt", 1e-4),
        ("sim.control_period", 1e-3),
        ("environment[0].stiffness", s["k"]),
        ("environment[0].damping", 0.5 * math.sqrt(s["k"])),
        ("environment[0].friction", s["mu"]),
        ("drc.law[0].alpha", s["alpha"]),
        ("plant.torque_latency", s["latency"]),
    ]:
        sc.set(k, v)
    try:
        res = delayref.mujoco.cosimulate(sc)
        return verdict(res.signals["t"], res.signals["F_table"], s["alpha"]), None
    except Exception as e:  # noqa: BLE001 - a failed cell is reported, not hidden
        return None, str(e)


def cause(spec, pred, mj):
    """The likely cause of a disagreement (docs/validation.md, the
    `delayref.mujoco` module docs)."""
    if spec["k"] < delayref.mujoco.PLATE_STIFFNESS:
        return ("a plane this soft is, under MuJoCo, a plate of "
                f"{delayref.mujoco.PLATE_MASS} kg on a spring-loaded slide: another plant, "
                "with the plate's own mode in the loop")
    if pred and not mj and spec["k"] < 1e5:
        return ("MuJoCo's impedance makes the tool act 1/(1 − d) times heavier on the contact "
                f"(d = {delayref.mujoco.IMPEDANCE}): on a soft table a slow, lightly damped "
                "contact mode that rings where delayref's spring does not")
    rigid = ("MuJoCo's contact takes up most of a load within a step, as a rigid surface "
             "does: the loop's tick-to-tick gain there (rigid_contact_gains) is higher "
             "than through delayref's penalty spring")
    if pred and not mj and spec["approach"] and spec["k"] > APPROACH_BOUND:
        return (f"{rigid}; beyond the approach's stiffness bound ({APPROACH_BOUND:.0e} N/m) "
                "the first impact is not held to the budget, and it bounces")
    if pred and not mj and spec["mu"] > 0:
        return (f"{rigid}; with friction on a stiff table MuJoCo's contact loses touch while "
                "sliding (issue 21's MuJoCo runs, docs/stiff_contacts.md)")
    if pred and not mj:
        return f"{rigid}, and a first impact bounces"
    return ("MuJoCo's impedance makes the tool act heavier on the contact "
            f"(1/(1 − d), d = {delayref.mujoco.IMPEDANCE}): a slower contact mode, with "
            "more phase margin at the loop's crossover")


def main():
    rows = json.loads((ROOT / "docs/stability/grid.json").read_text())["rows"]
    with multiprocessing.Pool(2) as pool:
        results = pool.map(run, rows)
    agree_pred = agree_sim = n = 0
    lines = []
    for row, (res, err) in zip(rows, results):
        s = row["spec"]
        pred, sim = row["predicted_stable"], row["settles"]
        if res is None:
            lines.append(f"| {s['k']:.0e} | {s['mu']} | {s['latency'] * 1e3:.0f} | {s['alpha']:.4f} | "
                         f"{'stable' if pred else 'unstable'} | {'settles' if sim else 'does not'} | "
                         f"failed: {err} | | | |")
            continue
        mj, chatter, out = res
        n += 1
        agree_pred += mj == pred
        agree_sim += mj == sim
        why = "" if mj == pred else cause(s, pred, mj)
        lines.append(f"| {s['k']:.0e} | {s['mu']} | {s['latency'] * 1e3:.0f} | {s['alpha']:.4f} | "
                     f"{'stable' if pred else 'unstable'} | {'settles' if sim else 'does not'} | "
                     f"{'settles' if mj else 'does not'} | {chatter:.4f} | {100 * out:.2f} | {why} |")
    print("# The sampled-stability grid under MuJoCo (issue 20)\n")
    print(f"Written by `scripts/stability_grid_mujoco.py` with MuJoCo {delayref.mujoco.MUJOCO_VERSION}: "
          "the cells of `docs/stability/grid.md` (the approach bounding the first impact, the law's "
          "own force loop after it; issue 20's five table cells without it) co-simulated at the "
          "same 0.1 ms step and 1 ms control, judged by the same criterion. A figure to read, not "
          "a bar: MuJoCo's contact is another model of the same table.\n")
    print(f"**MuJoCo agrees with the sampled analysis in {agree_pred} of {n} cells "
          f"({100 * agree_pred / max(n, 1):.1f} %), and with delayref's simulation in {agree_sim} "
          f"({100 * agree_sim / max(n, 1):.1f} %).**\n")
    print("| k (N/m) | μ | latency (ms) | α | predicted | delayref | MuJoCo | chatter | off (%) | likely cause of a mismatch |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for line in lines:
        print(line)


if __name__ == "__main__":
    main()
