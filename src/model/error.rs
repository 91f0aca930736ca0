//! [`ModelError`]: why a URDF could not be loaded or a model changed, naming
//! the element at fault.

use std::path::PathBuf;

/// Why a robot description could not be turned into a [`Model`](super::Model).
///
/// Every variant names the URDF element at fault (link, joint, attribute).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read.
    #[error("cannot read URDF file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The XML is malformed or does not follow the URDF schema.
    #[error("malformed URDF: {message}")]
    Xml {
        /// The parser's message.
        message: String,
    },
    /// A `<joint type=...>` that URDF does not define.
    #[error("joint '{joint}': unknown joint type '{joint_type}' (expected revolute, continuous, prismatic, fixed, floating or planar)")]
    UnknownJointType {
        /// The joint.
        joint: String,
        /// The type as written.
        joint_type: String,
    },
    /// A joint type this fixed-base model does not support.
    #[error("joint '{joint}': {joint_type} joints are not supported (delayref models fixed-base arms with 1-DOF joints)")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// The type.
        joint_type: String,
    },
    /// A joint names a link that does not exist.
    #[error("joint '{joint}': its {role} link '{link}' is not defined")]
    MissingLink {
        /// The joint.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The missing link's name.
        link: String,
    },
    /// A link is the child of more than one joint.
    #[error("link '{link}' is the child of two joints, '{first}' and '{second}'")]
    TwoParents {
        /// The link.
        link: String,
        /// First joint.
        first: String,
        /// Second joint.
        second: String,
    },
    /// The joints form a closed loop.
    #[error("the joints form a cycle: {}", cycle.join(" -> "))]
    JointCycle {
        /// The joints of the cycle, in order.
        cycle: Vec<String>,
    },
    /// No root link, or several.
    #[error("a URDF needs exactly one root link (a link that is no joint's child); found {}: {}", roots.len(), roots.join(", "))]
    Roots {
        /// The root links found.
        roots: Vec<String>,
    },
    /// Two links or two joints share a name.
    #[error("duplicate {kind} name '{name}'")]
    DuplicateName {
        /// `"link"` or `"joint"`.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A number is NaN or infinite where a finite value is required.
    #[error("{element}: {attribute} is not a finite number ({value})")]
    NonFinite {
        /// The element, e.g. `link 'arm' <inertial><mass>`.
        element: String,
        /// The attribute.
        attribute: &'static str,
        /// The value read.
        value: f64,
    },
    /// A link's mass is negative.
    #[error("link '{link}': negative mass {mass} kg")]
    NegativeMass {
        /// The link.
        link: String,
        /// The mass.
        mass: f64,
    },
    /// A link's rotational inertia is not positive (semi-)definite or violates the triangle inequality.
    #[error("link '{link}': the inertia tensor is not physically valid ({reason}); principal moments {moments:?} kg·m²")]
    InvalidInertia {
        /// The link.
        link: String,
        /// What is wrong.
        reason: &'static str,
        /// Principal moments, ascending.
        moments: [f64; 3],
    },
    /// A joint axis of zero length.
    #[error("joint '{joint}': <axis xyz> has zero length")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A negative or inconsistent joint limit.
    #[error("joint '{joint}': invalid <limit>: {reason}")]
    InvalidLimit {
        /// The joint.
        joint: String,
        /// What is wrong.
        reason: String,
    },
    /// A geometry with a negative or zero size.
    #[error("link '{link}': {role} geometry {index} has an invalid size: {reason}")]
    InvalidGeometry {
        /// The link.
        link: String,
        /// `<collision>` or `<visual>`.
        role: super::GeometryRole,
        /// Index of the element within the link's of its kind.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A mesh file was not found, and meshes were required
    /// ([`LoadOptions::require_meshes`](super::LoadOptions::require_meshes)).
    #[error(
        "link '{link}': {role} mesh '{filename}' not found (searched {})",
        super::package::Searched(searched)
    )]
    MissingMesh {
        /// The link.
        link: String,
        /// Its `<collision>` or its `<visual>`.
        role: super::GeometryRole,
        /// The file name as written.
        filename: String,
        /// Every place it was looked for.
        searched: Vec<super::package::SearchedPlace>,
    },
    /// A joint to lock does not exist or is not movable.
    #[error("cannot lock joint '{joint}': {reason}")]
    Lock {
        /// The joint.
        joint: String,
        /// Why.
        reason: String,
    },
    /// An unknown link or frame name.
    #[error("unknown frame '{name}' (known frames: {known})")]
    UnknownFrame {
        /// The name asked for.
        name: String,
        /// A list of the known names.
        known: String,
    },
    /// An unknown joint name.
    #[error("unknown joint '{name}'")]
    UnknownJoint {
        /// The name asked for.
        name: String,
    },
    /// Effort limits of the wrong length.
    #[error("effort limits: need {expected} values (one per velocity), got {got}")]
    EffortLimitCount {
        /// The model's velocity count.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// An effort limit that is NaN or not positive (`inf` is no limit).
    #[error("effort limit {value} must be positive")]
    EffortLimit {
        /// Its velocity index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A model parameter set through the API is invalid.
    #[error("{what}: {reason}")]
    Parameter {
        /// Which parameter.
        what: String,
        /// Why.
        reason: String,
    },
    /// A gravity vector with NaN or infinite entries.
    #[error("gravity must be finite, got {0:?}")]
    Gravity([f64; 3]),
}
