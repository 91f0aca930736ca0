//! `Scenario` (a TOML scenario, with dotted-path overrides) and
//! `RunResult` (what `Scenario.run` returns).

use std::path::PathBuf;

use delayref::analysis::sampled::{self, SampledOptions};
use delayref::analysis::stability::{self, ReportJson, StabilityOptions};
use delayref::cell::{Cell, OutputSettings, Progress, RunOutput};
use delayref::scenario::{Override, Scenario};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::arrays::{to_py, vector};
use crate::controller::PyController;
use crate::errors::{run_err, scenario_err};
use crate::simulator::PySimulator;

/// What a `Scenario` pickles as: its text as loaded, its file path and its
/// overrides (see [`overrides_of`]).
type PickleState = (String, String, Vec<(String, Option<String>)>);

/// The overrides as Python sees them: (path, value as a TOML literal), or
/// (path, None) for an unset.
fn overrides_of(s: &Scenario) -> Vec<(String, Option<String>)> {
    s.overrides()
        .iter()
        .map(|o| match o {
            Override::Set { path, value } => (path.clone(), Some(value.clone())),
            Override::Unset { path } => (path.clone(), None),
        })
        .collect()
}

/// A scenario: a whole cell in TOML (see `scenarios/README.md`).
#[pyclass(name = "Scenario", module = "delayref._core")]
pub struct PyScenario {
    scenario: Scenario,
    cell: Option<Cell>,
}

impl PyScenario {
    /// The scenario itself (for the other native functions).
    pub(crate) fn inner(&self) -> &Scenario {
        &self.scenario
    }

    fn wrap(scenario: Scenario) -> Self {
        Self {
            scenario,
            cell: None,
        }
    }

    /// The built cell (built once, again after an override).
    pub(crate) fn cell(&mut self) -> PyResult<&Cell> {
        if self.cell.is_none() {
            let cell = self.scenario.build().map_err(scenario_err)?;
            // The robot's meshes not found: once, when the cell is built.
            Python::attach(|py| crate::model::warn_unresolved(py, cell.model()))?;
            self.cell = Some(cell);
        }
        Ok(self.cell.as_ref().expect("built above"))
    }
}

/// A Python value as a TOML value: a bool, an int (64-bit), a float
/// (NaN and ±inf too: the scenario refuses them by the field's path), a
/// string, or a list, tuple or array of these. No text is made or parsed.
fn toml_value(value: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    use toml::Value;
    if value.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(Value::Integer(value.extract()?));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(Value::String(value.extract()?));
    }
    if value.is_instance_of::<PyList>()
        || value.is_instance_of::<PyTuple>()
        || value.hasattr("tolist")?
    {
        let items = if value.hasattr("tolist")? {
            value.call_method0("tolist")?
        } else {
            value.clone()
        };
        if items.is_instance_of::<PyList>() || items.is_instance_of::<PyTuple>() {
            return items
                .try_iter()?
                .map(|x| toml_value(&x?))
                .collect::<PyResult<Vec<_>>>()
                .map(Value::Array);
        }
        return toml_value(&items);
    }
    // Any other number (a NumPy scalar).
    if let Ok(x) = value.extract::<f64>() {
        return Ok(Value::Float(x));
    }
    Err(PyValueError::new_err(format!(
        "cannot set a field to {}: use a number, bool, string or list",
        value.repr()?
    )))
}

#[pymethods]
impl PyScenario {
    /// Reads a scenario file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Self::wrap(Scenario::load(&path).map_err(scenario_err)?))
    }

    /// Parses scenario text; relative paths in it resolve against `base_dir`.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None))]
    fn from_toml(text: &str, base_dir: Option<PathBuf>) -> PyResult<Self> {
        let path = base_dir
            .unwrap_or_else(|| PathBuf::from("."))
            .join("<text>.toml");
        Ok(Self::wrap(
            Scenario::from_str_at(text, path).map_err(scenario_err)?,
        ))
    }

    /// Rebuilds a scenario from its text, file path and overrides (pickling).
    #[staticmethod]
    fn _from_state(
        text: &str,
        path: PathBuf,
        overrides: Vec<(String, Option<String>)>,
    ) -> PyResult<Self> {
        let mut s = Scenario::from_str_at(text, path).map_err(scenario_err)?;
        for (field, value) in overrides {
            match value {
                Some(v) => s.set(&field, &v),
                None => s.unset(&field),
            }
            .map_err(scenario_err)?;
        }
        Ok(Self::wrap(s))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, PickleState)> {
        let restore = py.import("delayref")?.getattr("_restore_scenario")?;
        Ok((
            restore,
            (
                self.scenario.source_text().to_string(),
                self.scenario.path.to_string_lossy().to_string(),
                overrides_of(&self.scenario),
            ),
        ))
    }

    /// Sets the field at a dotted path (`"drc.law[0].alpha"`,
    /// `"environment[1].stiffness"`) to a number, bool, string or list. A
    /// string is read as a TOML literal when it is one (`"[0.0, 1.0]"`),
    /// else as the string, as `--set` reads it.
    fn set(&mut self, field: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        if value.is_instance_of::<PyString>() {
            let text: String = value.extract()?;
            self.scenario.set(field, &text)
        } else {
            self.scenario.set_value(field, toml_value(value)?)
        }
        .map_err(scenario_err)?;
        self.cell = None;
        Ok(())
    }

    /// Removes the field or table at a dotted path (`"drc.approach"`), so
    /// that its default applies; an error when it is not in the text.
    fn unset(&mut self, field: &str) -> PyResult<()> {
        self.scenario.unset(field).map_err(scenario_err)?;
        self.cell = None;
        Ok(())
    }

    /// The value of the field at a dotted path (None if unset).
    fn get<'py>(&self, py: Python<'py>, field: &str) -> PyResult<Bound<'py, PyAny>> {
        match self.scenario.get(field) {
            Some(v) => to_py(py, &v),
            None => Ok(py.None().into_bound(py)),
        }
    }

    /// The overrides applied so far, in order: (path, value as a TOML
    /// literal), or (path, None) for an unset.
    #[getter]
    fn overrides(&self) -> Vec<(String, Option<String>)> {
        overrides_of(&self.scenario)
    }

    /// The scenario as it runs, as a file of its own: every `set` applied
    /// and the URDF path absolute (what `delayref run` writes as
    /// `scenario.toml`).
    fn resolved_toml(&self) -> String {
        self.scenario.resolved_toml()
    }

    /// The scenario file's path (or `<base_dir>/<text>.toml`).
    #[getter]
    fn path(&self) -> String {
        self.scenario.path.to_string_lossy().to_string()
    }

    /// Runs the cell (the GIL is released meanwhile); `progress` shows a bar
    /// on a terminal.
    #[pyo3(signature = (progress=false))]
    fn run(&mut self, py: Python<'_>, progress: bool) -> PyResult<PyRunResult> {
        let mut cell = self.cell()?.clone();
        let settings = cell.output().clone();
        let out = py.detach(move || {
            if progress {
                let mut bar = Progress::new(cell.simulator().settings().duration);
                cell.run_observed(&mut bar)
            } else {
                cell.run()
            }
        });
        Ok(PyRunResult {
            output: out.map_err(run_err)?,
            settings,
            resolved: self.scenario.resolved_toml(),
        })
    }

    /// The plan check before a run, without simulating (`delayref check
    /// --json`'s dict): `violations` (the first of each kind, with `l`,
    /// `time`, `pose`, `position`, `rpy`, `q`, `finding` and `reason`),
    /// `timing_binds`, `not_checked`, `margins` per sample and the
    /// `settings` used. The plan passes when `violations` is empty.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let scenario = self.scenario.clone();
        let report = py.detach(move || scenario.check()).map_err(scenario_err)?;
        to_py(py, &report)
    }

    /// The stability analysis: the dict `delayref stability --json` prints
    /// (the sampled loop's), or with `continuous=True` the continuous-time
    /// analysis's (`--continuous`).
    #[pyo3(signature = (alpha_range=None, at=None, continuous=false))]
    fn stability<'py>(
        &mut self,
        py: Python<'py>,
        alpha_range: Option<(f64, f64)>,
        at: Option<f64>,
        continuous: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some((a, b)) = alpha_range {
            if !(a > 0.0 && b > a && b.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "alpha_range ({a}, {b}): need 0 < a < b"
                )));
            }
        }
        if let Some(t) = at {
            if !(t.is_finite() && t >= 0.0) {
                return Err(PyValueError::new_err(format!(
                    "at = {t}: need a time ≥ 0 s"
                )));
            }
        }
        let cell = self.cell()?.clone();
        if !continuous {
            let opts = SampledOptions {
                alpha_range,
                at,
                ..SampledOptions::default()
            };
            let report = py
                .detach(move || sampled::analyze(&cell, &opts))
                .map_err(scenario_err)?;
            return to_py(py, &report);
        }
        let opts = StabilityOptions {
            alpha_range,
            at,
            ..StabilityOptions::default()
        };
        let report = py
            .detach(move || stability::analyze(&cell, &opts))
            .map_err(scenario_err)?;
        to_py(py, &ReportJson::from(&report))
    }

    /// The environment objects of the built cell, holes expanded into their
    /// walls, as dicts: `name`, `shape` (`{"type": "plane", "normal": [..]}`,
    /// `"box"` with `half_extents`, `"sphere"` with `radius`, `"cylinder"`
    /// with `radius` and `length`, `"mesh"` with `source`, `solid`,
    /// `vertices` and `triangles`, `"bore"` with `radius`, `depth`,
    /// `chamfer` and `outer_radius`), `pose` (4×4 world pose, nested lists),
    /// `stiffness` (N/m), `damping` (N·s/m), `friction`, `static_friction`
    /// (μ_s where the object sticks, a bore or a point contact's stiction; else None) and `active` (`[start, end]` s, or None).
    fn environment<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        use delayref::contact::EnvShape;
        let cell = self.cell()?;
        let out = PyList::empty(py);
        for o in cell.simulator().contacts().objects() {
            let d = PyDict::new(py);
            d.set_item("name", &o.name)?;
            let shape = PyDict::new(py);
            match &o.shape {
                EnvShape::Plane { normal } => {
                    shape.set_item("type", "plane")?;
                    shape.set_item("normal", normal.as_slice().to_vec())?;
                }
                EnvShape::Box { half_extents } => {
                    shape.set_item("type", "box")?;
                    shape.set_item("half_extents", half_extents.as_slice().to_vec())?;
                }
                EnvShape::Sphere { radius } => {
                    shape.set_item("type", "sphere")?;
                    shape.set_item("radius", *radius)?;
                }
                EnvShape::Cylinder { radius, length } => {
                    shape.set_item("type", "cylinder")?;
                    shape.set_item("radius", *radius)?;
                    shape.set_item("length", *length)?;
                }
                EnvShape::Mesh {
                    mesh,
                    source,
                    solid,
                } => {
                    shape.set_item("type", "mesh")?;
                    shape.set_item("source", source)?;
                    shape.set_item("solid", *solid)?;
                    let vertices: Vec<[f64; 3]> =
                        mesh.vertices.iter().map(|v| [v.x, v.y, v.z]).collect();
                    shape.set_item("vertices", vertices)?;
                    shape.set_item("triangles", mesh.triangles.clone())?;
                }
                EnvShape::Bore(b) => {
                    shape.set_item("type", "bore")?;
                    shape.set_item("radius", b.radius)?;
                    shape.set_item("depth", b.depth)?;
                    shape.set_item("chamfer", b.chamfer)?;
                    shape.set_item("outer_radius", b.outer_radius)?;
                }
            }
            d.set_item("shape", shape)?;
            let r = o.pose.rotation;
            let t = o.pose.translation;
            let pose: Vec<Vec<f64>> = (0..4)
                .map(|i| {
                    if i < 3 {
                        vec![r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]]
                    } else {
                        vec![0.0, 0.0, 0.0, 1.0]
                    }
                })
                .collect();
            d.set_item("pose", pose)?;
            d.set_item("stiffness", o.stiffness)?;
            d.set_item("damping", o.damping)?;
            d.set_item("friction", o.friction)?;
            d.set_item("static_friction", o.static_friction)?;
            d.set_item("active", o.active.map(|(a, b)| vec![a, b]))?;
            out.append(d)?;
        }
        Ok(out)
    }

    /// The robot as the cell has it: `urdf` (absolute path), `tool` (frame),
    /// `tool_link` (the URDF link that carries the tool's shapes),
    /// `joint_names` (joint order), `initial_q`, `contact_links`,
    /// `under_planes` (the `[link, object]` pairs set aside: links under a
    /// plane at the start, on its other side), `dt`,
    /// `control_period` (s, or None when continuous), `duration`, `integrator`,
    /// `locked`, `path_duration` (`l_f`, s), `path_start` (s), `path_samples`
    /// (the path geometry, 2001 points, m), `effort_limits` and `approach`
    /// (the `[drc.approach]` plan as `summary.json` has it, or None).
    fn robot<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let urdf = self.scenario.folder().join(&self.scenario.spec.robot.urdf);
        let urdf = std::fs::canonicalize(&urdf).unwrap_or(urdf);
        let spec_tool = self.scenario.spec.robot.tool.clone();
        let links = self.scenario.spec.robot.contact_links;
        let locked = self.scenario.spec.robot.lock.clone();
        let cell = self.cell()?;
        let d = PyDict::new(py);
        d.set_item("urdf", urdf.to_string_lossy().to_string())?;
        d.set_item("tool", &spec_tool)?;
        d.set_item("tool_link", &cell.model().frame(cell.tool()).name)?;
        d.set_item(
            "joint_names",
            cell.model()
                .joint_names()
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>(),
        )?;
        d.set_item("initial_q", cell.initial_q().to_vec())?;
        d.set_item(
            "contact_links",
            match links {
                delayref::contact::ContactLinks::Tool => "tool",
                delayref::contact::ContactLinks::All => "all",
            },
        )?;
        d.set_item("under_planes", cell.contacts_under_planes().to_vec())?;
        let st = cell.simulator().settings();
        d.set_item("dt", st.dt)?;
        d.set_item(
            "control_period",
            match st.control {
                delayref::sim::ControlRate::Period(p) => Some(p),
                delayref::sim::ControlRate::Continuous => None,
            },
        )?;
        d.set_item("duration", st.duration)?;
        d.set_item(
            "integrator",
            match st.integrator {
                delayref::sim::Integrator::Rk4 => "rk4",
                delayref::sim::Integrator::SemiImplicitEuler => "semi_implicit_euler",
            },
        )?;
        d.set_item("locked", locked)?;
        d.set_item("path_duration", cell.path_duration())?;
        d.set_item("path_start", cell.path_start())?;
        let samples: Vec<Vec<f64>> = cell
            .path_samples()
            .iter()
            .map(|p| vec![p.x, p.y, p.z])
            .collect();
        d.set_item("path_samples", samples)?;
        d.set_item(
            "effort_limits",
            cell.model().limits().effort.as_slice().to_vec(),
        )?;
        // `summary.json`'s `approach`, as delayref's run writes it.
        let approach = match cell.approach() {
            Some(plan) => Some(to_py(py, plan)?),
            None => None,
        };
        d.set_item("approach", approach)?;
        Ok(d)
    }

    /// The resolved `[tool]` (None without one): frame, shape (type sphere,
    /// box or cylinder with its dimensions; a disc is a cylinder), pose
    /// (4x4, the shape in the tool frame), mass, com (tool frame) and
    /// inertia (3x3 about the com, tool frame axes).
    fn tool<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        match self.scenario.tool().map_err(scenario_err)? {
            None => Ok(None),
            Some(t) => Ok(Some(crate::plant::tool_dict(py, &t)?)),
        }
    }

    /// The resolved `[plant]` (defaults without one): what the simulated
    /// arm has beyond the controller's model, for an engine that builds its
    /// own plant (`delayref.mujoco`).
    fn plant<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let parts = self.scenario.plant_parts().map_err(scenario_err)?;
        let cell = self.cell()?;
        let model = cell.model().clone();
        // The measurement the cell's simulator has: the scenario's, or the
        // perfect link-side one a cell with `[drc.force_estimate]` gets.
        let torque_sensor = cell.simulator().torque_sensor().cloned();
        crate::plant::plant_dict(py, &self.scenario, &model, &parts, torque_sensor.as_ref())
    }

    /// The controller's model (the URDF with `[tool]` mounted).
    fn model(&mut self) -> PyResult<crate::model::PyModel> {
        Ok(crate::model::PyModel::new(self.cell()?.model().clone()))
    }

    /// The plant's model as delayref's simulator steps it (`[plant]`'s
    /// URDF, scales and payload over the controller's model).
    fn plant_model(&mut self) -> PyResult<crate::model::PyModel> {
        Ok(crate::model::PyModel::new(
            self.cell()?.simulator().model().clone(),
        ))
    }

    /// The scenario's own plant, for a loop written in Python.
    fn simulator(&mut self) -> PyResult<PySimulator> {
        PySimulator::new(self.cell()?.clone())
    }

    /// The scenario's DRC (with its inner loop and QP), for a plant that is
    /// not delayref's (MuJoCo, a robot).
    fn controller(&mut self) -> PyResult<PyController> {
        PyController::new(self.cell()?)
    }

    /// The scenario's plant as a robot (servo and sensor included), read
    /// and commanded as a robot client is: the stand-in for a real arm.
    fn simulated_robot(&mut self) -> PyResult<crate::robot::PySimulatedRobot> {
        crate::robot::PySimulatedRobot::new(self.cell()?)
    }

    fn __repr__(&self) -> String {
        format!("Scenario('{}')", self.scenario.path.display())
    }
}

/// What `Scenario.run` returns.
#[pyclass(name = "RunResult", module = "delayref._core")]
pub struct PyRunResult {
    output: RunOutput,
    settings: OutputSettings,
    /// The scenario that ran, resolved (`scenario.toml`).
    resolved: String,
}

#[pymethods]
impl PyRunResult {
    /// The summary: a dict with the keys of `summary.json`.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.output.summary)
    }

    /// The recorded signals: column name (as in `signals.csv`) to ndarray.
    #[getter]
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let rec = &self.output.recorder;
        for name in rec.header() {
            let col = rec.column(&name).unwrap_or_default();
            d.set_item(name, vector(py, &col))?;
        }
        Ok(d)
    }

    /// Writes the files `delayref run` writes (`signals.csv`, the plots as the
    /// scenario's `[output]` says, `summary.json`, `scenario.toml`) into
    /// `out_dir`, with `mcap` (or the scenario's `output.mcap`) the record
    /// as ROS 2 messages `run.mcap`, and with `replay` the 3D replay page
    /// `replay.html`; returns their paths.
    #[pyo3(signature = (out_dir, replay=false, mcap=false))]
    fn write(&self, out_dir: PathBuf, replay: bool, mcap: bool) -> PyResult<Vec<String>> {
        let io = |e: &dyn std::fmt::Display| pyo3::exceptions::PyOSError::new_err(e.to_string());
        let settings = OutputSettings {
            mcap: self.settings.mcap || mcap,
            ..self.settings.clone()
        };
        let mut files = self.output.write(&out_dir, &settings).map_err(|e| io(&e))?;
        let resolved = out_dir.join(delayref::scenario::RESOLVED_FILE);
        std::fs::write(&resolved, &self.resolved).map_err(|e| io(&e))?;
        files.push(resolved);
        if replay {
            files.push(write_replay(
                &[out_dir.as_path()],
                &out_dir.join("replay.html"),
            )?);
        }
        Ok(files
            .iter()
            .map(|f| f.to_string_lossy().to_string())
            .collect())
    }

    /// Writes the record as ROS 2 messages in one MCAP file at `path`
    /// (`delayref run --mcap`'s `run.mcap`); returns the path.
    fn write_mcap(&self, path: PathBuf) -> PyResult<String> {
        let written = self
            .output
            .write_mcap(&path)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
        Ok(written.to_string_lossy().to_string())
    }
}

/// `delayref_app::replay::write` with its default options; a failure is an
/// `OSError` naming the folder or file.
fn write_replay(dirs: &[&std::path::Path], page: &std::path::Path) -> PyResult<PathBuf> {
    let info =
        delayref_app::replay::write(dirs, page, &delayref_app::replay::ReplayOptions::default())
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
    Ok(info.path)
}

/// Writes the 3D replay page of the run folder `run_dir` (as `delayref run`
/// or `RunResult.write` wrote it), with `other` drawn over it when given;
/// `out` defaults to `replay.html` in `run_dir`. Returns the page's path.
#[pyfunction]
#[pyo3(signature = (run_dir, other=None, out=None))]
pub(crate) fn replay(
    run_dir: PathBuf,
    other: Option<PathBuf>,
    out: Option<PathBuf>,
) -> PyResult<String> {
    let page = out.unwrap_or_else(|| run_dir.join("replay.html"));
    let mut dirs = vec![run_dir.as_path()];
    dirs.extend(other.as_deref());
    Ok(write_replay(&dirs, &page)?.to_string_lossy().to_string())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRunResult>()?;
    m.add_function(wrap_pyfunction!(write_run, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    Ok(())
}

/// Writes a run recorded elsewhere (a co-simulation, a robot's log) as
/// `delayref run` writes its own: `signals.csv` (the columns of
/// `RunResult.signals`, all of them), the PNG plots, and `summary.json`
/// from `summary` (a dict), and `scenario.toml` from `scenario` (a
/// `Scenario`'s `resolved_toml()`) when given, which `replay` needs.
/// Returns the paths written.
#[pyfunction]
#[pyo3(signature = (out_dir, signals, summary, nv, contact_names, plots=true, scenario=None))]
#[allow(clippy::too_many_arguments)] // mirrors the Python signature, keywords after `nv`
pub(crate) fn write_run(
    py: Python<'_>,
    out_dir: PathBuf,
    signals: &Bound<'_, PyDict>,
    summary: &Bound<'_, PyAny>,
    nv: usize,
    contact_names: Vec<String>,
    plots: bool,
    scenario: Option<String>,
) -> PyResult<Vec<String>> {
    let mut columns = std::collections::HashMap::new();
    for (k, v) in signals.iter() {
        let values: Vec<f64> = py
            .import("numpy")?
            .call_method1("asarray", (v, "float64"))?
            .call_method0("tolist")?
            .extract()?;
        columns.insert(k.extract::<String>()?, values);
    }
    let refs: Vec<&str> = contact_names.iter().map(String::as_str).collect();
    let rec = delayref::sim::Recorder::from_columns(nv, &refs, &columns)
        .map_err(PyValueError::new_err)?;
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))?;
    let io = |e: &dyn std::fmt::Display| pyo3::exceptions::PyOSError::new_err(e.to_string());
    let mut files = Vec::new();
    let csv = out_dir.join("signals.csv");
    rec.write_csv(&csv).map_err(|e| io(&e))?;
    files.push(csv);
    if plots {
        files.extend(delayref::cell::write_plots(&rec, &out_dir).map_err(|e| io(&e))?);
    }
    let text: String = py
        .import("json")?
        .call_method1("dumps", (summary,))?
        .extract()?;
    let pretty: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let json = out_dir.join("summary.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&pretty).unwrap_or(text) + "\n",
    )
    .map_err(|e| io(&e))?;
    files.push(json);
    if let Some(text) = scenario {
        let resolved = out_dir.join(delayref::scenario::RESOLVED_FILE);
        std::fs::write(&resolved, text).map_err(|e| io(&e))?;
        files.push(resolved);
    }
    Ok(files
        .iter()
        .map(|f| f.to_string_lossy().to_string())
        .collect())
}
