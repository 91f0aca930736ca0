//! URDF → [`Model`]: parsing with `urdf-rs`, validation, fixed-joint merging
//! and joint locking.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{DVector, Matrix3, SymmetricEigen, Vector3};

use super::package::{split_package_uri, PackageSearch, PackageSource, Resolver, SearchedPlace};
use super::{
    Frame, FrameId, Geometry, GeometryObject, GeometryRole, Joint, JointAxis, JointKind,
    JointLimits, LoadWarning, Mimic, Model, ModelError, SignedPermutation, DEFAULT_GRAVITY,
};
use crate::spatial::{Inertia, Se3};

/// Options for loading a URDF.
///
/// The defaults load every movable joint, resolve `package://` meshes from
/// the environment ([`PackageSearch::from_env`]), accept a mesh that is not
/// found with a warning (dynamics do not need it) and use gravity
/// [`DEFAULT_GRAVITY`].
///
/// ```
/// use delayref::model::LoadOptions;
/// let opts = LoadOptions::default()
///     .lock("panda_finger_joint1", 0.02)
///     .lock("panda_finger_joint2", 0.02);
/// assert_eq!(opts.locked.len(), 2);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Joints to lock (name, value in rad or m): each becomes a fixed joint at
    /// that value and is merged into its parent body.
    pub locked: Vec<(String, f64)>,
    /// Turn a mesh that is not found (collision or visual) into
    /// [`ModelError::MissingMesh`] instead of a [`LoadWarning::MissingMesh`]
    /// (the contact layer needs the file; dynamics do not).
    pub require_meshes: bool,
    /// Folder against which relative mesh paths resolve. Defaults to the
    /// URDF file's folder, or the current folder for a string.
    pub base_dir: Option<PathBuf>,
    /// Where `package://` meshes are looked for ([`super::package`]).
    pub packages: PackageSearch,
    /// Gravity, world frame, m/s².
    pub gravity: [f64; 3],
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            locked: Vec::new(),
            require_meshes: false,
            base_dir: None,
            packages: PackageSearch::default(),
            gravity: DEFAULT_GRAVITY,
        }
    }
}

impl LoadOptions {
    /// Adds a joint to lock at `value` (rad or m).
    pub fn lock(mut self, joint: impl Into<String>, value: f64) -> Self {
        self.locked.push((joint.into(), value));
        self
    }

    /// Requires mesh files to exist.
    pub fn require_meshes(mut self, yes: bool) -> Self {
        self.require_meshes = yes;
        self
    }

    /// Adds package `name` at `dir` (its own directory), searched before
    /// the environment.
    pub fn package(mut self, name: impl Into<String>, dir: impl Into<PathBuf>) -> Self {
        self.packages = self.packages.package(name, dir);
        self
    }
}

impl Model {
    /// Loads a URDF file with default [`LoadOptions`].
    pub fn from_urdf_file(path: impl AsRef<Path>) -> Result<Model, ModelError> {
        Self::from_urdf_file_with(path, &LoadOptions::default())
    }

    /// Loads a URDF file.
    pub fn from_urdf_file_with(
        path: impl AsRef<Path>,
        options: &LoadOptions,
    ) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut opts = options.clone();
        if opts.base_dir.is_none() {
            opts.base_dir = path.parent().map(Path::to_path_buf);
        }
        Self::from_urdf_str_with(&text, &opts)
    }

    /// Loads a URDF from a string with default [`LoadOptions`].
    pub fn from_urdf_str(text: &str) -> Result<Model, ModelError> {
        Self::from_urdf_str_with(text, &LoadOptions::default())
    }

    /// Loads a URDF from a string.
    pub fn from_urdf_str_with(text: &str, options: &LoadOptions) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| {
            // urdf-rs reports an unknown joint type as a bare serde message;
            // find the joint ourselves so the error names it.
            if let Some((joint, joint_type)) = find_unknown_joint_type(text) {
                ModelError::UnknownJointType { joint, joint_type }
            } else {
                ModelError::Xml {
                    message: e.to_string(),
                }
            }
        })?;
        build(&robot, options)
    }
}

const KNOWN_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// Scans `<joint ...>` start tags for a `type` URDF does not define.
fn find_unknown_joint_type(text: &str) -> Option<(String, String)> {
    let mut rest = text;
    while let Some(pos) = rest.find("<joint") {
        rest = &rest[pos + 6..];
        if !rest.starts_with(|c: char| c.is_whitespace()) {
            continue;
        }
        let end = rest.find('>')?;
        let tag = &rest[..end];
        let attr = |key: &str| -> Option<String> {
            let mut t = tag;
            while let Some(p) = t.find(key) {
                let before_ok = p == 0 || t[..p].ends_with(|c: char| c.is_whitespace());
                let after = t[p + key.len()..].trim_start();
                if before_ok && after.starts_with('=') {
                    let after = after[1..].trim_start();
                    let quote = after.chars().next()?;
                    if quote == '"' || quote == '\'' {
                        let body = &after[1..];
                        let close = body.find(quote)?;
                        return Some(body[..close].to_string());
                    }
                }
                t = &t[p + key.len()..];
            }
            None
        };
        if let Some(ty) = attr("type") {
            if !KNOWN_TYPES.contains(&ty.as_str()) {
                return Some((attr("name").unwrap_or_default(), ty));
            }
        }
    }
    None
}

fn check_finite(element: &str, attribute: &'static str, values: &[f64]) -> Result<(), ModelError> {
    for &v in values {
        if !v.is_finite() {
            return Err(ModelError::NonFinite {
                element: element.to_string(),
                attribute,
                value: v,
            });
        }
    }
    Ok(())
}

fn pose(p: &urdf_rs::Pose, element: &str) -> Result<Se3, ModelError> {
    check_finite(element, "xyz", &p.xyz.0)?;
    check_finite(element, "rpy", &p.rpy.0)?;
    Ok(Se3::from_rpy_xyz(p.rpy.0, p.xyz.0))
}

fn link_inertia(link: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let el = format!("link '{}' <inertial>", link.name);
    let inertial = &link.inertial;
    let origin = pose(&inertial.origin, &format!("{el}<origin>"))?;
    let m = inertial.mass.value;
    check_finite(&format!("{el}<mass>"), "value", &[m])?;
    if m < 0.0 {
        return Err(ModelError::NegativeMass {
            link: link.name.clone(),
            mass: m,
        });
    }
    let i = &inertial.inertia;
    check_finite(
        &format!("{el}<inertia>"),
        "ixx/ixy/ixz/iyy/iyz/izz",
        &[i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz],
    )?;
    let ic = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let eig = SymmetricEigen::new(ic);
    let mut moments = [eig.eigenvalues[0], eig.eigenvalues[1], eig.eigenvalues[2]];
    moments.sort_by(|a, b| a.total_cmp(b));
    let scale = ic.abs().max().max(f64::MIN_POSITIVE);
    if moments[0] < -1e-12 * scale {
        return Err(ModelError::InvalidInertia {
            link: link.name.clone(),
            reason: "not positive semi-definite",
            moments,
        });
    }
    // The inertia is given at the centre of mass, in the inertial frame.
    let ic_link = origin.rotation * ic * origin.rotation.transpose();
    Ok(Inertia::from_com(m, origin.translation, ic_link))
}

/// Where a link's geometry is: its link, `<collision>` or `<visual>`,
/// and its index among those.
#[derive(Clone, Copy)]
struct GeometryAt<'a> {
    link: &'a str,
    role: GeometryRole,
    index: usize,
}

/// A geometry, validated; a mesh resolved or, with the places searched,
/// not.
fn geometry(
    at: GeometryAt<'_>,
    g: &urdf_rs::Geometry,
    base_dir: Option<&Path>,
    resolver: &mut Resolver<'_>,
) -> Result<(Geometry, Vec<SearchedPlace>), ModelError> {
    let GeometryAt { link, role, index } = at;
    let el = format!("link '{link}' <{role}> {index} <geometry>");
    let bad = |reason: String| ModelError::InvalidGeometry {
        link: link.to_string(),
        role,
        index,
        reason,
    };
    let mut searched = Vec::new();
    let shape = match g {
        urdf_rs::Geometry::Box { size } => {
            check_finite(&el, "size", &size.0)?;
            if size.0.iter().any(|&s| s <= 0.0) {
                return Err(bad(format!("box size {:?} must be positive", size.0)));
            }
            Geometry::Box {
                half_extents: Vector3::new(size[0], size[1], size[2]) * 0.5,
            }
        }
        urdf_rs::Geometry::Cylinder { radius, length }
        | urdf_rs::Geometry::Capsule { radius, length } => {
            check_finite(&el, "radius/length", &[*radius, *length])?;
            if *radius <= 0.0 || *length < 0.0 {
                return Err(bad(format!(
                    "radius {radius} must be positive and length {length} non-negative"
                )));
            }
            if matches!(g, urdf_rs::Geometry::Cylinder { .. }) {
                Geometry::Cylinder {
                    radius: *radius,
                    length: *length,
                }
            } else {
                Geometry::Capsule {
                    radius: *radius,
                    length: *length,
                }
            }
        }
        urdf_rs::Geometry::Sphere { radius } => {
            check_finite(&el, "radius", &[*radius])?;
            if *radius <= 0.0 {
                return Err(bad(format!("sphere radius {radius} must be positive")));
            }
            Geometry::Sphere { radius: *radius }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
            check_finite(&el, "scale", &scale)?;
            let path = match resolve_mesh(filename, base_dir, resolver) {
                Ok(path) => Some(path),
                Err(tried) => {
                    searched = tried;
                    None
                }
            };
            Geometry::Mesh {
                filename: filename.clone(),
                path,
                scale: Vector3::from(scale),
            }
        }
    };
    Ok((shape, searched))
}

/// Resolves a mesh file name: a `package://` URI by `resolver`, and
/// `file://` or plain paths (relative to `base_dir`) as files. Not found:
/// every place tried.
fn resolve_mesh(
    filename: &str,
    base_dir: Option<&Path>,
    resolver: &mut Resolver<'_>,
) -> Result<PathBuf, Vec<SearchedPlace>> {
    if let Some((name, rest)) = split_package_uri(filename) {
        return resolver.resolve(name, rest);
    }
    let raw = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(raw);
    let p = if p.is_relative() {
        base_dir
            .map(|b| b.join(p))
            .unwrap_or_else(|| p.to_path_buf())
    } else {
        p.to_path_buf()
    };
    if p.is_file() {
        return Ok(p);
    }
    Err(vec![SearchedPlace {
        via: PackageSource::File,
        path: p,
    }])
}

struct Limits {
    lower: f64,
    upper: f64,
    velocity: f64,
    effort: f64,
}

fn joint_limits(j: &urdf_rs::Joint, continuous: bool) -> Result<Limits, ModelError> {
    let l = &j.limit;
    for (name, v) in [("effort", l.effort), ("velocity", l.velocity)] {
        if v.is_nan() {
            return Err(ModelError::NonFinite {
                element: format!("joint '{}' <limit>", j.name),
                attribute: if name == "effort" {
                    "effort"
                } else {
                    "velocity"
                },
                value: v,
            });
        }
        if v < 0.0 {
            return Err(ModelError::InvalidLimit {
                joint: j.name.clone(),
                reason: format!("{name} limit {v} is negative"),
            });
        }
    }
    if l.lower.is_nan() || l.upper.is_nan() {
        return Err(ModelError::NonFinite {
            element: format!("joint '{}' <limit>", j.name),
            attribute: "lower/upper",
            value: f64::NAN,
        });
    }
    // urdf-rs fills an absent <limit> with zeros; 0 effort or velocity means "not given".
    let inf_if_zero = |v: f64| if v == 0.0 { f64::INFINITY } else { v };
    let (lower, upper) = if continuous || (l.lower == 0.0 && l.upper == 0.0) {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (l.lower, l.upper)
    };
    if lower > upper {
        return Err(ModelError::InvalidLimit {
            joint: j.name.clone(),
            reason: format!("lower {lower} is above upper {upper}"),
        });
    }
    Ok(Limits {
        lower,
        upper,
        velocity: inf_if_zero(l.velocity),
        effort: inf_if_zero(l.effort),
    })
}

/// The motion of a 1-DOF joint at value `q`: `joint_at_zero_from_joint_at_q`.
pub(crate) fn joint_motion(kind: &JointKind, q: f64) -> Se3 {
    match kind {
        JointKind::Revolute { axis } => {
            let r = nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Unit::new_unchecked(axis.vector()),
                q,
            );
            Se3::new(*r.matrix(), Vector3::zeros())
        }
        JointKind::Prismatic { axis } => Se3::new(Matrix3::identity(), axis.vector() * q),
    }
}

fn build(robot: &urdf_rs::Robot, options: &LoadOptions) -> Result<Model, ModelError> {
    let link_index = check_names(robot, options)?;
    let (children, root) = topology(robot, &link_index)?;
    // --- depth-first build -------------------------------------------------
    let base_dir = options.base_dir.as_deref();
    let mut b = Builder {
        robot,
        options,
        children: &children,
        link_index: &link_index,
        joints: vec![Joint {
            name: "universe".into(),
            parent: 0,
            placement: Se3::identity(),
            kind: JointKind::Revolute { axis: JointAxis::Z },
            mimic: None,
            continuous: false,
            permutation: None,
        }],
        inertias: vec![Inertia::zero()],
        frames: Vec::new(),
        collisions: Vec::new(),
        visuals: Vec::new(),
        limits: Vec::new(),
        damping: Vec::new(),
        friction: Vec::new(),
        warnings: Vec::new(),
        base_dir,
        resolver: Resolver::new(&options.packages),
    };
    b.visit(root, 0, Se3::identity())?;

    let n = b.joints.len();
    let subtree_end = subtree_ends(&b.joints);
    let col = |f: fn(&Limits) -> f64| DVector::from_iterator(n - 1, b.limits.iter().map(f));
    let limits = JointLimits {
        position_lower: col(|l| l.lower),
        position_upper: col(|l| l.upper),
        velocity: col(|l| l.velocity),
        effort: col(|l| l.effort),
        damping: DVector::from_vec(b.damping.clone()),
        friction: DVector::from_vec(b.friction.clone()),
    };
    let g = options.gravity;
    check_finite("load options", "gravity", &g).map_err(|_| ModelError::Gravity(g))?;
    let com_form = b
        .inertias
        .iter()
        .map(crate::spatial::ComInertia::from_inertia)
        .collect();
    let is_chain = b
        .joints
        .iter()
        .enumerate()
        .skip(1)
        .all(|(i, j)| j.parent == i - 1);
    Ok(Model {
        com_form,
        is_chain,
        name: robot.name.clone(),
        joints: b.joints,
        inertias: b.inertias,
        frames: b.frames,
        collisions: b.collisions,
        visuals: b.visuals,
        limits,
        gravity: Vector3::from(g),
        warnings: b.warnings,
        subtree_end,
    })
}

/// Unique link and joint names, and locks that name a lockable joint;
/// returns the link index by name.
fn check_names<'r>(
    robot: &'r urdf_rs::Robot,
    options: &LoadOptions,
) -> Result<HashMap<&'r str, usize>, ModelError> {
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, l) in robot.links.iter().enumerate() {
        if link_index.insert(l.name.as_str(), i).is_some() {
            return Err(ModelError::DuplicateName {
                kind: "link",
                name: l.name.clone(),
            });
        }
    }
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for (i, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), i).is_some() {
            return Err(ModelError::DuplicateName {
                kind: "joint",
                name: j.name.clone(),
            });
        }
    }
    for (name, _) in &options.locked {
        let Some(&ji) = joint_names.get(name.as_str()) else {
            return Err(ModelError::Lock {
                joint: name.clone(),
                reason: "no joint of that name".into(),
            });
        };
        if !matches!(
            robot.joints[ji].joint_type,
            urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic
        ) {
            return Err(ModelError::Lock {
                joint: name.clone(),
                reason: "only revolute, continuous and prismatic joints can be locked".into(),
            });
        }
    }
    Ok(link_index)
}

/// Each link's parent joint and child joints (sorted by name), checked for
/// missing links, two parents, cycles and a single root; returns the
/// children and the root link.
fn topology(
    robot: &urdf_rs::Robot,
    link_index: &HashMap<&str, usize>,
) -> Result<(Vec<Vec<usize>>, usize), ModelError> {
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        let p = *link_index
            .get(j.parent.link.as_str())
            .ok_or_else(|| ModelError::MissingLink {
                joint: j.name.clone(),
                role: "parent",
                link: j.parent.link.clone(),
            })?;
        let c = *link_index
            .get(j.child.link.as_str())
            .ok_or_else(|| ModelError::MissingLink {
                joint: j.name.clone(),
                role: "child",
                link: j.child.link.clone(),
            })?;
        if let Some(prev) = parent_joint[c] {
            return Err(ModelError::TwoParents {
                link: j.child.link.clone(),
                first: robot.joints[prev].name.clone(),
                second: j.name.clone(),
            });
        }
        parent_joint[c] = Some(ji);
        children[p].push(ji);
    }
    if let Some(cycle) = find_cycle(robot, link_index, &parent_joint) {
        return Err(ModelError::JointCycle { cycle });
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    if roots.len() != 1 {
        return Err(ModelError::Roots {
            roots: roots.iter().map(|&l| robot.links[l].name.clone()).collect(),
        });
    }
    for c in &mut children {
        c.sort_by(|&a, &b| robot.joints[a].name.cmp(&robot.joints[b].name));
    }
    Ok((children, roots[0]))
}

/// A cycle of joints, if any: follow parents from every link; with one
/// parent per link a walk longer than the number of links has looped.
fn find_cycle(
    robot: &urdf_rs::Robot,
    link_index: &HashMap<&str, usize>,
    parent_joint: &[Option<usize>],
) -> Option<Vec<String>> {
    for start in 0..robot.links.len() {
        let mut link = start;
        let mut steps = 0;
        while let Some(ji) = parent_joint[link] {
            link = link_index[robot.joints[ji].parent.link.as_str()];
            steps += 1;
            if link == start || steps > robot.links.len() {
                let mut cycle = Vec::new();
                let mut l = link;
                loop {
                    let ji = parent_joint[l].expect("on a cycle");
                    cycle.push(robot.joints[ji].name.clone());
                    l = link_index[robot.joints[ji].parent.link.as_str()];
                    if l == link {
                        break;
                    }
                }
                cycle.reverse();
                return Some(cycle);
            }
        }
    }
    None
}

/// DFS pre-order: the subtree of joint `i` is `i..end[i]`, `end` being the
/// next joint that is not a descendant.
fn subtree_ends(joints: &[Joint]) -> Vec<usize> {
    let n = joints.len();
    let mut subtree_end = vec![n; n];
    for i in (1..n).rev() {
        let mut end = i + 1;
        while end < n && is_descendant(joints, end, i) {
            end += 1;
        }
        subtree_end[i] = end;
    }
    subtree_end[0] = n;
    subtree_end
}

fn is_descendant(joints: &[Joint], mut j: usize, ancestor: usize) -> bool {
    while j > ancestor {
        j = joints[j].parent;
    }
    j == ancestor
}

struct Builder<'a> {
    robot: &'a urdf_rs::Robot,
    options: &'a LoadOptions,
    children: &'a [Vec<usize>],
    link_index: &'a HashMap<&'a str, usize>,
    joints: Vec<Joint>,
    inertias: Vec<Inertia>,
    frames: Vec<Frame>,
    collisions: Vec<GeometryObject>,
    visuals: Vec<GeometryObject>,
    limits: Vec<Limits>,
    damping: Vec<f64>,
    friction: Vec<f64>,
    warnings: Vec<LoadWarning>,
    base_dir: Option<&'a Path>,
    resolver: Resolver<'a>,
}

impl Builder<'_> {
    /// Adds link `li`, rigidly attached to joint `body` with `joint_from_link`.
    /// Adds link `li` to body `body` (placed at `joint_from_link` in the
    /// body's joint frame), then its child joints depth first.
    fn visit(&mut self, li: usize, body: usize, joint_from_link: Se3) -> Result<(), ModelError> {
        self.add_link(li, body, joint_from_link)?;
        for &ji in &self.children[li] {
            self.add_joint(ji, body, joint_from_link)?;
        }
        Ok(())
    }

    /// The link's inertia (merged into its body), its frame and its
    /// collision objects.
    fn add_link(&mut self, li: usize, body: usize, joint_from_link: Se3) -> Result<(), ModelError> {
        let link = &self.robot.links[li];
        let inertia = link_inertia(link)?.transformed(&joint_from_link);
        self.inertias[body].add_assign(&inertia);
        let frame = FrameId(self.frames.len());
        self.frames.push(Frame {
            name: link.name.clone(),
            joint: body,
            placement: joint_from_link,
        });
        let collisions = link.collision.iter().map(|c| (&c.origin, &c.geometry));
        let visuals = link.visual.iter().map(|v| (&v.origin, &v.geometry));
        for (role, list) in [
            (GeometryRole::Collision, collisions.collect::<Vec<_>>()),
            (GeometryRole::Visual, visuals.collect()),
        ] {
            for (index, (origin, g)) in list.into_iter().enumerate() {
                let at = GeometryAt {
                    link: &link.name,
                    role,
                    index,
                };
                let object = self.geometry_object(at, origin, g, frame, body, joint_from_link)?;
                match role {
                    GeometryRole::Collision => self.collisions.push(object),
                    GeometryRole::Visual => self.visuals.push(object),
                }
            }
        }
        Ok(())
    }

    /// One `<collision>` or `<visual>` of a link, placed on its body; a
    /// mesh not found is a warning, or with `require_meshes` an error.
    fn geometry_object(
        &mut self,
        at: GeometryAt<'_>,
        origin: &urdf_rs::Pose,
        g: &urdf_rs::Geometry,
        frame: FrameId,
        body: usize,
        joint_from_link: Se3,
    ) -> Result<GeometryObject, ModelError> {
        let el = format!("link '{}' <{}> {} <origin>", at.link, at.role, at.index);
        let origin = pose(origin, &el)?;
        let (geometry, searched) = geometry(at, g, self.base_dir, &mut self.resolver)?;
        if let Geometry::Mesh {
            filename,
            path: None,
            ..
        } = &geometry
        {
            let (link, role, filename) = (at.link.to_string(), at.role, filename.clone());
            if self.options.require_meshes {
                return Err(ModelError::MissingMesh {
                    link,
                    role,
                    filename,
                    searched,
                });
            }
            self.warnings.push(LoadWarning::MissingMesh {
                link,
                role,
                filename,
                searched,
            });
        }
        Ok(GeometryObject {
            link: at.link.to_string(),
            frame,
            joint: body,
            placement: joint_from_link.compose(&origin),
            geometry,
        })
    }

    /// Joint `ji` below body `body`: a fixed or locked joint merges its
    /// child into the body, a moving one starts a new body.
    fn add_joint(
        &mut self,
        ji: usize,
        body: usize,
        joint_from_link: Se3,
    ) -> Result<(), ModelError> {
        let j = &self.robot.joints[ji];
        let origin = pose(&j.origin, &format!("joint '{}' <origin>", j.name))?;
        let child = self.link_index[j.child.link.as_str()];
        let placement = joint_from_link.compose(&origin);
        let Some((kind, continuous)) = joint_kind(j)? else {
            return self.visit(child, body, placement);
        };
        let limits = joint_limits(j, continuous)?;
        let (damping, friction) = joint_dynamics(j)?;
        if let Some(&(_, value)) = self.options.locked.iter().find(|(n, _)| *n == j.name) {
            if !value.is_finite() || value < limits.lower || value > limits.upper {
                return Err(ModelError::Lock {
                    joint: j.name.clone(),
                    reason: format!(
                        "value {value} is outside the limits [{}, {}]",
                        limits.lower, limits.upper
                    ),
                });
            }
            let fixed = placement.compose(&super::urdf::joint_motion(&kind, value));
            return self.visit(child, body, fixed);
        }
        let mimic = j.mimic.as_ref().map(|m| Mimic {
            joint: m.joint.clone(),
            multiplier: m.multiplier.unwrap_or(1.0),
            offset: m.offset.unwrap_or(0.0),
        });
        if let Some(m) = &mimic {
            self.warnings.push(LoadWarning::MimicIgnored {
                joint: j.name.clone(),
                mimicked: m.joint.clone(),
            });
        }
        let index = self.joints.len();
        let permutation = SignedPermutation::of(&placement.rotation);
        let placement = match &permutation {
            Some(p) => Se3::new(p.matrix(), placement.translation),
            None => placement,
        };
        self.joints.push(Joint {
            name: j.name.clone(),
            parent: body,
            placement,
            kind,
            mimic,
            continuous,
            permutation,
        });
        self.inertias.push(Inertia::zero());
        self.limits.push(limits);
        self.damping.push(damping);
        self.friction.push(friction);
        self.visit(child, index, Se3::identity())
    }
}

/// The kind of a moving joint and whether it is continuous (None: fixed).
fn joint_kind(j: &urdf_rs::Joint) -> Result<Option<(JointKind, bool)>, ModelError> {
    use urdf_rs::JointType as T;
    let (prismatic, continuous) = match j.joint_type {
        T::Fixed => return Ok(None),
        T::Revolute => (false, false),
        T::Continuous => (false, true),
        T::Prismatic => (true, false),
        T::Floating | T::Planar | T::Spherical => {
            return Err(ModelError::UnsupportedJoint {
                joint: j.name.clone(),
                joint_type: format!("{:?}", j.joint_type).to_lowercase(),
            })
        }
    };
    let el = format!("joint '{}' <axis>", j.name);
    check_finite(&el, "xyz", &j.axis.xyz.0)?;
    let a = Vector3::from(j.axis.xyz.0);
    let norm = a.norm();
    if norm < 1e-12 {
        return Err(ModelError::ZeroAxis {
            joint: j.name.clone(),
        });
    }
    let axis = JointAxis::from_unit(a / norm);
    let kind = if prismatic {
        JointKind::Prismatic { axis }
    } else {
        JointKind::Revolute { axis }
    };
    Ok(Some((kind, continuous)))
}

/// `<dynamics damping friction>`, zeros when absent.
fn joint_dynamics(j: &urdf_rs::Joint) -> Result<(f64, f64), ModelError> {
    match &j.dynamics {
        Some(d) => {
            check_finite(
                &format!("joint '{}' <dynamics>", j.name),
                "damping/friction",
                &[d.damping, d.friction],
            )?;
            Ok((d.damping, d.friction))
        }
        None => Ok((0.0, 0.0)),
    }
}
