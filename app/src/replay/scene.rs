//! What the page draws, as the JSON the viewer reads: the robot's shapes,
//! the environment, the planned path, and per run the frames
//! ([`super::frames`]).

use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use super::encode::{floats, quaternion};
use super::mesh;
use delayref::contact::{EnvObject, EnvShape};
use delayref::model::{Geometry, Model};
use delayref::spatial::Se3;

/// The whole scene.
#[derive(Serialize)]
pub(super) struct Scene {
    pub title: String,
    /// One per collision object of the model, in the model's order (the
    /// frames' poses follow it).
    pub shapes: Vec<Shape>,
    pub meshes: Vec<Mesh>,
    pub objects: Vec<Object>,
    /// `g(l)` sampled, base64 f32 `x y z`.
    pub planned: String,
    /// Side of the square a plane is drawn as, m.
    pub extent: f64,
    /// Force arrow length per newton, m/N.
    pub newton: f64,
    pub warnings: Vec<String>,
    pub runs: Vec<super::frames::RunFrames>,
}

/// A robot shape in its own frame: `kind` is `box` (half extents),
/// `sphere` (radius), `cylinder` and `capsule` (radius, length along z),
/// `mesh` (index into [`Scene::meshes`]) or `placeholder`.
#[derive(Serialize)]
pub(super) struct Shape {
    pub link: String,
    pub kind: &'static str,
    pub size: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh: Option<usize>,
}

#[derive(Serialize)]
pub(super) struct Mesh {
    /// base64 f32, 9 per triangle.
    pub positions: String,
    pub triangles: usize,
}

/// An environment object as drawn: `plane` (a square of side
/// [`Scene::extent`] whose +z is the outward normal, centred under the
/// task), `box`, `sphere`, `cylinder`, `bore` (radius, depth, chamfer,
/// outer radius) or `mesh` (index into [`Scene::meshes`]; a mesh of more
/// than [`MAX_DRAWN_TRIANGLES`] is drawn as its bounding box), with
/// `world_from_object`.
#[derive(Serialize)]
pub(super) struct Object {
    pub name: String,
    pub kind: &'static str,
    pub size: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mesh: Option<usize>,
    pub position: [f64; 3],
    /// `(x, y, z, w)`.
    pub quaternion: [f64; 4],
    /// `[start, end)` when the object exists only then, s.
    pub active: Option<[f64; 2]>,
}

/// The model's collision shapes, the meshes they name, and a warning for
/// every mesh that is missing or unreadable (drawn as a placeholder).
pub(super) fn shapes(model: &Model) -> (Vec<Shape>, Vec<Mesh>, Vec<String>) {
    let (mut shapes, mut meshes, mut warnings) = (Vec::new(), Vec::new(), Vec::new());
    for c in model.collisions() {
        let link = c.link.clone();
        let (kind, size, mesh) = match &c.geometry {
            Geometry::Box { half_extents } => ("box", half_extents.as_slice().to_vec(), None),
            Geometry::Sphere { radius } => ("sphere", vec![*radius], None),
            Geometry::Cylinder { radius, length } => ("cylinder", vec![*radius, *length], None),
            Geometry::Capsule { radius, length } => ("capsule", vec![*radius, *length], None),
            Geometry::Mesh {
                filename,
                path,
                scale,
            } => match path.as_deref().map(|p| mesh::read_stl(p, scale)) {
                Some(Ok(m)) => {
                    meshes.push(Mesh {
                        positions: floats(m.positions.iter().map(|x| f64::from(*x))),
                        triangles: m.triangles(),
                    });
                    ("mesh", Vec::new(), Some(meshes.len() - 1))
                }
                Some(Err(e)) => {
                    warnings.push(format!("link '{link}': {e}; drawn as a placeholder"));
                    ("placeholder", Vec::new(), None)
                }
                None => {
                    warnings.push(format!(
                        "link '{link}': mesh '{filename}' not found; drawn as a placeholder"
                    ));
                    ("placeholder", Vec::new(), None)
                }
            },
        };
        shapes.push(Shape {
            link,
            kind,
            size,
            mesh,
        });
    }
    (shapes, meshes, warnings)
}

/// The most triangles a workpiece mesh is drawn with (36 bytes each in the
/// page, before base64): 2·10⁵ keep a page under 10 MB.
pub(super) const MAX_DRAWN_TRIANGLES: usize = 200_000;

/// The environment objects; a plane's square is centred on the projection
/// of `centre` (the task's middle) onto it. Mesh workpieces are added to
/// `meshes`.
pub(super) fn objects(
    objects: &[EnvObject],
    centre: &Vector3<f64>,
    meshes: &mut Vec<Mesh>,
) -> Vec<Object> {
    objects
        .iter()
        .map(|o| {
            let mut drawn = None;
            let (kind, size, pose) = match &o.shape {
                EnvShape::Plane { normal } => {
                    let n = o.pose.rotation * normal.normalize();
                    let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &n)
                        .unwrap_or_else(|| {
                            UnitQuaternion::from_axis_angle(
                                &Vector3::x_axis(),
                                std::f64::consts::PI,
                            )
                        });
                    let p = centre - n * n.dot(&(centre - o.pose.translation));
                    let pose = Se3::new(*rotation.to_rotation_matrix().matrix(), p);
                    ("plane", Vec::new(), pose)
                }
                EnvShape::Box { half_extents } => ("box", half_extents.as_slice().to_vec(), o.pose),
                EnvShape::Sphere { radius } => ("sphere", vec![*radius], o.pose),
                EnvShape::Cylinder { radius, length } => {
                    ("cylinder", vec![*radius, *length], o.pose)
                }
                EnvShape::Mesh { mesh, .. } if mesh.triangles.len() <= MAX_DRAWN_TRIANGLES => {
                    let positions = mesh.triangles.iter().flat_map(|t| {
                        t.iter()
                            .flat_map(|&i| mesh.vertices[i as usize].iter().copied())
                    });
                    meshes.push(Mesh {
                        positions: floats(positions),
                        triangles: mesh.triangles.len(),
                    });
                    drawn = Some(meshes.len() - 1);
                    ("mesh", Vec::new(), o.pose)
                }
                EnvShape::Mesh { mesh, .. } => {
                    // Too large for the page: its bounding box.
                    let (lo, hi) = mesh.bounds();
                    let centre = o.pose.transform_point(&((lo + hi) / 2.0));
                    let half = ((hi - lo) / 2.0).as_slice().to_vec();
                    ("box", half, Se3::new(o.pose.rotation, centre))
                }
                EnvShape::Bore(b) => (
                    "bore",
                    vec![b.radius, b.depth, b.chamfer, b.outer_radius],
                    o.pose,
                ),
            };
            Object {
                name: o.name.clone(),
                kind,
                size,
                mesh: drawn,
                position: pose.translation.into(),
                quaternion: quaternion(&pose),
                active: o.active.map(|(a, b)| [a, b]),
            }
        })
        .collect()
}
