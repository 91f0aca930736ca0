//! The robot model: an immutable kinematic tree with inertias, limits and
//! collision geometry, loaded from URDF.
//!
//! # Conventions
//!
//! * **Joints.** Index 0 is the *universe* (the root link and everything
//!   fixed to it). Movable joints are numbered 1..=n in depth-first order from
//!   the root; children of a link are visited in alphabetical order of their
//!   joint names (the order urdfdom and therefore Pinocchio use). Every
//!   movable joint has one degree of freedom, so joint `i` owns entry `i − 1`
//!   of `q`, `q̇`, `q̈` and `τ`: the **configuration order is the velocity
//!   order**, and [`Model::joint_names`] lists it.
//! * **Fixed joints** are merged: the child link's inertia is added exactly
//!   to its parent body, and the link stays addressable as a [`Frame`].
//!   Joints locked with [`LoadOptions::lock`] are merged in the same way at
//!   their locked value.
//! * **Frames.** Every URDF link is a frame, attached to the joint that moves
//!   it, with a constant placement `joint_from_frame`.
//! * **Joint frames** move with the child body; the joint axis is expressed
//!   in it; `placement` maps the joint frame at `q = 0` to its parent joint
//!   frame. A placement rotation within 1e-15 per entry of a signed
//!   permutation (an rpy of whole quarter turns, whose cosines round to
//!   ±6e-17 rather than 0) is stored as that exact permutation, so the
//!   algorithms can apply it by moving columns; the change is below the
//!   round-off of the rpy conversion itself. Other rotations, including
//!   quarter turns written to fewer digits (`1.57079632679`, 5e-12 off), are
//!   kept as given.
//! * **Mimic joints** are treated as independent coordinates, as Pinocchio
//!   does; the loader records a [`LoadWarning::MimicIgnored`] for each.
//! * Units are SI: m, rad, kg, s, N, N·m. Gravity defaults to
//!   `(0, 0, −9.81)` m/s² in the world (root) frame.
//!
//! Names are resolved to indices once, with [`Model::frame_id`] and
//! [`Model::joint_index`]; the algorithms take indices.

mod error;
pub mod package;
mod urdf;

pub use error::ModelError;
pub use package::PackageSearch;
pub use urdf::LoadOptions;

use nalgebra::{DVector, Vector3};
use std::path::PathBuf;

use crate::spatial::{Inertia, Se3};

/// Default gravity, m/s², world frame: 9.81 m/s² downwards along −z.
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// The direction of a 1-DOF joint in its own frame.
///
/// Axis-aligned axes get their own variants so that the joint transform is a
/// single plane rotation (the same specialisation Pinocchio's `RX/RY/RZ` use).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointAxis {
    /// `+x`.
    X,
    /// `+y`.
    Y,
    /// `+z`.
    Z,
    /// Any other unit vector.
    Unaligned(Vector3<f64>),
}

impl JointAxis {
    /// Classifies a unit vector.
    pub fn from_unit(a: Vector3<f64>) -> Self {
        if a == Vector3::x() {
            JointAxis::X
        } else if a == Vector3::y() {
            JointAxis::Y
        } else if a == Vector3::z() {
            JointAxis::Z
        } else {
            JointAxis::Unaligned(a)
        }
    }

    /// The unit vector.
    #[inline]
    pub fn vector(&self) -> Vector3<f64> {
        match self {
            JointAxis::X => Vector3::x(),
            JointAxis::Y => Vector3::y(),
            JointAxis::Z => Vector3::z(),
            JointAxis::Unaligned(a) => *a,
        }
    }
}

/// What a movable joint does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Rotation about `axis` by `q` radians (URDF `revolute` and `continuous`).
    Revolute {
        /// Rotation axis in the joint frame.
        axis: JointAxis,
    },
    /// Translation along `axis` by `q` metres.
    Prismatic {
        /// Translation axis in the joint frame.
        axis: JointAxis,
    },
}

/// Mimic relation declared in the URDF (kept for information only).
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// The joint mimicked.
    pub joint: String,
    /// `q = multiplier · q_joint + offset`.
    pub multiplier: f64,
    /// Offset, rad or m.
    pub offset: f64,
}

/// A movable joint of the tree.
#[derive(Clone, Debug)]
pub struct Joint {
    /// URDF name.
    pub name: String,
    /// Index of the parent joint (0 = universe).
    pub parent: usize,
    /// `parent_joint_from_joint` at `q = 0` (exact for quarter-turn
    /// rotations: see the module conventions).
    pub placement: Se3,
    /// Revolute or prismatic, with its axis.
    pub kind: JointKind,
    /// The mimic tag, if the URDF had one (not enforced: see the module docs).
    pub mimic: Option<Mimic>,
    /// `true` for URDF `continuous` joints (no position limits).
    pub continuous: bool,
    /// `placement.rotation` as a signed permutation, when it is one.
    pub(crate) permutation: Option<SignedPermutation>,
}

/// A rotation whose columns are signed unit axes: column `j` is
/// `sign[j] · e_index[j]`. URDF origins with rpy in multiples of π/2 (most
/// arms' joints) give such rotations up to round-off (cos π/2 ≈ 6e-17); the
/// loader stores them exactly, so products with them are moves and sign
/// flips rather than 27 multiplications.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SignedPermutation {
    pub index: [usize; 3],
    pub sign: [f64; 3],
}

impl SignedPermutation {
    /// Entries within this of 0 or ±1 count as exact (a few ulps of 1:
    /// the round-off of an rpy rotation, far below any physical meaning).
    const TOLERANCE: f64 = 1e-15;

    /// The signed permutation within [`Self::TOLERANCE`] of `r`, if any.
    pub fn of(r: &nalgebra::Matrix3<f64>) -> Option<Self> {
        let mut index = [0; 3];
        let mut sign = [0.0; 3];
        for j in 0..3 {
            let col = r.column(j);
            let k = (0..3).find(|&k| (col[k].abs() - 1.0).abs() <= Self::TOLERANCE)?;
            if (0..3).any(|o| o != k && col[o].abs() > Self::TOLERANCE) {
                return None;
            }
            index[j] = k;
            sign[j] = col[k].signum();
        }
        let distinct = index[0] != index[1] && index[1] != index[2] && index[0] != index[2];
        let p = SignedPermutation { index, sign };
        // A reflection is not a rotation: keep the matrix as it is then.
        (distinct && p.matrix().determinant() > 0.0).then_some(p)
    }

    /// The exact matrix.
    pub fn matrix(&self) -> nalgebra::Matrix3<f64> {
        let mut m = nalgebra::Matrix3::zeros();
        for j in 0..3 {
            m[(self.index[j], j)] = self.sign[j];
        }
        m
    }

    /// `a · P`: column `j` is `sign[j] ·` column `index[j]` of `a`. The
    /// columns are picked with constant indices, one arm per permutation,
    /// so that `a` can stay in registers (a load at a computed offset from
    /// a matrix just written stalls on store forwarding).
    #[inline(always)]
    pub fn right_mul(&self, a: &nalgebra::Matrix3<f64>) -> nalgebra::Matrix3<f64> {
        let (c0, c1, c2) = (a.column(0), a.column(1), a.column(2));
        let [s0, s1, s2] = self.sign;
        let cols = match self.index {
            [0, 1, 2] => [c0 * s0, c1 * s1, c2 * s2],
            [0, 2, 1] => [c0 * s0, c2 * s1, c1 * s2],
            [1, 0, 2] => [c1 * s0, c0 * s1, c2 * s2],
            [1, 2, 0] => [c1 * s0, c2 * s1, c0 * s2],
            [2, 0, 1] => [c2 * s0, c0 * s1, c1 * s2],
            _ => [c2 * s0, c1 * s1, c0 * s2],
        };
        nalgebra::Matrix3::from_columns(&cols)
    }

    /// `P · b`: row `index[j]` is `sign[j] ·` row `j` of `b`, placed with
    /// constant indices as in [`Self::right_mul`].
    #[inline(always)]
    pub fn left_mul(&self, b: &nalgebra::Matrix3<f64>) -> nalgebra::Matrix3<f64> {
        let [s0, s1, s2] = self.sign;
        let (r0, r1, r2) = (b.row(0) * s0, b.row(1) * s1, b.row(2) * s2);
        let rows = match self.index {
            [0, 1, 2] => [r0, r1, r2],
            [0, 2, 1] => [r0, r2, r1],
            [1, 0, 2] => [r1, r0, r2],
            [1, 2, 0] => [r2, r0, r1],
            [2, 0, 1] => [r1, r2, r0],
            _ => [r2, r1, r0],
        };
        nalgebra::Matrix3::from_rows(&rows)
    }
}

/// A named frame: a URDF link, attached to the joint that moves it.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The link name.
    pub name: String,
    /// The joint that moves this frame (0 = universe).
    pub joint: usize,
    /// `joint_from_frame`, constant.
    pub placement: Se3,
}

/// Index of a [`Frame`] in a [`Model`], obtained once from a name with [`Model::frame_id`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FrameId(pub usize);

/// A collision primitive as declared in the URDF, in its own frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A box centred on its frame; half extents, m.
    Box {
        /// Half extents along x, y, z.
        half_extents: Vector3<f64>,
    },
    /// A cylinder along the frame's z axis, centred on its origin.
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Full length, m.
        length: f64,
    },
    /// A capsule along z (URDF 1.1 extension).
    Capsule {
        /// Radius, m.
        radius: f64,
        /// Length of the cylindrical part, m.
        length: f64,
    },
    /// A sphere centred on its frame.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A mesh file reference.
    Mesh {
        /// The file name as written in the URDF.
        filename: String,
        /// The resolved path, when the file exists.
        path: Option<PathBuf>,
        /// Scale per axis.
        scale: Vector3<f64>,
    },
}

/// A link's `<collision>` or `<visual>` geometry, attached to a joint's
/// body (Pinocchio's `GeometryObject`).
#[derive(Clone, Debug)]
pub struct GeometryObject {
    /// The link it was declared on.
    pub link: String,
    /// The frame of that link.
    pub frame: FrameId,
    /// The joint whose body carries it.
    pub joint: usize,
    /// `joint_from_geometry`, constant.
    pub placement: Se3,
    /// The shape.
    pub geometry: Geometry,
}

/// Which of a link's geometries: `<collision>` (contacts) or `<visual>`
/// (drawing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeometryRole {
    /// A `<collision>` element.
    Collision,
    /// A `<visual>` element.
    Visual,
}

impl GeometryRole {
    /// `"collision"` or `"visual"`, as the URDF's element is named.
    pub fn name(self) -> &'static str {
        match self {
            GeometryRole::Collision => "collision",
            GeometryRole::Visual => "visual",
        }
    }
}

impl std::fmt::Display for GeometryRole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Something the loader accepted but the user should know about.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum LoadWarning {
    /// A mimic joint is modelled as an independent coordinate.
    MimicIgnored {
        /// The mimic joint.
        joint: String,
        /// The joint it mimics.
        mimicked: String,
    },
    /// A mesh file could not be found (dynamics do not need it): the
    /// contacts and the replay go without it.
    MissingMesh {
        /// The link.
        link: String,
        /// Its `<collision>` or its `<visual>`.
        role: GeometryRole,
        /// The file name as written.
        filename: String,
        /// Every place it was looked for.
        searched: Vec<package::SearchedPlace>,
    },
}

impl std::fmt::Display for LoadWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadWarning::MimicIgnored { joint, mimicked } => write!(
                f,
                "joint '{joint}' mimics '{mimicked}': treated as an independent coordinate (as in Pinocchio)"
            ),
            LoadWarning::MissingMesh {
                link,
                role,
                filename,
                searched,
            } => write!(
                f,
                "link '{link}': {role} mesh '{filename}' not found (searched {}); \
                 the link goes without it",
                package::Searched(searched)
            ),
        }
    }
}

/// Per-joint limits and joint-friction parameters, in joint (velocity) order.
#[derive(Clone, Debug)]
pub struct JointLimits {
    /// Lower position limits, rad or m (−∞ when unbounded).
    pub position_lower: DVector<f64>,
    /// Upper position limits, rad or m (+∞ when unbounded).
    pub position_upper: DVector<f64>,
    /// Velocity limits, rad/s or m/s (+∞ when absent).
    pub velocity: DVector<f64>,
    /// Effort (torque or force) limits, N·m or N (+∞ when absent).
    pub effort: DVector<f64>,
    /// Viscous damping `<dynamics damping>`, N·m·s/rad or N·s/m.
    pub damping: DVector<f64>,
    /// Coulomb friction `<dynamics friction>`, N·m or N.
    pub friction: DVector<f64>,
}

/// An immutable robot model. Build it with [`Model::from_urdf_file`] or
/// [`Model::from_urdf_str`]; compute with a [`Data`](crate::dynamics::Data)
/// workspace and the functions of [`dynamics`](crate::dynamics).
///
/// ```
/// use delayref::model::Model;
/// let urdf = r#"<robot name="pendulum">
///   <link name="base"/>
///   <link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="2"/>
///     <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
///   <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
///     <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
/// </robot>"#;
/// let model = Model::from_urdf_str(urdf).unwrap();
/// assert_eq!(model.nv(), 1);
/// assert_eq!(model.joint_names(), vec!["hinge"]);
/// assert_eq!(model.limits().effort[0], 50.0);
/// ```
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) name: String,
    /// Index 0 is the universe (a placeholder joint with no DOF).
    pub(crate) joints: Vec<Joint>,
    /// Body inertia of each joint, in its joint frame (index 0: the fixed base).
    pub(crate) inertias: Vec<Inertia>,
    pub(crate) frames: Vec<Frame>,
    pub(crate) collisions: Vec<GeometryObject>,
    pub(crate) visuals: Vec<GeometryObject>,
    pub(crate) limits: JointLimits,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) warnings: Vec<LoadWarning>,
    /// For each joint, the first joint index after its subtree (subtree of i = i..subtree_end[i]).
    pub(crate) subtree_end: Vec<usize>,
    /// The body inertias in centre-of-mass form `(m, c, I_c)`, derived from
    /// `inertias` (kept in step by every setter) for CRBA's world transform.
    pub(crate) com_form: Vec<crate::spatial::ComInertia>,
    /// `true` when every joint's parent is the joint before it (no branches).
    pub(crate) is_chain: bool,
}

impl Model {
    /// Number of degrees of freedom (length of `q`, `q̇`, `τ`).
    #[inline]
    pub fn nv(&self) -> usize {
        self.joints.len() - 1
    }

    /// The robot's name from `<robot name>`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Movable joints, index 0 being the universe placeholder.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Joint names in configuration (= velocity) order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints[1..].iter().map(|j| j.name.as_str()).collect()
    }

    /// Velocity index of a movable joint by name.
    pub fn joint_index(&self, name: &str) -> Result<usize, ModelError> {
        self.joints[1..]
            .iter()
            .position(|j| j.name == name)
            .ok_or_else(|| ModelError::UnknownJoint {
                name: name.to_string(),
            })
    }

    /// The body inertias, one per joint, in the joint frame (index 0: the base).
    pub fn inertias(&self) -> &[Inertia] {
        &self.inertias
    }

    /// All frames (one per URDF link, locked and fixed links included).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// A frame by index.
    pub fn frame(&self, id: FrameId) -> &Frame {
        &self.frames[id.0]
    }

    /// Resolves a link (frame) name to its index; do this once, outside loops.
    pub fn frame_id(&self, name: &str) -> Result<FrameId, ModelError> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId)
            .ok_or_else(|| ModelError::UnknownFrame {
                name: name.to_string(),
                known: self
                    .frames
                    .iter()
                    .map(|f| f.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Collision shapes of all links.
    pub fn collisions(&self) -> &[GeometryObject] {
        &self.collisions
    }

    /// Visual shapes of all links (what the replay draws).
    pub fn visuals(&self) -> &[GeometryObject] {
        &self.visuals
    }

    /// Every geometry with its role: the collisions, then the visuals.
    pub fn geometries(&self) -> impl Iterator<Item = (GeometryRole, &GeometryObject)> {
        let collisions = self.collisions.iter().map(|o| (GeometryRole::Collision, o));
        collisions.chain(self.visuals.iter().map(|o| (GeometryRole::Visual, o)))
    }

    /// The meshes the load did not find ([`LoadWarning::MissingMesh`]).
    pub fn unresolved_meshes(&self) -> impl Iterator<Item = &LoadWarning> {
        self.warnings
            .iter()
            .filter(|w| matches!(w, LoadWarning::MissingMesh { .. }))
    }

    /// Replaces the collision shapes of frame `frame` (the URDF's, meshes
    /// included) by `shapes`, each given as `(frame_from_shape, geometry)`:
    /// a tool the user defines on a vendor's URDF.
    pub fn set_frame_collisions(&mut self, frame: FrameId, shapes: &[(Se3, Geometry)]) {
        let f = self.frames[frame.0].clone();
        self.collisions.retain(|c| c.frame != frame);
        for (frame_from_shape, geometry) in shapes {
            self.collisions.push(GeometryObject {
                link: f.name.clone(),
                frame,
                joint: f.joint,
                placement: f.placement.compose(frame_from_shape),
                geometry: geometry.clone(),
            });
        }
    }

    /// Joint limits and friction parameters.
    pub fn limits(&self) -> &JointLimits {
        &self.limits
    }

    /// Gravity in the world frame, m/s².
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets gravity (world frame, m/s²).
    pub fn set_gravity(&mut self, g: Vector3<f64>) -> Result<(), ModelError> {
        if !g.iter().all(|x| x.is_finite()) {
            return Err(ModelError::Gravity([g.x, g.y, g.z]));
        }
        self.gravity = g;
        Ok(())
    }

    /// Warnings recorded while loading.
    pub fn warnings(&self) -> &[LoadWarning] {
        &self.warnings
    }

    /// Total mass of the moving bodies (the base excluded), kg.
    pub fn moving_mass(&self) -> f64 {
        self.inertias[1..].iter().map(|i| i.mass).sum()
    }

    /// Replaces the body inertia carried by joint `joint` (1..=nv; the inertia
    /// is expressed in that joint's frame), for parameter studies.
    pub fn set_body_inertia(&mut self, joint: usize, inertia: Inertia) -> Result<(), ModelError> {
        if joint == 0 || joint >= self.joints.len() {
            return Err(ModelError::Parameter {
                what: format!("body of joint {joint}"),
                reason: format!("joint index must be in 1..={}", self.nv()),
            });
        }
        let values = [inertia.mass]
            .into_iter()
            .chain(inertia.first_moment.iter().copied())
            .chain(inertia.rotational_about_origin.iter().copied());
        if values.clone().any(|x| !x.is_finite()) || inertia.mass < 0.0 {
            return Err(ModelError::Parameter {
                what: format!("body of joint '{}'", self.joints[joint].name),
                reason: format!(
                    "mass {} must be non-negative and every entry finite",
                    inertia.mass
                ),
            });
        }
        self.inertias[joint] = inertia;
        self.com_form[joint] = crate::spatial::ComInertia::from_inertia(&inertia);
        Ok(())
    }

    /// Sets the viscous damping of the joint at velocity index `index`
    /// (N·m·s/rad or N·s/m, ≥ 0).
    pub fn set_damping(&mut self, index: usize, damping: f64) -> Result<(), ModelError> {
        if index >= self.nv() || !damping.is_finite() || damping < 0.0 {
            return Err(ModelError::Parameter {
                what: format!("damping of joint index {index}"),
                reason: format!(
                    "{damping} must be finite and non-negative, index below {}",
                    self.nv()
                ),
            });
        }
        self.limits.damping[index] = damping;
        Ok(())
    }

    /// Sets the effort limits (joint order, N·m or N, > 0; +∞ for none).
    pub fn set_effort_limits(&mut self, effort: &[f64]) -> Result<(), ModelError> {
        if effort.len() != self.nv() {
            return Err(ModelError::EffortLimitCount {
                expected: self.nv(),
                got: effort.len(),
            });
        }
        if let Some((index, &value)) = effort
            .iter()
            .enumerate()
            .find(|(_, e)| e.is_nan() || **e <= 0.0)
        {
            return Err(ModelError::EffortLimit { index, value });
        }
        self.limits.effort.copy_from_slice(effort);
        Ok(())
    }

    /// `true` if joint `ancestor` is `joint` or lies on its path to the root.
    #[inline]
    pub fn supports(&self, ancestor: usize, joint: usize) -> bool {
        ancestor <= joint && joint < self.subtree_end[ancestor]
    }
}
