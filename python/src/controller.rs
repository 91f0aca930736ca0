//! `Controller`: the scenario's DRC (inner loop and QP included) for a
//! plant that is not delayref's. The caller owns the loop: each `step`
//! takes the measured state and forces (or a wrist sensor's wrench),
//! returns the command, and advances the controller's own states by
//! explicit Euler, as on hardware. A Python robot client (`ur_rtde`,
//! `pylibfranka`) runs its own fixed-rate loop and calls `step` each cycle.

use delayref::cell::Cell;
use delayref::control::{ContactMeasurement, ControlInput, Controller, TorqueSample};
use delayref::drc::DrcController;
use delayref::sensor_processing::{Wrench, WrenchSample};
use delayref::sim::ControlRate;
use nalgebra::{DVector, Vector3};
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{values, vector, Vector};
use crate::errors::ControlError;

/// The scenario's DRC controller.
#[pyclass(name = "Controller", module = "delayref._core")]
pub struct PyController {
    drc: DrcController,
    nv: usize,
    joint_names: Vec<String>,
    contact_names: Vec<String>,
    control_period: f64,
    t_start: f64,
    state: Vec<f64>,
    rate: Vec<f64>,
    tau: DVector<f64>,
    measurements: Vec<ContactMeasurement>,
}

impl PyController {
    pub(crate) fn new(cell: &Cell) -> PyResult<Self> {
        let settings = cell.simulator().settings();
        let control_period = match settings.control {
            ControlRate::Period(p) => p,
            ControlRate::Continuous => settings.dt,
        };
        let mut c = Self {
            drc: cell.controller().clone(),
            nv: cell.model().nv(),
            joint_names: cell
                .model()
                .joint_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            contact_names: cell.contact_names().to_vec(),
            control_period,
            t_start: 0.0,
            state: Vec::new(),
            rate: Vec::new(),
            tau: DVector::zeros(cell.model().nv()),
            measurements: Vec::with_capacity(cell.contact_names().len()),
        };
        c.start(cell.initial_q(), 0.0);
        Ok(c)
    }

    fn start(&mut self, q: &[f64], t: f64) {
        self.drc.reset();
        let n = self.drc.state_len();
        self.state = vec![0.0; n];
        self.rate = vec![0.0; n];
        self.tau.fill(0.0);
        self.drc.initial_state(q, &mut self.state);
        self.t_start = t;
    }

    /// Fills the measurements from `forces` (contact name → normal force).
    fn measure(&mut self, forces: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.measurements.clear();
        let Some(d) = forces else {
            return Ok(());
        };
        for (k, v) in d.iter() {
            let name: String = k.extract()?;
            let Some(i) = self.contact_names.iter().position(|n| *n == name) else {
                return Err(PyValueError::new_err(format!(
                    "forces: no contact named '{name}' (contacts: {})",
                    self.contact_names.join(", ")
                )));
            };
            let f: f64 = v.extract().map_err(|_| {
                PyValueError::new_err(format!("forces['{name}'] must be a number (N)"))
            })?;
            // The DRC reads the normal force; the other fields describe the
            // contact for recorders and are not measured here.
            self.measurements.push(ContactMeasurement {
                contact: i,
                normal_force: f,
                normal: Vector3::zeros(),
                point: Vector3::zeros(),
                force: Vector3::zeros(),
            });
        }
        self.measurements.sort_unstable_by_key(|m| m.contact);
        Ok(())
    }
}

#[pymethods]
impl PyController {
    /// Starts over at joint positions `q` (joint order); times given to
    /// `step` count from `t`.
    #[pyo3(signature = (q, t=0.0))]
    fn reset(&mut self, q: Vector<'_>, t: f64) -> PyResult<()> {
        let q = values("q", &q, self.nv)?;
        if !t.is_finite() || !q.iter().all(|x| x.is_finite()) {
            return Err(PyValueError::new_err("reset: q and t must be finite"));
        }
        self.start(&q, t);
        Ok(())
    }

    /// One control tick at time `t` (s, from `reset`'s `t`) with the measured
    /// joint positions `q` and velocities `v` and `forces`, a dict of contact
    /// name to normal force (N; a contact left out is not touching), or
    /// `wrench`, a wrist sensor's `[fx, fy, fz, τx, τy, τz]` (N, N·m, in the
    /// sensor's frame: the wrench the tool side applies to it) taken at
    /// `wrench_time` (s, on `t`'s clock; default `t`), for a scenario with
    /// `[drc.sensor]`, whose chain (tare, tool compensation, low-pass) turns
    /// it into the contact's force, or `tau_measured`, the joint torques
    /// measured (N·m, joint order: link-side sensors, or motor currents times
    /// their torque constants) taken at `tau_time` (default `t`), for a
    /// scenario with `[drc.force_estimate]`, whose observer estimates the
    /// contact's force from them (a NaN in it holds the path, with a
    /// reason, as a missing or stale reading does). Returns the command (joint order): τ,
    /// or joint-position targets when `command_kind` is `"joint_position"`;
    /// and advances the controller's states by `dt` (default: one control
    /// period) by explicit Euler. On a NaN or infinite input it raises
    /// `ControlError`, whose `.safe_torque` is the command held (the last
    /// valid one), and leaves the states as they were.
    #[pyo3(signature = (t, q, v, forces=None, dt=None, wrench=None, wrench_time=None, tau_measured=None, tau_time=None))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: Vector<'_>,
        v: Vector<'_>,
        forces: Option<&Bound<'_, PyDict>>,
        dt: Option<f64>,
        wrench: Option<Vector<'_>>,
        wrench_time: Option<f64>,
        tau_measured: Option<Vector<'_>>,
        tau_time: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, v) = (values("q", &q, self.nv)?, values("v", &v, self.nv)?);
        // A NaN passes: the watchdog holds the path on it, with a reason.
        let tau_measured = match &tau_measured {
            None => None,
            Some(x) => Some(values("tau_measured", x, self.nv)?),
        };
        let joint_torque = tau_measured.as_deref().map(|tau| TorqueSample {
            tau,
            time: tau_time.unwrap_or(t) - self.t_start,
        });
        let wrench = match &wrench {
            None => None,
            Some(w) => {
                let w = values("wrench", w, 6)?;
                let time = wrench_time.unwrap_or(t) - self.t_start;
                Some(WrenchSample {
                    wrench: Wrench::from_array([w[0], w[1], w[2], w[3], w[4], w[5]]),
                    time,
                })
            }
        };
        let dt = dt.unwrap_or(self.control_period);
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PyValueError::new_err(format!(
                "dt = {dt}: need a finite step > 0 s"
            )));
        }
        self.measure(forces)?;
        let input = ControlInput {
            t: t - self.t_start,
            q: &q,
            v: &v,
            contacts: &self.measurements,
            wrench,
            joint_torque,
        };
        match self
            .drc
            .update(&input, &self.state, &mut self.tau, &mut self.rate)
        {
            Ok(()) => {
                for (z, r) in self.state.iter_mut().zip(&self.rate) {
                    *z += dt * r;
                }
                Ok(vector(py, self.tau.as_slice()))
            }
            Err(e) => {
                let err = ControlError::new_err(e.to_string());
                err.value(py)
                    .setattr("safe_torque", vector(py, self.tau.as_slice()))?;
                Err(err)
            }
        }
    }

    /// Joint names, joint order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.joint_names.clone()
    }

    /// Contact names the `forces` dict may use.
    #[getter]
    fn contact_names(&self) -> Vec<String> {
        self.contact_names.clone()
    }

    /// What `step` returns: `"torque"` (N·m, N) or `"joint_position"`
    /// (rad, m: targets for the robot's own servo).
    #[getter]
    fn command_kind(&self) -> &'static str {
        crate::arrays::command_kind_name(self.drc.command_kind())
    }

    /// The safety layer since `reset`: `hold` (None, or `{t, reason,
    /// trigger}` once the watchdog held the path), `triggers` (ticks each
    /// condition held), `torque_rate_hits`, `stream` (a streaming loop's
    /// shaping counts) and `tare_done`.
    fn safety<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        use crate::arrays::to_py;
        let r = self.drc.safety();
        let hold = match r.watchdog.trip {
            None => py.None().into_bound(py),
            Some((t, reason)) => {
                let d = PyDict::new(py);
                d.set_item("t", t)?;
                d.set_item("reason", reason.to_string())?;
                d.set_item("trigger", to_py(py, &reason)?)?;
                d.into_any()
            }
        };
        let d = PyDict::new(py);
        d.set_item("hold", hold)?;
        d.set_item("triggers", to_py(py, &r.watchdog.counts)?)?;
        d.set_item("torque_rate_hits", r.torque_rate_hits)?;
        d.set_item("stream", to_py(py, &r.stream)?)?;
        d.set_item("tare_done", r.tare_done)?;
        Ok(d.into_any())
    }

    /// Whether the controller has a safety layer (a sensor, a search, a
    /// watchdog trigger, a torque-rate limit or a stream's shaping): where
    /// it has, `summary.json` carries `safety`.
    #[getter]
    fn has_safety(&self) -> bool {
        self.drc.has_safety()
    }

    /// The scenario's control period, s.
    #[getter]
    fn control_period(&self) -> f64 {
        self.control_period
    }

    /// Number of joints.
    #[getter]
    fn nv(&self) -> usize {
        self.nv
    }

    /// The delay `T`, s.
    #[getter]
    fn delay(&self) -> f64 {
        self.state.first().copied().unwrap_or(0.0)
    }

    /// The path variable `l` of the last step, s.
    #[getter]
    fn path_variable(&self) -> f64 {
        self.drc.signals().path_variable
    }

    /// The reference position `x_d` of the last step (world, m).
    #[getter]
    fn reference_position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.drc.signals().reference_position.as_slice())
    }

    /// The signals of the last step: path variable, delay, delay rate,
    /// reference position and velocity, tool position, IK residual, and the
    /// time the path has been held (`held_time`, s: watchdog holds and the
    /// approach's partial hold; the on-time path variable is
    /// `t − held_time − path start`), and the force the laws saw
    /// (`law_force`, N).
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.drc.signals();
        let d = PyDict::new(py);
        d.set_item("path_variable", s.path_variable)?;
        d.set_item("delay", s.delay)?;
        d.set_item("delay_rate", s.delay_rate)?;
        d.set_item(
            "reference_position",
            vector(py, s.reference_position.as_slice()),
        )?;
        d.set_item(
            "reference_velocity",
            vector(py, s.reference_velocity.as_slice()),
        )?;
        d.set_item("tool_position", vector(py, s.tool_position.as_slice()))?;
        d.set_item("ik_residual", s.ik_residual)?;
        d.set_item("held_time", s.held_time)?;
        d.set_item("law_force", s.law_force)?;
        Ok(d)
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyController>()
}
