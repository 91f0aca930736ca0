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
use convert::{from_vector, to_pose, z_from_y, Manifolds};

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
    /// Per pair: its parry manifolds (used by multi-point pairs only).
    manifolds: Vec<Manifolds>,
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
            manifolds: vec![Manifolds::default(); pairs.len()],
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
            self.states[k] = ContactState::default();
            if !object.is_active(t) || (object.stiffness == 0.0 && object.damping == 0.0) {
                continue;
            }
            let world_from_frame = dynamics::frame_placement(model, data, pair.frame)?;
            let world_from_shape = world_from_frame.compose(&pair.placement);
            let shape_pose = to_pose(&world_from_shape);
            let (oshape, ofix) = &self.object_shapes[pair.object];
            let object_pose = to_pose(&object.pose.compose(ofix));
            let frozen = self.frozen_friction.as_ref().map(|f| f[k]);
            let at = Placed {
                model,
                frame: pair.frame,
                world_from_frame,
                v: vv,
                object,
                frozen,
            };
            let state = if pair.multi_point {
                let manifolds = &mut self.manifolds[k];
                if !manifolds.compute(
                    &object_pose,
                    oshape.as_ref(),
                    &shape_pose,
                    pair.shape.as_ref(),
                ) {
                    continue;
                }
                at.multi_point(data, manifolds, &mut self.jacobian, tau_ext)?
            } else {
                // The object goes first: with the robot's shape first, parry
                // 0.31 reports ball–half-space contacts on the wrong side of
                // the plane (checked in tests/contact.rs).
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
                // normal1: the object's outward normal, towards the robot.
                let point = TouchPoint {
                    point: from_vector(&c.point2),
                    normal: from_vector(&c.normal1),
                    depth: -c.dist,
                };
                at.single_point(data, &point, &mut self.jacobian, tau_ext)?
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

/// A penetrating point: on the robot's shape (world), the unit normal from
/// the object into the robot, and the depth.
type TouchPoint = convert::ManifoldPoint;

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
}

/// The force of one point: normal force, total force, depth rate and slip.
struct PointForce {
    normal_force: f64,
    force: Vector3<f64>,
    depth_rate: f64,
    slip: Vector3<f64>,
}

impl Placed<'_> {
    /// The penalty law at a point moving at `vp`, with stiffness and
    /// damping scaled by `share` (1 for a single point, 1/m for one of m
    /// manifold points). Friction is the frozen force when frozen (whole,
    /// for a single point; shared for a manifold's points).
    fn law(&self, p: &TouchPoint, vp: &Vector3<f64>, share: f64) -> PointForce {
        let o = self.object;
        let n = p.normal;
        let depth_rate = -n.dot(vp);
        let fn_ = ((o.stiffness * p.depth + o.damping * depth_rate) * share).max(0.0);
        let slip = vp - n * n.dot(vp);
        let ft = if let Some(frozen) = self.frozen {
            frozen * share
        } else if o.friction > 0.0 {
            -slip
                * (o.friction * fn_
                    / (slip.norm_squared() + FRICTION_VELOCITY * FRICTION_VELOCITY).sqrt())
        } else {
            Vector3::zeros()
        };
        PointForce {
            normal_force: fn_,
            force: n * fn_ + ft,
            depth_rate,
            slip,
        }
    }

    /// One point: `τ += J_pᵀ f` with the point Jacobian at the contact.
    fn single_point(
        &self,
        data: &mut Data,
        p: &TouchPoint,
        jacobian: &mut Matrix6xX<f64>,
        tau_ext: &mut DVector<f64>,
    ) -> Result<Option<ContactState>, dynamics::DynamicsError> {
        let local = self.world_from_frame.inverse_transform_point(&p.point);
        dynamics::point_jacobian(self.model, data, self.frame, &local, jacobian)?;
        let vel: nalgebra::Vector6<f64> = &*jacobian * self.v;
        let vp = Vector3::new(vel[0], vel[1], vel[2]);
        let f = self.law(p, &vp, 1.0);
        add_wrench(jacobian, &f.force, &Vector3::zeros(), tau_ext);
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
        jacobian: &mut Matrix6xX<f64>,
        tau_ext: &mut DVector<f64>,
    ) -> Result<Option<ContactState>, dynamics::DynamicsError> {
        let m = manifolds.points().count();
        if m == 0 {
            return Ok(None);
        }
        let share = 1.0 / m as f64;
        dynamics::point_jacobian(self.model, data, self.frame, &Vector3::zeros(), jacobian)?;
        let vel: nalgebra::Vector6<f64> = &*jacobian * self.v;
        let v_origin = Vector3::new(vel[0], vel[1], vel[2]);
        let omega = Vector3::new(vel[3], vel[4], vel[5]);
        let origin = self.world_from_frame.translation;
        let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
        let (mut fn_sum, mut weighted_normal, mut weighted_point, mut weighted_slip) =
            (0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let mut deepest: Option<(TouchPoint, f64)> = None;
        for p in manifolds.points() {
            let r = p.point - origin;
            let vp = v_origin + omega.cross(&r);
            let f = self.law(&p, &vp, share);
            force += f.force;
            moment += r.cross(&f.force);
            fn_sum += f.normal_force;
            weighted_normal += p.normal * f.normal_force;
            weighted_point += p.point * f.normal_force;
            weighted_slip += f.slip * f.normal_force;
            if deepest.as_ref().is_none_or(|(d, _)| p.depth > d.depth) {
                deepest = Some((p, f.depth_rate));
            }
        }
        add_wrench(jacobian, &force, &moment, tau_ext);
        let Some((deep, depth_rate)) = deepest else {
            return Ok(None);
        };
        let pushing = fn_sum > 0.0;
        Ok(Some(ContactState {
            active: true,
            depth: deep.depth,
            depth_rate,
            normal_force: fn_sum,
            normal: if pushing {
                weighted_normal.try_normalize(1e-12).unwrap_or(deep.normal)
            } else {
                deep.normal
            },
            point: if pushing {
                weighted_point / fn_sum
            } else {
                deep.point
            },
            force,
            slip: if pushing {
                weighted_slip / fn_sum
            } else {
                Vector3::zeros()
            },
            points: m,
            ..ContactState::default()
        }))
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
