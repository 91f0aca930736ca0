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
//!   `f_t = −μ F_n v_t / √(|v_t|² + v_ε²)`, `v_ε` = [`FRICTION_VELOCITY`];
//!   it enters the dynamics as `τ = J_pᵀ f` (linear rows of the world-aligned
//!   Jacobian at the contact point).

mod convert;
mod environment;
pub mod mesh;

pub use environment::{hole, EnvObject, EnvShape};

use nalgebra::{DVector, Matrix6xX, Vector3};
use parry3d_f64::shape::{Ball, Cuboid, Cylinder, SharedShape};

use crate::control::ContactMeasurement;
use crate::dynamics;
use crate::model::{FrameId, Geometry, Model};
use crate::spatial::Se3;
use crate::Data;
use convert::{from_vector, to_pose, z_from_y};

/// Velocity scale of the friction regularisation, m/s: below it friction
/// grows linearly with slip instead of jumping to `μ F_n`.
pub const FRICTION_VELOCITY: f64 = 1e-3;

/// Bad contact configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ContactError {
    /// An environment object parameter is invalid.
    #[error("environment object '{object}': {reason}")]
    Parameter {
        /// The object.
        object: String,
        /// What is wrong.
        reason: String,
    },
    /// A robot collision shape that cannot be used (mesh files are not loaded).
    #[error("link '{link}': {reason}")]
    RobotShape {
        /// The link.
        link: String,
        /// Why.
        reason: String,
    },
    /// No robot shape was selected.
    #[error("no collision shapes on the selected links ({0})")]
    NoRobotShapes(String),
    /// Two objects share a name.
    #[error("two environment objects are named '{0}'")]
    DuplicateObject(String),
}

/// Which links' collision shapes take part in contacts (scenario field
/// `robot.contact_links`). Default: the tool's link only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactLinks {
    /// Only the tool frame's link.
    #[default]
    Tool,
    /// Every link (mesh shapes skipped).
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
    /// The tool's and every other link's collision shapes (meshes skipped).
    AllLinks(FrameId),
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
}

#[derive(Clone)]
struct Pair {
    name: String,
    frame: FrameId,
    /// `frame_from_shape` including the parry axis correction.
    placement: Se3,
    shape: SharedShape,
    object: usize,
}

/// The robot–environment contact model, preallocated for a model.
#[derive(Clone)]
pub struct ContactModel {
    /// Friction forces per contact held constant by
    /// [`freeze_friction`](Self::freeze_friction), if frozen.
    frozen_friction: Option<Vec<Vector3<f64>>>,
    objects: Vec<EnvObject>,
    object_shapes: Vec<(SharedShape, Se3)>,
    pairs: Vec<Pair>,
    states: Vec<ContactState>,
    jacobian: Matrix6xX<f64>,
}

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
    let tool = match &robot {
        RobotShapes::Tool(f) | RobotShapes::AllLinks(f) => *f,
    };
    let tool_link = model.frame(tool).name.clone();
    let mut robot_shapes = Vec::new();
    for c in model.collisions() {
        let is_tool = c.frame == tool;
        if !is_tool && matches!(robot, RobotShapes::Tool(_)) {
            continue;
        }
        // Express the shape relative to its link frame.
        let frame = model.frame(c.frame);
        let frame_from_shape = frame.placement.inverse().compose(&c.placement);
        let Some((shape, fix)) = parry_shape(&c.geometry) else {
            if is_tool {
                return Err(ContactError::RobotShape {
                    link: c.link.clone(),
                    reason: "mesh tool shapes are not supported; use a primitive".into(),
                });
            }
            continue;
        };
        robot_shapes.push((
            c.link.clone(),
            c.frame,
            frame_from_shape.compose(&fix),
            shape,
            is_tool,
        ));
    }
    if robot_shapes.is_empty() {
        return Err(ContactError::NoRobotShapes(tool_link));
    }
    Ok(robot_shapes)
}

/// The parry shape of a URDF primitive and the rotation from parry's
/// convention to URDF's (a cylinder's axis: y in parry, z in URDF); None
/// for a mesh.
fn parry_shape(geometry: &Geometry) -> Option<(SharedShape, Se3)> {
    Some(match geometry {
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
        Geometry::Mesh { .. } => return None,
    })
}

/// One pair per (object, robot shape), named by the object (tool shapes)
/// or `link/object`.
fn pairs(objects: &[EnvObject], robot_shapes: &[RobotShape]) -> Vec<Pair> {
    let mut pairs = Vec::new();
    for (oi, o) in objects.iter().enumerate() {
        for (link, frame, placement, shape, is_tool) in robot_shapes {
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
            pairs.push(Pair {
                name,
                frame: *frame,
                placement: *placement,
                shape: shape.clone(),
                object: oi,
            });
        }
    }
    pairs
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
        let robot_shapes = robot_shapes(model, &robot)?;
        let pairs = pairs(&objects, &robot_shapes);
        let object_shapes = objects.iter().map(|o| o.parry_shape()).collect();
        Ok(Self {
            frozen_friction: None,
            states: vec![ContactState::default(); pairs.len()],
            jacobian: Matrix6xX::zeros(model.nv()),
            objects,
            object_shapes,
            pairs,
        })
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
            return Err(ContactError::Parameter {
                object: o.name.clone(),
                reason: format!("stiffness {stiffness} must be finite and non-negative"),
            });
        }
        o.stiffness = stiffness;
        Ok(())
    }

    fn object_mut(&mut self, object: usize) -> Result<&mut EnvObject, ContactError> {
        let count = self.objects.len();
        self.objects
            .get_mut(object)
            .ok_or_else(|| ContactError::Parameter {
                object: format!("#{object}"),
                reason: format!("no such object (there are {count})"),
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

    /// Back to friction that answers slip (undoes [`freeze_friction`](Self::freeze_friction)).
    pub fn unfreeze_friction(&mut self) {
        self.frozen_friction = None;
    }

    /// Whether friction is frozen.
    pub fn friction_frozen(&self) -> bool {
        self.frozen_friction.is_some()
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

    /// The environment objects.
    pub fn objects(&self) -> &[EnvObject] {
        &self.objects
    }

    /// Contact states of the last [`evaluate`](Self::evaluate).
    pub fn states(&self) -> &[ContactState] {
        &self.states
    }

    /// Computes every contact at `(t, q, v)` and adds the generalised contact
    /// forces `Σ J_pᵀ f` to `tau_ext`. Needs the placements of `q` in `data`
    /// (it runs forward kinematics itself).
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
        for (k, pair) in self.pairs.iter().enumerate() {
            let object = &self.objects[pair.object];
            let state = &mut self.states[k];
            *state = ContactState::default();
            if !object.is_active(t) || (object.stiffness == 0.0 && object.damping == 0.0) {
                continue;
            }
            let world_from_frame = dynamics::frame_placement(model, data, pair.frame)?;
            let shape_pose = to_pose(&world_from_frame.compose(&pair.placement));
            let (oshape, ofix) = &self.object_shapes[pair.object];
            let object_pose = to_pose(&object.pose.compose(ofix));
            // The object goes first: with the robot's shape first, parry
            // 0.31 reports ball–half-space contacts on the wrong side of the
            // plane (checked in tests/contact.rs).
            let Ok(Some(c)) = parry3d_f64::query::contact(
                &object_pose,
                oshape.as_ref(),
                &shape_pose,
                pair.shape.as_ref(),
                0.0,
            ) else {
                continue;
            };
            if c.dist >= 0.0 {
                continue;
            }
            let depth = -c.dist;
            // normal1: the object's outward normal, towards the robot.
            let normal = from_vector(&c.normal1);
            let point = from_vector(&c.point2);
            let local = world_from_frame.inverse_transform_point(&point);
            dynamics::point_jacobian(model, data, pair.frame, &local, &mut self.jacobian)?;
            let vel: nalgebra::Vector6<f64> = &self.jacobian * vv;
            let vp = Vector3::new(vel[0], vel[1], vel[2]);
            let depth_rate = -normal.dot(&vp);
            let fn_ = (object.stiffness * depth + object.damping * depth_rate).max(0.0);
            let slip = vp - normal * normal.dot(&vp);
            let ft = if let Some(frozen) = &self.frozen_friction {
                frozen[k]
            } else if object.friction > 0.0 {
                -slip
                    * (object.friction * fn_
                        / (slip.norm_squared() + FRICTION_VELOCITY * FRICTION_VELOCITY).sqrt())
            } else {
                Vector3::zeros()
            };
            let force = normal * fn_ + ft;
            // τ += J_linᵀ f
            for (j, out) in tau_ext.iter_mut().enumerate() {
                let col = self.jacobian.column(j);
                *out += col[0] * force.x + col[1] * force.y + col[2] * force.z;
            }
            *state = ContactState {
                active: true,
                depth,
                depth_rate,
                normal_force: fn_,
                normal,
                point,
                force,
                slip,
            };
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
