//! Triangle meshes as the replay draws them: a triangle soup in the mesh's
//! own frame, scaled (read by [`delayref::contact::mesh`]).

use std::path::Path;

use nalgebra::Vector3;

/// A triangle soup: three vertices per triangle, `x y z` each, m.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleMesh {
    /// `9 × triangles` coordinates.
    pub positions: Vec<f32>,
}

impl TriangleMesh {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.positions.len() / 9
    }
}

pub use delayref::contact::mesh::MeshError;

/// Reads the STL, OBJ or Collada file at `path`, scaled per axis by
/// `scale`, as a triangle soup ([`delayref::contact::mesh::read_mesh`]).
pub fn read_triangles(path: &Path, scale: &Vector3<f64>) -> Result<TriangleMesh, MeshError> {
    let mesh = delayref::contact::mesh::read_mesh(path, scale)?;
    let mut positions = Vec::with_capacity(9 * mesh.triangles.len());
    for t in &mesh.triangles {
        for &i in t {
            positions.extend(mesh.vertices[i as usize].iter().map(|x| *x as f32));
        }
    }
    Ok(TriangleMesh { positions })
}
