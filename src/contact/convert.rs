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
