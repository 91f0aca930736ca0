"""Issue 21's polishing grid under MuJoCo, the scenario as committed: the cells
of `examples/polish_grid` (see `examples/polish_grid/bars.rs`) run by
`delayref.mujoco.cosimulate` and held to the issue's bars, MuJoCo's
first-touch bar being 3/α (its constraint takes an impact as a heavier
tool would), then the curved parts at 10⁶ N/m. Writes markdown, worst
cells first; about 11 minutes:

    .venv/bin/python scripts/polish_grid_mujoco.py > docs/stiff_contacts/polish_grid_mujoco.md
"""

import math
import pathlib

import numpy as np

import delayref
import delayref.mujoco

ROOT = pathlib.Path(__file__).resolve().parents[1]
BARS = dict(passes=0.02, last_half=0.03, out_of_contact=0.01, touch_peak=3.0, late_peak=1.3,
            chatter=0.02, completion=1.5)


def grid():
    for k in (1e3, 1e4, 1e5, 1e6, 3e6):
        for mu in (0.3, 0.6):
            for force in (5.0, 10.0, 20.0):
                if k == 1e3 and force == 20.0:
                    continue
                for shift in (-0.005, 0.0, 0.005):
                    yield dict(k=k, mu=mu, force=force, shift=shift)


def scenario(c, approach=True):
    """The cell, as examples/polish_grid/bars.rs builds it."""
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("environment[0].stiffness", c["k"])
    s.set("environment[0].damping", 0.2 * math.sqrt(c["k"] * 3.0))
    s.set("environment[0].friction", c["mu"])
    pos = s.get("environment[0].position")  # the plate's centre, 2 cm under its top
    s.set("environment[0].position", [pos[0], pos[1], 0.38 + c["shift"]])
    s.set("drc.law[0].alpha", 1.0 / c["force"])
    if not approach:
        # As before issue 21: no approach, the 20 Hz rate filter.
        s.unset("drc.approach")
        s.set("drc.rate_filter", 20.0)
    return s


def other_cells():
    """bars.rs's other cells: the curved parts at 10⁶ N/m, the part at 0 and
    ± 5 mm along z, friction and α as bundled."""
    for name, contact in (("polish_cylinder_ur5e", "cylinder"), ("polish_dome_panda", "dome")):
        for shift in (-0.005, 0.0, 0.005):
            s = delayref.Scenario.load(ROOT / "scenarios" / f"{name}.toml")
            pos = s.get("environment[0].position")
            s.set("environment[0].stiffness", 1e6)
            s.set("environment[0].damping", 0.2 * math.sqrt(3e6))
            s.set("environment[0].position", [pos[0], pos[1], pos[2] + shift])
            yield name, contact, shift, s


def figures(res, force, plan, contact="table"):
    """bars.rs's measures on a co-simulation's record; `plan` is the
    path's duration, s."""
    sig = res.signals
    t, f = sig["t"], sig[f"F_{contact}"]
    a = 1.0 / force
    touch = np.flatnonzero(f > 0)
    if touch.size == 0:
        return None
    i0, t0 = touch[0], t[touch[0]]
    contact = f[i0:]
    half = contact[len(contact) // 2:]
    late = f[t >= t0 + 0.5]
    dt = t[1] - t[0]
    speed = np.sqrt(np.diff(sig["xd_x"]) ** 2 + np.diff(sig["xd_y"]) ** 2 + np.diff(sig["xd_z"]) ** 2) / dt
    run, keep = 0, []
    for k in range(1, len(t)):
        run = run + 1 if speed[k - 1] > 0.99 * 0.05 and f[k] > 0 else 0
        if run * dt > 0.3:
            keep.append(f[k])
    done = res.summary["completion_time"]
    return dict(
        passes=abs(np.mean(keep) * a - 1.0) if keep else math.inf,
        last_half=abs(half.mean() * a - 1.0),
        out_of_contact=float(np.mean(late <= 0)) if late.size else 0.0,
        touch_peak=float(f[(t >= t0) & (t <= t0 + 0.5)].max()) * a,
        late_peak=float(late.max(initial=0.0)) * a,
        chatter=a * math.sqrt(np.mean(np.diff(half) ** 2)),
        completion=done / plan if done is not None else math.inf,
    )


def main():
    rows = []
    for c in grid():
        s = scenario(c)
        fig = figures(delayref.mujoco.cosimulate(s), c["force"], s.robot()["path_duration"])
        misses = [k for k, bar in BARS.items() if fig is None or not fig[k] <= bar]
        worst = math.inf if fig is None else max(fig[k] / bar for k, bar in BARS.items())
        rows.append((worst, c, fig, misses))
    rows.sort(key=lambda r: -r[0])
    ok = sum(1 for r in rows if not r[3])
    print("# The polishing grid with `[drc.approach]` under MuJoCo (issue 21)\n")
    print("Written by `scripts/polish_grid_mujoco.py`: the cells of `examples/polish_grid` under "
          "`delayref.mujoco.cosimulate` (MuJoCo 4.0.1, 1 ms). Bars as there, the first-touch peak's "
          f"3/α. **{ok}/{len(rows)} cells meet every bar.**\n")
    print("| k (N/m) | μ | 1/α (N) | table (mm) | passes | last half | out | touch peak | later peak | chatter | completion | misses |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for _, c, f, misses in rows:
        if f is None:
            print(f"| {c['k']:.0e} | {c['mu']} | {c['force']:g} | {c['shift'] * 1e3:+.0f} | never touches | | | | | | | all |")
            continue
        print(f"| {c['k']:.0e} | {c['mu']} | {c['force']:g} | {c['shift'] * 1e3:+.0f} | {f['passes']:.4f} | "
              f"{f['last_half']:.4f} | {f['out_of_contact'] * 100:.2f} % | {f['touch_peak']:.2f} | "
              f"{f['late_peak']:.2f} | {f['chatter']:.4f} | {f['completion']:.2f} | {', '.join(misses)} |")
    print("\n## The curved parts at 10⁶ N/m\n")
    print("`polish_cylinder_ur5e.toml` and `polish_dome_panda.toml` as committed, the part's stiffness "
          "10⁶ N/m (damping at ζ = 0.1 for 3 kg) and its height shifted along z (bars.rs's other cells).\n")
    print("| scenario | part (mm) | passes | last half | out | touch peak | later peak | chatter | completion | misses |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, contact, shift, s in other_cells():
        alpha = s.get("drc.law[0].alpha")
        f = figures(delayref.mujoco.cosimulate(s), 1.0 / alpha, s.robot()["path_duration"], contact)
        misses = [k for k, bar in BARS.items() if f is None or not f[k] <= bar]
        print(f"| {name} | {shift * 1e3:+.0f} | {f['passes']:.4f} | {f['last_half']:.4f} | "
              f"{f['out_of_contact'] * 100:.2f} % | {f['touch_peak']:.2f} | {f['late_peak']:.2f} | "
              f"{f['chatter']:.4f} | {f['completion']:.2f} | {', '.join(misses)} |")


if __name__ == "__main__":
    main()
