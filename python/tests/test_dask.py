"""The Dask example runs a Monte-Carlo study on a local cluster of two
workers and writes the command line's files, for the same seed."""

import subprocess
import sys

import pytest

import dask.distributed  # noqa: F401  (a hard requirement of the test environment)

import delayref
from conftest import ROOT, delayref_binary

STUDY = """
[[vary]]
field = "plant.payload.mass"
dist = "uniform"
low = 0.0
high = 2.0

[[vary]]
field = "environment[0].stiffness"
dist = "loguniform"
low = 0.3
high = 3.0
apply = "scale"
"""


def test_the_dask_example_gives_the_command_lines_rows(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    scenario = ROOT / "scenarios" / "polish_ur5e.toml"
    cli, dask_out = tmp_path / "cli", tmp_path / "dask"
    subprocess.run([str(delayref_binary()), "montecarlo", str(scenario), "--study", str(study),
                    "--runs", "6", "--seed", "4", "--out", str(cli)], check=True, capture_output=True)
    subprocess.run([sys.executable, str(ROOT / "python" / "examples" / "dask_montecarlo.py"),
                    str(scenario), "--study", str(study), "--runs", "6", "--seed", "4",
                    "--workers", "2", "--chunk", "2", "--out", str(dask_out)],
                   check=True, capture_output=True, timeout=300)
    for name in ["rows.csv", "study.json", "report.json", "report.md", "force_error.png"]:
        assert (dask_out / name).read_bytes() == (cli / name).read_bytes(), name


def test_study_runs_are_independent_of_how_they_are_split():
    s = delayref.Scenario.load(ROOT / "scenarios" / "polish_ur5e.toml")
    s.set("sim.duration", 4.0)
    one = delayref.study_runs(s, STUDY, 9, [0, 1, 2])
    split = delayref.study_runs(s, STUDY, 9, [2]) + delayref.study_runs(s, STUDY, 9, [0, 1])
    assert sorted(one) == sorted(split)
    with pytest.raises(ValueError, match="vary"):
        delayref.study_runs(s, "[[vary]]\nfield = 'x'\ndist = 'uniform'\n", 0, [0])
    with pytest.raises(ValueError, match="each of runs"):
        delayref.write_study("unused", s, STUDY, 9, 4, one)
