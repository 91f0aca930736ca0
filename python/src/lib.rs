//! `delayref._core`: the native module of the Python package.
//!
//! Names mirror the Rust library: `Model` with the dynamics functions
//! (`rnea`, `crba`, `aba`, ...), `Scenario` with `run`, `stability`,
//! `simulator` and `controller`. Arrays come in as anything NumPy converts
//! to float64 and go out as `numpy.ndarray`.
//!
//! Threads: an object is used by one thread at a time (a second thread
//! gets a `RuntimeError`, never a crash); `Scenario.run` releases the GIL,
//! so runs of different scenarios go on in parallel threads. For parallel
//! studies use processes: a `Scenario` pickles.

mod arrays;
mod controller;
mod errors;
mod model;
mod plant;
mod robot;
mod scenario;
mod simulator;
mod study;

use pyo3::prelude::*;

/// The native module of delayref: the model and dynamics functions, scenarios,
/// the simulator and the DRC controller (see the `delayref` package).
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    model::register(m)?;
    plant::register(m)?;
    scenario::register(m)?;
    simulator::register(m)?;
    controller::register(m)?;
    robot::register(m)?;
    study::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
