//! Contact geometry and forces: the robot's collision shapes against a
//! static environment of primitive objects, with `parry3d-f64` for the
//! geometry (its glam types stay inside the private `convert` module).
//!
//! # Conventions
//!
//! * A **contact** is a pair (robot collision shape, environment object).
//!   Tool contacts are named after the object; contacts of other links are
//!   named `"<link>/<object>"`. Contacts are indexed once, at construction.
//! * `normal` points from the environment into the robot: the direction of
//!   the normal force on the robot. `depth ≥ 0` is the penetration.
//! * The force on the robot is `f = F_n n + f_t` (world frame, N) with
//!   `F_n = max(0, k_e d + d_e ḋ)` and regularised Coulomb friction
//!   `f_t = −μ F_n v_t / √(|v_t|² + v_ε²)`, `v_ε` = [`FRICTION_VELOCITY`]
//!   (or, where the object sets `static_friction`, a point contact's
//!   bristle that sticks up to `μ_s F_n`: [`stiction`]);
//!   it enters the dynamics as `τ = J_pᵀ f` (linear rows of the world-aligned
//!   Jacobian at the contact point).
//! * **Single-point and multi-point contacts.** A ball on the tool, and every
//!   shape of a link other than the tool's, touches at one point: parry's
//!   deepest point (`query::contact`). A tool shape with flat faces (a disc
//!   pad, a cylinder peg, a box) touches through parry's **contact
//!   manifolds**: every penetrating manifold point `i` carries its own
//!   depth `d_i`, normal `n_i` and slip, and the object's stiffness and
//!   damping are the totals for the contact, shared over its `m` points:
//!   `F_i = max(0, (k_e d_i + d_e ḋ_i)/m)`. A flat face pressed `d` evenly
//!   thus feels `k_e d` whatever `m` is. Friction acts per point. The forces
//!   enter as one wrench at the link frame: `τ = J_linᵀ Σ f_i + J_angᵀ Σ r_i × f_i`.
//! * A multi-point contact's [`ContactState`] is the resultant: the summed
//!   normal force, the force-weighted normal, and the **pressure centre**
//!   `Σ F_i p_i / Σ F_i` as its point (the deepest point when no point
//!   pushes). A tilted pad shows as a pressure centre away from its axis
//!   ([`ContactState::axis`], [`ContactState::centre`]).
//! * A **bore** ([`EnvShape::Bore`]) is analytic and touches the tool's
//!   cylinder (a peg) only, through sampled rims and edges with friction
//!   that sticks ([`bore`]); it makes one contact per surface (`_top`,
//!   `_chamfer`, `_wall`, `_bottom`), so that each can have its own law.

pub mod bore;
mod convert;
mod environment;
pub mod linearize;
pub mod mesh;
mod self_collision;
pub mod stiction;

pub use bore::{Bore, BoreFault, BoreSurface, BORE_SAMPLES};
pub use environment::{hole, EnvObject, EnvShape};
pub use linearize::{ContactLinearization, Linearized};
pub use self_collision::{SelfCollision, SelfCollisionError, UnknownLink};

use nalgebra::{DVector, Matrix6xX, Vector3};
use parry3d_f64::shape::{Ball, Cuboid, Cylinder, SharedShape};

use crate::control::ContactMeasurement;
use crate::dynamics;
use crate::model::{FrameId, Geometry, Model};
use crate::spatial::Se3;
use crate::Data;
use convert::{from_vector, to_pose, z_from_y, Manifolds};

/// Velocity scale of the friction regularisation, m/s: below it friction
/// grows linearly with slip instead of jumping to `μ F_n`.
pub const FRICTION_VELOCITY: f64 = 1e-3;

/// What is wrong with a setting of an environment object
/// ([`ContactError::Object`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ObjectFault {
    /// A value that must be finite and non-negative.
    #[error("{0} must be finite and non-negative")]
    Negative(f64),
    /// A shape's size that must be finite and positive.
    #[error("{name} = {value} must be finite and positive")]
    NotPositive {
        /// Which (`radius`, `length`).
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A box's half extent along its axis `axis` (0 to 2) that is not
    /// finite and positive.
    #[error("box half extent = {value} must be finite and positive")]
    HalfExtent {
        /// The axis, 0 to 2 (x, y, z of the box's frame).
        axis: usize,
        /// Its value, m.
        value: f64,
    },
    /// Static friction below the kinetic, or not finite.
    #[error("{value} must be finite and at least friction = {friction}")]
    BelowFriction {
        /// `static_friction`.
        value: f64,
        /// `friction`.
        friction: f64,
    },
    /// An `active` window that is not an interval.
    #[error("[{0}, {1}) is not a valid interval")]
    Window(f64, f64),
    /// A plane's normal that is zero or not finite.
    #[error("plane normal must be a finite non-zero vector")]
    Normal,
    /// A pose with a value that is not finite.
    #[error("position and rpy must be finite")]
    Pose,
    /// A mesh without triangles.
    #[error("mesh {0}: no triangles")]
    EmptyMesh(String),
    /// A solid mesh that is not closed.
    #[error("mesh {file}: {open} edges are not shared by exactly two triangles: a solid must be closed (or give solid = false for a one-sided surface)")]
    OpenMesh {
        /// The mesh's file.
        file: String,
        /// How many edges are open.
        open: usize,
    },
    /// A bore's dimensions.
    #[error(transparent)]
    Bore(#[from] bore::BoreFault),
    /// Stiction on a contact that touches through a flat face.
    #[error("stiction is modelled on bores and on point contacts (a ball tool, other links' shapes); contact '{0}' touches through a flat face")]
    FlatFace(String),
}

/// Bad contact configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ContactError {
    /// A setting of an environment object is invalid.
    #[error("environment object '{object}': {field}: {fault}")]
    Object {
        /// The object.
        object: String,
        /// The setting, by its scenario name (`stiffness`, `shape`,
        /// `static_friction`, `active`, `position`).
        field: &'static str,
        /// What is wrong.
        fault: ObjectFault,
    },
    /// No object has that index.
    #[error("no environment object {index} (there are {count})")]
    NoObject {
        /// The index asked for.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// A robot collision shape that cannot be used with an object (a bore
    /// needs a cylinder peg).
    #[error("link '{link}': {reason}")]
    RobotShape {
        /// The link.
        link: String,
        /// Why.
        reason: String,
    },
    /// A robot link's collision mesh that cannot be used.
    #[error("link '{link}': collision mesh: {fault}")]
    RobotMesh {
        /// The link.
        link: String,
        /// What is wrong.
        fault: RobotMeshFault,
    },
    /// The tool's link has no collision shape.
    #[error("no collision shapes on the tool's link ({0})")]
    NoRobotShapes(String),
    /// Two objects share a name.
    #[error("two environment objects are named '{0}'")]
    DuplicateObject(String),
}

/// Why a robot link's collision mesh cannot take part in contacts.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RobotMeshFault {
    /// The tool's mesh was not found when the model was loaded (its load
    /// warning names the places searched).
    #[error("'{0}' was not found when the model was loaded")]
    NotFound(String),
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] mesh::MeshError),
    /// Its vertices span no volume: no convex hull.
    #[error("{0}: its vertices span no volume")]
    Flat(std::path::PathBuf),
}

/// Which links' collision shapes take part in contacts (scenario field
/// `robot.contact_links`). Default: every link's, so that a forearm that
/// meets a fixture is seen (an unexpected contact, [`crate::cell`]); the
/// links fixed to the world take no part.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ContactLinks {
    /// Only the tool frame's link.
    Tool,
    /// Every link that moves, and the tool's (a mesh that was not found
    /// skipped).
    #[default]
    All,
}

impl ContactLinks {
    /// The selection for the tool frame `tool`.
    pub fn shapes(self, tool: FrameId) -> RobotShapes {
        match self {
            ContactLinks::Tool => RobotShapes::Tool(tool),
            ContactLinks::All => RobotShapes::AllLinks(tool),
        }
    }
}

/// Which robot shapes take part in contacts.
#[derive(Clone, Debug, PartialEq)]
pub enum RobotShapes {
    /// Only the collision shapes of the tool frame's link.
    Tool(FrameId),
    /// The tool's and every other moving link's collision shapes (a mesh
    /// not found skipped; links fixed to the world take no part).
    AllLinks(FrameId),
}

impl RobotShapes {
    /// The tool frame.
    pub fn tool(&self) -> FrameId {
        match self {
            RobotShapes::Tool(f) | RobotShapes::AllLinks(f) => *f,
        }
    }
}

/// The state of one contact at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactState {
    /// In touch (penetrating, object active).
    pub active: bool,
    /// Penetration depth, m.
    pub depth: f64,
    /// Its rate, m/s.
    pub depth_rate: f64,
    /// Normal force magnitude, N.
    pub normal_force: f64,
    /// Unit normal from the environment into the robot.
    pub normal: Vector3<f64>,
    /// Contact point on the robot (world), m.
    pub point: Vector3<f64>,
    /// Total force on the robot (world), N.
    pub force: Vector3<f64>,
    /// Slip velocity of the robot point along the surface, m/s.
    pub slip: Vector3<f64>,
    /// Number of points in touch: 1 for a single-point contact, the
    /// penetrating manifold points for a multi-point one.
    pub points: usize,
    /// The robot shape's axis (world; the URDF z of a cylinder, disc or
    /// box), zero for a ball or a capsule.
    pub axis: Vector3<f64>,
    /// The robot shape's centre (world), m.
    pub centre: Vector3<f64>,
}

impl ContactState {
    /// Angle between the robot shape's axis and the contact normal, rad
    /// (`acos |n·a|`, so either face counts); `None` for a shape with no
    /// axis or a contact not in touch. A pad lying flat on the surface
    /// reads 0.
    pub fn tilt(&self) -> Option<f64> {
        (self.active && self.axis != Vector3::zeros())
            .then(|| self.normal.dot(&self.axis).abs().min(1.0).acos())
    }

    /// Distance of the contact point (a multi-point contact's pressure
    /// centre) from the robot shape's axis, m; `None` as for
    /// [`tilt`](Self::tilt).
    pub fn centre_offset(&self) -> Option<f64> {
        (self.active && self.axis != Vector3::zeros()).then(|| {
            let r = self.point - self.centre;
            (r - self.axis * r.dot(&self.axis)).norm()
        })
    }
}

#[derive(Clone)]
struct Pair {
    name: String,
    frame: FrameId,
    /// `frame_from_shape` including the parry axis correction.
    placement: Se3,
    shape: SharedShape,
    object: usize,
    /// Touches through contact manifolds (a tool shape that is not a ball).
    multi_point: bool,
    /// The shape's axis in the frame (URDF z), if it has one.
    axis: Option<Vector3<f64>>,
    /// A bore's surface: this pair is that surface's contact (the
    /// group's four pairs are consecutive, `Top` first).
    bore: Option<BoreSurface>,
    /// The tool's shape (not another link's).
    tool: bool,
    /// The bound's centre in its frame's joint frame, and that joint: the
    /// cull before the frame is placed ([`ContactModel::evaluate`]).
    joint_bound: (usize, Vector3<f64>),
    /// A sphere bounding the shape, its centre in the frame (m) and its
    /// radius: a link other than the tool's skips parry's query while the
    /// sphere is clear of the object ([`ContactModel::evaluate`]).
    bound: (Vector3<f64>, f64),
}

/// The robot–environment contact model, preallocated for a model.
#[derive(Clone)]
pub struct ContactModel {
    /// Friction forces per contact held constant by
    /// [`freeze_friction`](Self::freeze_friction), if frozen.
    frozen_friction: Option<Vec<Vector3<f64>>>,
    /// Per contact: the velocity its surface slides at, world, if set
    /// ([`set_surface_velocities`](Self::set_surface_velocities)).
    surface_velocities: Option<Vec<Vector3<f64>>>,
    objects: Vec<EnvObject>,
    /// Parry shapes of the objects (`None`: a bore).
    object_shapes: Vec<Option<(SharedShape, Se3)>>,
    pairs: Vec<Pair>,
    /// Per pair: its parry manifolds (used by multi-point pairs only).
    manifolds: Vec<Manifolds>,
    /// Per pair: a bore group's samples and stiction (on its `Top` pair).
    bores: Vec<Option<Box<bore::BoreState>>>,
    /// Per pair: a single-point pair's stiction anchor, where its object
    /// sets `static_friction` ([`stiction`]).
    sticks: Vec<Option<stiction::Anchor>>,
    states: Vec<ContactState>,
    /// Per pair: its force law linearised at the last evaluation.
    linearizations: Vec<ContactLinearization>,
    /// The coming step, s, when near contacts are anticipated
    /// ([`set_anticipation`](ContactModel::set_anticipation)).
    anticipation: Option<f64>,
    jacobian: Matrix6xX<f64>,
}

/// The fastest approach, m/s, at which a contact is anticipated: parry is
/// asked for pairs up to this speed times the step apart.
pub const ANTICIPATION_SPEED: f64 = 2.0;

impl std::fmt::Debug for ContactModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ContactModel")
            .field("objects", &self.objects)
            .field("contacts", &self.names())
            .finish()
    }
}

/// A robot collision shape that takes part in contacts: its link, frame,
/// placement in the frame, shape, and whether it is the tool's.
type RobotShape = (String, FrameId, Se3, SharedShape, bool);

/// The robot shapes `robot` selects, in the model's collision order.
fn robot_shapes(model: &Model, robot: &RobotShapes) -> Result<Vec<RobotShape>, ContactError> {
    let tool = robot.tool();
    let mut robot_shapes = Vec::new();
    for c in model.collisions() {
        let is_tool = c.frame == tool;
        if !is_tool && matches!(robot, RobotShapes::Tool(_)) {
            continue;
        }
        // Express the shape relative to its link frame.
        let frame = model.frame(c.frame);
        let frame_from_shape = frame.placement.inverse().compose(&c.placement);
        let mesh_fault = |fault| ContactError::RobotMesh {
            link: c.link.clone(),
            fault,
        };
        if let Geometry::Mesh {
            filename,
            path: None,
            ..
        } = &c.geometry
        {
            // Not found when the model was loaded: the tool needs its
            // shape; another link goes without it.
            if is_tool {
                return Err(mesh_fault(RobotMeshFault::NotFound(filename.clone())));
            }
            continue;
        }
        let (shape, fix) = parry_shape(&c.geometry).map_err(mesh_fault)?;
        robot_shapes.push((
            c.link.clone(),
            c.frame,
            frame_from_shape.compose(&fix),
            shape,
            is_tool,
        ));
    }
    Ok(robot_shapes)
}

/// The parry shape of a URDF geometry and the rotation from parry's
/// convention to URDF's (a cylinder's axis: y in parry, z in URDF). A mesh
/// is read and becomes its convex hull ([`convert::to_convex_hull`]); one
/// that was not found is [`RobotMeshFault::NotFound`].
fn parry_shape(geometry: &Geometry) -> Result<(SharedShape, Se3), RobotMeshFault> {
    Ok(match geometry {
        Geometry::Sphere { radius } => (SharedShape::new(Ball::new(*radius)), Se3::identity()),
        Geometry::Box { half_extents } => (
            SharedShape::new(Cuboid::new(convert::to_vector(half_extents))),
            Se3::identity(),
        ),
        Geometry::Cylinder { radius, length } => (
            SharedShape::new(Cylinder::new(0.5 * length, *radius)),
            Se3::new(z_from_y(), Vector3::zeros()),
        ),
        Geometry::Capsule { radius, length } => (
            SharedShape::new(parry3d_f64::shape::Capsule::new_z(0.5 * length, *radius)),
            Se3::identity(),
        ),
        Geometry::Mesh {
            path: Some(path),
            scale,
            ..
        } => {
            let m = mesh::read_mesh(path, scale)?;
            let hull = convert::to_convex_hull(&m).ok_or(RobotMeshFault::Flat(path.clone()))?;
            (hull, Se3::identity())
        }
        Geometry::Mesh {
            path: None,
            filename,
            ..
        } => return Err(RobotMeshFault::NotFound(filename.clone())),
    })
}

/// One pair per (object, robot shape), named by the object (tool shapes)
/// or `link/object`; a bore makes four pairs with the tool's cylinder and
/// none with other links.
fn pairs(
    model: &Model,
    objects: &[EnvObject],
    robot_shapes: &[RobotShape],
) -> Result<Vec<Pair>, ContactError> {
    let mut pairs = Vec::new();
    for (oi, o) in objects.iter().enumerate() {
        if matches!(o.shape, EnvShape::Bore(_)) {
            bore_pairs(model, oi, o, robot_shapes, &mut pairs)?;
            continue;
        }
        let tool_shapes = robot_shapes.iter().filter(|s| s.4);
        shape_pairs(model, oi, o, tool_shapes, &mut pairs);
    }
    // The other links' pairs after all of the tool's: a contact keeps its
    // index whichever links take part.
    for (oi, o) in objects.iter().enumerate() {
        if !matches!(o.shape, EnvShape::Bore(_)) {
            let others = robot_shapes.iter().filter(|s| !s.4);
            shape_pairs(model, oi, o, others, &mut pairs);
        }
    }
    Ok(pairs)
}

/// The pairs of object `o` (index `oi`) with `shapes`, appended to `pairs`.
fn shape_pairs<'a>(
    model: &Model,
    oi: usize,
    o: &EnvObject,
    shapes: impl Iterator<Item = &'a RobotShape>,
    pairs: &mut Vec<Pair>,
) {
    for (link, frame, placement, shape, is_tool) in shapes {
        let name = if *is_tool {
            o.name.clone()
        } else {
            format!("{link}/{}", o.name)
        };
        // Several tool shapes against one object: suffix an index.
        let name = if pairs.iter().any(|p: &Pair| p.name == name) {
            format!(
                "{name}#{}",
                pairs
                    .iter()
                    .filter(|p: &&Pair| p.name.starts_with(&name))
                    .count()
            )
        } else {
            name
        };
        let (bound, joint_bound) = bounds(model, *frame, placement, shape);
        let ball = shape.as_ball().is_some();
        let axis = if ball || shape.as_capsule().is_some() {
            None
        } else if shape.as_cylinder().is_some() {
            // The parry fix turned parry's y onto URDF's z.
            Some(placement.rotation * Vector3::y())
        } else {
            Some(placement.rotation * Vector3::z())
        };
        pairs.push(Pair {
            name,
            frame: *frame,
            placement: *placement,
            shape: shape.clone(),
            object: oi,
            multi_point: *is_tool && !ball,
            axis,
            bore: None,
            tool: *is_tool,
            bound,
            joint_bound,
        });
    }
}

/// A sphere bounding `shape` at `placement` in `frame`: centre (m) and
/// radius (m); and the joint that moves the frame, with the centre in that
/// joint's frame (the cull in [`ContactModel::evaluate`]).
fn bounds(
    model: &Model,
    frame: FrameId,
    placement: &Se3,
    shape: &SharedShape,
) -> ((Vector3<f64>, f64), (usize, Vector3<f64>)) {
    let b = shape.compute_local_bounding_sphere();
    let centre = placement.transform_point(&from_vector(&b.center));
    let f = model.frame(frame);
    (
        (centre, b.radius),
        (f.joint, f.placement.transform_point(&centre)),
    )
}

/// A bore's four pairs with the tool's cylinder (the peg).
fn bore_pairs(
    model: &Model,
    oi: usize,
    o: &EnvObject,
    robot_shapes: &[RobotShape],
    pairs: &mut Vec<Pair>,
) -> Result<(), ContactError> {
    let mut pegs = robot_shapes.iter().filter(|s| s.4);
    let peg = pegs.next();
    let Some((_, frame, placement, shape, _)) =
        peg.filter(|p| p.3.as_cylinder().is_some() && pegs.next().is_none())
    else {
        let link = peg.map_or_else(|| "the tool".to_string(), |p| p.0.clone());
        return Err(ContactError::RobotShape {
            link,
            reason: format!(
                "bore '{}' needs the tool's one shape to be a cylinder (a peg)",
                o.name
            ),
        });
    };
    let (bound, joint_bound) = bounds(model, *frame, placement, shape);
    for surface in BoreSurface::ALL {
        pairs.push(Pair {
            name: format!("{}_{}", o.name, surface.suffix()),
            frame: *frame,
            placement: *placement,
            shape: shape.clone(),
            object: oi,
            multi_point: true,
            // No pad summary: a peg's axis against a wall's normal is 90°
            // by design, not a tilt.
            axis: None,
            bore: Some(surface),
            tool: true,
            bound,
            joint_bound,
        });
    }
    Ok(())
}

impl ContactModel {
    /// Pairs the selected robot shapes with every object of `objects`.
    pub fn new(
        model: &Model,
        robot: RobotShapes,
        objects: Vec<EnvObject>,
    ) -> Result<Self, ContactError> {
        for (i, o) in objects.iter().enumerate() {
            o.validate()?;
            if objects[..i].iter().any(|p| p.name == o.name) {
                return Err(ContactError::DuplicateObject(o.name.clone()));
            }
        }
        // A link fixed to the world (the base) is moved by no contact
        // force: it takes no part.
        let mut robot_shapes = robot_shapes(model, &robot)?;
        robot_shapes.retain(|s| s.4 || model.frame(s.1).joint != 0);
        // The tool touches, whichever links do besides.
        if !robot_shapes.iter().any(|s| s.4) {
            let tool = model.frame(robot.tool()).name.clone();
            return Err(ContactError::NoRobotShapes(tool));
        }
        let pairs = pairs(model, &objects, &robot_shapes)?;
        let object_shapes = objects.iter().map(|o| o.parry_shape()).collect();
        let mut sticks = Vec::with_capacity(pairs.len());
        for p in &pairs {
            let o = &objects[p.object];
            // Stiction on the tool's contacts only: another link's touch is
            // unexpected, and Coulomb friction is enough to see it.
            sticks.push(match (p.bore, o.static_friction) {
                (None, Some(_)) if !p.tool => None,
                (None, Some(_)) if p.multi_point => {
                    return Err(ContactError::Object {
                        object: o.name.clone(),
                        field: "static_friction",
                        fault: ObjectFault::FlatFace(p.name.clone()),
                    })
                }
                (None, Some(_)) => Some(stiction::Anchor::default()),
                _ => None,
            });
        }
        Ok(Self {
            sticks,
            frozen_friction: None,
            surface_velocities: None,
            states: vec![ContactState::default(); pairs.len()],
            linearizations: vec![ContactLinearization::new(model.nv()); pairs.len()],
            anticipation: None,
            manifolds: vec![Manifolds::default(); pairs.len()],
            bores: pairs
                .iter()
                .map(|p| (p.bore == Some(BoreSurface::Top)).then(Box::default))
                .collect(),
            jacobian: Matrix6xX::zeros(model.nv()),
            objects,
            object_shapes,
            pairs,
        })
    }

    /// Sets aside the pairs of links other than the tool's with a plane
    /// that they are under at the joint positions `q` (penetrating it: an
    /// arm mounted below a table's top), and returns them as (link,
    /// object) names. A plane
    /// is a surface without extent: such a link is on its other side, not
    /// in it. Call before the first evaluation; the contacts after a
    /// removed one move down by one index.
    pub fn set_aside_under_planes(
        &mut self,
        model: &Model,
        q: &[f64],
    ) -> Result<Vec<[String; 2]>, dynamics::DynamicsError> {
        let mut data = Data::new(model);
        dynamics::forward_kinematics(model, &mut data, q)?;
        let mut keep = Vec::with_capacity(self.pairs.len());
        for pair in &self.pairs {
            let plane = matches!(self.objects[pair.object].shape, EnvShape::Plane { .. });
            let under = !pair.tool
                && plane
                && self
                    .clearance(
                        pair.frame,
                        &dynamics::frame_placement(model, &data, pair.frame)?,
                        pair.object,
                        0.0,
                    )
                    .is_some_and(|(d, _, _)| d < 0.0);
            keep.push(!under);
        }
        let aside = self
            .pairs
            .iter()
            .zip(&keep)
            .filter(|(_, k)| !**k)
            .map(|(p, _)| {
                let object = self.objects[p.object].name.clone();
                [model.frame(p.frame).name.clone(), object]
            })
            .collect();
        fn retain<T>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = keep.iter();
            v.retain(|_| *k.next().unwrap_or(&true));
        }
        retain(&mut self.pairs, &keep);
        retain(&mut self.manifolds, &keep);
        retain(&mut self.bores, &keep);
        retain(&mut self.sticks, &keep);
        retain(&mut self.states, &keep);
        retain(&mut self.linearizations, &keep);
        Ok(aside)
    }

    /// Index of the environment object named `name`.
    pub fn object_index(&self, name: &str) -> Option<usize> {
        self.objects.iter().position(|o| o.name == name)
    }

    /// Sets the stiffness `k_e` (N/m) of object `object`; it must be
    /// finite and non-negative.
    pub fn set_stiffness(&mut self, object: usize, stiffness: f64) -> Result<(), ContactError> {
        let o = self.object_mut(object)?;
        if !(stiffness.is_finite() && stiffness >= 0.0) {
            return Err(ContactError::Object {
                object: o.name.clone(),
                field: "stiffness",
                fault: ObjectFault::Negative(stiffness),
            });
        }
        o.stiffness = stiffness;
        Ok(())
    }

    fn object_mut(&mut self, object: usize) -> Result<&mut EnvObject, ContactError> {
        let count = self.objects.len();
        self.objects.get_mut(object).ok_or(ContactError::NoObject {
            index: object,
            count,
        })
    }

    /// Holds every contact's friction force at its value in the last
    /// [`evaluate`](Self::evaluate) (zero for contacts not in touch then):
    /// friction becomes a constant load that no longer answers slip. The
    /// stability analysis uses this at a settled state, where regularised
    /// Coulomb friction at stick is too steep for a Newton step
    /// (`∂f_t/∂v_t = μ F_n / v_ε`). Normal forces are unaffected.
    pub fn freeze_friction(&mut self) {
        self.frozen_friction = Some(
            self.states
                .iter()
                .map(|s| {
                    if s.active {
                        s.force - s.normal * s.normal_force
                    } else {
                        Vector3::zeros()
                    }
                })
                .collect(),
        );
    }

    /// Lets contact `k`'s surface slide under the robot at `v[k]` (world,
    /// m/s; only its part along the surface counts), as a conveyor would:
    /// the friction and the damping see the robot point's velocity
    /// relative to it. The sampled stability analysis holds a tool at
    /// rest on a surface sliding at minus the pass's speed, so that its
    /// frozen-time operating point slides as the pass does
    /// ([`crate::analysis::sampled`]). A bore's walls ignore it. `None`:
    /// every surface at rest (the default). A list of the wrong length is
    /// ignored where it has no entry.
    pub fn set_surface_velocities(&mut self, v: Option<Vec<Vector3<f64>>>) {
        self.surface_velocities = v;
    }

    /// Back to friction that answers slip (undoes [`freeze_friction`](Self::freeze_friction)).
    pub fn unfreeze_friction(&mut self) {
        self.frozen_friction = None;
    }

    /// Whether friction is frozen.
    pub fn friction_frozen(&self) -> bool {
        self.frozen_friction.is_some()
    }

    /// The environment object of contact `k`.
    pub fn contact_object(&self, k: usize) -> Option<&EnvObject> {
        self.pairs.get(k).map(|p| &self.objects[p.object])
    }

    /// The robot frame of contact `k`'s shape (the frame whose point
    /// Jacobian moves the contact point).
    pub fn contact_frame(&self, k: usize) -> Option<FrameId> {
        self.pairs.get(k).map(|p| p.frame)
    }

    /// Contact names, in index order.
    pub fn names(&self) -> Vec<&str> {
        self.pairs.iter().map(|p| p.name.as_str()).collect()
    }

    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Whether there are no contacts.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// The signed distance, m (negative: penetrating), from object
    /// `object` to the shapes of frame `frame` with that frame at
    /// `world_from_frame`, with the object's outward normal there and the
    /// robot shape's nearest point (world): the nearest of the frame's
    /// pairs with it, or `None` when every one is farther than `max` m (or
    /// the object is a bore, which has no parry shape). For planning (the
    /// approach to an expected contact, [`crate::drc::approach`]), not the
    /// control loop.
    pub fn clearance(
        &self,
        frame: FrameId,
        world_from_frame: &Se3,
        object: usize,
        max: f64,
    ) -> Option<(f64, Vector3<f64>, Vector3<f64>)> {
        let (oshape, ofix) = self.object_shapes.get(object)?.as_ref()?;
        let object_pose = to_pose(&self.objects[object].pose.compose(ofix));
        self.pairs
            .iter()
            .filter(|p| p.frame == frame && p.object == object)
            .filter_map(|pair| {
                let shape_pose = to_pose(&world_from_frame.compose(&pair.placement));
                let geometry = ParryPair {
                    object_pose: &object_pose,
                    object: oshape.as_ref(),
                    robot_pose: &shape_pose,
                    robot: pair.shape.as_ref(),
                };
                geometry.nearest(max).map(|(p, d)| (d, p.normal, p.point))
            })
            .reduce(|a, b| if b.0 < a.0 { b } else { a })
    }

    /// The environment objects.
    pub fn objects(&self) -> &[EnvObject] {
        &self.objects
    }

    /// Ends a simulation step at time `t`: every bore sample's stiction
    /// stretch advances with the slip of the last
    /// [`evaluate`](Self::evaluate) ([`bore`]). The simulator calls it after
    /// each step; without bores it does nothing.
    pub fn commit_step(&mut self, t: f64) {
        for (k, group) in self.bores.iter_mut().enumerate() {
            if let Some(group) = group {
                group
                    .bristles
                    .commit(&bore_stiction(&self.objects[self.pairs[k].object]), t);
            }
        }
        for (k, stick) in self.sticks.iter_mut().enumerate() {
            if let Some(stick) = stick {
                stick.commit(&point_stiction(&self.objects[self.pairs[k].object]), t);
            }
        }
    }

    /// Visits the anchor of every point contact's stiction ([`stiction`]),
    /// three per pair whose object sets `static_friction`, in pair order:
    /// state of the simulation between steps, for the sampled analysis
    /// (`sim::tick_state`). A bore's bristles are not visited.
    pub fn visit_stiction_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for stick in self.sticks.iter_mut().flatten() {
            stick.visit_state(f);
        }
    }

    /// How many states [`visit_stiction_state`](Self::visit_stiction_state) visits.
    pub fn stiction_state_len(&self) -> usize {
        3 * self.sticks.iter().flatten().count()
    }

    /// Lets every bore sample's stiction go (the start of a run).
    pub fn reset_stiction(&mut self) {
        for group in self.bores.iter_mut().flatten() {
            group.bristles.reset();
        }
        for stick in self.sticks.iter_mut().flatten() {
            stick.reset();
        }
    }

    /// Contact states of the last [`evaluate`](Self::evaluate).
    pub fn states(&self) -> &[ContactState] {
        &self.states
    }

    /// Per contact, its force law linearised at the last
    /// [`evaluate`](Self::evaluate) ([`linearize`]).
    pub fn linearizations(&self) -> &[ContactLinearization] {
        &self.linearizations
    }

    /// Anticipates contacts that a step of `step` s will bring into touch
    /// (`None`: only contacts in touch are linearised). A pair parry
    /// queries (not a bore) that is apart by less than its approach speed
    /// times `step` is then [`Linearized::Near`]; pairs approaching faster
    /// than [`ANTICIPATION_SPEED`] are not seen. Forces are unchanged.
    pub fn set_anticipation(&mut self, step: Option<f64>) {
        self.anticipation = step.filter(|s| s.is_finite() && *s > 0.0);
    }

    /// Computes every contact at `(t, q, v)` and adds the generalised contact
    /// forces `Σ J_pᵀ f` to `tau_ext`. Needs the placements of `q` in `data`
    /// (it runs forward kinematics itself).
    // About 110 lines: one pass over the contact pairs, whose three kinds
    // (bore, manifold, point) share the pair's buffers and the running
    // sums; it runs every substep and allocates nothing.
    pub fn evaluate(
        &mut self,
        model: &Model,
        data: &mut Data,
        t: f64,
        q: &[f64],
        v: &[f64],
        tau_ext: &mut DVector<f64>,
    ) -> Result<(), dynamics::DynamicsError> {
        dynamics::forward_kinematics(model, data, q)?;
        let vv = nalgebra::DVectorView::from_slice(v, v.len());
        let reach = self
            .anticipation
            .map(|step| (step, ANTICIPATION_SPEED * step));
        for (k, pair) in self.pairs.iter().enumerate() {
            let object = &self.objects[pair.object];
            self.states[k] = ContactState::default();
            if let Some(stick) = self.sticks[k].as_mut() {
                stick.begin();
            }
            let lin = &mut self.linearizations[k];
            lin.clear();
            if !object.is_active(t) || (object.stiffness == 0.0 && object.damping == 0.0) {
                continue;
            }
            // A far single-point pair (most of a whole arm's) is culled
            // before its frame is placed: its bound, placed from the joint
            // and grown by `CULL_MARGIN` against rounding, is clear only
            // where the placed bound below would be too.
            if !pair.multi_point && pair.bore.is_none() {
                let (joint, centre) = &pair.joint_bound;
                let centre = data.world_from_joint[*joint].transform_point(centre);
                let radius = pair.bound.1 + reach.map_or(0.0, |r| r.1) + CULL_MARGIN;
                if clear_of(&centre, radius, object) {
                    continue;
                }
            }
            let world_from_frame = dynamics::frame_placement(model, data, pair.frame)?;
            let world_from_shape = world_from_frame.compose(&pair.placement);
            let frozen = self.frozen_friction.as_ref().map(|f| f[k]);
            let surface = self
                .surface_velocities
                .as_ref()
                .and_then(|v| v.get(k).copied())
                .unwrap_or_else(Vector3::zeros);
            let at = Placed {
                model,
                frame: pair.frame,
                world_from_frame,
                v: vv,
                object,
                frozen,
                surface,
            };
            let state = if let (Some(surface), EnvShape::Bore(bore)) = (pair.bore, &object.shape) {
                let Some(group) = self.bores[k - surface as usize].as_deref_mut() else {
                    continue;
                };
                if surface == BoreSurface::Top {
                    let peg = peg_in_bore(pair, &world_from_shape, &object.pose);
                    bore.samples(&peg, &mut group.samples);
                    group.bristles.begin();
                    for s in &mut group.samples {
                        s.point.point = object.pose.transform_point(&s.point.point);
                        s.point.normal = object.pose.rotation * s.point.normal;
                    }
                }
                at.bore(
                    data,
                    (group, surface, t),
                    (&mut self.jacobian, lin),
                    tau_ext,
                )?
            } else {
                let Some((oshape, ofix)) = &self.object_shapes[pair.object] else {
                    continue;
                };
                if !pair.multi_point
                    && clear_of(
                        &world_from_frame.transform_point(&pair.bound.0),
                        pair.bound.1 + reach.map_or(0.0, |r| r.1),
                        object,
                    )
                {
                    continue;
                }
                let shape_pose = to_pose(&world_from_shape);
                let object_pose = to_pose(&object.pose.compose(ofix));
                let geometry = ParryPair {
                    object_pose: &object_pose,
                    object: oshape.as_ref(),
                    robot_pose: &shape_pose,
                    robot: pair.shape.as_ref(),
                };
                let mut near = None;
                let state = if pair.multi_point {
                    let manifolds = &mut self.manifolds[k];
                    if !manifolds.compute(
                        geometry.object_pose,
                        geometry.object,
                        geometry.robot_pose,
                        geometry.robot,
                    ) {
                        continue;
                    }
                    let state =
                        at.multi_point(data, manifolds, (&mut self.jacobian, &mut *lin), tau_ext)?;
                    if let (None, Some((_, distance))) = (&state, reach) {
                        near = geometry.nearest(distance);
                    }
                    state
                } else {
                    match geometry.nearest(reach.map_or(0.0, |r| r.1)) {
                        Some((point, dist)) if dist < 0.0 => at.single_point(
                            data,
                            &point,
                            (&mut self.jacobian, &mut *lin),
                            (tau_ext, self.sticks[k].as_mut().map(|a| (a, t))),
                        )?,
                        other => {
                            near = other;
                            None
                        }
                    }
                };
                if let (Some(near), Some((step, _))) = (near, reach) {
                    at.anticipate(data, near, (step, &mut self.jacobian, lin))?;
                }
                state
            };
            let Some(mut state) = state else { continue };
            state.axis = pair
                .axis
                .map_or(Vector3::zeros(), |a| world_from_frame.rotation * a);
            state.centre = world_from_shape.translation;
            self.states[k] = state;
        }
        Ok(())
    }

    /// Writes the active contacts as controller measurements into `out`
    /// (cleared first; capacity is reused), returning how many.
    pub fn measurements(&self, out: &mut Vec<ContactMeasurement>) -> usize {
        out.clear();
        for (k, s) in self.states.iter().enumerate() {
            if s.active {
                out.push(ContactMeasurement {
                    contact: k,
                    normal_force: s.normal_force,
                    normal: s.normal,
                    point: s.point,
                    force: s.force,
                });
            }
        }
        out.len()
    }
}

/// What the cull in [`ContactModel::evaluate`] adds to a bound placed from
/// its joint (m): far more than the rounding by which that placement and
/// the frame's differ (~1e-16 m at arm scale), so that the cull skips only
/// pairs that the frame's own test would skip too.
const CULL_MARGIN: f64 = 1e-9;

/// Whether a ball of radius `radius` at `centre` (world) is clear of
/// `object` (farther than zero from it): checked for a plane, box and
/// sphere, whose distance to a point is closed-form; `false` for any other
/// shape (not known to be clear). Used to skip parry's query for a single-
/// point pair whose bounding sphere, grown by the anticipation distance,
/// is clear, so the query would find nothing.
fn clear_of(centre: &Vector3<f64>, radius: f64, object: &EnvObject) -> bool {
    let local = object.pose.inverse_transform_point(centre);
    let distance = match &object.shape {
        EnvShape::Plane { normal } => local.dot(&normal.normalize()),
        EnvShape::Box { half_extents } => {
            let outside = local.abs() - half_extents;
            outside.map(|d| d.max(0.0)).norm()
        }
        EnvShape::Sphere { radius } => local.norm() - radius,
        _ => return false,
    };
    distance > radius
}

/// A penetrating point: on the robot's shape (world), the unit normal from
/// the object into the robot, and the depth.
type TouchPoint = convert::ManifoldPoint;

/// A pair's two parry shapes at their poses.
struct ParryPair<'a> {
    object_pose: &'a parry3d_f64::math::Pose,
    object: &'a dyn parry3d_f64::shape::Shape,
    robot_pose: &'a parry3d_f64::math::Pose,
    robot: &'a dyn parry3d_f64::shape::Shape,
}

impl ParryPair<'_> {
    /// The deepest point (parry's `query::contact`) and the signed
    /// distance (negative: penetrating), if they are closer than
    /// `prediction` (m).
    fn nearest(&self, prediction: f64) -> Option<(TouchPoint, f64)> {
        // The object goes first: with the robot's shape first, parry
        // 0.31 reports ball–half-space contacts on the wrong side of
        // the plane (checked in tests/contact.rs).
        let Ok(Some(c)) = parry3d_f64::query::contact(
            self.object_pose,
            self.object,
            self.robot_pose,
            self.robot,
            prediction,
        ) else {
            return None;
        };
        // normal1: the object's outward normal, towards the robot.
        let point = TouchPoint {
            point: from_vector(&c.point2),
            normal: from_vector(&c.normal1),
            depth: -c.dist,
        };
        (c.dist < prediction.max(0.0)).then_some((point, c.dist))
    }
}

/// The tool's cylinder `pair` at `world_from_shape` (parry's frame: axis
/// y) as a peg in the frame of the bore at `world_from_bore`.
fn peg_in_bore(pair: &Pair, world_from_shape: &Se3, world_from_bore: &Se3) -> bore::Peg {
    let (radius, half_length) = pair
        .shape
        .as_cylinder()
        .map_or((0.0, 0.0), |c| (c.radius, c.half_height));
    let bore_from_shape = world_from_bore.inverse().compose(world_from_shape);
    let r = &bore_from_shape.rotation;
    bore::Peg {
        centre: bore_from_shape.translation,
        axis: r * Vector3::y(),
        across: [r * Vector3::z(), r * Vector3::x()],
        radius,
        half_length,
    }
}

/// What one pair's force law needs: the robot frame that carries the
/// shape, its placement and the joint velocities, the object, and the
/// friction force when frozen.
struct Placed<'a> {
    model: &'a Model,
    frame: FrameId,
    world_from_frame: Se3,
    v: nalgebra::DVectorView<'a, f64>,
    object: &'a EnvObject,
    frozen: Option<Vector3<f64>>,
    /// The surface's own velocity (world; its tangential part counts).
    surface: Vector3<f64>,
}

/// The force of one point: normal force, total force, depth rate and
/// slip, and the friction's slope when it answers slip.
struct PointForce {
    normal_force: f64,
    force: Vector3<f64>,
    depth_rate: f64,
    slip: Vector3<f64>,
    slope: Option<nalgebra::Matrix3<f64>>,
    /// `c = μ s / √(|s|² + v_ε²)` when friction answers slip.
    drag: Option<Vector3<f64>>,
    /// The point's bristle holds it ([`stiction`]).
    stuck: bool,
}

impl Placed<'_> {
    /// The penalty law at a point moving at `vp`, with stiffness and
    /// damping scaled by `share` (1 for a single point, 1/m for one of m
    /// manifold points). Friction is the frozen force when frozen (whole,
    /// for a single point; shared for a manifold's points).
    ///
    /// With `stick` (the point's anchor and the time), friction sticks
    /// ([`stiction`]): no regularised slope, and `stuck` says whether the
    /// bristle holds.
    fn law(
        &self,
        p: &TouchPoint,
        vp: &Vector3<f64>,
        share: f64,
        stick: Option<(&mut stiction::Anchor, f64)>,
    ) -> PointForce {
        let o = self.object;
        let n = p.normal;
        let slide = self.surface - n * n.dot(&self.surface);
        let vp = &(vp - slide);
        let depth_rate = -n.dot(vp);
        let fn_ = ((o.stiffness * p.depth + o.damping * depth_rate) * share).max(0.0);
        let slip = vp - n * n.dot(vp);
        let mut force = PointForce {
            normal_force: fn_,
            force: n * fn_,
            depth_rate,
            slip,
            slope: None,
            drag: None,
            stuck: false,
        };
        if let Some(frozen) = self.frozen {
            force.force += frozen * share;
        } else if o.friction <= 0.0 {
            // Frictionless.
        } else if let Some((anchor, t)) = stick {
            let law = point_stiction(o);
            let (ft, stuck) = anchor.friction_stuck(&law, (t, &slide), &p.point, &slip, &n, fn_);
            force.force += ft;
            force.stuck = stuck && fn_ > 0.0;
        } else {
            let root = (slip.norm_squared() + FRICTION_VELOCITY * FRICTION_VELOCITY).sqrt();
            force.force -= slip * (o.friction * fn_ / root);
            if fn_ > 0.0 {
                force.slope = Some(linearize::coulomb_slope(
                    o.friction * fn_,
                    &slip,
                    &n,
                    FRICTION_VELOCITY,
                ));
                // c = μ s / √(|s|² + v_ε²), so that f_t = −F_n c.
                force.drag = Some(slip * (o.friction / root));
            }
        }
        force
    }

    /// The point's share of the stiffness and of the damping for the
    /// linearisation: both zero while its force is cut off (`F_n = 0`
    /// does not answer depth or its rate).
    fn shares(&self, f: &PointForce, share: f64) -> (f64, f64) {
        if f.normal_force > 0.0 {
            (self.object.stiffness * share, self.object.damping * share)
        } else {
            (0.0, 0.0)
        }
    }

    /// A pair apart by less than it approaches in `step`: kept as
    /// [`Linearized::Near`] with its nearest point's stiffness and damping.
    fn anticipate(
        &self,
        data: &mut Data,
        (p, gap): (TouchPoint, f64),
        (step, jacobian, lin): (f64, &mut Matrix6xX<f64>, &mut ContactLinearization),
    ) -> Result<(), dynamics::DynamicsError> {
        let local = self.world_from_frame.inverse_transform_point(&p.point);
        dynamics::point_jacobian(self.model, data, self.frame, &local, jacobian)?;
        let vel: nalgebra::Vector6<f64> = &*jacobian * self.v;
        let approach = -p.normal.dot(&Vector3::new(vel[0], vel[1], vel[2]));
        if gap.max(0.0) <= approach * step {
            lin.begin(Linearized::Near, jacobian);
            let o = self.object;
            lin.add_point(&Vector3::zeros(), &p.normal, o.stiffness, o.damping, None);
            lin.single_normal = Some(p.normal);
        }
        Ok(())
    }

    /// One point: `τ += J_pᵀ f` with the point Jacobian at the contact.
    /// With `stick`, its friction sticks ([`stiction`]).
    fn single_point(
        &self,
        data: &mut Data,
        p: &TouchPoint,
        (jacobian, lin): (&mut Matrix6xX<f64>, &mut ContactLinearization),
        (tau_ext, stick): (&mut DVector<f64>, Option<(&mut stiction::Anchor, f64)>),
    ) -> Result<Option<ContactState>, dynamics::DynamicsError> {
        let local = self.world_from_frame.inverse_transform_point(&p.point);
        dynamics::point_jacobian(self.model, data, self.frame, &local, jacobian)?;
        let vel: nalgebra::Vector6<f64> = &*jacobian * self.v;
        let vp = Vector3::new(vel[0], vel[1], vel[2]);
        let f = self.law(p, &vp, 1.0, stick);
        add_wrench(jacobian, &f.force, &Vector3::zeros(), tau_ext);
        lin.begin(Linearized::Active, jacobian);
        let (k, b) = self.shares(&f, 1.0);
        lin.add_point(&Vector3::zeros(), &p.normal, k, b, f.slope.as_ref());
        if f.stuck {
            let law = point_stiction(self.object);
            lin.add_bristle(&Vector3::zeros(), &p.normal, law.stiffness, law.damping);
        }
        lin.single_normal = Some(p.normal);
        lin.coupling = f.drag.map(|drag| linearize::FrictionCoupling {
            drag,
            normal: p.normal,
            stiffness: k,
            damping: b,
        });
        Ok(Some(ContactState {
            active: true,
            depth: p.depth,
            depth_rate: f.depth_rate,
            normal_force: f.normal_force,
            normal: p.normal,
            point: p.point,
            force: f.force,
            slip: f.slip,
            points: 1,
            ..ContactState::default()
        }))
    }

    /// Every penetrating manifold point, sharing the object's stiffness
    /// and damping; one wrench at the frame origin:
    /// `τ += J_linᵀ Σ f_i + J_angᵀ Σ r_i × f_i`.
    fn multi_point(
        &self,
        data: &mut Data,
        manifolds: &Manifolds,
        (jacobian, lin): (&mut Matrix6xX<f64>, &mut ContactLinearization),
        tau_ext: &mut DVector<f64>,
    ) -> Result<Option<ContactState>, dynamics::DynamicsError> {
        let m = manifolds.points().count();
        if m == 0 {
            return Ok(None);
        }
        let share = 1.0 / m as f64;
        let [origin, v_origin, omega] = self.frame_twist(data, jacobian)?;
        lin.begin(Linearized::Active, jacobian);
        let mut sum = Resultant::default();
        for p in manifolds.points() {
            let r = p.point - origin;
            let vp = v_origin + omega.cross(&r);
            let f = self.law(&p, &vp, share, None);
            let (k, b) = self.shares(&f, share);
            lin.add_point(&r, &p.normal, k, b, f.slope.as_ref());
            sum.add(
                &p,
                r.cross(&f.force),
                &f.force,
                (f.normal_force, f.depth_rate, f.slip),
            );
        }
        add_wrench(jacobian, &sum.force, &sum.moment, tau_ext);
        Ok(sum.state(m))
    }
}

impl Placed<'_> {
    /// The frame's origin (world), its velocity and angular velocity, with
    /// its Jacobian left in `jacobian` for the wrench.
    fn frame_twist(
        &self,
        data: &mut Data,
        jacobian: &mut Matrix6xX<f64>,
    ) -> Result<[Vector3<f64>; 3], dynamics::DynamicsError> {
        dynamics::point_jacobian(self.model, data, self.frame, &Vector3::zeros(), jacobian)?;
        let vel: nalgebra::Vector6<f64> = &*jacobian * self.v;
        Ok([
            self.world_from_frame.translation,
            Vector3::new(vel[0], vel[1], vel[2]),
            Vector3::new(vel[3], vel[4], vel[5]),
        ])
    }

    /// One surface of a bore: its samples in `group` (world, computed on
    /// the group's `Top` pair) at time `t`, each `1/N` of the stiffness and
    /// damping with friction that sticks ([`bore`]); one wrench at the frame
    /// origin, and the resultant as the state (as [`multi_point`](Self::multi_point)).
    fn bore(
        &self,
        data: &mut Data,
        (group, surface, t): (&mut bore::BoreState, BoreSurface, f64),
        (jacobian, lin): (&mut Matrix6xX<f64>, &mut ContactLinearization),
        tau_ext: &mut DVector<f64>,
    ) -> Result<Option<ContactState>, dynamics::DynamicsError> {
        let m = group
            .samples
            .iter()
            .filter(|s| s.surface == surface)
            .count();
        if m == 0 {
            return Ok(None);
        }
        let o = self.object;
        let share = 1.0 / BORE_SAMPLES as f64;
        let stiction = bore_stiction(o);
        let [origin, v_origin, omega] = self.frame_twist(data, jacobian)?;
        lin.begin(Linearized::Active, jacobian);
        let mut sum = Resultant::default();
        for i in 0..group.samples.len() {
            let s = group.samples[i];
            if s.surface != surface {
                continue;
            }
            let (p, n) = (&s.point, s.point.normal);
            let r = p.point - origin;
            let vp = v_origin + omega.cross(&r);
            let depth_rate = -n.dot(&vp);
            let fn_ = ((o.stiffness * p.depth + o.damping * depth_rate) * share).max(0.0);
            let slip = vp - n * n.dot(&vp);
            let (ft, stuck) = match self.frozen {
                Some(frozen) => (frozen / m as f64, false),
                None if o.friction > 0.0 => group
                    .bristles
                    .friction_stuck(&stiction, s.slot, t, &slip, &n, fn_),
                None => (Vector3::zeros(), false),
            };
            if fn_ > 0.0 {
                lin.add_point(&r, &n, o.stiffness * share, o.damping * share, None);
            }
            if stuck {
                lin.add_bristle(&r, &n, stiction.stiffness, stiction.damping);
            }
            let force = n * fn_ + ft;
            sum.add(p, r.cross(&force), &force, (fn_, depth_rate, slip));
        }
        add_wrench(jacobian, &sum.force, &sum.moment, tau_ext);
        Ok(sum.state(m))
    }
}

/// Object `o`'s stiction, per bore sample: its stiffness and damping
/// shared over [`BORE_SAMPLES`].
fn bore_stiction(o: &EnvObject) -> stiction::Stiction {
    let share = 1.0 / BORE_SAMPLES as f64;
    stiction::Stiction {
        kinetic: o.friction,
        static_: o.static_friction.unwrap_or(o.friction),
        stiffness: o.stiffness * share,
        damping: o.damping * share,
    }
}

/// Object `o`'s stiction at a single-point contact: its whole stiffness
/// and damping.
fn point_stiction(o: &EnvObject) -> stiction::Stiction {
    stiction::Stiction {
        kinetic: o.friction,
        static_: o.static_friction.unwrap_or(o.friction),
        stiffness: o.stiffness,
        damping: o.damping,
    }
}

/// A multi-point contact's sums, and its deepest point.
#[derive(Default)]
struct Resultant {
    force: Vector3<f64>,
    moment: Vector3<f64>,
    normal_force: f64,
    normal: Vector3<f64>,
    point: Vector3<f64>,
    slip: Vector3<f64>,
    deepest: Option<(TouchPoint, f64)>,
}

impl Resultant {
    /// Adds a point's force and moment about the frame origin, with its
    /// normal force, depth rate and slip.
    fn add(
        &mut self,
        p: &TouchPoint,
        moment: Vector3<f64>,
        force: &Vector3<f64>,
        (fn_, depth_rate, slip): (f64, f64, Vector3<f64>),
    ) {
        self.force += force;
        self.moment += moment;
        self.normal_force += fn_;
        self.normal += p.normal * fn_;
        self.point += p.point * fn_;
        self.slip += slip * fn_;
        if self.deepest.as_ref().is_none_or(|(d, _)| p.depth > d.depth) {
            self.deepest = Some((*p, depth_rate));
        }
    }

    /// The contact's state: summed force, force-weighted normal and slip,
    /// the pressure centre (the deepest point when nothing pushes).
    fn state(&self, points: usize) -> Option<ContactState> {
        let (deep, depth_rate) = self.deepest?;
        let pushing = self.normal_force > 0.0;
        Some(ContactState {
            active: true,
            depth: deep.depth,
            depth_rate,
            normal_force: self.normal_force,
            normal: if pushing {
                self.normal.try_normalize(1e-12).unwrap_or(deep.normal)
            } else {
                deep.normal
            },
            point: if pushing {
                self.point / self.normal_force
            } else {
                deep.point
            },
            force: self.force,
            slip: if pushing {
                self.slip / self.normal_force
            } else {
                Vector3::zeros()
            },
            points,
            ..ContactState::default()
        })
    }
}

/// `τ += J_linᵀ f + J_angᵀ m` for the world-aligned Jacobian `jacobian`.
fn add_wrench(
    jacobian: &Matrix6xX<f64>,
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
    tau_ext: &mut DVector<f64>,
) {
    for (j, out) in tau_ext.iter_mut().enumerate() {
        let col = jacobian.column(j);
        *out += col[0] * force.x
            + col[1] * force.y
            + col[2] * force.z
            + col[3] * moment.x
            + col[4] * moment.y
            + col[5] * moment.z;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cull's bound, placed from its joint, is the frame's placed bound
    /// (to rounding), and the cull skips a pair only where the test on the
    /// frame's placement would skip it too: over 1 000 configurations of
    /// each bundled arm around its home pose, every link against each shape
    /// the cull knows (a plate, a half-space and a ball under the tool).
    #[test]
    fn the_cull_skips_only_pairs_that_the_placed_bound_would_skip() {
        for robot in [crate::robots::UR5E, crate::robots::PANDA_ARM] {
            let model = robot.model().unwrap();
            let tool = model.frame_id(robot.tool).unwrap();
            let mut data = Data::new(&model);
            dynamics::forward_kinematics(&model, &mut data, robot.home).unwrap();
            let below = dynamics::frame_placement(&model, &data, tool)
                .unwrap()
                .translation
                - Vector3::new(0.0, 0.0, 0.05);
            let at = |z: f64| Se3::from_rpy_xyz([0.0; 3], [below.x, below.y, below.z - z]);
            let objects = [
                EnvShape::Box {
                    half_extents: Vector3::new(0.15, 0.15, 0.02),
                },
                EnvShape::Plane {
                    normal: Vector3::z(),
                },
                EnvShape::Sphere { radius: 0.1 },
            ]
            .map(|shape| {
                let depth = match &shape {
                    EnvShape::Box { half_extents } => half_extents.z,
                    EnvShape::Sphere { radius } => *radius,
                    _ => 0.0,
                };
                EnvObject::new("part", shape, at(depth), 1e4)
            });
            for object in objects {
                let shape = format!("{} / {:?}", robot.tool, object.shape);
                let contacts =
                    ContactModel::new(&model, RobotShapes::AllLinks(tool), vec![object]).unwrap();
                let (culled, clear) = cull_against_placed(&model, &contacts, robot.home, &shape);
                // It tests something: many pairs are clear, and the margin
                // costs (almost) none of them.
                assert!(clear > 1000, "{shape}: {clear} clear pairs");
                assert!(
                    culled as f64 >= 0.999 * clear as f64,
                    "{shape}: {culled} of {clear}"
                );
            }
        }
    }

    /// Over 1 000 configurations within ±1.5 rad of `home`: asserts that
    /// each single-point pair's bound placed from its joint is the one
    /// placed from its frame, and that the cull skips no pair the placed
    /// test keeps; returns how many the cull skipped and how many the placed
    /// test found clear.
    fn cull_against_placed(
        model: &Model,
        contacts: &ContactModel,
        home: &[f64],
        shape: &str,
    ) -> (usize, usize) {
        let mut data = Data::new(model);
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut culled, mut clear) = (0usize, 0usize);
        for _ in 0..1000 {
            let q: Vec<f64> = home.iter().map(|h| h + 3.0 * (uniform() - 0.5)).collect();
            dynamics::forward_kinematics(model, &mut data, &q).unwrap();
            for pair in contacts
                .pairs
                .iter()
                .filter(|p| !p.multi_point && p.bore.is_none())
            {
                let object = &contacts.objects[pair.object];
                let (joint, centre) = &pair.joint_bound;
                let by_joint = data.world_from_joint[*joint].transform_point(centre);
                let frame = dynamics::frame_placement(model, &data, pair.frame).unwrap();
                let by_frame = frame.transform_point(&pair.bound.0);
                assert!(
                    (by_joint - by_frame).norm() < 1e-12,
                    "{shape}: {}",
                    pair.name
                );
                let cull = clear_of(&by_joint, pair.bound.1 + CULL_MARGIN, object);
                let placed = clear_of(&by_frame, pair.bound.1, object);
                assert!(
                    !cull || placed,
                    "{shape}: {} culled at q = {q:?}",
                    pair.name
                );
                culled += usize::from(cull);
                clear += usize::from(placed);
            }
        }
        (culled, clear)
    }
}
