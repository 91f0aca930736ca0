//! The one boundary between this crate's nalgebra types and parry's glam
//! types. Nothing else in the crate touches glam.

use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Mat3, Pose, Rot3, Vector};
use parry3d_f64::shape::{SharedShape, TriMesh, TriMeshFlags};

use crate::spatial::Se3;

/// nalgebra → parry pose.
#[inline]
pub(crate) fn to_pose(x: &Se3) -> Pose {
    let r = &x.rotation;
    let m = Mat3::from_cols(
        Vector::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
        Vector::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
        Vector::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
    );
    Pose::from_parts(to_vector(&x.translation), Rot3::from_mat3(&m).normalize())
}

/// nalgebra → parry vector.
#[inline]
pub(crate) fn to_vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// parry → nalgebra vector.
#[inline]
pub(crate) fn from_vector(v: &Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// A rotation taking parry's y-axis cylinders to URDF's z-axis ones.
#[inline]
pub(crate) fn z_from_y() -> Matrix3<f64> {
    // Rx(+90°): y → z.
    Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)
}

/// A mesh as parry's `TriMesh` (duplicate vertices merged, internal edges
/// fixed; oriented, with pseudo-normals, when it bounds a solid). An empty
/// mesh (refused by the object's validation) gives a degenerate ball.
pub(crate) fn to_trimesh(mesh: &super::mesh::IndexedMesh, solid: bool) -> SharedShape {
    let vertices = mesh.vertices.iter().map(to_vector).collect();
    let mut flags = TriMeshFlags::FIX_INTERNAL_EDGES;
    if solid {
        flags |= TriMeshFlags::ORIENTED;
    }
    match TriMesh::with_flags(vertices, mesh.triangles.clone(), flags) {
        Ok(t) => SharedShape::new(t),
        Err(_) => SharedShape::new(parry3d_f64::shape::Ball::new(0.0)),
    }
}

/// A robot link's mesh as the convex hull of its vertices (parry's
/// `ConvexPolyhedron`), scaled; None when the vertices span no volume.
/// The hull, not the triangles: a link is a solid, and a hull has an
/// inside, so a penetration has a depth and a normal; a triangle soup
/// has neither. It over-covers a link's concave parts, as MuJoCo's mesh
/// geoms do.
pub(crate) fn to_convex_hull(mesh: &super::mesh::IndexedMesh) -> Option<SharedShape> {
    let points: Vec<_> = mesh.vertices.iter().map(to_vector).collect();
    let hull = SharedShape::convex_hull(&points)?;
    // Coplanar points give parry a hull of zero volume: no inside.
    let (lo, hi) = mesh.bounds();
    let volume = hull.mass_properties(1.0).mass();
    (volume > 1e-9 * (hi - lo).norm().powi(3)).then_some(hull)
}

/// One penetrating point of a contact manifold, in world coordinates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ManifoldPoint {
    /// The point on the robot's shape, m.
    pub point: Vector3<f64>,
    /// Unit normal from the object into the robot.
    pub normal: Vector3<f64>,
    /// Penetration depth, m (> 0).
    pub depth: f64,
}

/// A pair's parry contact manifolds (one for two convex shapes, one per
/// touched triangle against a mesh), kept between evaluations so that
/// their buffers are reused.
///
/// Convex pairs are recomputed from the current poses alone: parry's
/// manifold update would otherwise carry the previous points over when the
/// poses moved by less than 1° and 1 mm, so the result would depend on the
/// history (and on the integrator's stages).
#[derive(Clone, Default)]
pub(crate) struct Manifolds {
    manifolds: Vec<parry3d_f64::query::ContactManifold<(), ()>>,
    workspace: Option<parry3d_f64::query::ContactManifoldsWorkspace>,
    /// The poses of the last computation (object first).
    poses: Option<(Pose, Pose)>,
    scratch: Scratch,
}

/// GJK's simplex and EPA's buffers, reused (parry's own convex–convex
/// manifold builds a new EPA, and so allocates, at every call), and the
/// last normal, GJK's first search direction.
#[derive(Default)]
struct Scratch {
    simplex: Option<parry3d_f64::query::gjk::VoronoiSimplex>,
    epa: parry3d_f64::query::epa::EPA,
    direction: Option<Vector>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Self {
            direction: self.direction,
            ..Self::default()
        }
    }
}

/// The edge radius of a robot cylinder against a convex object, m: a
/// quarter of its half length or a tenth of its radius, at most 2 mm (a
/// 5 cm pad 1 cm thick: 1.25 mm; a 12 mm peg: 0.6 mm).
fn edge_radius(c: &parry3d_f64::shape::Cylinder) -> f64 {
    (0.25 * c.half_height).min(0.1 * c.radius).min(2e-3)
}

impl Manifolds {
    /// Computes the manifolds of `object` at `object_pose` (shape 1)
    /// against `robot` at `robot_pose` (shape 2), with no prediction
    /// distance. `false`: parry does not support this pair.
    pub(crate) fn compute(
        &mut self,
        object_pose: &Pose,
        object: &dyn parry3d_f64::shape::Shape,
        robot_pose: &Pose,
        robot: &dyn parry3d_f64::shape::Shape,
    ) -> bool {
        use parry3d_f64::query::{
            ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher,
        };
        let pos12 = object_pose.inv_mul(robot_pose);
        self.poses = Some((*object_pose, *robot_pose));
        if object.as_composite_shape().is_some() {
            let ok = DefaultQueryDispatcher
                .contact_manifolds(
                    &pos12,
                    object,
                    robot,
                    0.0,
                    &mut self.manifolds,
                    &mut self.workspace,
                )
                .is_ok();
            self.manifolds.iter_mut().for_each(clip_points_only);
            return ok;
        }
        if self.manifolds.is_empty() {
            self.manifolds.push(ContactManifold::new());
        }
        self.manifolds.truncate(1);
        let m = &mut self.manifolds[0];
        m.points.clear();
        m.local_n1 = Vector::ZERO;
        m.local_n2 = Vector::ZERO;
        let ok = match (robot.as_cylinder(), object.as_polygonal_feature_map()) {
            (Some(pad), Some((pfm, 0.0))) if object.as_halfspace().is_none() => {
                pad_manifold(&pos12, pfm, pad, &mut self.scratch, m);
                true
            }
            _ => DefaultQueryDispatcher
                .contact_manifold_convex_convex(&pos12, object, robot, None, None, 0.0, m)
                .is_ok(),
        };
        clip_points_only(m);
        ok
    }

    /// The penetrating points of the last [`compute`](Self::compute).
    pub(crate) fn points(&self) -> impl Iterator<Item = ManifoldPoint> + '_ {
        let (object_pose, robot_pose) = self.poses.unwrap_or((Pose::IDENTITY, Pose::IDENTITY));
        self.manifolds.iter().flat_map(move |m| {
            let pose1 = m.subshape_pos1().map_or(object_pose, |p| object_pose * *p);
            let pose2 = m.subshape_pos2().map_or(robot_pose, |p| robot_pose * *p);
            let normal = from_vector(&(pose1.rotation * m.local_n1));
            m.points
                .iter()
                .filter(|p| p.dist < 0.0)
                .map(move |p| ManifoldPoint {
                    point: from_vector(&pose2.transform_point(p.local_p2)),
                    normal,
                    depth: -p.dist,
                })
        })
    }
}

/// Points closer than this (m) are one point.
const SAME_POINT: f64 = 1e-9;

/// Keeps the points of parry's feature clipping, each once. Parry adds
/// the GJK deepest point to every 3-D manifold and can give a clipped
/// point twice (a face clipped against an edge, and the edge against the
/// face); for a solver that only needs the manifold to span the contact
/// this is harmless, but a penalty law that shares the stiffness over the
/// points would weigh them wrongly. The deepest point stays only when the
/// clipping gave nothing. Reuses the buffer (no allocation).
fn clip_points_only(m: &mut parry3d_f64::query::ContactManifold<(), ()>) {
    use parry3d_f64::shape::PackedFeatureId;
    let unknown = |p: &parry3d_f64::query::TrackedContact<()>| {
        p.fid1 == PackedFeatureId::UNKNOWN && p.fid2 == PackedFeatureId::UNKNOWN
    };
    if m.points.iter().any(|p| !unknown(p)) {
        m.points.retain(|p| !unknown(p));
    }
    let mut i = 1;
    while i < m.points.len() {
        let p = m.points[i].local_p2;
        if m.points[..i]
            .iter()
            .any(|q| (q.local_p2 - p).length_squared() < SAME_POINT * SAME_POINT)
        {
            m.points.remove(i);
        } else {
            i += 1;
        }
    }
}

/// The manifold of a convex object (shape 1, with no rounded border)
/// against a robot cylinder (shape 2: a pad or a peg), as parry's
/// polygonal-feature clipping does it, with one difference: the cylinder's
/// cap, which parry approximates by a square with a vertex at a hinted
/// azimuth, is oriented with a vertex along the object's contact edge when
/// the object touches with an edge (a cylinder's side: the chord a flat pad
/// lies along). The square is then symmetric about that chord's
/// perpendicular, so the clipped chord is centred on the pad's axis
/// whatever the pad's roll. With parry's own hint (the GJK point, which may
/// lie anywhere on the chord), rolling a 5 cm pad 1° on a 0.15 m cylinder
/// moved the pressure centre 1.7 mm along the chord, a spurious moment that
/// tilted the bundled pad by 0.8° at rest.
fn pad_manifold(
    pos12: &Pose,
    object: &dyn parry3d_f64::shape::PolygonalFeatureMap,
    pad: &parry3d_f64::shape::Cylinder,
    scratch: &mut Scratch,
    manifold: &mut parry3d_f64::query::ContactManifold<(), ()>,
) {
    use parry3d_f64::query::gjk::{self, CsoPoint, GJKResult, VoronoiSimplex};
    use parry3d_f64::shape::{PolygonalFeature, PolygonalFeatureMap};
    // The core: the cylinder shrunk by its edge radius ρ. The tool is the
    // core's Minkowski sum with a ball of radius ρ: the same face and side,
    // its rim rounded by ρ. While the penetration is below ρ the cores do
    // not meet, and GJK alone gives their closest points (no EPA).
    let rho = edge_radius(pad);
    let core = parry3d_f64::shape::Cylinder::new(pad.half_height - rho, pad.radius - rho);
    let dir = scratch
        .direction
        .or_else(|| pos12.translation.try_normalize())
        .unwrap_or(Vector::X);
    let simplex = scratch.simplex.get_or_insert_with(VoronoiSimplex::new);
    simplex.reset(CsoPoint::from_shapes(pos12, object, &core, dir));
    let mut result = gjk::closest_points(pos12, object, &core, rho, true, simplex);
    if result == GJKResult::Intersection {
        result = match scratch.epa.closest_points(pos12, object, &core, simplex) {
            Some((p1, p2, n)) => GJKResult::ClosestPoints(p1, p2, n),
            None => GJKResult::NoIntersection(Vector::X),
        };
    }
    let GJKResult::ClosestPoints(p1, p2_1, n1) = result else {
        scratch.direction = None;
        return;
    };
    scratch.direction = Some(n1);
    let n2 = pos12.rotation.inverse() * -n1;
    let mut feature1 = PolygonalFeature::default();
    let mut feature2 = PolygonalFeature::default();
    object.local_support_feature_toward(n1, p1, &mut feature1);
    let hint = if feature1.num_vertices == 2 {
        // The edge's direction in the pad's frame, as an azimuth on its cap.
        pos12.rotation.inverse() * (feature1.vertices[1] - feature1.vertices[0])
    } else {
        pos12.inverse_transform_point(p2_1)
    };
    core.local_support_feature_toward(n2, hint, &mut feature2);
    PolygonalFeature::contacts(
        pos12,
        &pos12.inverse(),
        n1,
        n2,
        &feature1,
        &feature2,
        manifold,
        false,
    );
    if manifold.points.is_empty() {
        manifold
            .points
            .push(parry3d_f64::query::TrackedContact::new(
                p1,
                pos12.inverse_transform_point(p2_1),
                parry3d_f64::shape::PackedFeatureId::UNKNOWN,
                parry3d_f64::shape::PackedFeatureId::UNKNOWN,
                (p2_1 - p1).dot(n1),
            ));
    }
    // From the core's surface out to the tool's.
    for p in &mut manifold.points {
        p.local_p2 += n2 * rho;
        p.dist -= rho;
    }
    manifold.local_n1 = n1;
    manifold.local_n2 = n2;
}

/// The distance along the unit `direction` from `from` to the first hit on
/// `shape` at `pose` (world), within `max` m; `None` if the ray misses.
pub(crate) fn cast_ray(
    shape: &dyn parry3d_f64::shape::Shape,
    pose: &Se3,
    from: &Vector3<f64>,
    direction: &Vector3<f64>,
    max: f64,
) -> Option<f64> {
    let ray = parry3d_f64::query::Ray::new(to_vector(from), to_vector(direction));
    shape.cast_ray(&to_pose(pose), &ray, max, true)
}
