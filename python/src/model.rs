//! `Model` and the dynamics functions: `rnea`, `crba`, `aba`,
//! `gravity_torques`, `nonlinear_effects`, `frame_placement`,
//! `frame_jacobian`, `point_jacobian`, `frame_bias_acceleration`,
//! `kinetic_energy`, `potential_energy`.
//!
//! Conventions as in the Rust library: SI units; joint order is velocity
//! order (`Model.joint_names`); Jacobians are world-aligned at the frame
//! origin (or the given point), rows vx vy vz wx wy wz; bias accelerations
//! are classical (`J̇q̇` with q̈ = 0). The model keeps its own workspace, so a
//! call allocates only its output array.

use delayref::model::{FrameId, LoadOptions};
use delayref::{dynamics, Data, Model};
use nalgebra::{Matrix6xX, Vector3};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{matrix, values, vector, Vector};
use crate::errors::model_err;

/// A robot model loaded from URDF, with its own dynamics workspace.
#[pyclass(name = "Model", module = "delayref._core")]
pub struct PyModel {
    pub(crate) model: Model,
    data: Data,
    jacobian: Matrix6xX<f64>,
}

impl PyModel {
    pub(crate) fn new(model: Model) -> Self {
        Self {
            data: Data::new(&model),
            jacobian: Matrix6xX::zeros(model.nv()),
            model,
        }
    }

    fn frame(&self, name: &str) -> PyResult<FrameId> {
        self.model.frame_id(name).map_err(model_err)
    }
}

/// A mesh as NumPy arrays: vertices `(n, 3)` and triangles `(m, 3)`.
type MeshArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>);

/// Reads an STL, OBJ or Collada file as delayref reads it (vertices at
/// one position welded into one, single precision as the files store
/// them): `(vertices, triangles)`, `(n, 3)` float64 in m (times `scale`,
/// one factor or three) and `(m, 3)` int64 indices, counter-clockwise from
/// outside. A file that cannot be read is a `ValueError` naming it.
#[pyfunction]
#[pyo3(signature = (path, scale=None))]
pub(crate) fn read_mesh<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
    scale: Option<Vec<f64>>,
) -> PyResult<MeshArrays<'py>> {
    let scale = match scale.as_deref() {
        None => Vector3::repeat(1.0),
        Some([s]) => Vector3::repeat(*s),
        Some([x, y, z]) => Vector3::new(*x, *y, *z),
        Some(other) => {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "scale has {} values: give one or three",
                other.len()
            )))
        }
    };
    if !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "scale {:?} must be finite and positive",
            scale.as_slice()
        )));
    }
    let mesh = delayref::contact::mesh::read_mesh(&path, &scale)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    let vertices: Vec<Vec<f64>> = mesh
        .vertices
        .iter()
        .map(|v| v.as_slice().to_vec())
        .collect();
    let triangles: Vec<Vec<i64>> = mesh
        .triangles
        .iter()
        .map(|t| t.iter().map(|&i| i64::from(i)).collect())
        .collect();
    Ok((
        PyArray2::from_vec2(py, &vertices)?,
        PyArray2::from_vec2(py, &triangles)?,
    ))
}

/// `package_dirs` as Pinocchio takes it: one folder or a sequence of
/// folders, each holding ROS packages by name.
fn package_dirs(dirs: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<std::path::PathBuf>> {
    let Some(d) = dirs else {
        return Ok(Vec::new());
    };
    if let Ok(one) = d.extract::<std::path::PathBuf>() {
        return Ok(vec![one]);
    }
    d.extract::<Vec<std::path::PathBuf>>().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "package_dirs: a folder (str or os.PathLike) or a sequence of folders",
        )
    })
}

fn options(
    lock: Option<&Bound<'_, PyDict>>,
    dirs: Option<&Bound<'_, PyAny>>,
    require_meshes: bool,
) -> PyResult<LoadOptions> {
    let mut opts = LoadOptions {
        require_meshes,
        ..LoadOptions::default()
    };
    opts.packages.package_dirs = package_dirs(dirs)?;
    if let Some(d) = lock {
        let mut locked: Vec<(String, f64)> = d.extract::<Vec<(String, f64)>>().or_else(|_| {
            d.iter()
                .map(|(k, v)| Ok((k.extract::<String>()?, v.extract::<f64>()?)))
                .collect::<PyResult<Vec<_>>>()
        })?;
        locked.sort_by(|a, b| a.0.cmp(&b.0));
        for (name, value) in locked {
            if !value.is_finite() {
                return Err(model_err(format!(
                    "lock value of joint '{name}' is {value}: it must be finite"
                )));
            }
            opts = opts.lock(name, value);
        }
    }
    Ok(opts)
}

/// Each mesh the load did not find, as a Python `UserWarning` (what the
/// CLI writes to stderr).
pub(crate) fn warn_unresolved(py: Python<'_>, model: &Model) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    for w in model.unresolved_meshes() {
        let text = std::ffi::CString::new(w.to_string().replace('\0', " "))
            .map_err(|e| model_err(e.to_string()))?;
        PyErr::warn(py, &category, &text, 2)?;
    }
    Ok(())
}

#[pymethods]
impl PyModel {
    /// Loads a URDF file. `lock` maps joint names to the values at which
    /// they are fixed (rad or m). `package_dirs` (Pinocchio's keyword): a
    /// folder or folders holding ROS packages, searched for
    /// `package://NAME/…` meshes before `ROS_PACKAGE_PATH` and
    /// `AMENT_PREFIX_PATH`. A mesh not found is a `UserWarning`, or with
    /// `require_meshes` a `ModelError`.
    #[staticmethod]
    #[pyo3(signature = (path, lock=None, package_dirs=None, require_meshes=false))]
    fn from_urdf(
        py: Python<'_>,
        path: std::path::PathBuf,
        lock: Option<&Bound<'_, PyDict>>,
        package_dirs: Option<&Bound<'_, PyAny>>,
        require_meshes: bool,
    ) -> PyResult<Self> {
        let opts = options(lock, package_dirs, require_meshes)?;
        let model = Model::from_urdf_file_with(&path, &opts).map_err(model_err)?;
        warn_unresolved(py, &model)?;
        Ok(Self::new(model))
    }

    /// Loads URDF text (mesh paths resolve against the current folder);
    /// the keywords as for `from_urdf`.
    #[staticmethod]
    #[pyo3(signature = (text, lock=None, package_dirs=None, require_meshes=false))]
    fn from_urdf_string(
        py: Python<'_>,
        text: &str,
        lock: Option<&Bound<'_, PyDict>>,
        package_dirs: Option<&Bound<'_, PyAny>>,
        require_meshes: bool,
    ) -> PyResult<Self> {
        let opts = options(lock, package_dirs, require_meshes)?;
        let model = Model::from_urdf_str_with(text, &opts).map_err(model_err)?;
        warn_unresolved(py, &model)?;
        Ok(Self::new(model))
    }

    /// The collision meshes that were found, each as a dict: `link`,
    /// `filename` (as the URDF writes it), `file` (the path it resolved
    /// to), `scale` (3) and `pose`, the 4×4 `link_from_mesh` (the
    /// `<collision>` origin in its link's frame). What an engine that
    /// builds its own plant collides (`delayref.mujoco`).
    #[getter]
    fn collision_meshes<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let mut out = Vec::new();
        for o in self.model.collisions() {
            let delayref::model::Geometry::Mesh {
                filename,
                path: Some(path),
                scale,
            } = &o.geometry
            else {
                continue;
            };
            let frame = self.model.frame(o.frame);
            let pose = frame.placement.inverse().compose(&o.placement);
            let d = PyDict::new(py);
            d.set_item("link", &o.link)?;
            d.set_item("filename", filename)?;
            d.set_item("file", path)?;
            d.set_item("scale", scale.as_slice().to_vec())?;
            let mut h = nalgebra::Matrix4::<f64>::identity();
            h.fixed_view_mut::<3, 3>(0, 0).copy_from(&pose.rotation);
            h.fixed_view_mut::<3, 1>(0, 3).copy_from(&pose.translation);
            d.set_item("pose", matrix(py, 4, 4, h.as_slice())?)?;
            out.push(d);
        }
        Ok(out)
    }

    /// The model's meshes: `(link, role, filename, file)` with role
    /// `"collision"` or `"visual"`, and `file` the path it resolved to
    /// (None: not found).
    #[getter]
    fn meshes(&self) -> Vec<(String, &'static str, String, Option<std::path::PathBuf>)> {
        self.model
            .geometries()
            .filter_map(|(role, o)| match &o.geometry {
                delayref::model::Geometry::Mesh { filename, path, .. } => {
                    Some((o.link.clone(), role.name(), filename.clone(), path.clone()))
                }
                _ => None,
            })
            .collect()
    }

    /// Number of joints (degrees of freedom).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// Joint names in velocity order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Frame (link) names.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames().iter().map(|f| f.name.clone()).collect()
    }

    /// Effort limits, N·m or N (inf where unlimited).
    #[getter]
    fn effort_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.limits().effort.as_slice())
    }

    /// Lower position limits, rad or m (-inf where unbounded).
    #[getter]
    fn lower_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.limits().position_lower.as_slice())
    }

    /// Upper position limits, rad or m (inf where unbounded).
    #[getter]
    fn upper_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.limits().position_upper.as_slice())
    }

    fn __repr__(&self) -> String {
        format!("Model('{}', nv={})", self.model.name(), self.model.nv())
    }
}

/// Inverse dynamics `τ = M(q) a + C(q, v) v + g(q)` (RNEA).
#[pyfunction]
fn rnea<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    v: Vector<'_>,
    a: Vector<'_>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let nv = model.model.nv();
    let (q, v, a) = (
        values("q", &q, nv)?,
        values("v", &v, nv)?,
        values("a", &a, nv)?,
    );
    let m = &mut *model;
    let tau = dynamics::rnea(&m.model, &mut m.data, &q, &v, &a).map_err(model_err)?;
    Ok(vector(py, tau.as_slice()))
}

/// The joint-space mass matrix `M(q)`, full and symmetric (CRBA).
#[pyfunction]
fn crba<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let nv = model.model.nv();
    let q = values("q", &q, nv)?;
    let m = &mut *model;
    let mm = dynamics::crba(&m.model, &mut m.data, &q).map_err(model_err)?;
    matrix(py, nv, nv, mm.as_slice())
}

/// Forward dynamics `q̈ = M⁻¹ (τ − h)` (ABA).
#[pyfunction]
fn aba<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    v: Vector<'_>,
    tau: Vector<'_>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let nv = model.model.nv();
    let (q, v, tau) = (
        values("q", &q, nv)?,
        values("v", &v, nv)?,
        values("tau", &tau, nv)?,
    );
    let m = &mut *model;
    let a = dynamics::aba(&m.model, &mut m.data, &q, &v, &tau).map_err(model_err)?;
    Ok(vector(py, a.as_slice()))
}

/// Gravity torques `g(q)`.
#[pyfunction]
fn gravity_torques<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let nv = model.model.nv();
    let q = values("q", &q, nv)?;
    let m = &mut *model;
    let g = dynamics::gravity_torques(&m.model, &mut m.data, &q).map_err(model_err)?;
    Ok(vector(py, g.as_slice()))
}

/// Nonlinear effects `h(q, v) = C(q, v) v + g(q)`.
#[pyfunction]
fn nonlinear_effects<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    v: Vector<'_>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let nv = model.model.nv();
    let (q, v) = (values("q", &q, nv)?, values("v", &v, nv)?);
    let m = &mut *model;
    let h = dynamics::nonlinear_effects(&m.model, &mut m.data, &q, &v).map_err(model_err)?;
    Ok(vector(py, h.as_slice()))
}

/// The world pose of a frame, 4×4 homogeneous (rotation, translation in m).
#[pyfunction]
fn frame_placement<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    frame: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let nv = model.model.nv();
    let q = values("q", &q, nv)?;
    let id = model.frame(frame)?;
    let m = &mut *model;
    dynamics::forward_kinematics(&m.model, &mut m.data, &q).map_err(model_err)?;
    let x = dynamics::frame_placement(&m.model, &m.data, id).map_err(model_err)?;
    let mut h = nalgebra::Matrix4::<f64>::identity();
    h.fixed_view_mut::<3, 3>(0, 0).copy_from(&x.rotation);
    h.fixed_view_mut::<3, 1>(0, 3).copy_from(&x.translation);
    matrix(py, 4, 4, h.as_slice())
}

fn jacobian_at<'py>(
    py: Python<'py>,
    model: &mut PyModel,
    q: &[f64],
    frame: &str,
    point: Vector3<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let id = model.frame(frame)?;
    let nv = model.model.nv();
    dynamics::forward_kinematics(&model.model, &mut model.data, q).map_err(model_err)?;
    dynamics::point_jacobian(&model.model, &model.data, id, &point, &mut model.jacobian)
        .map_err(model_err)?;
    matrix(py, 6, nv, model.jacobian.as_slice())
}

/// The world-aligned Jacobian of a frame's origin, 6×nv (rows vx vy vz wx wy wz).
#[pyfunction]
fn frame_jacobian<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    frame: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let nv = model.model.nv();
    let q = values("q", &q, nv)?;
    jacobian_at(py, &mut model, &q, frame, Vector3::zeros())
}

/// The world-aligned Jacobian of a point given in a frame's coordinates (m).
#[pyfunction]
fn point_jacobian<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    frame: &str,
    point: Vector<'_>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let nv = model.model.nv();
    let q = values("q", &q, nv)?;
    let p = values("point", &point, 3)?;
    if !p.iter().all(|x| x.is_finite()) {
        return Err(model_err("point must be finite"));
    }
    jacobian_at(py, &mut model, &q, frame, Vector3::new(p[0], p[1], p[2]))
}

/// `J̇ q̇` of a frame's origin (classical acceleration with q̈ = 0), 6 values.
#[pyfunction]
fn frame_bias_acceleration<'py>(
    py: Python<'py>,
    mut model: PyRefMut<'_, PyModel>,
    q: Vector<'_>,
    v: Vector<'_>,
    frame: &str,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let nv = model.model.nv();
    let (q, v) = (values("q", &q, nv)?, values("v", &v, nv)?);
    let id = model.frame(frame)?;
    let m = &mut *model;
    let b =
        dynamics::frame_bias_acceleration(&m.model, &mut m.data, &q, &v, id).map_err(model_err)?;
    Ok(vector(py, b.as_slice()))
}

/// Kinetic energy `½ vᵀ M(q) v`, J.
#[pyfunction]
fn kinetic_energy(mut model: PyRefMut<'_, PyModel>, q: Vector<'_>, v: Vector<'_>) -> PyResult<f64> {
    let nv = model.model.nv();
    let (q, v) = (values("q", &q, nv)?, values("v", &v, nv)?);
    let m = &mut *model;
    dynamics::kinetic_energy(&m.model, &mut m.data, &q, &v).map_err(model_err)
}

/// Potential energy in gravity, J.
#[pyfunction]
fn potential_energy(mut model: PyRefMut<'_, PyModel>, q: Vector<'_>) -> PyResult<f64> {
    let nv = model.model.nv();
    let q = values("q", &q, nv)?;
    let m = &mut *model;
    dynamics::potential_energy(&m.model, &mut m.data, &q).map_err(model_err)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_function(wrap_pyfunction!(rnea, m)?)?;
    m.add_function(wrap_pyfunction!(crba, m)?)?;
    m.add_function(wrap_pyfunction!(aba, m)?)?;
    m.add_function(wrap_pyfunction!(gravity_torques, m)?)?;
    m.add_function(wrap_pyfunction!(nonlinear_effects, m)?)?;
    m.add_function(wrap_pyfunction!(frame_placement, m)?)?;
    m.add_function(wrap_pyfunction!(frame_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(point_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(frame_bias_acceleration, m)?)?;
    m.add_function(wrap_pyfunction!(kinetic_energy, m)?)?;
    m.add_function(wrap_pyfunction!(potential_energy, m)?)?;
    m.add_function(wrap_pyfunction!(read_mesh, m)?)?;
    Ok(())
}
