"""Runs a Monte-Carlo study (delayref montecarlo's) on a Dask cluster and
writes the same files as the command line, for the same seed.

    python python/examples/dask_montecarlo.py scenarios/polish_ur5e.toml \\
        --study scenarios/studies/polish_ur5e.toml --runs 200 --seed 1 --workers 2
    python python/examples/dask_montecarlo.py ... --scheduler tcp://HOST:8786

Without --scheduler it starts a LocalCluster of --workers processes, one
thread each; with it, the same code runs on that cluster. What travels to
the workers is text: the scenario pickles as its file's text plus its
overrides (a Scenario's pickle), the study as its file's text, and the rows
come back as the lines of rows.csv. Each worker runs its runs one after
the other in one Rust thread (delayref.study_runs). On a real cluster the
scenario's URDF must be at the same path on every worker (a shared file
system), as its path is resolved there.

Needs `pip install ./python "dask[distributed]"`.
"""

import argparse
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
# Run from the repository, Python puts python/examples first on the path;
# keep the source package (without its native module) out of the way.
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() not in (HERE, HERE.parent)]

import delayref  # noqa: E402


def _runs(scenario, study, seed, indices):
    """One task: some of the study's runs, on a worker."""
    import delayref as d  # noqa: PLC0415  (imported on the worker)

    return d.study_runs(scenario, study, seed, indices)


def run_study(client, scenario, study, runs, seed, chunk=8):
    """Every run of the study on `client`'s cluster, `chunk` runs a task;
    returns their rows.csv lines."""
    chunks = [list(range(i, min(i + chunk, runs))) for i in range(0, runs, chunk)]
    futures = client.map(_runs, [scenario] * len(chunks), [study] * len(chunks),
                         [seed] * len(chunks), chunks, pure=False)
    return [line for part in client.gather(futures) for line in part]


def main(argv=None) -> int:
    from dask.distributed import Client, LocalCluster  # noqa: PLC0415

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=pathlib.Path)
    ap.add_argument("--study", type=pathlib.Path, required=True)
    ap.add_argument("--runs", type=int, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=pathlib.Path, default=None,
                    help="output folder (default out/<name>_montecarlo_dask)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster workers (without --scheduler)")
    ap.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    ap.add_argument("--chunk", type=int, default=8, help="runs per task")
    args = ap.parse_args(argv)
    scenario = delayref.Scenario.load(args.scenario)
    study = args.study.read_text()
    out = args.out or pathlib.Path("out") / f"{args.scenario.stem}_montecarlo_dask"
    if args.scheduler:
        client, cluster = Client(args.scheduler), None
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        lines = run_study(client, scenario, study, args.runs, args.seed, args.chunk)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    for f in delayref.write_study(out, scenario, study, args.seed, args.runs, lines,
                                  name=str(args.scenario)):
        print("wrote", f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
