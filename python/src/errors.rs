//! The package's exceptions. The three library errors are subclasses of
//! `ValueError` and carry the library's messages unchanged (a scenario
//! error keeps its `file:line: field: reason`).

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    delayref,
    ModelError,
    PyValueError,
    "A URDF that cannot be loaded, or a joint, frame or lock that is not in the model."
);
create_exception!(
    delayref,
    ScenarioError,
    PyValueError,
    "A scenario file, field or override that is invalid (`file:line: field: reason`)."
);
create_exception!(
    delayref,
    ControlError,
    PyValueError,
    "A controller input that is invalid (NaN, infinite, an unknown contact). `.safe_torque` holds the torque the controller holds."
);
create_exception!(
    delayref,
    SimulationError,
    PyRuntimeError,
    "A run that failed: the closed loop diverged, or the controller failed inside it."
);

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("ControlError", py.get_type::<ControlError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}

pub(crate) fn model_err(e: impl std::fmt::Display) -> PyErr {
    ModelError::new_err(e.to_string())
}

pub(crate) fn scenario_err(e: impl std::fmt::Display) -> PyErr {
    ScenarioError::new_err(e.to_string())
}

/// A run's failure: a controller error inside the run is a `ControlError`,
/// anything else a `SimulationError`.
pub(crate) fn run_err(e: delayref::cell::CellError) -> PyErr {
    use delayref::cell::CellError;
    use delayref::sim::SimError;
    match e {
        CellError::Run(SimError::Control { .. }) => ControlError::new_err(e.to_string()),
        CellError::Run(_) => SimulationError::new_err(e.to_string()),
        other => ScenarioError::new_err(other.to_string()),
    }
}
