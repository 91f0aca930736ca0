"""Type stubs of the native module delayref._core."""

from os import PathLike
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]
StrPath = Union[str, "PathLike[str]"]

__version__: str

class ModelError(ValueError):
    """A URDF that cannot be loaded, or a joint, frame or lock that is not in the model."""

class ScenarioError(ValueError):
    """A scenario file, field or override that is invalid (``file:line: field: reason``)."""

class ControlError(ValueError):
    """A controller input that is invalid. ``safe_torque`` is the torque the controller holds."""
    safe_torque: Array

class SimulationError(RuntimeError):
    """A run that failed: the closed loop diverged."""

class Model:
    """A robot model loaded from URDF, with its own dynamics workspace."""
    @staticmethod
    def from_urdf(
        path: StrPath,
        lock: Optional[Mapping[str, float]] = None,
        package_dirs: Optional[Union[StrPath, Sequence[StrPath]]] = None,
        require_meshes: bool = False,
    ) -> "Model":
        """Loads a URDF file; ``lock`` fixes joints at values (rad or m).

        ``package_dirs`` (Pinocchio's keyword): folders holding ROS packages,
        searched for ``package://NAME/...`` meshes before ``ROS_PACKAGE_PATH``
        and ``AMENT_PREFIX_PATH``. A mesh not found is a ``UserWarning`` naming
        the places searched, or with ``require_meshes`` a ``ModelError``."""
    @staticmethod
    def from_urdf_string(
        text: str,
        lock: Optional[Mapping[str, float]] = None,
        package_dirs: Optional[Union[StrPath, Sequence[StrPath]]] = None,
        require_meshes: bool = False,
    ) -> "Model":
        """Loads URDF text (relative mesh paths against the current folder)."""
    @property
    def meshes(self) -> List[Tuple[str, str, str, Optional[PathLike[str]]]]:
        """``(link, role, filename, file)`` per mesh; role ``"collision"`` or
        ``"visual"``; ``file`` the path it resolved to, or None."""
    @property
    def collision_meshes(self) -> List[Dict[str, Any]]:
        """The collision meshes found: ``link``, ``filename``, ``file``, ``scale``
        (3) and ``pose`` (4×4 ``link_from_mesh``), what ``delayref.mujoco`` collides."""
    @property
    def nv(self) -> int:
        """Number of joints."""
    @property
    def joint_names(self) -> List[str]:
        """Joint names in velocity order."""
    @property
    def frame_names(self) -> List[str]:
        """Frame (link) names."""
    @property
    def effort_limits(self) -> Array:
        """Effort limits, N·m or N (inf where unlimited)."""
    @property
    def lower_limits(self) -> Array:
        """Lower position limits (-inf where unbounded)."""
    @property
    def upper_limits(self) -> Array:
        """Upper position limits (inf where unbounded)."""

def rnea(model: Model, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> Array:
    """Inverse dynamics τ = M(q) a + C(q, v) v + g(q)."""
def crba(model: Model, q: ArrayLike) -> Array:
    """The mass matrix M(q), nv×nv, full and symmetric."""
def aba(model: Model, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> Array:
    """Forward dynamics q̈ = M⁻¹ (τ − h)."""
def identify_payload(
    rotations: Sequence[Sequence[Sequence[float]]],
    wrenches: Sequence[Sequence[float]],
    gravity: Optional[Sequence[float]] = None,
) -> Dict[str, Any]:
    """Tool mass (kg), centre of mass (m, sensor frame) and sensor bias by
    least squares from readings at rest: each sensor rotation
    ``world_from_sensor`` (3×3) with its wrench (6 values)."""
def gravity_torques(model: Model, q: ArrayLike) -> Array:
    """Gravity torques g(q)."""
def nonlinear_effects(model: Model, q: ArrayLike, v: ArrayLike) -> Array:
    """h(q, v) = C(q, v) v + g(q)."""
def frame_placement(model: Model, q: ArrayLike, frame: str) -> Array:
    """The world pose of a frame, 4×4 homogeneous."""
def frame_jacobian(model: Model, q: ArrayLike, frame: str) -> Array:
    """World-aligned Jacobian of a frame origin, 6×nv, rows vx vy vz wx wy wz."""
def point_jacobian(model: Model, q: ArrayLike, frame: str, point: ArrayLike) -> Array:
    """World-aligned Jacobian of a point given in a frame (m), 6×nv."""
def frame_bias_acceleration(model: Model, q: ArrayLike, v: ArrayLike, frame: str) -> Array:
    """J̇q̇ of a frame origin (classical, q̈ = 0), 6 values."""
def kinetic_energy(model: Model, q: ArrayLike, v: ArrayLike) -> float:
    """½ vᵀ M(q) v, J."""
def potential_energy(model: Model, q: ArrayLike) -> float:
    """Potential energy in gravity, J."""
def read_mesh(path: StrPath, scale: Optional[Sequence[float]] = None) -> Tuple[Array, Array]:
    """An STL, OBJ or Collada file as delayref reads it: ``(vertices, triangles)``,
    ``(n, 3)`` float64 in m (times ``scale``: one factor or three) and ``(m, 3)``
    int64 indices, counter-clockwise seen from outside. ``ValueError`` naming the
    file when it cannot be read."""

def write_run(
    out_dir: StrPath,
    signals: Mapping[str, ArrayLike],
    summary: Mapping[str, Any],
    nv: int,
    contact_names: Sequence[str],
    plots: bool = True,
    scenario: Optional[str] = None,
) -> List[str]:
    """Writes a run recorded elsewhere as delayref run does: signals.csv, plots,
    summary.json, and scenario.toml from `scenario` (Scenario.resolved_toml())."""

def study_runs(scenario: Scenario, study: str, seed: int, indices: Sequence[int]) -> List[str]:
    """Runs the runs `indices` of a Monte-Carlo study (the study file's text,
    seeded with `seed`) one after the other in this thread, the GIL released;
    returns each run's line of rows.csv. Run i draws from (seed, i) alone, so
    any split of the indices over workers gives the same lines."""

def write_study(
    out_dir: StrPath,
    scenario: Scenario,
    study: str,
    seed: int,
    runs: int,
    lines: Sequence[str],
    name: Optional[str] = None,
) -> List[str]:
    """Writes what delayref montecarlo writes (rows.csv, study.json, report.md,
    report.json, force_error.png) from every run's line (any order); `name` is
    the scenario as the report names it (default its path)."""

def scenario_schema_json() -> str:
    """The scenario file's JSON Schema as JSON text."""
def replay(run_dir: StrPath, other: Optional[StrPath] = None, out: Optional[StrPath] = None) -> str:
    """Writes the 3D replay page of a run folder (replay.html in it unless `out`
    is given), with the run in `other` drawn over it; returns the page's path."""

class RunResult:
    """What Scenario.run returns."""
    @property
    def summary(self) -> Dict[str, Any]:
        """The summary, with the keys of summary.json."""
    @property
    def signals(self) -> Dict[str, Array]:
        """Column name (as in signals.csv) to ndarray."""
    def write(self, out_dir: StrPath, replay: bool = False, mcap: bool = False) -> List[str]:
        """Writes signals.csv, the plots, summary.json and scenario.toml, with
        `mcap` (or the scenario's output.mcap) run.mcap, and with `replay` the
        3D replay page replay.html; returns the paths."""
    def write_mcap(self, path: StrPath) -> str:
        """Writes the record as ROS 2 messages (CDR) in one MCAP file at
        `path`, as delayref run --mcap writes run.mcap; returns the path."""

class SimulatedRobot:
    """A scenario's plant (servo and wrist sensor included) read and
    commanded as a robot client is."""
    def read(self, t: float) -> Dict[str, Any]:
        """Advances to the step nearest ``t`` (s) holding the last command:
        ``t``, ``q``, ``v``, ``wrench`` (or None), ``wrench_time``,
        ``tau_measured`` (the measured joint torques, or None), ``tau_time``,
        ``forces``."""
    def write(self, command: ArrayLike) -> None:
        """The command held until the next read (torques or joint targets)."""
    @property
    def command_kind(self) -> str: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def contact_names(self) -> List[str]: ...
    @property
    def time(self) -> float: ...
    def applied_torque(self) -> Array:
        """The torque the arm applies (its servo's, for a position-controlled arm)."""

class Simulator:
    """The scenario's plant, stepped one control period at a time."""
    def reset(self) -> None:
        """Back to rest at the initial joint positions, t = 0."""
    def step(self, tau: ArrayLike) -> None:
        """Advances one control period with tau held."""
    @property
    def t(self) -> float: ...
    @property
    def q(self) -> Array: ...
    @property
    def v(self) -> Array: ...
    def motor_state(self) -> Tuple[Array, Array]:
        """The elastic joints' motor angles θ and velocities θ̇ (link side,
        rad and rad/s, in joint order of the elastic joints); empty for a
        rigid arm."""
        ...
    @property
    def control_period(self) -> float: ...
    @property
    def joint_names(self) -> List[str]: ...
    def contact_forces(self) -> Dict[str, float]:
        """Normal force per contact, N (0 when not touching)."""
    def measured_torques(self) -> Optional[Array]:
        """The joint torques measured at the current state
        (``[plant.torque_sensor]``, or a perfect link-side sensor with
        ``[drc.force_estimate]``), N·m, joint order; None without one."""

class Controller:
    """The scenario's DRC for a plant that is not delayref's."""
    def reset(self, q: ArrayLike, t: float = 0.0) -> None:
        """Starts over at q; step times count from t."""
    def step(
        self,
        t: float,
        q: ArrayLike,
        v: ArrayLike,
        forces: Optional[Mapping[str, float]] = None,
        dt: Optional[float] = None,
        wrench: Optional[ArrayLike] = None,
        wrench_time: Optional[float] = None,
        tau_measured: Optional[ArrayLike] = None,
        tau_time: Optional[float] = None,
    ) -> Array:
        """One tick: returns the command (τ, or joint targets for a streaming
        loop) and advances the states by dt (default one period). With
        ``[drc.sensor]``, ``wrench`` is the wrist sensor's
        ``[fx, fy, fz, τx, τy, τz]`` in its frame (the wrench the tool side
        applies to it) taken at ``wrench_time`` (default ``t``). With
        ``[drc.force_estimate]``, ``tau_measured`` is the measured joint
        torques (N·m, joint order) taken at ``tau_time`` (default ``t``); a
        NaN in it, or a missing or stale reading, holds the path."""
    @property
    def command_kind(self) -> str:
        """``"torque"`` or ``"joint_position"``."""
    def safety(self) -> Dict[str, Any]:
        """``hold`` (None or ``{t, reason, trigger}``), ``triggers``,
        ``torque_rate_hits``, ``stream``, ``tare_done``."""
    @property
    def has_safety(self) -> bool:
        """Whether it has a safety layer (sensor, search, watchdog trigger,
        torque-rate limit, stream shaping): summary.json then has ``safety``."""
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def contact_names(self) -> List[str]: ...
    @property
    def control_period(self) -> float: ...
    @property
    def nv(self) -> int: ...
    @property
    def delay(self) -> float: ...
    @property
    def path_variable(self) -> float: ...
    @property
    def reference_position(self) -> Array: ...
    def signals(self) -> Dict[str, Any]:
        """The last step's path_variable, delay, delay_rate,
        reference_position, reference_velocity, tool_position, ik_residual,
        held_time (s the path has been held: watchdog holds and the approach's
        partial hold) and law_force (N: the normal force the laws saw, summed,
        from the exact forces, the wrist sensor or the estimate)."""

class Scenario:
    """A whole cell in TOML, with dotted-path overrides."""
    @staticmethod
    def load(path: StrPath) -> "Scenario": ...
    @staticmethod
    def from_toml(text: str, base_dir: Optional[StrPath] = None) -> "Scenario": ...
    @staticmethod
    def _from_state(text: str, path: StrPath, overrides: Sequence[Tuple[str, Optional[str]]]) -> "Scenario": ...
    def resolved_toml(self) -> str:
        """The scenario as it runs, as a file of its own (every set applied,
        the URDF path absolute): what delayref run writes as scenario.toml."""
    def set(self, field: str, value: Union[float, int, bool, str, Sequence[float], Sequence[str]]) -> None:
        """Sets the field at a dotted path, e.g. "drc.law[0].alpha". A string
        is the value's TOML text ("auto", or "[0.0, 1.0]"); the strings of a
        list are TOML strings (``["q", "F"]`` for ``output.signals``)."""
    def unset(self, field: str) -> None:
        """Removes the field or table at a dotted path (e.g. "drc.approach"), so
        that its default applies; ValueError when it is not set, or is required."""
    def get(self, field: str) -> Any:
        """The field's value at a dotted path (None if unset)."""
    @property
    def overrides(self) -> List[Tuple[str, Optional[str]]]:
        """The overrides so far, in order: (path, value as a TOML literal), or (path, None) for an unset."""
        ...
    @property
    def path(self) -> str: ...
    def run(self, progress: bool = False) -> RunResult:
        """Runs the cell (GIL released)."""
    def check(self) -> Dict[str, Any]:
        """The plan check without a simulation (``delayref check --json``'s
        dict): ``violations`` (the first of each kind, with ``l``, ``time``,
        ``pose``, ``position``, ``rpy``, ``q``, ``finding``, ``reason``),
        ``timing_binds``, ``not_checked``, ``margins`` and ``settings``. The
        plan passes when ``violations`` is empty."""
    def stability(
        self,
        alpha_range: Optional[Tuple[float, float]] = None,
        at: Optional[float] = None,
        continuous: bool = False,
    ) -> Dict[str, Any]:
        """The dict delayref stability --json prints: the sampled loop's analysis
        (points, multipliers, alpha_max, latency_margin, limit_cycle), or with
        continuous=True the continuous-time analysis's (--continuous)."""
    def environment(self) -> List[Dict[str, Any]]:
        """The environment objects of the built cell (holes expanded), as dicts:
        name, shape (type plane, box, sphere, cylinder, mesh or bore, with its
        dimensions), pose (4x4), stiffness, damping, friction, static_friction (μ_s where
        the object sticks: a bore, or a point contact's stiction; else None), active."""
    def robot(self) -> Dict[str, Any]:
        """The robot, settings and path of the built cell, as a dict; its
        "approach" is the [drc.approach] plan as summary.json has it (None
        without one), and "under_planes" the [link, object] pairs set aside
        because the link starts under that plane."""
    def tool(self) -> Optional[Dict[str, Any]]:
        """The resolved [tool] (None without one): frame, shape (type sphere,
        box or cylinder with its dimensions; a disc is a cylinder), pose (4x4,
        the shape in the tool frame), mass, com (tool frame) and inertia (3x3
        about the com, tool frame axes)."""
    def plant(self) -> Dict[str, Any]:
        """The resolved [plant] (defaults without one): urdf, own_urdf,
        mass_scale, link_mass_scale, payload (frame, mass, com, inertia 3x3, or
        None), joint_stops, and per joint coulomb, viscous, armature; stiction,
        torque_latency, torque_bandwidth, torque_noise, seed, servo (bool), and
        torque_sensor (the cell's joint-torque measurement: [plant.torque_sensor],
        or a perfect link-side one with [drc.force_estimate] and none; kind
        "link" or "motor_current", noise, bias per joint, bandwidth or None,
        seed; None without a measurement)."""
    def model(self) -> Model:
        """The controller's model (the URDF with [tool] mounted)."""
    def plant_model(self) -> Model:
        """The plant's model as delayref's simulator steps it ([plant]'s URDF,
        scales and payload over the controller's model)."""
    def simulator(self) -> Simulator: ...
    def controller(self) -> Controller: ...
    def simulated_robot(self) -> SimulatedRobot:
        """The scenario's plant as a robot: the stand-in for a real arm."""
