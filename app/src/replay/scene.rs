//! What the page draws, as the JSON the viewer reads: the robot's shapes,
//! the environment, the planned path, and per run the frames
//! ([`super::frames`]).

use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;

use super::encode::{floats, quaternion};
use super::mesh;
use delayref::contact::{EnvObject, EnvShape};
use delayref::model::{FrameId, Geometry, GeometryObject, Model};
use delayref::spatial::Se3;

/// The whole scene.
#[derive(Serialize)]
pub(super) struct Scene {
    pub title: String,
    /// The robot's shapes ([`robot`]), in the order of the frames' poses.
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
/// `mesh` (index into [`Scene::meshes`]), `segment` (a bone of the
/// kinematic skeleton: radius and length along z) or `placeholder` (a mesh
/// that could not be read).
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

/// The robot as drawn: its shapes, each with the frame that carries it
/// and its placement there (`frame_from_shape`, constant), the meshes they
/// draw, and a warning per mesh not found or not readable.
pub(super) struct Robot {
    pub shapes: Vec<Shape>,
    pub parts: Vec<(FrameId, Se3)>,
    pub meshes: Vec<Mesh>,
    pub warnings: Vec<String>,
}

/// The skeleton's bones' radius, m.
const BONE_RADIUS: f64 = 0.006;

/// What the page draws of `model`. Each link draws its `<visual>`s where
/// it has one that was found, and else its `<collision>` shapes; the tool
/// frame `tool` draws its collision shapes too (what touches, a scenario's
/// `[tool]` among them). When a mesh is missing, the kinematic skeleton is
/// drawn as well: one bone from each joint to each of its children.
pub(super) fn robot(model: &Model, tool: FrameId) -> Robot {
    let mut robot = Robot {
        shapes: Vec::new(),
        parts: Vec::new(),
        meshes: Vec::new(),
        warnings: model.unresolved_meshes().map(|w| w.to_string()).collect(),
    };
    let found = |o: &&GeometryObject| !matches!(o.geometry, Geometry::Mesh { path: None, .. });
    for (f, frame) in model.frames().iter().enumerate() {
        let id = FrameId(f);
        let visuals: Vec<_> = model
            .visuals()
            .iter()
            .filter(|o| o.frame == id)
            .filter(found)
            .collect();
        let collisions = model
            .collisions()
            .iter()
            .filter(|o| o.frame == id)
            .filter(found);
        let draw_collisions = visuals.is_empty() || id == tool;
        for o in visuals
            .into_iter()
            .chain(collisions.filter(|_| draw_collisions))
        {
            let shape = robot.shape(o);
            robot.shapes.push(shape);
            robot
                .parts
                .push((id, frame.placement.inverse().compose(&o.placement)));
        }
    }
    if model.unresolved_meshes().next().is_some() {
        robot.skeleton(model);
    }
    robot
}

impl Robot {
    /// One geometry as a shape; a mesh file read now (a placeholder, with a
    /// warning, when it cannot be).
    fn shape(&mut self, o: &GeometryObject) -> Shape {
        let link = o.link.clone();
        let (kind, size, mesh) = match &o.geometry {
            Geometry::Box { half_extents } => ("box", half_extents.as_slice().to_vec(), None),
            Geometry::Sphere { radius } => ("sphere", vec![*radius], None),
            Geometry::Cylinder { radius, length } => ("cylinder", vec![*radius, *length], None),
            Geometry::Capsule { radius, length } => ("capsule", vec![*radius, *length], None),
            Geometry::Mesh { path, scale, .. } => {
                match path.as_deref().map(|p| mesh::read_triangles(p, scale)) {
                    Some(Ok(m)) => {
                        self.meshes.push(Mesh {
                            positions: floats(m.positions.iter().map(|x| f64::from(*x))),
                            triangles: m.triangles(),
                        });
                        ("mesh", Vec::new(), Some(self.meshes.len() - 1))
                    }
                    Some(Err(e)) => {
                        self.warnings
                            .push(format!("link '{link}': {e}; drawn as a placeholder"));
                        ("placeholder", Vec::new(), None)
                    }
                    None => ("placeholder", Vec::new(), None),
                }
            }
        };
        Shape {
            link,
            kind,
            size,
            mesh,
        }
    }

    /// A bone from every joint's origin to each child joint's, and to each
    /// frame away from it (a link merged over a fixed joint, a flange),
    /// carried by the joint's first frame.
    fn skeleton(&mut self, model: &Model) {
        let carrier = |joint: usize| model.frames().iter().position(|fr| fr.joint == joint);
        let joints = model.joints().iter().skip(1);
        let to_joints = joints.map(|j| (j.parent, j.placement.translation, j.name.as_str()));
        let to_frames = model
            .frames()
            .iter()
            .map(|f| (f.joint, f.placement.translation, f.name.as_str()));
        for (parent, to, name) in to_joints.chain(to_frames) {
            let Some(f) = carrier(parent) else {
                continue;
            };
            let length = to.norm();
            if length < 1e-6 {
                continue;
            }
            // z along the bone, centred on it.
            let rotation =
                UnitQuaternion::rotation_between(&Vector3::z(), &to).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                });
            let bone = Se3::new(*rotation.to_rotation_matrix().matrix(), 0.5 * to);
            self.shapes.push(Shape {
                link: format!("bone:{name}"),
                kind: "segment",
                size: vec![BONE_RADIUS, length],
                mesh: None,
            });
            let frame = &model.frames()[f];
            self.parts
                .push((FrameId(f), frame.placement.inverse().compose(&bone)));
        }
    }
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
