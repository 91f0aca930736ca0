//! Triangle meshes from STL (`stl_io`) and OBJ (`tobj`) files: the
//! workpieces of [`EnvShape::Mesh`](super::EnvShape::Mesh), and the robot
//! meshes the replay (the application crate's) draws.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

/// An indexed triangle mesh, m, in the mesh's own frame (scaled).
#[derive(Clone, Debug, PartialEq)]
pub struct IndexedMesh {
    /// Vertex positions, m.
    pub vertices: Vec<Vector3<f64>>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl IndexedMesh {
    /// Edges not shared by exactly two triangles (0: a closed surface).
    pub fn open_edges(&self) -> usize {
        let mut uses = std::collections::HashMap::<(u32, u32), u32>::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *uses.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        uses.values().filter(|n| **n != 2).count()
    }

    /// The smallest and largest corner of its bounding box, m.
    pub fn bounds(&self) -> (Vector3<f64>, Vector3<f64>) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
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
    /// Neither an STL nor an OBJ file (by its extension).
    #[error("mesh {0}: only STL and OBJ meshes are read")]
    Unsupported(PathBuf),
    /// An STL or OBJ file, and a library built without its `mesh` feature.
    #[error("mesh {0}: this build of delayref reads no mesh files (its `mesh` feature is off)")]
    NoMeshFeature(PathBuf),
    /// The file holds no triangle.
    #[error("mesh {0}: no triangles")]
    Empty(PathBuf),
    /// A vertex index or coordinate that is not usable, or a parse error.
    #[error("mesh {path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Reads the STL or OBJ file at `path` (by extension), scaled per axis by
/// `scale` (a mesh in mm takes `0.001`). OBJ faces with more than three
/// corners are triangulated; every OBJ model of the file goes in one mesh.
pub fn read_mesh(path: &Path, scale: &Vector3<f64>) -> Result<IndexedMesh, MeshError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let (raw, triangles) = match ext.as_deref() {
        Some("stl") => files::stl(path)?,
        Some("obj") => files::obj(path)?,
        _ => return Err(MeshError::Unsupported(path.to_path_buf())),
    };
    let invalid = |reason: String| MeshError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    if triangles.is_empty() {
        return Err(MeshError::Empty(path.to_path_buf()));
    }
    let n = raw.len() as u32;
    if let Some(t) = triangles.iter().find(|t| t.iter().any(|i| *i >= n)) {
        return Err(invalid(format!("triangle {t:?} indexes past {n} vertices")));
    }
    let mut vertices = Vec::with_capacity(raw.len());
    for v in raw {
        let v = Vector3::new(v[0] * scale.x, v[1] * scale.y, v[2] * scale.z);
        if !v.iter().all(|x| x.is_finite()) {
            return Err(invalid("a coordinate is not finite".into()));
        }
        vertices.push(v);
    }
    Ok(IndexedMesh {
        vertices,
        triangles,
    })
}

/// The two file readers: `stl_io` and `tobj` behind the `mesh` feature,
/// and without it a [`MeshError::NoMeshFeature`].
/// Vertices and triangles, as the file has them.
type Raw = (Vec<[f64; 3]>, Vec<[u32; 3]>);

#[cfg(feature = "mesh")]
mod files {
    use super::{MeshError, Raw};
    use std::path::Path;

    pub(super) fn stl(path: &Path) -> Result<Raw, MeshError> {
        let io = |source| MeshError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = std::fs::File::open(path).map_err(io)?;
        let mesh = stl_io::read_stl(&mut file).map_err(io)?;
        let vertices = mesh.vertices.iter().map(|v| v.0.map(f64::from)).collect();
        let mut tris = Vec::with_capacity(mesh.faces.len());
        for face in &mesh.faces {
            let [a, b, c] = face.vertices;
            tris.push([a as u32, b as u32, c as u32]);
        }
        Ok((vertices, tris))
    }

    pub(super) fn obj(path: &Path) -> Result<Raw, MeshError> {
        if !path.is_file() {
            return Err(MeshError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            });
        }
        let options = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ..Default::default()
        };
        let (models, _) = tobj::load_obj(path, &options).map_err(|e| MeshError::Invalid {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let mut vertices = Vec::new();
        let mut tris = Vec::new();
        for m in &models {
            let base = vertices.len() as u32;
            for p in m.mesh.positions.chunks_exact(3) {
                vertices.push([p[0], p[1], p[2]]);
            }
            for t in m.mesh.indices.chunks_exact(3) {
                tris.push([base + t[0], base + t[1], base + t[2]]);
            }
        }
        Ok((vertices, tris))
    }
}

#[cfg(not(feature = "mesh"))]
mod files {
    use super::{MeshError, Raw};
    use std::path::Path;

    pub(super) fn stl(path: &Path) -> Result<Raw, MeshError> {
        Err(MeshError::NoMeshFeature(path.to_path_buf()))
    }

    pub(super) fn obj(path: &Path) -> Result<Raw, MeshError> {
        Err(MeshError::NoMeshFeature(path.to_path_buf()))
    }
}
