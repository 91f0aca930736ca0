"""Runs a scenario's controller against MuJoCo and writes the same files as
`delayref run` (signals.csv, the four plots, summary.json), plus the MJCF
that was built (and with --replay the 3D replay page).

    python python/examples/mujoco_cosim.py scenarios/polish_ur5e.toml --out out/polish_mujoco
    python python/examples/mujoco_cosim.py scenarios/polish_ur5e.toml --set drc.rate_filter=0  # the paper's DRC: chatters

Needs `pip install ./python mujoco==4.0.1`.
"""

import argparse
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
# Run from the repository, Python puts python/examples first on the path;
# keep the source package (without its native module) out of the way.
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() not in (HERE, HERE.parent)]

import delayref  # noqa: E402
import delayref.mujoco as dm  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=pathlib.Path)
    ap.add_argument("--out", type=pathlib.Path, default=None, help="output folder (default out/<name>_mujoco)")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="override a field")
    ap.add_argument("--duration", type=float, default=None, help="simulated time, s")
    ap.add_argument("--replay", action="store_true",
                    help="also write replay.html (`delayref replay OWN_RUN THIS_RUN` overlays the two)")
    args = ap.parse_args(argv)
    scenario = delayref.Scenario.load(args.scenario)
    for s in args.set:
        path, _, value = s.partition("=")
        scenario.set(path, value)
    out = args.out or pathlib.Path("out") / f"{args.scenario.stem}_mujoco"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = dm.cosimulate(scenario, duration=args.duration, save_xml=str(out / "model.xml"))
    wall = time.perf_counter() - t0
    for f in result.write(out, replay=args.replay):
        print("wrote", f)
    print("wrote", out / "model.xml")
    simulated = float(result.signals["t"][-1])
    print(f"{simulated:.2f} s simulated in {wall:.2f} s ({simulated / wall:.0f}× real time)")
    for name, c in result.summary["contacts"].items():
        if c["max_normal_force"] > 0:
            print(f"{name}: steady {c['steady_normal_force']:.4f} N, peak {c['max_normal_force']:.3f} N")
    return 0


if __name__ == "__main__":
    sys.exit(main())
