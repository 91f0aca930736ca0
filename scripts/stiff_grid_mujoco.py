"""The stiff-contact grid of issue 19 under MuJoCo, for comparison (not a
bar): every cell of `examples/stiff_grid/cells.rs` run by
`delayref.mujoco.cosimulate`, its mean over the last half of the contact,
its peak and its time out of contact beside delayref's own figures from
`docs/stiff_contacts/grid.json` (run `cargo run --release --example
stiff_grid` first). MuJoCo's contact is its own soft constraint (its
`solref`/`solimp` set from the stiffness and damping, see
`docs/validation.md`), so the two are different models of the same cell.

    .venv/bin/python scripts/stiff_grid_mujoco.py > docs/stiff_contacts/mujoco.md
"""

import json
import math
import pathlib

import numpy as np

import delayref
import delayref.mujoco

ROOT = pathlib.Path(__file__).resolve().parents[1]
ALPHA = 0.1


def stats(t, f):
    """Mean over the last half of the contact, peak and time out of contact
    from 0.5 s after the first touch (`analysis::trace`'s definitions)."""
    t, f = np.asarray(t), np.asarray(f)
    touch = np.flatnonzero(f > 0)
    if touch.size == 0:
        return None
    i0 = touch[0]
    contact = f[i0:]
    half = contact[len(contact) // 2:]
    late = f[t >= t[i0] + 0.5]
    chatter = ALPHA * math.sqrt(np.mean(np.diff(half) ** 2))
    return dict(mean=float(half.mean()), peak=float(f.max()), chatter=chatter,
                out=float(np.mean(late <= 0)) if late.size else 0.0)


def main():
    rows = json.loads((ROOT / "docs/stiff_contacts/grid.json").read_text())
    print("# The stiff-contact grid under MuJoCo (issue 19)\n")
    print("Written by `scripts/stiff_grid_mujoco.py`; delayref's figures are "
          "`docs/stiff_contacts/grid.json`'s (1 ms). MuJoCo 4.0.1 at the scenario's 1 ms.\n")
    print("| k (N/m) | ζ | μ | mean: delayref / MuJoCo (N) | peak (N) | chatter | out of contact |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        s = delayref.Scenario.load(str(ROOT / "scenarios/polish_ur5e.toml"))
        # As it was for issue 19 (before issue 21's approach).
        s.unset("drc.approach")
        s.set("drc.rate_filter", 20.0)
        s.set("sim.duration", 12.0)
        s.set("environment[0].stiffness", r["k"])
        s.set("environment[0].damping", r["damping"])
        s.set("environment[0].friction", r["mu"])
        try:
            res = delayref.mujoco.cosimulate(s)
            m = stats(res.signals["t"], res.signals["F_table"])
        except Exception as e:  # noqa: BLE001 - a failed cell is reported, not hidden
            m = None
            print(f"<!-- {r['k']:.0e} {r['zeta']} {r['mu']}: {e} -->")
        d = r["comparison"]["run"]
        if m is None:
            mj = ("–",) * 4
        else:
            mj = (f"{m['mean']:.3f}", f"{m['peak']:.1f}", f"{m['chatter']:.4f}", f"{m['out']:.4f}")
        print(f"| {r['k']:.0e} | {r['zeta']} | {r['mu']} | {d['mean']:.3f} / {mj[0]} | "
              f"{d['peak']:.1f} / {mj[1]} | {d['chatter']:.4f} / {mj[2]} | "
              f"{d['out_of_contact']:.4f} / {mj[3]} |")


if __name__ == "__main__":
    main()
