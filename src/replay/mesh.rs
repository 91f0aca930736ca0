//! Triangle meshes from STL files (binary or ASCII, with `stl_io`), as the
//! replay draws them: a triangle soup in the mesh's own frame, scaled.

use std::path::{Path, PathBuf};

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

/// Why a mesh could not be read. Each names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("mesh {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not an STL file (only STL is read so far).
    #[error("mesh {0}: only STL meshes are read")]
    Unsupported(PathBuf),
    /// The file holds no triangle.
    #[error("mesh {0}: no triangles")]
    Empty(PathBuf),
    /// A vertex index or coordinate that is not usable.
    #[error("mesh {path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Reads the STL file at `path`, scaled per axis by `scale`.
pub fn read_stl(path: &Path, scale: &Vector3<f64>) -> Result<TriangleMesh, MeshError> {
    let is_stl = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("stl"));
    if !is_stl {
        return Err(MeshError::Unsupported(path.to_path_buf()));
    }
    let io = |source| MeshError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mesh = stl_io::read_stl(&mut file).map_err(io)?;
    if mesh.faces.is_empty() {
        return Err(MeshError::Empty(path.to_path_buf()));
    }
    let mut positions = Vec::with_capacity(9 * mesh.faces.len());
    for face in &mesh.faces {
        for &i in &face.vertices {
            let v = mesh.vertices.get(i).ok_or_else(|| MeshError::Invalid {
                path: path.to_path_buf(),
                reason: format!("vertex index {i} of {}", mesh.vertices.len()),
            })?;
            for (axis, x) in v.0.iter().enumerate() {
                let x = f64::from(*x) * scale[axis];
                if !x.is_finite() {
                    return Err(MeshError::Invalid {
                        path: path.to_path_buf(),
                        reason: "a coordinate is not finite".into(),
                    });
                }
                positions.push(x as f32);
            }
        }
    }
    Ok(TriangleMesh { positions })
}
