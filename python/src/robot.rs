//! `SimulatedRobot`: the simulator behind a robot client's calls, for a
//! Python loop (the robot-client examples' `--simulate`), and
//! `identify_payload`.

use delayref::robot_interface::{RobotInterface, RobotState, SimulatedRobot};
use delayref::sensor_processing::Wrench;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{values, vector, Vector};
use crate::errors::SimulationError;

/// A robot played by a scenario's simulator (its servo and wrist sensor
/// included), read and commanded as a robot client is: `read(t)` advances
/// the plant, holding the last command, to the step nearest `t` (s from
/// the start) and returns its state; `write(command)` sets the command
/// (torques, or joint targets for a position-controlled arm).
#[pyclass(name = "SimulatedRobot", module = "delayref._core")]
pub struct PySimulatedRobot {
    robot: SimulatedRobot,
    state: RobotState,
    joint_names: Vec<String>,
    contact_names: Vec<String>,
}

impl PySimulatedRobot {
    pub(crate) fn new(cell: &delayref::cell::Cell) -> PyResult<Self> {
        let robot =
            SimulatedRobot::from_cell(cell).map_err(|e| SimulationError::new_err(e.to_string()))?;
        let nv = cell.model().nv();
        Ok(Self {
            state: RobotState::new(nv, robot.contact_count()),
            robot,
            joint_names: cell
                .model()
                .joint_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            contact_names: cell.contact_names().to_vec(),
        })
    }
}

#[pymethods]
impl PySimulatedRobot {
    /// The state at `t` (s from the start): a dict with `t`, `q`, `v`,
    /// `wrench` (the wrist sensor's `[fx, fy, fz, τx, τy, τz]` in its frame,
    /// or None without `[sensor]`), `wrench_time` (when it was sampled),
    /// `tau_measured` (the joint torques `[plant.torque_sensor]` measures, or
    /// None without one), `tau_time`, and `forces` (contact name → exact
    /// normal force, which only a simulated robot has).
    fn read<'py>(&mut self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyDict>> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t = {t}: must be finite")));
        }
        self.robot
            .read(t, &mut self.state)
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
        let d = PyDict::new(py);
        d.set_item("t", self.robot.simulator().time())?;
        d.set_item("q", vector(py, &self.state.q))?;
        d.set_item("v", vector(py, &self.state.v))?;
        match self.state.wrench {
            Some(w) => {
                d.set_item("wrench", vector(py, &w.wrench.to_array()))?;
                d.set_item("wrench_time", w.time)?;
            }
            None => {
                d.set_item("wrench", py.None())?;
                d.set_item("wrench_time", py.None())?;
            }
        }
        match self.state.torque_time {
            Some(time) => {
                d.set_item("tau_measured", vector(py, &self.state.torque))?;
                d.set_item("tau_time", time)?;
            }
            None => {
                d.set_item("tau_measured", py.None())?;
                d.set_item("tau_time", py.None())?;
            }
        }
        let forces = PyDict::new(py);
        for name in &self.contact_names {
            forces.set_item(name, 0.0)?;
        }
        for c in &self.state.contacts {
            forces.set_item(&self.contact_names[c.contact], c.normal_force)?;
        }
        d.set_item("forces", forces)?;
        Ok(d)
    }

    /// Sets the command held until the next `read` (joint order).
    fn write(&mut self, command: Vector<'_>) -> PyResult<()> {
        let c = values("command", &command, self.joint_names.len())?;
        self.robot
            .write(&c)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// `"torque"` or `"joint_position"`: what `write` takes.
    #[getter]
    fn command_kind(&self) -> &'static str {
        crate::arrays::command_kind_name(self.robot.command_kind())
    }

    /// Joint names, joint order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.joint_names.clone()
    }

    /// Contact names, index order.
    #[getter]
    fn contact_names(&self) -> Vec<String> {
        self.contact_names.clone()
    }

    /// The simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.robot.simulator().time()
    }

    /// The torque the arm applies: the servo's for a position-controlled
    /// arm, else the command.
    fn applied_torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let sim = self.robot.simulator();
        match sim.servo_torque() {
            Some(t) => vector(py, t),
            None => vector(py, sim.command()),
        }
    }
}

/// The tool's mass and centre of mass and the sensor's bias by least
/// squares from readings at rest in several orientations: `rotations`
/// (each the sensor's 3×3 `world_from_sensor`), `wrenches` (each
/// `[fx, fy, fz, τx, τy, τz]` in the sensor's frame). Returns a dict with
/// `mass` (kg), `com` (m, sensor frame) and `bias` (6 values).
#[pyfunction]
#[pyo3(signature = (rotations, wrenches, gravity=None))]
pub(crate) fn identify_payload<'py>(
    py: Python<'py>,
    rotations: Vec<Vec<Vec<f64>>>,
    wrenches: Vec<Vec<f64>>,
    gravity: Option<[f64; 3]>,
) -> PyResult<Bound<'py, PyDict>> {
    if rotations.len() != wrenches.len() {
        return Err(PyValueError::new_err(format!(
            "{} rotations and {} wrenches: one of each per pose",
            rotations.len(),
            wrenches.len()
        )));
    }
    let mut samples = Vec::with_capacity(rotations.len());
    for (k, (r, w)) in rotations.iter().zip(&wrenches).enumerate() {
        if r.len() != 3 || r.iter().any(|row| row.len() != 3) {
            return Err(PyValueError::new_err(format!("rotations[{k}] must be 3×3")));
        }
        if w.len() != 6 {
            return Err(PyValueError::new_err(format!(
                "wrenches[{k}] has {} values; 6 are needed",
                w.len()
            )));
        }
        let m = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
        samples.push((m, Wrench::from_array([w[0], w[1], w[2], w[3], w[4], w[5]])));
    }
    let g = gravity.unwrap_or([0.0, 0.0, -9.81]);
    let (load, bias) =
        delayref::sensor_processing::identify_payload(&samples, &nalgebra::Vector3::from(g))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("mass", load.mass)?;
    d.set_item("com", vector(py, load.com.as_slice()))?;
    d.set_item("bias", vector(py, &bias.to_array()))?;
    Ok(d)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulatedRobot>()?;
    m.add_function(wrap_pyfunction!(identify_payload, m)?)
}
