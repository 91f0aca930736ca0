"""Co-simulation of delayref's controllers against MuJoCo.

``cosimulate(scenario)`` builds a MuJoCo model of the scenario's cell, with
what delayref's own model has and nothing else, and steps it at the
scenario's ``sim.dt`` while the scenario's DRC (``scenario.controller()``)
runs at its control period on MuJoCo's state, mapped by joint name.
MuJoCo is imported only when this module is used; the tests pin the
version in :data:`MUJOCO_VERSION`.

The model
---------
* **Every scenario field** is mapped here or refused by name
  (:data:`delayref.mujoco_fields.FIELDS`, walked against the scenario
  schema by the tests); :func:`build` raises ``ValueError`` naming each
  refused field a scenario sets.
* **Robot**: the plant's URDF (``plant.urdf``, else ``robot.urdf``)
  through MuJoCo's URDF import, with
  ``inertiafromgeom="false"`` (a link without ``<inertial>`` gets no mass,
  as in delayref), ``fusestatic="false"`` (fixed links such as ``tool0``
  stay bodies), ``discardvisual="true"``. Joint damping and ranges come
  over from the URDF. URDF ``<dynamics friction>`` would become MuJoCo's
  ``frictionloss`` (dry friction, a constraint), where delayref uses a
  regularised ``tanh(q̇ / 1 mm/s)`` law; no bundled robot has joint
  friction, and :func:`build` refuses one that does rather than map one to
  the other silently. MuJoCo's own meshes are dropped (it resolves no
  ``package://`` and reads no Collada); the collision meshes delayref
  resolved (``[robot] packages``, ``ROS_PACKAGE_PATH``,
  ``AMENT_PREFIX_PATH``) come back as mesh geoms made of delayref's own
  vertices, with no mass (``inertiafromgeom="false"``). MuJoCo collides a
  mesh by its convex hull, as delayref does.
* **Tool** (``Scenario.tool()``, resolved by delayref): its shape replaces
  the tool body's geoms at its pose (a disc is a cylinder), and its mass,
  centre of mass and inertia are merged into the moving body that carries
  the tool frame, as delayref merges them.
* **Plant** (``Scenario.plant()``): ``mass_scale`` and
  ``link_mass_scale`` scale the bodies (the tool's merged mass with them,
  as in delayref), the payload is merged after them, ``viscous`` adds to
  the URDF damping, ``armature`` is MuJoCo's, ``joint_stops = false``
  unlimits the joints.
* **Contacts as in the scenario**: only the tool link's geoms collide
  (``contact_links = "tool"``) or every link's (``"all"``, the default),
  except with a plane that the link starts under, which delayref sets
  aside too (each such plane gets a collision bit of its own); links never
  collide with each other. Each environment object becomes a geom (plane,
  box, sphere, cylinder; a hole is its five boxes) with the scenario's
  friction (``condim`` 3 with friction, 1 without) and a higher
  ``priority``, so its parameters decide the contact.
* **Stiffness and damping in N/m and N·s/m.** MuJoCo's contact is a soft
  constraint: with ``solref = (−K, −B)`` ("direct" stiffness and damping,
  per unit of effective mass) and a constant impedance ``d``
  (``solimp = (d, d, …)``), MuJoCo 4.0.1's static contact settles where
  ``F = K r / ((1 − d) A)``, with ``A`` the constraint's inverse effective
  mass (``efc_diagA``) and ``r`` the penetration: measured with
  :func:`stiffness_check` (a first mapping that assumed
  ``F = K d² r / ((1 − d) A)``, from the soft-constraint formulas, came
  out exactly ``d²`` too stiff). So ``K = k (1 − d) A`` and, by the same
  scaling, ``B = b (1 − d) A`` give the scenario's ``k`` and ``b``. ``A`` depends on the arm's configuration;
  it is read from MuJoCo after each step for every touching object, and
  the object's ``solref`` is updated for the next (``d`` =
  :data:`IMPEDANCE`). The points of one object's contact share its
  stiffness, as in delayref: ``A`` is ``1 / Σᵢ 1/Aᵢ`` over them, so a pad
  resting on two points is ``k`` in total. :func:`stiffness_check` checks
  the mapping.
* **What the impedance does.** Within a step the constraint takes up the
  share ``d`` of the force applied against it, as a rigid surface does,
  and the penetration follows ``r̈ = (1 − d) A (F − k r − b ṙ)``: the
  scenario's spring and damper, but as if the tool were ``1/(1 − d)``
  times heavier (a slow, lightly damped mode: 13 rad/s with ζ = 0.03 for
  the polishing table at ``d`` = 0.95). :data:`IMPEDANCE` is 0.9, MuJoCo's
  own default ``solimp`` dmin: the share that answers within a step, and
  with it the force loop's chatter without the rate filter, is as at 0.95,
  while the mode is 1.4 times as fast and no longer makes a light press on
  a grippy table bounce (docs/validation.md).
* **Soft surfaces are spring-mounted plates.** MuJoCo's soft constraint
  is not a spring: within a step it takes up all but ``1 − d`` of the
  force applied to the body it holds, and only its static balance is
  ``k`` (above). That is what a stiff table does, but not what a 10 N/m
  surface does (the paper's rig, which then rings up to kilonewtons). A
  plane softer than :data:`PLATE_STIFFNESS` therefore becomes a thin box
  on a slide joint along its normal, with the scenario's stiffness and
  damping as the joint's spring and damper (exact in MuJoCo), a mass of
  :data:`PLATE_MASS`, and a stiff contact with the tool (``solref`` time
  constant two steps). When such a surface appears (its ``active``
  window opens) with the tool already inside, the plate is placed at the
  tool's depth and moves with it, so its spring starts at ``k x`` as
  delayref's penalty contact does; its depth is the plate's displacement
  plus the contact's own penetration.
* **Solver**: the scenario's integrator (semi-implicit Euler → MuJoCo's
  ``Euler``, RK4 → ``RK4``), ``timestep = sim.dt``, elliptic friction
  cones, ``impratio = 1``, Newton solver.
* **Actuators**: the scenario's ``plant.torque_latency``, rounded to
  whole steps of ``sim.dt``, delays the torques as delayref's actuators
  do (the first command held until it has travelled the line), and
  ``plant.torque_bandwidth`` lags them by the same first-order step;
  torque noise is refused.
* Torques go in through ``qfrc_applied``. Each contact's normal force comes
  from ``mj_contactForce`` (contact frame, first component, ≥ 0) and is
  summed per environment object.
* **Measured joint torques** (``[drc.force_estimate]``): the controller's
  observer reads, at each tick, the torque ``qfrc_applied`` held over the
  last step, as delayref's ``[plant.torque_sensor]`` reads the delivered
  torque. Link side (the default, and a perfect one without
  ``[plant.torque_sensor]``, as in delayref) it is less the joints' damping
  at the tick's velocity and the rotors' ``armature × q̈`` over the last
  step (MuJoCo's ``dof_damping``, which holds ``plant.viscous``, and
  ``dof_armature``); motor currents read it as it is. Then the sensor's
  bias, first-order lag and white noise: NumPy's ``default_rng(seed)``,
  the same σ as delayref's but other draws (:class:`_TorqueSensor`).
"""

from __future__ import annotations

import math
import pathlib
import re
from collections import deque
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from . import _core, mujoco_fields

MUJOCO_VERSION = "4.0.1"
#: Constant impedance of every contact (solimp dmin = dmax): MuJoCo's
#: default dmin (module docs, "What the impedance does").
IMPEDANCE = 0.9
#: A plane softer than this (N/m) is a spring-mounted plate (module docs).
PLATE_STIFFNESS = 1000.0
#: Mass of a spring-mounted plate, kg: light beside any arm, and heavy
#: enough for its spring to be slow against a 1 ms step at ``PLATE_STIFFNESS``
#: (ω·dt = 0.3).
PLATE_MASS = 0.01

_GEOM = {"plane", "box", "sphere", "cylinder"}
# Collision bits: robot geoms have contype 2 and conaffinity 0, environment
# geoms contype 1 and conaffinity 2, so robot meets environment only.
_ENV_CONTYPE, _ENV_CONAFFINITY = 1, 2


def _mujoco():
    try:
        import mujoco  # noqa: PLC0415
    except ImportError as e:  # pragma: no cover - the test environment has it
        raise ImportError(f"delayref.mujoco needs the mujoco package (pip install mujoco=={MUJOCO_VERSION})") from e
    return mujoco


@dataclass
class Plant:
    """A MuJoCo model of a scenario's cell, and how it maps to delayref's names."""

    model: object
    data: object
    joint_names: List[str]
    qpos: np.ndarray
    dof: np.ndarray
    objects: Dict[int, str]
    stiffness: Dict[str, float]
    damping: Dict[str, float]
    active: Dict[str, Optional[List[float]]]
    #: Spring-mounted plates: object name → (slide joint qpos address, dof
    #: address, plate body id).
    plates: Dict[str, tuple] = field(default_factory=dict)
    #: The collision bit of each plane that some link starts under, by
    #: object name (the others have bit 2).
    affinity: Dict[str, int] = field(default_factory=dict)
    tool_body: int = 0
    xml: str = ""

    def set_state(self, q, v=None):
        """Sets the joint positions (and velocities), delayref's joint order."""
        mj = _mujoco()
        self.data.qpos[self.qpos] = q
        self.data.qvel[self.dof] = 0.0 if v is None else v
        mj.mj_forward(self.model, self.data)

    @property
    def q(self) -> np.ndarray:
        """Joint positions, delayref's joint order."""
        return self.data.qpos[self.qpos].copy()

    @property
    def v(self) -> np.ndarray:
        """Joint velocities, delayref's joint order."""
        return self.data.qvel[self.dof].copy()

    def contact_forces(self) -> Dict[str, float]:
        """Normal force per environment object (summed over its contacts), N."""
        mj = _mujoco()
        out = {name: 0.0 for name in self.stiffness}
        f6 = np.zeros(6)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            name = self.objects.get(c.geom1, self.objects.get(c.geom2))
            if name is None:
                continue
            mj.mj_contactForce(self.model, self.data, i, f6)
            out[name] += max(0.0, f6[0])
        return out

    def step(self, tau=None):
        """One MuJoCo step of `timestep` with joint torques `tau` (delayref's
        joint order; zero when None), after updating the contacts."""
        mj = _mujoco()
        self.update_contacts(self.data.time)
        self.data.qfrc_applied[:] = 0.0
        if tau is not None:
            self.data.qfrc_applied[self.dof] = tau
        mj.mj_step(self.model, self.data)

    def _tool_inverse_mass(self) -> float:
        """trace(J M⁻¹ Jᵀ)/3 of the tool body's origin (translational rows), 1/kg."""
        mj = _mujoco()
        jac = np.zeros((3, self.model.nv))
        mj.mj_jacBody(self.model, self.data, jac, None, self.tool_body)
        x = np.zeros((3, self.model.nv))
        mj.mj_solveM(self.model, self.data, x, jac)  # rows: M x_i = J_i
        return float(np.trace(jac @ x.T) / 3.0)

    def contact_depths(self) -> Dict[str, float]:
        """Largest penetration per environment object, m (a plate's
        displacement added, module docs)."""
        out = {name: 0.0 for name in self.stiffness}
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            name = self.objects.get(c.geom1, self.objects.get(c.geom2))
            if name is not None:
                out[name] = max(out[name], -c.dist)
        for name, (qa, _, _) in self.plates.items():
            if out[name] > 0.0:
                out[name] += self.data.qpos[qa]
        return out

    def _tool_depth(self, body: int):
        """Depth of the tool's spheres and meshes (their deepest vertex)
        below the face of plate `body` (its frame's z = outward normal,
        origin on the face), and the tool's velocity into it."""
        mj = _mujoco()
        n = self.data.xmat[body].reshape(3, 3)[:, 2]
        o = self.data.xpos[body]
        depth, speed = 0.0, 0.0
        for g in range(self.model.ngeom):
            kind = self.model.geom_type[g]
            if self.model.geom_bodyid[g] != self.tool_body:
                continue
            if kind == mj.mjtGeom.mjGEOM_SPHERE:
                d = self.model.geom_size[g][0] - float(n @ (self.data.geom_xpos[g] - o))
            elif kind == mj.mjtGeom.mjGEOM_MESH:
                m = self.model.geom_dataid[g]
                a, k = self.model.mesh_vertadr[m], self.model.mesh_vertnum[m]
                world = self.model.mesh_vert[a:a + k] @ self.data.geom_xmat[g].reshape(3, 3).T + self.data.geom_xpos[g]
                d = float(-((world - o) @ n).min())
            else:
                continue
            if d > depth:
                vel = np.zeros(6)
                mj.mj_objectVelocity(self.model, self.data, mj.mjtObj.mjOBJ_GEOM, g, vel, 0)
                depth, speed = d, -float(n @ vel[3:])
        return depth, speed

    def update_contacts(self, t: float):
        """Sets each object's solref from the current inverse effective mass
        (see the module docs), and turns objects on and off by their `active` window."""
        d = IMPEDANCE
        # Per object, 1 / Σ 1/A_i over its contacts: its points share the
        # object's stiffness, as in delayref (module docs).
        compliance: Dict[int, float] = {}
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            g = c.geom1 if c.geom1 in self.objects else c.geom2
            if g in self.objects and c.efc_address >= 0:
                compliance[g] = compliance.get(g, 0.0) + 1.0 / self.data.efc_diagA[c.efc_address]
        seen = {g: 1.0 / x for g, x in compliance.items()}
        guess = None
        for g, name in self.objects.items():
            window = self.active[name]
            on = window is None or (window[0] <= t < window[1])
            was_on = self.model.geom_contype[g] != 0
            self.model.geom_contype[g] = _ENV_CONTYPE if on else 0
            self.model.geom_conaffinity[g] = self.affinity.get(name, _ENV_CONAFFINITY) if on else 0
            if name in self.plates:
                qa, da, body = self.plates[name]
                if on and not was_on:
                    # Appearing around the tool: the plate starts at its depth.
                    depth, speed = self._tool_depth(body)
                    self.data.qpos[qa], self.data.qvel[da] = depth, speed
                    _mujoco().mj_forward(self.model, self.data)
                continue
            if g not in seen:
                # Not touching yet: the tool's mean translational inverse
                # inertia, so that a first contact (a surface that appears
                # with the tool inside it) already has about the right stiffness.
                if guess is None:
                    guess = self._tool_inverse_mass()
                seen[g] = guess
            if g in seen:
                a = seen[g]
                self.model.geom_solref[g] = [
                    -self.stiffness[name] * (1 - d) * a,
                    -self.damping[name] * (1 - d) * a,
                ]


def build(scenario, save_xml: Optional[str] = None) -> Plant:
    """The MuJoCo model of a scenario's cell (see the module docs). Raises
    ``ValueError`` naming every field the plant cannot model
    (:data:`delayref.mujoco_fields.FIELDS`)."""
    mj = _mujoco()
    refused = mujoco_fields.refusals(scenario)
    if refused:
        raise ValueError("delayref.mujoco cannot model " + "; ".join(refused))
    robot, plant_spec, tool = scenario.robot(), scenario.plant(), scenario.tool()
    urdf = pathlib.Path(plant_spec["urdf"])
    text = urdf.read_text()
    if re.search(r"<dynamics[^>]*friction\s*=\s*\"(?!0(\.0*)?\")", text):
        raise ValueError(f"{urdf}: joint <dynamics friction> has no like-for-like MuJoCo mapping (see the module docs)")
    text = re.sub(
        r"(<robot[^>]*>)",
        r'\1<mujoco><compiler fusestatic="false" inertiafromgeom="false" discardvisual="true"/></mujoco>',
        text,
        count=1,
    )
    spec = mj.MjSpec.from_string(text)
    spec.option.timestep = robot["dt"]
    spec.option.integrator = mj.mjtIntegrator.mjINT_RK4 if robot["integrator"] == "rk4" else mj.mjtIntegrator.mjINT_EULER
    spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 1.0
    spec.option.solver = mj.mjtSolver.mjSOL_NEWTON
    # MuJoCo's own reading of the URDF's meshes goes: it resolves no
    # package:// URI and reads no Collada. delayref's resolved collision
    # meshes come back instead, as the vertices delayref reads.
    for body in spec.bodies:
        for g in list(body.geoms):
            if g.type == mj.mjtGeom.mjGEOM_MESH:
                spec.delete(g)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    bodies = {b.name: b for b in spec.bodies}
    _add_meshes(mj, spec, bodies, scenario.plant_model())
    if robot["tool_link"] not in bodies:
        raise ValueError(f"robot.tool = '{robot['tool_link']}' is not a body of MuJoCo's model of {urdf}")
    if tool is not None:
        _mount_tool(mj, spec, bodies[robot["tool_link"]], tool)
    _scale_masses(plant_spec, bodies)
    payload = plant_spec["payload"]
    if payload is not None:
        _add_mass(mj, spec, payload["frame"], payload["mass"], payload["com"], payload["inertia"])
    _joint_settings(mj, spec, robot["joint_names"], plant_spec)
    # Robot geoms: collide only with the environment (contype 2 / conaffinity 1
    # never meet each other), and only on the selected links.
    colliding = None if robot["contact_links"] == "all" else {robot["tool_link"]}
    affinity = _plane_bits(robot["under_planes"])
    for body in spec.bodies:
        for g in body.geoms:
            on = colliding is None or body.name in colliding
            g.contype = _robot_contype(body.name, robot["under_planes"], affinity) if on else 0
            g.conaffinity = 0
            g.friction = [0.0, 0.0, 0.0]
    objects, stiffness, damping, active = {}, {}, {}, {}
    names = []
    for o in scenario.environment():
        shape, pose = o["shape"], np.asarray(o["pose"], dtype=float)
        kind = shape["type"]
        if kind not in _GEOM:
            raise ValueError(
                f"environment object '{o['name']}': environment.shape.type = {kind} has no MuJoCo geom "
                "(its fields file, scale, solid, depth, chamfer, outer_radius and static_friction go with it)"
            )
        if o["static_friction"] is not None:
            raise ValueError(
                f"environment object '{o['name']}': cannot model environment.static_friction = "
                f"{o['static_friction']}: MuJoCo's friction has one coefficient (environment.friction), "
                "so delayref's stiction above it has no counterpart"
            )
        names.append(o["name"])
        stiffness[o["name"]], damping[o["name"]], active[o["name"]] = o["stiffness"], o["damping"], o["active"]
        if kind == "plane" and o["stiffness"] < PLATE_STIFFNESS:
            _collides_with_robot(_add_plate(mj, spec, o, pose, shape), o, affinity)
            continue
        g = spec.worldbody.add_geom()
        g.name = f"env_{o['name']}"
        g.pos = list(pose[:3, 3])
        if kind == "plane":
            quat = _plane_quat(mj, pose, shape)
            g.type = mj.mjtGeom.mjGEOM_PLANE
            g.size = [0.0, 0.0, 1.0]
        else:
            quat = np.zeros(4)
            mj.mju_mat2Quat(quat, np.ascontiguousarray(pose[:3, :3]).ravel())
        if kind == "box":
            g.type = mj.mjtGeom.mjGEOM_BOX
            g.size = list(shape["half_extents"])
        elif kind == "sphere":
            g.type = mj.mjtGeom.mjGEOM_SPHERE
            g.size = [shape["radius"], 0.0, 0.0]
        elif kind == "cylinder":
            g.type = mj.mjtGeom.mjGEOM_CYLINDER
            g.size = [shape["radius"], shape["length"] / 2.0, 0.0]
        g.quat = list(quat)
        _collides_with_robot(g, o, affinity)
        g.solimp = [IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0]
        # A first guess; `update_contacts` sets it from the effective mass.
        g.solref = [-o["stiffness"], -max(o["damping"], 1e-9)]
    model = spec.compile()
    for name in names:
        objects[mj.mj_name2id(model, mj.mjtObj.mjOBJ_GEOM, f"env_{name}")] = name
    joint_ids = [mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, n) for n in robot["joint_names"]]
    missing = [n for n, j in zip(robot["joint_names"], joint_ids) if j < 0]
    if missing:
        raise ValueError(f"MuJoCo's model has no joints {missing}")
    xml = spec.to_xml()
    if save_xml:
        pathlib.Path(save_xml).write_text(xml)
    plates = {}
    for name in names:
        j = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, f"plate_{name}")
        if j >= 0:
            plates[name] = (model.jnt_qposadr[j], model.jnt_dofadr[j], model.jnt_bodyid[j])
    plant = Plant(
        plates=plates,
        model=model,
        data=mj.MjData(model),
        joint_names=list(robot["joint_names"]),
        qpos=np.array([model.jnt_qposadr[j] for j in joint_ids]),
        dof=np.array([model.jnt_dofadr[j] for j in joint_ids]),
        objects=objects,
        stiffness=stiffness,
        damping=damping,
        active=active,
        affinity=affinity,
        tool_body=mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, robot["tool_link"]),
        xml=xml,
    )
    plant.set_state(robot["initial_q"])
    plant.update_contacts(0.0)
    return plant


def _add_meshes(mj, spec, bodies, model):
    """Each collision mesh delayref found (``Model.collision_meshes``) as a
    MuJoCo mesh geom on its link's body, at its ``<collision>`` origin. The
    vertices and triangles are delayref's (:func:`delayref.read_mesh`), so
    STL, OBJ and Collada all come over, and MuJoCo and delayref collide one
    shape: MuJoCo collides a mesh by its convex hull, as delayref does. A
    mesh that was not found is left out, as delayref leaves it out."""
    for k, m in enumerate(model.collision_meshes):
        body = bodies.get(m["link"])
        if body is None:
            raise ValueError(f"link '{m['link']}' has a collision mesh but is not a body of MuJoCo's model")
        vertices, triangles = _core.read_mesh(m["file"], m["scale"])
        mesh = spec.add_mesh()
        mesh.name = f"delayref_mesh_{k}"
        mesh.uservert = np.ascontiguousarray(vertices, dtype=float).ravel().tolist()
        mesh.userface = np.ascontiguousarray(triangles, dtype=np.int32).ravel().tolist()
        g = body.add_geom()
        g.type = mj.mjtGeom.mjGEOM_MESH
        g.meshname = mesh.name
        pose = np.asarray(m["pose"], dtype=float)
        g.pos = list(pose[:3, 3])
        g.quat = _quat(mj, pose[:3, :3])


def _quat(mj, rotation) -> List[float]:
    quat = np.zeros(4)
    mj.mju_mat2Quat(quat, np.ascontiguousarray(np.asarray(rotation, dtype=float)).ravel())
    return list(quat)


def _mount_tool(mj, spec, body, tool):
    """`[tool]` on the tool frame's body, as delayref mounts it: its shape
    replaces the body's geoms, its mass is a body welded to it."""
    for g in list(body.geoms):
        spec.delete(g)
    shape, pose = tool["shape"], np.asarray(tool["pose"], dtype=float)
    g = body.add_geom()
    g.name = "delayref_tool"
    kind = shape["type"]
    if kind == "sphere":
        g.type, g.size = mj.mjtGeom.mjGEOM_SPHERE, [shape["radius"], 0.0, 0.0]
    elif kind == "box":
        g.type, g.size = mj.mjtGeom.mjGEOM_BOX, list(shape["half_extents"])
    elif kind == "cylinder":
        g.type, g.size = mj.mjtGeom.mjGEOM_CYLINDER, [shape["radius"], shape["length"] / 2.0, 0.0]
    else:
        raise ValueError(f"tool.shape.type = {kind} has no MuJoCo geom")
    g.pos = list(pose[:3, 3])
    g.quat = _quat(mj, pose[:3, :3])
    if tool["mass"] > 0.0:
        _add_mass(mj, spec, body.name, tool["mass"], tool["com"], tool["inertia"])


def _moving_body(body):
    """The body that carries `body`: itself if it has a joint, else its
    nearest ancestor with one (the world for a fixed chain)."""
    while not body.joints and body.parent is not None and body.parent.name != "world":
        body = body.parent
    return body


def _add_mass(mj, spec, frame: str, mass, com, inertia):
    """`mass` at `com` with rotational `inertia` about it (3x3), both in
    body `frame`'s axes, merged into the inertia of the moving body that
    carries the frame, as delayref merges a payload into its joint's body.
    (A welded body of its own would be exact too, but MuJoCo refuses a
    body whose inertia is not positive definite, as a point mass's is.)"""
    model = spec.compile()
    target = _moving_body(next(b for b in spec.bodies if b.name == frame))
    carrier = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, target.name)
    # The frame's body in the carrier's frame: its parents' placements, composed.
    i = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, frame)
    rot, pos = np.eye(3), np.zeros(3)
    while i != carrier:
        r = np.zeros(9)
        mj.mju_quat2Mat(r, model.body_quat[i])
        rot, pos = r.reshape(3, 3) @ rot, r.reshape(3, 3) @ pos + model.body_pos[i]
        i = model.body_parentid[i]
    # Both inertias about the carrier's origin, in its axes, and summed.
    r = np.zeros(9)
    mj.mju_quat2Mat(r, model.body_iquat[carrier])
    r = r.reshape(3, 3)
    m0, c0 = model.body_mass[carrier], model.body_ipos[carrier]
    i0 = r @ np.diag(model.body_inertia[carrier]) @ r.T
    c1 = rot @ np.asarray(com, dtype=float) + pos
    i1 = rot @ np.asarray(inertia, dtype=float) @ rot.T

    def about_origin(m, c, i_c):
        return i_c + m * (c @ c * np.eye(3) - np.outer(c, c))

    total = m0 + mass
    c = (m0 * c0 + mass * c1) / total
    i_o = about_origin(m0, c0, i0) + about_origin(mass, c1, i1)
    i_c = i_o - total * (c @ c * np.eye(3) - np.outer(c, c))
    target.mass = total
    target.ipos = list(c)
    target.iquat = [1.0, 0.0, 0.0, 0.0]
    target.fullinertia = [i_c[0, 0], i_c[1, 1], i_c[2, 2], i_c[0, 1], i_c[0, 2], i_c[1, 2]]
    target.explicitinertial = True


def _scale(body, factor):
    body.mass *= factor
    if np.isnan(body.fullinertia[0]):
        body.inertia = list(np.asarray(body.inertia) * factor)
    else:
        body.fullinertia = list(np.asarray(body.fullinertia) * factor)


def _welded(body):
    """`body` and the bodies welded to it (no joint between), depth first."""
    out = [body]
    for child in body.bodies:
        if not child.joints:
            out += _welded(child)
    return out


def _scale_masses(plant_spec, bodies):
    """`plant.mass_scale` on every body; `plant.link_mass_scale` on the
    moving body carrying each link and the bodies welded to it (delayref
    merges a URDF's fixed links into their body)."""
    if plant_spec["mass_scale"] != 1.0:
        for name, b in bodies.items():
            if name != "world":
                _scale(b, plant_spec["mass_scale"])
    for link, factor in plant_spec["link_mass_scale"].items():
        for w in _welded(_moving_body(bodies[link])):
            _scale(w, factor)


def _joint_settings(mj, spec, joint_names, plant_spec):
    """`[plant]`'s joint terms: viscous friction on top of the URDF's
    damping, armature, and the joint stops on or off."""
    joints = {j.name: j for j in spec.joints}
    for i, name in enumerate(joint_names):
        j = joints[name]
        damping = np.array(j.damping, dtype=float)
        damping[0] += plant_spec["viscous"][i]
        j.damping = list(damping)
        j.armature = plant_spec["armature"][i]
        if not plant_spec["joint_stops"]:
            j.limited = mj.mjtLimited.mjLIMITED_FALSE


def _plane_quat(mj, pose, shape):
    """MuJoCo's plane is the z = 0 half-space of its frame: the rotation that
    turns +z onto the object's outward normal."""
    quat = np.zeros(4)
    mj.mju_quatZ2Vec(quat, pose[:3, :3] @ np.asarray(shape["normal"], dtype=float))
    return quat


def _plane_bits(under_planes) -> Dict[str, int]:
    """A collision bit of its own (4, 8, …) for each plane that some link
    starts under (delayref sets those pairs aside: ``Scenario.robot()``'s
    ``under_planes``), by object name; every other object has bit 2."""
    planes = sorted({o for _, o in under_planes})
    if len(planes) > 29:
        raise ValueError(f"{len(planes)} planes with links under them: MuJoCo's collision masks hold 29")
    return {o: 1 << (2 + i) for i, o in enumerate(planes)}


def _robot_contype(body: str, under_planes, affinity: Dict[str, int]) -> int:
    """A robot geom's contype: bit 2 (every object but the planes of
    ``affinity``) and the bit of each such plane its body is not under."""
    under = {o for link, o in under_planes if link == body}
    return 2 | sum(bit for o, bit in affinity.items() if o not in under)


def _collides_with_robot(g, o, affinity: Dict[str, int]):
    """An environment geom: meets the robot's geoms only (those not set
    aside from it, ``_plane_bits``), decides the contact's parameters
    (priority), with the object's friction."""
    g.contype = _ENV_CONTYPE
    g.conaffinity = affinity.get(o["name"], _ENV_CONAFFINITY)
    g.priority = 1
    mu = o["friction"]
    g.condim = 3 if mu > 0 else 1
    g.friction = [mu, 0.0, 0.0]


def _add_plate(mj, spec, o, pose, shape):
    """A spring-mounted plate for a soft plane (module docs): a body whose
    z axis is the outward normal, on a slide joint into the surface, with a
    thin box whose top face is the plane."""
    body = spec.worldbody.add_body()
    body.name = f"plate_{o['name']}"
    body.pos = list(pose[:3, 3])
    body.quat = list(_plane_quat(mj, pose, shape))
    body.mass = PLATE_MASS
    body.inertia = [1e-6, 1e-6, 1e-6]
    body.explicitinertial = True
    joint = body.add_joint()
    joint.name = f"plate_{o['name']}"
    joint.type = mj.mjtJoint.mjJNT_SLIDE
    joint.axis = [0.0, 0.0, -1.0]
    joint.stiffness = [o["stiffness"], 0.0, 0.0]  # MuJoCo 4: the linear term of a polynomial spring
    joint.damping = [o["damping"], 0.0, 0.0]
    joint.springref = 0.0
    g = body.add_geom()
    g.name = f"env_{o['name']}"
    g.type = mj.mjtGeom.mjGEOM_BOX
    g.size = [1.0, 1.0, 0.01]
    g.pos = [0.0, 0.0, -0.01]
    g.solref = [2.0 * spec.option.timestep, 1.0]
    return g


@dataclass
class Result:
    """A co-simulation's record: `signals` with the columns of `signals.csv`
    (`depth_<object>` is MuJoCo's largest penetration), and `summary` with
    the keys of `summary.json` (the QP's statistics left out)."""

    signals: Dict[str, np.ndarray] = field(default_factory=dict)
    summary: Dict[str, object] = field(default_factory=dict)
    xml: str = ""
    nv: int = 0
    contact_names: List[str] = field(default_factory=list)
    #: The scenario that ran, resolved (``Scenario.resolved_toml()``).
    scenario_toml: str = ""

    def write(self, out_dir, plots: bool = True, replay: bool = False) -> List[str]:
        """Writes signals.csv, the plots, summary.json and scenario.toml as
        `delayref run` does, and with `replay` the 3D replay page
        (``delayref.replay``; ``delayref replay OWN_RUN MUJOCO_RUN`` overlays
        this run on delayref's own)."""
        from . import replay as write_replay  # noqa: PLC0415
        from . import write_run  # noqa: PLC0415

        files = write_run(out_dir, self.signals, self.summary, self.nv, self.contact_names, plots,
                          scenario=self.scenario_toml or None)
        if replay:
            files.append(write_replay(out_dir))
        return files


class _Actuators:
    """delayref's actuators (``sim::plant``) between the controller and
    MuJoCo: ``plant.torque_latency`` in whole steps (the first command held
    until it has travelled the line), then ``plant.torque_bandwidth``'s
    first-order lag ``1 − exp(−2π f dt)`` per step, starting at the first
    command."""

    def __init__(self, plant_spec, dt: float):
        self.lag = int(round(plant_spec["torque_latency"] / dt))
        f = plant_spec["torque_bandwidth"]
        self.gain = 1.0 if f is None else 1.0 - math.exp(-2.0 * math.pi * f * dt)
        self.line: Optional[deque] = None
        self.output: Optional[np.ndarray] = None

    def step(self, tau) -> np.ndarray:
        """The torque MuJoCo gets for one step while `tau` is commanded."""
        tau = np.array(tau, dtype=float)
        if self.line is None:
            self.line = deque([tau] * self.lag)
            self.output = tau.copy()
        self.line.append(tau)
        self.output = self.output + self.gain * (self.line.popleft() - self.output)
        return self.output


class _TorqueSensor:
    """``[plant.torque_sensor]`` on the MuJoCo plant (module docs, "Measured
    joint torques"): `spec` is ``Scenario.plant()["torque_sensor"]`` (the
    cell's measurement: a perfect link-side one for a scenario with
    ``[drc.force_estimate]`` and no ``[plant.torque_sensor]``), `period` the
    control period."""

    def __init__(self, spec, plant: "Plant", period: float):
        n = len(plant.dof)
        self.link = spec["kind"] == "link"
        self.damping = np.asarray(plant.model.dof_damping[plant.dof], dtype=float)
        self.armature = np.asarray(plant.model.dof_armature[plant.dof], dtype=float)
        self.bias = np.zeros(n) if spec["bias"] is None else np.asarray(spec["bias"], dtype=float)
        f = spec["bandwidth"]
        self.gain = 1.0 if f is None else 1.0 - math.exp(-2.0 * math.pi * f * period)
        self.noise = float(spec["noise"])
        self.rng = np.random.default_rng(int(spec["seed"]))
        self.filtered: Optional[np.ndarray] = None

    def read(self, applied, v, v_before, dt: float) -> np.ndarray:
        """The reading at a tick: `applied` held over the last step of `dt`,
        the joint velocities `v` now and `v_before` at that step's start."""
        x = np.array(applied, dtype=float)
        if self.link:
            x -= self.damping * v + self.armature * (v - v_before) / dt
        x += self.bias
        if self.filtered is None:
            self.filtered = x
        self.filtered = self.filtered + self.gain * (x - self.filtered)
        z = self.rng.standard_normal(len(x)) if self.noise > 0.0 else 0.0
        return self.filtered + self.noise * z


def cosimulate(scenario, duration: Optional[float] = None, save_xml: Optional[str] = None) -> Result:
    """Runs the scenario's controller against MuJoCo (see the module docs)."""
    robot = scenario.robot()
    plant = build(scenario, save_xml=save_xml)
    ctrl = scenario.controller()
    period = robot["control_period"] or robot["dt"]
    steps = max(1, round(period / robot["dt"]))
    duration = robot["duration"] if duration is None else duration
    ticks = round(duration / (steps * robot["dt"]))
    nv = len(plant.joint_names)
    ctrl.reset(plant.q, t=0.0)
    cols: Dict[str, list] = {
        k: [] for k in ["t", "l", "T", "delay_rate", "xd_x", "xd_y", "xd_z", "x_x", "x_y", "x_z", "ik_residual"]
    }
    for p in ("q", "v", "tau"):
        for j in range(nv):
            cols[f"{p}{j}"] = []
    for name in plant.stiffness:
        cols[f"F_{name}"] = []
        cols[f"depth_{name}"] = []
    plant_spec = scenario.plant()
    actuators = _Actuators(plant_spec, robot["dt"])
    sensor = None
    if scenario.get("drc.force_estimate") is not None:
        sensor = _TorqueSensor(plant_spec["torque_sensor"], plant, steps * robot["dt"])
    applied, v_before = np.zeros(nv), plant.v
    held: List[float] = []
    t = 0.0
    for k in range(ticks + 1):
        forces = plant.contact_forces()
        q, v = plant.q, plant.v
        if sensor is None:
            tau = ctrl.step(t, q, v, forces)
        else:
            measured = sensor.read(applied, v, v_before, robot["dt"])
            tau = ctrl.step(t, q, v, forces, tau_measured=measured, tau_time=t)
        s = ctrl.signals()
        cols["t"].append(t)
        for j in range(nv):
            cols[f"q{j}"].append(q[j])
            cols[f"v{j}"].append(v[j])
            cols[f"tau{j}"].append(tau[j])
        cols["l"].append(s["path_variable"])
        cols["T"].append(s["delay"])
        cols["delay_rate"].append(s["delay_rate"])
        for a, c in enumerate("xyz"):
            cols[f"xd_{c}"].append(s["reference_position"][a])
            cols[f"x_{c}"].append(s["tool_position"][a])
        cols["ik_residual"].append(s["ik_residual"])
        held.append(s["held_time"])
        depths = plant.contact_depths()
        for name, f in forces.items():
            cols[f"F_{name}"].append(f)
            cols[f"depth_{name}"].append(depths[name])
        if k == ticks:
            break
        for _ in range(steps):
            # The actuators' delay line (delayref's sim::plant): the
            # command of `lag` steps ago, the first one until then.
            v_before = plant.v
            applied = actuators.step(tau)
            plant.step(applied)
        t = (k + 1) * steps * robot["dt"]
    signals = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    summary = _summary(signals, plant, nv, robot, scenario.get("drc.mode") != "scalar", np.asarray(held))
    if ctrl.has_safety:
        # The controller's own record (the watchdog's hold and triggers);
        # delayref's run adds its free-air stall check, not made here.
        summary["safety"] = ctrl.safety()
    return Result(
        signals=signals,
        summary=summary,
        xml=plant.xml,
        nv=nv,
        contact_names=list(plant.stiffness),
        scenario_toml=scenario.resolved_toml(),
    )


def _path_error(sig, samples) -> float:
    """Largest distance from the tool to the sampled path geometry, m."""
    tool = np.stack([sig["x_x"], sig["x_y"], sig["x_z"]], axis=1)
    a, b = samples[:-1], samples[1:]
    ab = b - a
    len2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    worst = 0.0
    for chunk in np.array_split(tool, max(1, len(tool) // 500)):
        d = chunk[:, None, :] - a[None, :, :]
        u = np.clip(np.einsum("kij,ij->ki", d, ab) / len2, 0.0, 1.0)
        dist = np.linalg.norm(d - u[:, :, None] * ab[None, :, :], axis=2).min(axis=1)
        worst = max(worst, float(dist.max()))
    return worst


def _summary(sig, plant, nv, robot, directional, held):
    t = sig["t"]
    dt = t[1] - t[0] if len(t) > 1 else 0.0
    contacts = {}
    for name in plant.stiffness:
        f = sig[f"F_{name}"]
        touching = f[f > 0]
        tail = touching[len(touching) - max(1, len(touching) // 10):] if len(touching) else touching
        contacts[name] = {
            "max_normal_force": float(f.max(initial=0.0)),
            "steady_normal_force": float(tail.mean()) if len(tail) else None,
            "time_in_contact": len(touching) * dt,
            "final_normal_force": float(f[-1]),
        }
    tool = np.stack([sig["x_x"], sig["x_y"], sig["x_z"]], axis=1)
    ref = np.stack([sig["xd_x"], sig["xd_y"], sig["xd_z"]], axis=1)
    l_f, t0 = robot["path_duration"], robot["path_start"]
    # Done as delayref's controller counts it: the on-time path variable
    # (t − held time − start) in the directional mode, l otherwise.
    done = np.flatnonzero(t - held - t0 >= l_f) if directional else np.flatnonzero(sig["l"] >= l_f)
    out = {
        "completion_time": float(t[done[0]]) if len(done) else None,
        "final_path_variable": float(sig["l"][-1]),
        "final_delay": float(sig["T"][-1]),
        "contacts": contacts,
        "max_abs_torque": [float(np.abs(sig[f"tau{j}"]).max()) for j in range(nv)],
        "max_path_error": _path_error(sig, np.asarray(robot["path_samples"])),
        "max_tracking_error": float(np.linalg.norm(tool - ref, axis=1).max()),
    }
    if robot.get("approach") is not None:
        out["approach"] = robot["approach"]
    return out


def stiffness_check(scenario, object_name: Optional[str] = None) -> float:
    """Runs the scenario's controller against MuJoCo (:func:`cosimulate`) and
    returns, at the end of the run, the penetration of `object_name`
    (default: the first object) divided by F / k: 1 when the stiffness
    mapping gives the scenario's k. Use it on a cell that settles in a press."""
    result = cosimulate(scenario)
    name = object_name or result.contact_names[0]
    force = result.signals[f"F_{name}"][-1]
    depth = result.signals[f"depth_{name}"][-1]
    assert force > 0, f"'{name}' is not touched at the end of the run"
    k = next(o["stiffness"] for o in scenario.environment() if o["name"] == name)
    return depth / (force / k)
