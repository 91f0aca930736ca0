"""What every scenario field becomes in :mod:`delayref.mujoco`'s plant.

The scenario schema (``delayref.scenario_schema()``, derived from the Rust
parser's own types) is the list of what a user can write. Each of its
fields is here, with one of five kinds:

* ``plant``: part of the MuJoCo model or of the co-simulation's plant loop
  (``how`` says what it becomes);
* ``controller``: read by ``Scenario.controller()``, which runs unchanged
  on MuJoCo's state (a whole section may be given: the controller is
  delayref's own, so nothing in it can be left out of the plant);
* ``run``: the run's length and its outputs, not the cell;
* ``none``: no effect on a MuJoCo plant, with the reason;
* ``refused``: :func:`refusals` names it, and ``delayref.mujoco.build``
  raises, when the scenario sets it (a section refused whole covers its
  fields).

A field of a ``plant`` or ``none`` section needs an entry of its own, so a
field added to the schema later is reported by :func:`unmapped` until it is
mapped or refused here (``python/tests/test_mujoco_tool.py`` walks the
schema). Paths are dotted, without array indices (``environment.shape.radius``
is every object's). ``docs/validation.md`` lists this table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional, Set

KINDS = ("plant", "controller", "run", "none", "refused")
#: Kinds whose entry on a section covers all of its fields.
_SECTION_KINDS = {"controller", "run", "refused"}


@dataclass(frozen=True)
class Field:
    """One schema field (or a whole section) and what the MuJoCo plant does with it."""

    path: str
    kind: str
    how: str


_NO_GEOM = "a shape with no MuJoCo geom: the object is refused by name (environment.shape.type)"

FIELDS = (
    Field("description", "run", "free text"),
    Field("check", "run", "the plan check's settings (delayref check, Scenario.check()): nothing is simulated"),
    Field("ros2", "run", "the ROS 2 node's topics and watchdog (delayref ros2): not the cell, nothing is simulated"),
    Field("output", "run", "Result.write's plots and CSV, as delayref run, of every signal at every tick (record_every and signals are delayref's recorder's)"),
    # [robot]
    Field("robot.urdf", "plant", "MuJoCo's URDF importer (inertiafromgeom false, fusestatic false); plant.urdf instead when set"),
    Field("robot.tool", "plant", "the tool frame's body: its geoms are the contact shapes, [tool] goes on it"),
    Field("robot.lock", "refused", "locked joints: fix them in the URDF"),
    Field("robot.initial_q", "plant", "the initial qpos, by joint name"),
    Field("robot.contact_links", "plant", "which bodies' geoms collide (the tool body's, or every body's)"),
    Field("robot.packages", "plant", "where package:// meshes resolve; the collision meshes delayref finds become mesh geoms"),
    Field("robot.require_meshes", "plant", "a mesh not found refuses the build, in delayref before MuJoCo"),
    Field("robot.allowed_collisions", "none", "the plan check's allowed self-contacts; MuJoCo's robot geoms never meet each other (collision bits)"),
    # [[environment]]
    Field("environment.name", "plant", "the geom's name env_<name>, the force column F_<name>"),
    Field("environment.shape.type", "plant", "plane, box, sphere, cylinder as MuJoCo's geoms; mesh and bore refused by name"),
    Field("environment.shape.normal", "plant", "the plane geom's z"),
    Field("environment.shape.size", "plant", "the box geom's half sizes (size / 2)"),
    Field("environment.shape.radius", "plant", "the sphere's or cylinder's radius"),
    Field("environment.shape.length", "plant", "the cylinder's half length times 2"),
    Field("environment.shape.file", "refused", _NO_GEOM),
    Field("environment.shape.scale", "refused", _NO_GEOM),
    Field("environment.shape.solid", "refused", _NO_GEOM),
    Field("environment.shape.depth", "refused", _NO_GEOM),
    Field("environment.shape.chamfer", "refused", _NO_GEOM),
    Field("environment.shape.outer_radius", "refused", _NO_GEOM),
    Field("environment.position", "plant", "the geom's pos"),
    Field("environment.rpy", "plant", "the geom's quat"),
    Field("environment.stiffness", "plant", "solref from k (1 − d) A each step (module docs), or a plate's spring below 1000 N/m"),
    Field("environment.damping", "plant", "solref's damping, the same way"),
    Field("environment.friction", "plant", "the geom's sliding friction (condim 3; condim 1 at 0), elliptic cones"),
    Field("environment.static_friction", "refused", "stiction: MuJoCo's friction has one coefficient (a bore's also has no geom), refused by name"),
    Field("environment.active", "plant", "contype/conaffinity switched at the window's ends"),
    # [[hole]]: five boxes each
    Field("hole.name", "plant", "the five boxes' names"),
    Field("hole.entry", "plant", "the boxes' poses"),
    Field("hole.rpy", "plant", "the boxes' poses"),
    Field("hole.half_width", "plant", "the boxes' sizes and poses"),
    Field("hole.depth", "plant", "the boxes' sizes and poses"),
    Field("hole.thickness", "plant", "the boxes' sizes"),
    Field("hole.stiffness", "plant", "each box's solref, as environment.stiffness"),
    Field("hole.damping", "plant", "each box's solref, as environment.damping"),
    Field("hole.friction", "plant", "each box's friction, as environment.friction"),
    # The controller: delayref's own, unchanged.
    Field("path", "controller", "the reference"),
    Field("drc", "controller", "the delay laws, filters, watchdog, torque-rate limit, search"),
    Field("drc.sensor", "refused", "the controller would read a wrist sensor; the co-simulation gives it MuJoCo's contact forces"),
    Field("drc.force_estimate", "controller", "the controller estimates its force from the joint torques measured on MuJoCo's plant (plant.torque_sensor)"),
    Field("inner", "controller", "the inner loop"),
    Field("limits", "controller", "the torque limits the controller and QP respect"),
    Field("qp", "controller", "the torque-limit QP"),
    # [sim]
    Field("sim.dt", "plant", "MuJoCo's timestep"),
    Field("sim.control_period", "plant", "the controller runs every round(period / dt) steps; \"continuous\" is every step, refused with RK4 (delayref evaluates it in every RK4 stage)"),
    Field("sim.duration", "run", "the co-simulation's length"),
    Field("sim.integrator", "plant", "semi_implicit_euler as MuJoCo's Euler, rk4 as RK4"),
    Field("sim.max_omega_h", "none", "delayref's own substepping in touch; MuJoCo's contact is an implicit constraint at its step"),
    Field("sim.max_substeps", "none", "delayref's own substepping in touch, as sim.max_omega_h"),
    Field("sim.contact_integration", "none", "delayref's own contact integration, as sim.max_omega_h"),
    # [plant]
    Field("plant.urdf", "plant", "MuJoCo imports the plant's own URDF ([tool] mounted on it too)"),
    Field("plant.joint_stops", "plant", "the URDF ranges as MuJoCo's joint limits (soft constraints, where delayref's stops are inelastic), off when false"),
    Field("plant.mass_scale", "plant", "every body's mass and inertia scaled (the tool's too, as in delayref)"),
    Field("plant.link_mass_scale", "plant", "the mass and inertia of the moving body carrying the link, and of the bodies welded to it, scaled"),
    Field("plant.payload.mass", "plant", "merged into the inertia of the moving body that carries the frame, as in delayref (after the scales)"),
    Field("plant.payload.com", "plant", "the merged mass's position, in the frame"),
    Field("plant.payload.frame", "plant", "the body whose moving body takes it"),
    Field("plant.payload.inertia", "plant", "the merged rotational inertia, about the com in the frame's axes"),
    Field("plant.coulomb", "refused", "dry joint friction: delayref's Karnopp law has no like-for-like MuJoCo mapping (frictionloss is a constraint)"),
    Field("plant.coulomb_of_effort", "refused", "dry joint friction, as plant.coulomb"),
    Field("plant.stiction", "refused", "dry joint friction, as plant.coulomb"),
    Field("plant.viscous", "plant", "added to the joints' damping"),
    Field("plant.armature", "plant", "the joints' armature"),
    Field("plant.torque_latency", "plant", "the torques delayed by whole steps, the first held, as delayref's actuators"),
    Field("plant.torque_bandwidth", "plant", "the first-order lag 1 − exp(−2π f dt) per step after the delay, as delayref's actuators"),
    Field("plant.torque_noise", "refused", "torque noise: MuJoCo's run could not draw delayref's sequence"),
    Field("plant.seed", "none", "seeds plant.torque_noise only, which is refused"),
    Field("plant.servo", "refused", "a position-controlled arm's servo: the MuJoCo plant takes torques"),
    Field("plant.elasticity", "refused", "elastic joints: cosimulate drives the links; python/tests/test_elastic.py builds the rotor bodies and spring tendons of its free-swing check itself"),
    Field("plant.torque_sensor.kind", "plant", "link: the torque qfrc_applied held over the last step less dof_damping × q̇ and dof_armature × q̈ (delayref's link side); motor_current: that torque as it is"),
    Field("plant.torque_sensor.bias", "plant", "added to each joint's reading, as in delayref"),
    Field("plant.torque_sensor.bandwidth", "plant", "the first-order lag 1 − exp(−2π f period) per control tick, as in delayref"),
    Field("plant.torque_sensor.noise", "plant", "white noise of this σ on each reading, drawn by NumPy: delayref's σ, other draws"),
    Field("plant.torque_sensor.seed", "plant", "seeds NumPy's draws of the reading's noise"),
    # [tool]
    Field("tool.shape.type", "plant", "sphere, box, cylinder as MuJoCo's geoms; a disc is a cylinder"),
    Field("tool.shape.radius", "plant", "the geom's radius"),
    Field("tool.shape.size", "plant", "the box geom's half sizes (size / 2)"),
    Field("tool.shape.length", "plant", "the cylinder geom's half length times 2"),
    Field("tool.shape.thickness", "plant", "the disc's cylinder half length times 2"),
    Field("tool.position", "plant", "the geom's pos on the tool body"),
    Field("tool.rpy", "plant", "the geom's quat on the tool body"),
    Field("tool.mass", "plant", "merged into the inertia of the moving body that carries the tool body, as in delayref"),
    Field("tool.com", "plant", "the merged mass's position, in the tool frame"),
    Field("tool.inertia", "plant", "the merged rotational inertia (the principal moments turned by tool.rpy)"),
    # [sensor]
    Field("sensor", "refused", "a simulated wrist sensor: the MuJoCo plant has none"),
)


def fields(schema: dict) -> List[str]:
    """Every field of a JSON Schema, as dotted paths without array indices
    (a tagged enum's variants merged: ``environment.shape.radius``)."""
    defs = schema.get("$defs", {})
    out: Set[str] = set()

    def props(node: dict, seen: frozenset) -> Dict[str, dict]:
        """The properties of `node` across its $ref, anyOf, oneOf and allOf
        branches and its items."""
        if "$ref" in node:
            name = node["$ref"].split("/")[-1]
            return {} if name in seen else props(defs[name], seen | {name})
        merged = dict(node.get("properties", {}))
        for key in ("anyOf", "oneOf", "allOf"):
            for sub in node.get(key, []):
                merged.update(props(sub, seen))
        if isinstance(node.get("items"), dict):
            merged.update(props(node["items"], seen))
        return merged

    def walk(node: dict, path: str, seen: frozenset):
        children = props(node, seen)
        if not children:
            out.add(path)
        for name, sub in children.items():
            walk(sub, f"{path}.{name}" if path else name, seen)

    walk(schema, "", frozenset())
    out.discard("")
    return sorted(out)


def entry(path: str, table: Iterable[Field] = FIELDS) -> Optional[Field]:
    """The entry that governs `path`: its own, else the nearest enclosing
    section's when that section's kind covers its fields."""
    by_path = {f.path: f for f in table}
    if path in by_path:
        return by_path[path]
    parts = path.split(".")
    for n in range(len(parts) - 1, 0, -1):
        f = by_path.get(".".join(parts[:n]))
        if f is not None:
            return f if f.kind in _SECTION_KINDS else None
    return None


def unmapped(schema: dict, table: Iterable[Field] = FIELDS) -> List[str]:
    """The schema's fields that no entry governs (empty when the table is
    complete), and entries that name no field of the schema (stale)."""
    table = tuple(table)
    paths = fields(schema)
    missing = [p for p in paths if entry(p, table) is None]
    stale = [f"{f.path} (stale)" for f in table
             if f.path not in paths and not any(p.startswith(f.path + ".") for p in paths)]
    return missing + stale


def _set(value) -> bool:
    return value not in (None, {}, [])


def refusals(scenario) -> List[str]:
    """The refused fields `scenario` sets, as messages naming each (the
    shapes without a geom are named by ``build``, per object)."""
    out = []
    for f in FIELDS:
        if f.kind != "refused" or f.path.startswith("environment."):
            continue
        value = scenario.get(f.path)
        if _set(value):
            out.append(f"{f.path} = {value!r}: {f.how}")
    period = scenario.get("sim.control_period")
    if period == "continuous" and scenario.get("sim.integrator") == "rk4":
        out.append("sim.control_period = 'continuous' with sim.integrator = 'rk4': delayref runs the "
                   "controller in every RK4 stage, MuJoCo's loop once per step")
    return out
