//! The scenario's plant as data, for an outside engine that builds its own
//! model of the cell (`delayref.mujoco`): the resolved `[tool]`, the
//! resolved `[plant]`, and the scenario file's JSON Schema. Every default
//! and check is the Rust library's; these only convert.

use delayref::model::{Geometry, Model};
use delayref::scenario::{MountedTool, Scenario};
use delayref::sim::{PlantModel, PlantSettings};
use delayref::spatial::Se3;
use nalgebra::Matrix3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A 4×4 homogeneous transform as nested lists.
pub(crate) fn pose_rows(pose: &Se3) -> Vec<Vec<f64>> {
    let (r, t) = (pose.rotation, pose.translation);
    (0..4)
        .map(|i| {
            if i < 3 {
                vec![r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]]
            } else {
                vec![0.0, 0.0, 0.0, 1.0]
            }
        })
        .collect()
}

fn matrix_rows(m: &Matrix3<f64>) -> Vec<Vec<f64>> {
    (0..3)
        .map(|i| vec![m[(i, 0)], m[(i, 1)], m[(i, 2)]])
        .collect()
}

/// A robot collision geometry as `{"type": ..., dimensions}` (a `[tool]`
/// is a sphere, box or cylinder; mesh and capsule are named for
/// completeness).
fn geometry<'py>(py: Python<'py>, g: &Geometry) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match g {
        Geometry::Sphere { radius } => {
            d.set_item("type", "sphere")?;
            d.set_item("radius", *radius)?;
        }
        Geometry::Box { half_extents } => {
            d.set_item("type", "box")?;
            d.set_item("half_extents", half_extents.as_slice().to_vec())?;
        }
        Geometry::Cylinder { radius, length } => {
            d.set_item("type", "cylinder")?;
            d.set_item("radius", *radius)?;
            d.set_item("length", *length)?;
        }
        Geometry::Capsule { radius, length } => {
            d.set_item("type", "capsule")?;
            d.set_item("radius", *radius)?;
            d.set_item("length", *length)?;
        }
        Geometry::Mesh { filename, .. } => {
            d.set_item("type", "mesh")?;
            d.set_item("filename", filename)?;
        }
    }
    Ok(d)
}

/// `Scenario.tool()`: the resolved `[tool]`.
pub(crate) fn tool_dict<'py>(py: Python<'py>, t: &MountedTool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("frame", &t.frame)?;
    d.set_item("shape", geometry(py, &t.geometry)?)?;
    d.set_item("pose", pose_rows(&t.placement))?;
    d.set_item("mass", t.mass)?;
    d.set_item("com", t.com.as_slice().to_vec())?;
    d.set_item("inertia", matrix_rows(&t.inertia))?;
    Ok(d)
}

/// `Scenario.plant()`: the resolved `[plant]`, frames by name (`model` is
/// the controller's model, whose frame ids `parts` holds).
pub(crate) fn plant_dict<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    model: &Model,
    parts: &(PlantModel, PlantSettings),
    torque_sensor: Option<&delayref::sim::TorqueSensorSettings>,
) -> PyResult<Bound<'py, PyDict>> {
    let (m, s) = parts;
    let d = PyDict::new(py);
    let urdf = scenario.plant_urdf();
    let urdf = std::fs::canonicalize(&urdf).unwrap_or(urdf);
    d.set_item("urdf", urdf.to_string_lossy().to_string())?;
    d.set_item("own_urdf", m.model.is_some())?;
    d.set_item("mass_scale", m.mass_scale)?;
    let scales = PyDict::new(py);
    for (frame, f) in &m.link_scales {
        scales.set_item(&model.frame(*frame).name, *f)?;
    }
    d.set_item("link_mass_scale", scales)?;
    match &m.payload {
        None => d.set_item("payload", py.None())?,
        Some(p) => {
            let pd = PyDict::new(py);
            pd.set_item("frame", &model.frame(p.frame).name)?;
            pd.set_item("mass", p.mass)?;
            pd.set_item("com", p.com.as_slice().to_vec())?;
            pd.set_item("inertia", matrix_rows(&p.inertia))?;
            d.set_item("payload", pd)?;
        }
    }
    let nv = model.nv();
    let per_joint = |v: &[f64]| {
        if v.is_empty() {
            vec![0.0; nv]
        } else {
            v.to_vec()
        }
    };
    d.set_item("joint_stops", s.joint_stops)?;
    d.set_item("coulomb", per_joint(&s.coulomb))?;
    d.set_item("stiction", s.stiction)?;
    d.set_item("viscous", per_joint(&s.viscous))?;
    d.set_item("armature", per_joint(&s.armature))?;
    d.set_item("torque_latency", s.torque_latency)?;
    d.set_item("torque_bandwidth", s.torque_bandwidth)?;
    d.set_item("torque_noise", s.torque_noise)?;
    d.set_item("seed", s.seed)?;
    d.set_item("servo", s.servo.is_some())?;
    match torque_sensor {
        None => d.set_item("torque_sensor", py.None())?,
        Some(t) => {
            let td = PyDict::new(py);
            let kind = match t.kind {
                delayref::sim::TorqueSensing::Link => "link",
                delayref::sim::TorqueSensing::MotorCurrent => "motor_current",
            };
            td.set_item("kind", kind)?;
            td.set_item("noise", t.noise)?;
            td.set_item("bias", per_joint(&t.bias))?;
            td.set_item("bandwidth", t.bandwidth)?;
            td.set_item("seed", t.seed)?;
            d.set_item("torque_sensor", td)?;
        }
    }
    Ok(d)
}

/// The scenario file's JSON Schema, as JSON text
/// (`delayref.scenario_schema()` parses it).
#[pyfunction]
pub(crate) fn scenario_schema_json() -> String {
    delayref::scenario::schema().to_string()
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(scenario_schema_json, m)?)?;
    Ok(())
}
