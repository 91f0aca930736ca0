"""Benchmarks of the Python package: medians, in µs per call unless said.

    python python/bench.py [--json]

- `Controller.step` on the bundled UR5e polishing scenario (a tick in contact);
- `rnea`, `crba`, `aba` on the shared Panda (9 joints), beside Pinocchio's
  Python bindings on the same inputs when `pinocchio` is installed
  (`pip install pin`);
- `Scenario.run()` on the polishing scenario beside `delayref run`, both as
  wall time of the whole job, with the time spent writing files apart.

Each figure is the median over batches (a batch's mean per call), so a
noisy neighbour inflates single batches rather than the result.
"""

import argparse
import json
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

# Run as `python python/bench.py`, Python puts python/ first on the path,
# where the source package (without its native module) would shadow the
# installed one.
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() != pathlib.Path(__file__).resolve().parent]
import delayref  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"


def per_call_us(fn, calls=2000, batches=25):
    fn()
    means = []
    for _ in range(batches):
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            fn()
        means.append((time.perf_counter_ns() - t0) / calls / 1e3)
    return statistics.median(means)


def median_s(fn, repeats=5):
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench_controller():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    c = s.controller()
    q = np.array(s.get("robot.initial_q"), dtype=float)
    v = np.zeros(6)
    forces = {"table": 10.0}
    c.reset(q)
    t = [3.0]
    # Two positions 1e-9 rad apart in turn (as in bench_dynamics).
    qs = [q, q + 1e-9]
    turn = [0]

    def tick():
        turn[0] ^= 1
        c.step(t[0], qs[turn[0]], v, forces)
        t[0] += 0.001

    return per_call_us(tick)


def bench_dynamics():
    urdf = SHARED / "robots" / "panda.urdf"
    m = delayref.Model.from_urdf(urdf)
    rng = np.random.default_rng(1)
    q, v, a = (rng.uniform(-1, 1, m.nv) for _ in range(3))
    # Two positions 1e-9 rad apart, taken in turn: delayref keeps each
    # joint's last sine and cosine for the next pass at the same q, and a
    # loop sees a new q every tick, so each call takes its own (Pinocchio
    # gets the same inputs).
    qs = [q, q + 1e-9]
    turn = [0]

    def next_q():
        turn[0] ^= 1
        return qs[turn[0]]

    out = {
        "rnea": per_call_us(lambda: delayref.rnea(m, next_q(), v, a), calls=5000),
        "crba": per_call_us(lambda: delayref.crba(m, next_q()), calls=5000),
        "aba": per_call_us(lambda: delayref.aba(m, next_q(), v, a), calls=5000),
    }
    ref = {}
    try:
        import pinocchio as pin
    except ImportError:
        pin = None
    if pin is not None:
        pm = pin.buildModelFromUrdf(str(urdf))
        pd = pm.createData()
        assert pm.nv == m.nv
        ref = {
            "rnea": per_call_us(lambda: pin.rnea(pm, pd, next_q(), v, a), calls=5000),
            "crba": per_call_us(lambda: pin.crba(pm, pd, next_q()), calls=5000),
            "aba": per_call_us(lambda: pin.aba(pm, pd, next_q(), v, a), calls=5000),
        }
    return out, ref


def bench_run():
    path = ROOT / "scenarios" / "polish_ur5e.toml"
    s = delayref.Scenario.load(path)
    s.run()  # builds the cell once (URDF, workspace check), as the CLI does per call
    run = median_s(lambda: s.run())
    tmp = pathlib.Path(tempfile.mkdtemp())
    result = s.run()
    write = median_s(lambda: result.write(tmp / "py"))
    cli = ROOT / "target" / "release" / "delayref"
    out = {"python_run_s": run, "python_write_s": write}
    if cli.is_file():
        whole = median_s(lambda: subprocess.run([str(cli), "run", str(path), "--out", str(tmp / "cli")],
                                                check=True, capture_output=True))
        bare = median_s(lambda: subprocess.run(
            [str(cli), "run", str(path), "--out", str(tmp / "bare"),
             "--set", "output.csv=false", "--set", "output.plots=false"],
            check=True, capture_output=True))
        out.update({"cli_run_with_files_s": whole, "cli_run_summary_only_s": bare})
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args()
    res = {"controller_step_us": bench_controller()}
    ours, pin = bench_dynamics()
    res["dynamics_us"] = ours
    res["pinocchio_us"] = pin or None
    res["run"] = bench_run()
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"Controller.step (polish_ur5e, in contact): {res['controller_step_us']:.2f} µs")
    for k, v in ours.items():
        p = f"   Pinocchio {pin[k]:.2f} µs" if pin else "   (pinocchio not installed)"
        print(f"{k:5s} (shared Panda, 9 joints): {v:.2f} µs{p}")
    r = res["run"]
    print(f"Scenario.run() polish_ur5e: {r['python_run_s']*1e3:.0f} ms, RunResult.write: {r['python_write_s']*1e3:.0f} ms")
    if "cli_run_with_files_s" in r:
        print(f"delayref run (whole process): {r['cli_run_with_files_s']*1e3:.0f} ms with files, "
              f"{r['cli_run_summary_only_s']*1e3:.0f} ms with summary.json only")
    return 0


if __name__ == "__main__":
    sys.exit(main())
