//! Triangle meshes from STL, OBJ and Collada files (`mesh-loader`): the
//! workpieces of [`EnvShape::Mesh`](super::EnvShape::Mesh), the robot's
//! collision meshes, and the meshes the replay (the application crate's)
//! draws.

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
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be opened or read.
    #[error("mesh {path}: {kind}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why, as the operating system gave it.
        kind: std::io::ErrorKind,
    },
    /// Not an STL, OBJ or Collada file (by its extension).
    #[error("mesh {0}: only STL, OBJ and Collada (.dae) meshes are read")]
    Unsupported(PathBuf),
    /// A mesh file, and a library built without its `mesh` feature.
    #[error("mesh {0}: this build of delayref reads no mesh files (its `mesh` feature is off)")]
    NoMeshFeature(PathBuf),
    /// The file holds no triangle.
    #[error("mesh {0}: no triangles")]
    Empty(PathBuf),
    /// A Collada scene that the reader would place wrongly
    /// ([`ColladaLimit`]): refused rather than drawn or touched in the
    /// wrong place.
    #[error("mesh {path}: {limit}")]
    Collada {
        /// The file.
        path: PathBuf,
        /// What the reader cannot place.
        limit: ColladaLimit,
    },
    /// A vertex index or coordinate that is not usable, or a parse error.
    #[error("mesh {path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Collada scenes that mesh-loader 0.1.13 places wrongly. It composes a
/// node's transform before its parent's (the reverse of Collada's order)
/// and leaves a node's translation out of the `<unit>` scaling; a file
/// with either case is refused instead. ROS description packages' files
/// (Blender's and SolidWorks' exports in metres, one transform per
/// geometry) have neither.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ColladaLimit {
    /// A geometry under a translated node, in a file whose unit is not 1 m.
    #[error("a translated node in a file whose <unit> is {meter} m is not placed right by the reader; export in metres (unit 1)")]
    TranslationWithUnit {
        /// The file's `<unit meter>`.
        meter: f64,
    },
    /// A geometry under two nested nodes that both move it.
    #[error("nested node transforms are not composed right by the reader; apply the transforms (flatten the scene) before export")]
    NestedTransforms,
}

/// Reads the STL, OBJ or Collada (`.dae`) file at `path` (by extension),
/// scaled per axis by `scale` (a mesh in mm takes `0.001`). OBJ faces with
/// more than three corners are triangulated; every model of an OBJ file,
/// and every geometry a Collada scene instances (placed by its node
/// transforms and its `<unit>`), goes in one mesh.
pub fn read_mesh(path: &Path, scale: &Vector3<f64>) -> Result<IndexedMesh, MeshError> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("stl" | "obj" | "dae")) {
        return Err(MeshError::Unsupported(path.to_path_buf()));
    }
    let (raw, triangles) = files::read(path)?;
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
        let v = Vector3::new(
            f64::from(v[0]) * scale.x,
            f64::from(v[1]) * scale.y,
            f64::from(v[2]) * scale.z,
        );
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

/// Vertices (single precision, as all three formats' readers give them)
/// and triangles, as the file has them.
type Raw = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// The file reader: `mesh-loader` behind the `mesh` feature, and without
/// it a [`MeshError::NoMeshFeature`].
#[cfg(feature = "mesh")]
mod files {
    use super::{MeshError, Raw};
    use std::path::Path;

    /// Every mesh of the file, merged: one vertex list, one triangle list.
    pub(super) fn read(path: &Path) -> Result<Raw, MeshError> {
        let bytes = std::fs::read(path).map_err(|e| MeshError::Io {
            path: path.to_path_buf(),
            kind: e.kind(),
        })?;
        if bytes.is_empty() {
            return Err(MeshError::Invalid {
                path: path.to_path_buf(),
                reason: "the file is empty".into(),
            });
        }
        // A Collada or OBJ file may name others (materials, textures); the
        // geometry needs none, so the loader is given no file to read.
        let no_files = |p: &Path| -> std::io::Result<Vec<u8>> {
            Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{} is not read (only the geometry is)", p.display()),
            ))
        };
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("dae"))
        {
            super::collada::check(&bytes).map_err(|limit| MeshError::Collada {
                path: path.to_path_buf(),
                limit,
            })?;
        }
        // Each mesh of the file apart, merged by `weld` (mesh-loader
        // 0.1.13's own merge offsets a mesh's indices by the previous
        // mesh's last index, not its vertex count, and so scrambles the
        // triangles of every mesh after the first).
        let scene = mesh_loader::Loader::default()
            .merge_meshes(false)
            .load_from_slice_with_reader(&bytes, path, no_files)
            .map_err(|e| MeshError::Invalid {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
        Ok(weld(scene.meshes.iter().map(|m| (&m.vertices, &m.faces))))
    }

    /// One vertex per distinct position. The readers give a vertex per
    /// corner (STL has no indices, and OBJ's and Collada's pair positions
    /// with normals), which would leave every edge open; corners at the
    /// same position (equal as numbers: −0 is 0) become one vertex. A
    /// triangle with two corners at one position is dropped, as assimp's
    /// `FindDegenerates` drops it. An index past its mesh's vertices is
    /// kept past the end, for the caller to report.
    fn weld<'a>(meshes: impl Iterator<Item = (&'a Vec<[f32; 3]>, &'a Vec<[u32; 3]>)>) -> Raw {
        let mut index = std::collections::HashMap::<[u32; 3], u32>::new();
        let (mut vertices, mut tris) = (Vec::new(), Vec::new());
        for (corners, faces) in meshes {
            let ids: Vec<u32> = corners
                .iter()
                .map(|v| {
                    *index
                        .entry(v.map(|x| (x + 0.0).to_bits()))
                        .or_insert_with(|| {
                            vertices.push(*v);
                            vertices.len() as u32 - 1
                        })
                })
                .collect();
            for f in faces {
                let t = f.map(|i| ids.get(i as usize).copied().unwrap_or(u32::MAX));
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] || t.contains(&u32::MAX) {
                    tris.push(t);
                }
            }
        }
        (vertices, tris)
    }
}

/// The Collada scenes [`ColladaLimit`] refuses, found by reading the
/// scene's nodes (roxmltree, mesh-loader's own XML reader). A file that is
/// not XML passes, for the reader to refuse with its own error.
#[cfg(feature = "mesh")]
mod collada {
    use super::ColladaLimit;

    pub(super) fn check(bytes: &[u8]) -> Result<(), ColladaLimit> {
        let Ok(text) = std::str::from_utf8(bytes) else {
            return Ok(());
        };
        let Ok(doc) = roxmltree::Document::parse(text) else {
            return Ok(());
        };
        let meter = doc
            .descendants()
            .find(|n| n.has_tag_name("unit") && n.parent().is_some_and(|p| p.has_tag_name("asset")))
            .and_then(|n| n.attribute("meter")?.trim().parse::<f64>().ok())
            .unwrap_or(1.0);
        for g in doc
            .descendants()
            .filter(|n| n.has_tag_name("instance_geometry"))
        {
            let nodes = g.ancestors().filter(|n| n.has_tag_name("node"));
            let (mut moved, mut translated) = (0, false);
            for node in nodes {
                let (moves, translates) = transform_of(node);
                moved += usize::from(moves);
                translated |= translates;
            }
            if moved > 1 {
                return Err(ColladaLimit::NestedTransforms);
            }
            if translated && meter != 1.0 {
                return Err(ColladaLimit::TranslationWithUnit { meter });
            }
        }
        Ok(())
    }

    /// Whether a node's own transform elements move anything, and whether
    /// they translate.
    fn transform_of(node: roxmltree::Node<'_, '_>) -> (bool, bool) {
        let (mut moves, mut translates) = (false, false);
        for t in node.children().filter(|c| c.is_element()) {
            let values: Vec<f64> = t
                .text()
                .unwrap_or("")
                .split_whitespace()
                .filter_map(|v| v.parse().ok())
                .collect();
            let (m, tr) = match t.tag_name().name() {
                "matrix" if values.len() == 16 => {
                    let identity = (0..16).all(|i| {
                        let e = if i % 5 == 0 { 1.0 } else { 0.0 };
                        (values[i] - e).abs() < 1e-12
                    });
                    let tr = [3, 7, 11].iter().any(|&i| values[i] != 0.0);
                    (!identity, tr)
                }
                "translate" => {
                    let tr = values.iter().any(|v| *v != 0.0);
                    (tr, tr)
                }
                "rotate" => (values.get(3).is_some_and(|a| *a != 0.0), false),
                "scale" => (values.iter().any(|v| *v != 1.0), false),
                "lookat" | "skew" | "matrix" => (true, true),
                _ => (false, false),
            };
            moves |= m;
            translates |= tr;
        }
        (moves, translates)
    }
}

#[cfg(not(feature = "mesh"))]
mod files {
    use super::{MeshError, Raw};
    use std::path::Path;

    pub(super) fn read(path: &Path) -> Result<Raw, MeshError> {
        Err(MeshError::NoMeshFeature(path.to_path_buf()))
    }
}
