//! `Simulator`: delayref's own plant, stepped from Python one control
//! period at a time with a held torque.

use delayref::cell::Cell;
use delayref::sim::ControlRate;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{values, vector, Vector};
use crate::errors::{scenario_err, SimulationError};

/// The scenario's plant (robot, contacts, joint damping and friction),
/// without its controller. `step(tau)` holds `tau` for one control period.
#[pyclass(name = "Simulator", module = "delayref._core")]
pub struct PySimulator {
    cell: Cell,
}

impl PySimulator {
    pub(crate) fn new(mut cell: Cell) -> PyResult<Self> {
        if matches!(cell.simulator().settings().control, ControlRate::Continuous) {
            return Err(scenario_err(
                "sim.control_period: the plant is stepped with a held torque, which needs a control period, not \"continuous\"",
            ));
        }
        cell.reset().map_err(scenario_err)?;
        cell.simulator_mut()
            .start_plant()
            .map_err(|e| SimulationError::new_err(e.to_string()))?;
        Ok(Self { cell })
    }
}

#[pymethods]
impl PySimulator {
    /// Back to the initial state: at rest at the initial joint positions, t = 0.
    fn reset(&mut self) -> PyResult<()> {
        self.cell.reset().map_err(scenario_err)?;
        self.cell
            .simulator_mut()
            .start_plant()
            .map_err(|e| SimulationError::new_err(e.to_string()))
    }

    /// Advances one control period with the joint torques `tau` held.
    fn step(&mut self, tau: Vector<'_>) -> PyResult<()> {
        let nv = self.cell.model().nv();
        let tau = values("tau", &tau, nv)?;
        self.cell
            .simulator_mut()
            .step_plant(&tau)
            .map_err(|e| match e {
                delayref::sim::SimError::Setting { .. } => {
                    pyo3::exceptions::PyValueError::new_err(e.to_string())
                }
                other => SimulationError::new_err(other.to_string()),
            })
    }

    /// Time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.cell.simulator().time()
    }

    /// Joint positions (joint order).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.cell.simulator().q())
    }

    /// Joint velocities.
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.cell.simulator().v())
    }

    /// The elastic joints' motors (`[plant.elasticity]`): their angles θ
    /// and velocities θ̇ at the link side, rad and rad/s, in joint order
    /// of the elastic joints; two empty arrays for a rigid arm.
    fn motor_state<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (theta, omega) = self.cell.simulator().motor_state();
        (vector(py, theta), vector(py, omega))
    }

    /// The control period, s.
    #[getter]
    fn control_period(&self) -> f64 {
        match self.cell.simulator().settings().control {
            ControlRate::Period(p) => p,
            ControlRate::Continuous => self.cell.simulator().settings().dt,
        }
    }

    /// Joint names, joint order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.cell
            .model()
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// The joint torques measured at the current state (`[plant.torque_sensor]`,
    /// or a perfect link-side sensor in a scenario with `[drc.force_estimate]`),
    /// joint order, N·m; `None` without a measurement.
    fn measured_torques<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.cell
            .simulator()
            .torque_reading()
            .map(|r| vector(py, r.tau))
    }

    /// Normal force per contact at the current state, N (0 when not touching).
    fn contact_forces<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let sim = self.cell.simulator();
        for (name, s) in self
            .cell
            .contact_names()
            .iter()
            .zip(sim.contacts().states())
        {
            d.set_item(name, if s.active { s.normal_force } else { 0.0 })?;
        }
        Ok(d)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulator>()
}
