//! `[tool]`: the end-effector a user mounts at `[robot] tool`, resolved
//! once ([`Scenario::tool`]) and mounted on a model (the controller's, and
//! a plant's own URDF alike). Another engine (`delayref.mujoco`) builds
//! its plant from the same resolved tool, so the defaults and checks live
//! here only.

use nalgebra::{Matrix3, Vector3};

use super::spec::ToolShapeSpec;
use super::{Bound, Rule, Scenario, ScenarioError};
use crate::model::{FrameId, Geometry, Model};
use crate::spatial::Se3;

/// `[tool]` resolved: its defaults applied and its values checked. Every
/// pose and vector is in the robot's tool frame (`robot.tool`).
#[derive(Clone, Debug, PartialEq)]
pub struct MountedTool {
    /// The frame it is mounted at (`robot.tool`).
    pub frame: String,
    /// The shape's frame in the tool frame (`tool.position`, `tool.rpy`).
    pub placement: Se3,
    /// The shape (a disc is a short cylinder along the shape's z).
    pub geometry: Geometry,
    /// Mass, kg (0: none).
    pub mass: f64,
    /// Centre of mass, m.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, in the tool frame's
    /// axes, kg·m² (the principal moments `tool.inertia` turned by
    /// `tool.rpy`).
    pub inertia: Matrix3<f64>,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl Scenario {
    /// `[tool]` resolved and checked (`None` without the table).
    pub fn tool(&self) -> Result<Option<MountedTool>, ScenarioError> {
        let Some(t) = &self.spec.tool else {
            return Ok(None);
        };
        let err = |field: &str, reason: Rule| self.field_error(format!("tool.{field}"), reason);
        // Each size by its own name: `tool.shape.radius`, `tool.shape.size[1]`.
        let sizes: Vec<(String, f64)> = match &t.shape {
            ToolShapeSpec::Sphere { radius } => vec![("radius".into(), *radius)],
            ToolShapeSpec::Box { size } => {
                (0..3).map(|i| (format!("size[{i}]"), size[i])).collect()
            }
            ToolShapeSpec::Cylinder { radius, length } => {
                vec![("radius".into(), *radius), ("length".into(), *length)]
            }
            ToolShapeSpec::Disc { radius, thickness } => {
                vec![("radius".into(), *radius), ("thickness".into(), *thickness)]
            }
        };
        if let Some((name, x)) = sizes.iter().find(|(_, x)| !(x.is_finite() && *x > 0.0)) {
            return Err(err(
                &format!("shape.{name}"),
                Rule::range(*x, " m", Bound::Positive),
            ));
        }
        let geometry = match &t.shape {
            ToolShapeSpec::Sphere { radius } => Geometry::Sphere { radius: *radius },
            ToolShapeSpec::Box { size } => Geometry::Box {
                half_extents: v3(*size) / 2.0,
            },
            ToolShapeSpec::Cylinder { radius, length } => Geometry::Cylinder {
                radius: *radius,
                length: *length,
            },
            ToolShapeSpec::Disc { radius, thickness } => Geometry::Cylinder {
                radius: *radius,
                length: *thickness,
            },
        };
        for (name, a) in [("position", t.position), ("rpy", t.rpy)] {
            if !a.iter().all(|x| x.is_finite()) {
                return Err(err(name, Rule::NotFinite { values: a.to_vec() }));
            }
        }
        let placement = Se3::from_rpy_xyz(t.rpy, t.position);
        let com = t.com.unwrap_or(t.position);
        let moments = t.inertia.unwrap_or([0.0; 3]);
        if let Some((name, rule)) = super::build::body_fault(t.mass, com, moments) {
            return Err(err(name, rule));
        }
        // A body's principal moments obey the triangle inequality (a rigid
        // body has no moment above the sum of the other two).
        let [a, b, c] = moments;
        if a > b + c + 1e-12 || b > a + c + 1e-12 || c > a + b + 1e-12 {
            return Err(err("inertia", Rule::Triangle { moments }));
        }
        if t.mass == 0.0 && moments != [0.0; 3] {
            return Err(err("inertia", Rule::Requires("tool.mass > 0")));
        }
        let r = placement.rotation;
        Ok(Some(MountedTool {
            frame: self.spec.robot.tool.clone(),
            placement,
            geometry,
            mass: t.mass,
            com: v3(com),
            inertia: r * Matrix3::from_diagonal(&v3(moments)) * r.transpose(),
        }))
    }

    /// `[tool]` on `model` (the controller's, or a plant's own URDF): its
    /// shape as frame `robot.tool`'s only collision shape, its mass as a
    /// payload there.
    pub(super) fn mount_tool(
        &self,
        mut model: Model,
        tool: &MountedTool,
    ) -> Result<Model, ScenarioError> {
        let frame: FrameId = model
            .frame_id(&tool.frame)
            .map_err(|e| self.field_error("robot.tool", e))?;
        model.set_frame_collisions(frame, &[(tool.placement, tool.geometry.clone())]);
        if tool.mass == 0.0 {
            return Ok(model);
        }
        let payload = crate::sim::PlantModel {
            payload: Some(crate::sim::Payload {
                frame,
                mass: tool.mass,
                com: tool.com,
                inertia: tool.inertia,
            }),
            ..Default::default()
        };
        payload
            .apply(&model)
            .map_err(|e| self.field_error("tool.mass", e))
    }
}
