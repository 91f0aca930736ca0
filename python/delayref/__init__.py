"""delayref: force-limited robot control by Delayed Reference Control (DRC).

The native module :mod:`delayref._core` is re-exported here; names mirror
the Rust library. Arrays go in as anything NumPy converts to float64 and
come out as ``numpy.ndarray``.

Conventions: SI units (m, rad, kg, s, N, N·m). Joint order is velocity
order (``Model.joint_names``). Jacobians are world-aligned, rows
``vx vy vz wx wy wz``, at the frame origin or the given point.

Threads: an object is used by one thread at a time (a second thread gets a
``RuntimeError``); ``Scenario.run`` releases the GIL. For parallel studies
use processes: a ``Scenario`` pickles as its text, file path and overrides.

Robot clients (ur_rtde, pylibfranka, ...) run their own loop and call
``Controller.step`` once per cycle, with the robot's wrench when the
scenario has ``[drc.sensor]``; ``Scenario.simulated_robot()`` stands in for
the robot (``python/examples/ur_rtde_polish.py``, ``franka_press.py``).
"""

from ._core import (
    ControlError,
    Controller,
    Model,
    ModelError,
    RunResult,
    Scenario,
    ScenarioError,
    SimulatedRobot,
    SimulationError,
    Simulator,
    __version__,
    aba,
    crba,
    frame_bias_acceleration,
    frame_jacobian,
    frame_placement,
    gravity_torques,
    identify_payload,
    kinetic_energy,
    nonlinear_effects,
    point_jacobian,
    potential_energy,
    read_mesh,
    replay,
    rnea,
    scenario_schema_json,
    study_runs,
    write_run,
    write_study,
)

__all__ = [
    "ControlError",
    "Controller",
    "Model",
    "ModelError",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SimulatedRobot",
    "SimulationError",
    "Simulator",
    "__version__",
    "aba",
    "crba",
    "frame_bias_acceleration",
    "frame_jacobian",
    "frame_placement",
    "gravity_torques",
    "identify_payload",
    "kinetic_energy",
    "nonlinear_effects",
    "point_jacobian",
    "potential_energy",
    "read_mesh",
    "replay",
    "rnea",
    "scenario_schema",
    "study_runs",
    "write_run",
    "write_study",
]


def _restore_scenario(text: str, path: str, overrides: list) -> Scenario:
    """Rebuilds a pickled :class:`Scenario` (its text, path and overrides)."""
    return Scenario._from_state(text, path, [tuple(o) for o in overrides])


def scenario_schema() -> dict:
    """The scenario file's JSON Schema (draft 2020-12) as a dict, derived
    from the Rust library's serde types: every table, field, variant and
    default the parser accepts (``delayref schema`` prints the same)."""
    import json  # noqa: PLC0415

    return json.loads(scenario_schema_json())
