//! The environment: object shapes, poses and contact parameters, and
//! [`hole`] for the peg tasks.

use nalgebra::Vector3;
use parry3d_f64::shape::{Ball, Cuboid, Cylinder, HalfSpace, SharedShape};

use super::bore::Bore;
use super::convert::{to_vector, z_from_y};
use super::{ContactError, ObjectFault};
use crate::spatial::Se3;

/// Where a projection's rays start above its plane, m, and how far beyond
/// it they reach ([`EnvObject::projected`]).
const PROJECTION_REACH: (f64, f64) = (1.0, 10.0);

/// The shape of an environment object, in the object's frame.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvShape {
    /// The half-space `{p : p · n ≤ 0}` of the object frame; `normal` is the
    /// outward unit normal (pointing into free space), e.g. `+z` for a table top
    /// at the object origin.
    Plane {
        /// Outward normal in the object frame.
        normal: Vector3<f64>,
    },
    /// A box centred on the frame.
    Box {
        /// Half extents, m.
        half_extents: Vector3<f64>,
    },
    /// A sphere centred on the frame.
    Sphere {
        /// Radius, m.
        radius: f64,
    },
    /// A cylinder along the frame's z axis, centred on it (URDF convention).
    Cylinder {
        /// Radius, m.
        radius: f64,
        /// Full length, m.
        length: f64,
    },
    /// A triangle mesh, a workpiece from a file ([`read_mesh`](super::mesh::read_mesh)),
    /// in parry's `TriMesh`. A contact is the deepest point of the robot's
    /// shape and the closest point of the mesh: on an edge or a vertex its
    /// normal points from that feature to the shape, so it turns smoothly
    /// from one face's normal to the next across the edges of a tessellated
    /// smooth surface. Internal edges of a flat region are handled by
    /// parry's `FIX_INTERNAL_EDGES`.
    Mesh {
        /// The mesh, in the object frame (shared by clones of a cell).
        mesh: std::sync::Arc<super::mesh::IndexedMesh>,
        /// Where it came from, for errors and the replay.
        source: String,
        /// A closed surface bounding a solid (its triangles counter-clockwise
        /// seen from outside; every edge shared by two triangles): a shape
        /// inside it is in contact at any depth. `false`: a one-sided sheet
        /// (open edges allowed), touched from its front.
        solid: bool,
    },
    /// A chamfered round bore in a block, for tight pegs ([`Bore`]): an
    /// analytic profile, so its geometry has no facet error. The frame's
    /// origin is the mouth's centre on the top face, `z` out of the bore.
    /// Only the tool's cylinder (the peg) touches it; it makes four
    /// contacts, `<name>_top`, `_chamfer`, `_wall` and `_bottom`.
    Bore(Bore),
}

/// A rigid, static object of the environment with a penalty contact law.
///
/// The normal force on the robot is `F = max(0, k_e·d + d_e·ḋ)` with `d`
/// the penetration depth and `ḋ` its rate (eq. 1's `F_e = k_e x` when
/// `d_e = 0`); friction is regularised Coulomb with coefficient `μ`.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvObject {
    /// Name; contacts with the tool carry it.
    pub name: String,
    /// Shape in the object frame.
    pub shape: EnvShape,
    /// `world_from_object`.
    pub pose: Se3,
    /// Contact stiffness `k_e`, N/m.
    pub stiffness: f64,
    /// Contact damping `d_e`, N·s/m.
    pub damping: f64,
    /// Coulomb friction coefficient `μ` (kinetic, where there is stiction).
    pub friction: f64,
    /// Static friction coefficient `μ_s ≥ μ` ([`super::stiction`]). A
    /// bore always sticks (`None`: `μ_s = μ`); on another object, setting
    /// it gives its point contacts stiction instead of the regularised
    /// Coulomb law (`None`, the default). A flat tool face (a manifold
    /// contact) against such an object is refused. The tool's contacts
    /// only: another link's keep the regularised Coulomb law.
    pub static_friction: Option<f64>,
    /// The object exists only for `start ≤ t < end` (s), if set (the paper
    /// removes its surface at `t_ev`).
    pub active: Option<(f64, f64)>,
}

impl EnvShape {
    /// The shape's own sizes checked: each fault names the size at fault.
    fn check(&self) -> Result<(), ObjectFault> {
        let positive = |name: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ObjectFault::NotPositive { name, value })
            }
        };
        match self {
            EnvShape::Plane { normal } => {
                if !normal.iter().all(|x| x.is_finite()) || normal.norm() <= 1e-12 {
                    return Err(ObjectFault::Normal);
                }
            }
            EnvShape::Box { half_extents } => {
                if let Some((axis, &value)) = half_extents
                    .iter()
                    .enumerate()
                    .find(|(_, h)| !(h.is_finite() && **h > 0.0))
                {
                    return Err(ObjectFault::HalfExtent { axis, value });
                }
            }
            EnvShape::Sphere { radius } => positive("radius", *radius)?,
            EnvShape::Cylinder { radius, length } => {
                positive("radius", *radius)?;
                positive("length", *length)?;
            }
            EnvShape::Mesh {
                mesh,
                source,
                solid,
            } => {
                if mesh.triangles.is_empty() {
                    return Err(ObjectFault::EmptyMesh(source.clone()));
                }
                let open = mesh.open_edges();
                if *solid && open > 0 {
                    return Err(ObjectFault::OpenMesh {
                        file: source.clone(),
                        open,
                    });
                }
            }
            EnvShape::Bore(bore) => bore.check()?,
        }
        Ok(())
    }
}

impl EnvObject {
    /// A frictionless, undamped object present at all times.
    pub fn new(name: impl Into<String>, shape: EnvShape, pose: Se3, stiffness: f64) -> Self {
        Self {
            name: name.into(),
            shape,
            pose,
            stiffness,
            damping: 0.0,
            friction: 0.0,
            static_friction: None,
            active: None,
        }
    }

    /// Sets the damping `d_e`, N·s/m.
    pub fn with_damping(mut self, damping: f64) -> Self {
        self.damping = damping;
        self
    }

    /// Sets the friction coefficient.
    pub fn with_friction(mut self, mu: f64) -> Self {
        self.friction = mu;
        self
    }

    /// Sets the static friction coefficient `μ_s` (stiction, [`super::stiction`]).
    pub fn with_static_friction(mut self, mu_s: f64) -> Self {
        self.static_friction = Some(mu_s);
        self
    }

    /// Present only for `start ≤ t < end`.
    pub fn active_between(mut self, start: f64, end: f64) -> Self {
        self.active = Some((start, end));
        self
    }

    /// Whether the object exists at time `t`.
    #[inline]
    pub fn is_active(&self, t: f64) -> bool {
        match self.active {
            None => true,
            Some((a, b)) => t >= a && t < b,
        }
    }

    pub(crate) fn validate(&self) -> Result<(), ContactError> {
        let bad = |field: &'static str, fault: ObjectFault| ContactError::Object {
            object: self.name.clone(),
            field,
            fault,
        };
        for (what, v) in [
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("friction", self.friction),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(what, ObjectFault::Negative(v)));
            }
        }
        if let Some(mu_s) = self.static_friction {
            if !(mu_s.is_finite() && mu_s >= self.friction) {
                return Err(bad(
                    "static_friction",
                    ObjectFault::BelowFriction {
                        value: mu_s,
                        friction: self.friction,
                    },
                ));
            }
        }
        if let Some((a, b)) = self.active {
            if !(a.is_finite() || a == f64::NEG_INFINITY) || b.is_nan() || b < a {
                return Err(bad("active", ObjectFault::Window(a, b)));
            }
        }
        let pose_finite = self.pose.rotation.iter().all(|x| x.is_finite())
            && self.pose.translation.iter().all(|x| x.is_finite());
        if !pose_finite {
            return Err(bad("position", ObjectFault::Pose));
        }
        self.shape.check().map_err(|f| bad("shape", f))
    }

    /// The distance along the unit `direction` (world) from `from` to the
    /// object's surface, the first hit within `max` m (a ray that starts
    /// inside a solid hits at 0); `None` if it misses, or for a bore (whose
    /// contacts are analytic and which has no parry shape). For planning
    /// paths onto parts, never in the control tick.
    pub fn cast_ray(&self, from: &Vector3<f64>, direction: &Vector3<f64>, max: f64) -> Option<f64> {
        let (shape, fix) = self.parry_shape()?;
        super::convert::cast_ray(
            shape.as_ref(),
            &self.pose.compose(&fix),
            from,
            direction,
            max,
        )
    }

    /// The object's surface seen along `−e_n` of `projection` over the
    /// plane's `ranges` (u, v), sampled every `spacing` m: a height field
    /// for paths projected onto the part ([`crate::path::HeightField`]).
    /// Planned once, before a run. A bore has no parry shape to cast on,
    /// and is refused.
    pub fn projected(
        &self,
        projection: crate::path::Projection,
        ranges: ([f64; 2], [f64; 2]),
        spacing: f64,
    ) -> Result<crate::path::Surface, crate::path::PathError> {
        if matches!(self.shape, EnvShape::Bore(_)) {
            return Err(crate::path::PathError::Parameter {
                name: "object",
                reason: format!(
                    "'{}' is a bore; a path is projected onto a mesh or a primitive",
                    self.name
                ),
            });
        }
        let (reach, beyond) = PROJECTION_REACH;
        let field =
            crate::path::HeightField::sample(projection, ranges, (spacing, reach), |p, d| {
                self.cast_ray(p, d, reach + beyond)
            })?;
        Ok(crate::path::Surface::Projected(std::sync::Arc::new(field)))
    }

    /// Whether the ray of `projection` through its plane's point `(u, v)`
    /// meets the object (as [`projected`](Self::projected) casts it).
    pub fn under(&self, projection: &crate::path::Projection, u: f64, v: f64) -> bool {
        let (reach, beyond) = PROJECTION_REACH;
        let n = projection.normal();
        let above = projection.origin + projection.u * u + projection.v * v + n * reach;
        self.cast_ray(&above, &-n, reach + beyond).is_some()
    }

    /// The parry shape and the pose correction `object_from_shape`; `None`
    /// for a bore, whose contacts are analytic.
    pub(crate) fn parry_shape(&self) -> Option<(SharedShape, Se3)> {
        Some(match &self.shape {
            EnvShape::Plane { normal } => (
                SharedShape::new(HalfSpace::new(to_vector(&normal.normalize()))),
                Se3::identity(),
            ),
            EnvShape::Box { half_extents } => (
                SharedShape::new(Cuboid::new(to_vector(half_extents))),
                Se3::identity(),
            ),
            EnvShape::Sphere { radius } => (SharedShape::new(Ball::new(*radius)), Se3::identity()),
            EnvShape::Cylinder { radius, length } => (
                SharedShape::new(Cylinder::new(0.5 * length, *radius)),
                Se3::new(z_from_y(), Vector3::zeros()),
            ),
            EnvShape::Mesh { mesh, solid, .. } => {
                (super::convert::to_trimesh(mesh, *solid), Se3::identity())
            }
            EnvShape::Bore(_) => return None,
        })
    }
}

/// A square hole for peg-in-hole tasks, made of four wall boxes and a
/// bottom plate, all with the same contact parameters.
///
/// The hole's frame `entry` has its origin at the centre of the opening and
/// its z axis pointing out of the hole (insertion goes along −z). The walls
/// are `thickness` thick and `depth` deep, the clear opening is
/// `2 half_width` wide; objects are named `<name>_wall_px`, `_wall_nx`,
/// `_wall_py`, `_wall_ny` (by the side of the opening they stand on) and
/// `<name>_bottom`.
///
/// ```
/// use delayref::contact::hole;
/// use delayref::spatial::Se3;
/// let parts = hole("hole", &Se3::identity(), 0.012, 0.03, 0.01, 2e4);
/// assert_eq!(parts.len(), 5);
/// assert_eq!(parts[4].name, "hole_bottom");
/// ```
pub fn hole(
    name: &str,
    entry: &Se3,
    half_width: f64,
    depth: f64,
    thickness: f64,
    stiffness: f64,
) -> Vec<EnvObject> {
    let at = |x: f64, y: f64, z: f64| {
        entry.compose(&Se3::new(
            nalgebra::Matrix3::identity(),
            Vector3::new(x, y, z),
        ))
    };
    let (w, t, d) = (half_width, thickness, depth);
    let outer = w + t;
    let mut parts = vec![
        (
            "wall_px",
            at(w + 0.5 * t, 0.0, -0.5 * d),
            Vector3::new(0.5 * t, outer, 0.5 * d),
        ),
        (
            "wall_nx",
            at(-w - 0.5 * t, 0.0, -0.5 * d),
            Vector3::new(0.5 * t, outer, 0.5 * d),
        ),
        (
            "wall_py",
            at(0.0, w + 0.5 * t, -0.5 * d),
            Vector3::new(w, 0.5 * t, 0.5 * d),
        ),
        (
            "wall_ny",
            at(0.0, -w - 0.5 * t, -0.5 * d),
            Vector3::new(w, 0.5 * t, 0.5 * d),
        ),
    ]
    .into_iter()
    .map(|(suffix, pose, half)| {
        EnvObject::new(
            format!("{name}_{suffix}"),
            EnvShape::Box { half_extents: half },
            pose,
            stiffness,
        )
    })
    .collect::<Vec<_>>();
    parts.push(EnvObject::new(
        format!("{name}_bottom"),
        EnvShape::Box {
            half_extents: Vector3::new(outer, outer, 0.5 * t),
        },
        at(0.0, 0.0, -d - 0.5 * t),
        stiffness,
    ));
    parts
}
