"""The sensorless polishing cell's robustness, for each way of measuring
the force (issue 33; docs/robustness.md, "Without a wrist sensor").

Runs, with the release command line (`cargo build --release` first):

* the Monte-Carlo study scenarios/studies/polish_panda_sensorless.toml,
  200 runs, seed 1, on three cells: link-side torque sensors (as bundled),
  motor currents (the observer told the friction), and a wrist
  force/torque sensor under the same plant;
* one-field sweeps from the bundled scenario: how much of each model error
  a cell tolerates before the 5 % bar fails (`delayref sweep --field`,
  judged by runs).

Writes docs/robustness/sensorless/<cell>/ (the study's rows.csv,
study.json, report.md, report.json, force_error.png) and
docs/robustness/sensorless/tolerance.md|json. About 4 minutes on 2 cores.

    .venv/bin/python scripts/sensorless_study.py
"""

import csv
import json
import pathlib
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parent.parent
DELAYREF = ROOT / "target" / "release" / "delayref"
SCENARIO = "scenarios/polish_panda_sensorless.toml"
STUDY = "scenarios/studies/polish_panda_sensorless.toml"
OUT = ROOT / "docs" / "robustness" / "sensorless"

# The Panda's effort limits are 87 N·m (joints 1-4) and 12 N·m (5-7):
# 2 % of them is what the motor-current observer is told.
KNOWN_COULOMB = "[1.74,1.74,1.74,1.74,0.24,0.24,0.24]"
KNOWN_VISCOUS = "[0.3,0.3,0.3,0.3,0.3,0.3,0.3]"

CELLS = {
    "link": [],
    "motor_current": [
        "--set", "plant.torque_sensor.kind=motor_current",
        "--set", f"drc.force_estimate.friction.viscous={KNOWN_VISCOUS}",
        "--set", f"drc.force_estimate.friction.coulomb={KNOWN_COULOMB}",
    ],
    "wrist": [
        "--unset", "drc.force_estimate",
        "--set", "drc.sensor.tare_samples=100",
        "--set", "sensor.noise_force=0.1",
    ],
}

# The sweeps start from the bundled plant, which has no dry friction: the
# motor-current observer is told its viscous friction only, so that the
# dry-friction sweep is of friction it does not know.
SWEEP_CELLS = {
    **CELLS,
    "motor_current": CELLS["motor_current"][:4],
}

# One field at a time. The joint-torque noise does not reach the wrist
# cell, whose own noise is swept instead.
SWEEPS = {
    "plant.payload.mass": "0,0.3,0.6,1.5,3,4.5,6,9",
    "plant.viscous": "0,0.3,0.6,1,2,4,8",
    "plant.coulomb_of_effort": "0,0.0025,0.005,0.01,0.02,0.03,0.05",
    "plant.torque_sensor.noise": "0,0.05,0.15,0.5,1.5,5",
    "sensor.noise_force": "0,0.1,0.3,1,3,10",
}


def run(args):
    print("+", " ".join(map(str, args)), flush=True)
    subprocess.run([str(DELAYREF), *map(str, args)], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL)


def study(cell, extra):
    out = OUT / cell
    run(["montecarlo", SCENARIO, "--study", STUDY, "--runs", 200, "--seed", 1,
         "--out", out, *extra])
    report = json.loads((out / "report.json").read_text())
    errors = []
    with open(out / "rows.csv") as f:
        for row in csv.DictReader(f):
            if row["force_error"]:
                errors.append(float(row["force_error"]))
    return {
        "success": report["rate"],
        "force_error": [min(errors), max(errors)],
    }


def sweep(cell, extra, field, values):
    with tempfile.TemporaryDirectory() as tmp:
        run(["sweep", SCENARIO, "--field", f"{field}={values}", "--out", tmp, *extra])
        with open(pathlib.Path(tmp) / "fields.csv") as f:
            rows = list(csv.DictReader(f))
    points = []
    for r in rows:
        points.append({
            "value": float(r[field]),
            "pass": r["stable"] == "true",
            "force_error": float(r["force_error"]) if r["force_error"] else None,
        })
    # The largest value from which every smaller one passes.
    tolerated = None
    for p in points:
        if not p["pass"]:
            break
        tolerated = p["value"]
    first_fail = next((p["value"] for p in points if not p["pass"]), None)
    return {"field": field, "points": points, "tolerated": tolerated, "fails_from": first_fail}


def fmt_error(e):
    return "–" if e is None else f"{100 * e:+.2f} %"


def main():
    if not DELAYREF.exists():
        sys.exit(f"{DELAYREF} is missing: run `cargo build --release` first")
    studies = {cell: study(cell, extra) for cell, extra in CELLS.items()}
    sweeps = {}
    for cell, extra in SWEEP_CELLS.items():
        other = "plant.torque_sensor.noise" if cell == "wrist" else "sensor.noise_force"
        fields = [f for f in SWEEPS if f != other]
        sweeps[cell] = [sweep(cell, extra, f, SWEEPS[f]) for f in fields]
    (OUT / "tolerance.json").write_text(
        json.dumps({"studies": studies, "sweeps": sweeps}, indent=2) + "\n")
    md = ["# The sensorless polish: how much model error each sensing tolerates", "",
          "Written by `scripts/sensorless_study.py`. Each sweep changes one field of "
          f"`{SCENARIO}` (with the cell's overrides: `SWEEP_CELLS` in the script; the "
          "motor-current observer told the viscous friction only) and judges each value by "
          "a run: within 5 % of 1/α over the last half of the contact, and no "
          "chatter (`delayref sweep --field`).", ""]
    for cell, rows in sweeps.items():
        md += [f"## {cell}", "", "| field | tolerated up to | fails from | force error at each value |",
               "| --- | --- | --- | --- |"]
        for r in rows:
            pts = ", ".join(f"{p['value']:g}: {fmt_error(p['force_error'])}" for p in r["points"])
            tol = "–" if r["tolerated"] is None else f"{r['tolerated']:g}"
            fail = "none in the range" if r["fails_from"] is None else f"{r['fails_from']:g}"
            md += [f"| `{r['field']}` | {tol} | {fail} | {pts} |"]
        md += [""]
    (OUT / "tolerance.md").write_text("\n".join(md))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
