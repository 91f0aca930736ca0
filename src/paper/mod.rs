//! The paper's section-4 experiment, built from the generic parts: the
//! 1-DOF URDF rig, a task-space PD on its tool point, a straight-line path,
//! a linear delay law and a surface present between two instants.
//!
//! Nothing here is specific to one degree of freedom except the choice of
//! robot: the experiment is a [`Cell`](crate::cell::Cell) assembled by the same
//! [`CellBuilder`](crate::cell::CellBuilder) that assembles the arms' cells, with the same
//! [`DrcController`](crate::drc::DrcController), [`TaskPd`](crate::control::TaskPd)
//! and [`Simulator`](crate::sim::Simulator).
//!
//! The surface is a plane with outward normal `−x`, placed so that contact
//! starts at `x = 0` (the tool is a 1 cm sphere at the cart origin, the
//! plane sits at `x = 1 cm`): the penetration is the paper's `x` and
//! `F_e = k_e x`.
//!
//! # One source of defaults
//!
//! [`PaperParams::default`] reads the bundled `scenarios/paper_sdof.toml`
//! (embedded in the crate) for every value it sets (stiffness, contact
//! window, path, α, gains, time step, duration, integrator) and the
//! bundled `robots/paper_sdof.urdf` for the mass and damping; the command
//! line's `delayref paper` options default to it. A test checks that the
//! cell built from the defaults runs bit for bit like the scenario file.
//!
//! # Files
//!
//! * this file: [`PaperParams`] and its defaults, [`PaperError`];
//! * `experiment.rs`: the cell ([`build`]), a reduced run ([`run`]) and the
//!   linearisation ([`linearize`]).
//!
//! One case as `delayref paper` prints it, with the figures 3–10, is the
//! application crate's (`app/src/paper_report.rs`).

mod experiment;

pub use experiment::{
    build, linearize, model, run, surface, Linearization, PaperRun, SURFACE, TOOL_RADIUS,
};

use crate::analysis::SdofDrc;
use crate::scenario::Scenario;
use crate::sim::{ControlRate, Integrator};

/// The bundled scenario of the experiment, the source of [`PaperParams::default`].
pub const SCENARIO_TOML: &str = include_str!("../../scenarios/paper_sdof.toml");

/// α of the paper's "unstable" case (figures 7–10), 1/(N·s); the paper's
/// own text gives 100.
pub const UNSTABLE_ALPHA: f64 = 100.0;

/// The experiment's parameters. Defaults ([`Default`]) are those of the
/// bundled `scenarios/paper_sdof.toml` and `robots/paper_sdof.urdf`, which
/// are the paper's section 4 where it gives them; the path speed `b` and
/// length are not given there and are chosen there (0.1 m/s for 10 s of
/// path time).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperParams {
    /// Mass, kg (paper: 19).
    pub m: f64,
    /// Internal damping, N·s/m (paper: 20).
    pub c: f64,
    /// Surface stiffness, N/m (paper: 10).
    pub ke: f64,
    /// PD proportional gain, N/m (paper: 4000).
    pub kp: f64,
    /// PD derivative gain, N·s/m (paper: 370).
    pub kd: f64,
    /// Path speed `b = dg/dl`, m/s (not in the paper; 0.1).
    pub speed: f64,
    /// Delay law gain α, 1/(N·s) (paper: 1, and 100 for the unstable case).
    pub alpha: f64,
    /// Surface appears, s (paper: 3).
    pub contact_start: f64,
    /// Surface removed (`t_ev`), s (paper: 6).
    pub contact_end: f64,
    /// Path length in path time `l_f`, s (10).
    pub path_duration: f64,
    /// Simulated time, s (25).
    pub duration: f64,
    /// Integration step, s (1 ms).
    pub dt: f64,
    /// Control rate (1 kHz, zero-order hold).
    pub control: ControlRate,
    /// Integrator (RK4).
    pub integrator: Integrator,
}

impl Default for PaperParams {
    /// The values of the bundled scenario and URDF (module docs).
    fn default() -> Self {
        Self::from_bundled_scenario().expect(
            "the bundled paper_sdof scenario and URDF hold every default (tests/paper_sdof.rs)",
        )
    }
}

impl PaperParams {
    /// Reads the defaults from [`SCENARIO_TOML`] and the bundled URDF.
    pub fn from_bundled_scenario() -> Result<Self, PaperError> {
        let scenario = Scenario::from_str_at(SCENARIO_TOML, "scenarios/paper_sdof.toml".into())
            .map_err(|e| PaperError::Defaults(e.to_string()))?;
        let num = |path: &str| -> Result<f64, PaperError> {
            scenario
                .get(path)
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .ok_or_else(|| PaperError::Defaults(format!("{path} is not a number")))
        };
        let path_duration = num("path.timing.duration")?;
        let length = num("path.end[0]")? - num("path.start[0]")?;
        let integrator: Integrator = scenario
            .get("sim.integrator")
            .and_then(|v| v.try_into().ok())
            .ok_or_else(|| PaperError::Defaults("sim.integrator".into()))?;
        let rig = crate::robots::PAPER_SDOF.model()?;
        Ok(Self {
            m: rig.moving_mass(),
            c: rig.limits().damping[0],
            ke: num("environment[0].stiffness")?,
            kp: num("inner.kp")?,
            kd: num("inner.kd")?,
            speed: length / path_duration,
            alpha: num("drc.law[0].alpha")?,
            contact_start: num("environment[0].active[0]")?,
            contact_end: num("environment[0].active[1]")?,
            path_duration,
            duration: num("sim.duration")?,
            dt: num("sim.dt")?,
            control: ControlRate::Period(num("sim.control_period")?),
            integrator,
        })
    }
}

/// A parameter of the experiment is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("paper experiment: {name} = {value}: {reason}")]
pub struct ParamError {
    /// Which parameter.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// The requirement.
    pub reason: &'static str,
}

/// Any failure building or running the experiment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PaperError {
    /// A parameter is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// Contact configuration failed.
    #[error(transparent)]
    Contact(#[from] crate::contact::ContactError),
    /// Controller configuration failed.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// The path is invalid.
    #[error(transparent)]
    Path(#[from] crate::path::PathError),
    /// The delay law is invalid.
    #[error(transparent)]
    Law(#[from] crate::drc::LawError),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] crate::sim::SimError),
    /// The cell could not be built or run.
    #[error(transparent)]
    Cell(crate::cell::CellError),
    /// The bundled scenario does not hold a default.
    #[error("bundled paper scenario: {0}")]
    Defaults(String),
    /// Writing the figures or the record failed.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
    /// The linear analysis failed.
    #[error(transparent)]
    Analysis(Box<crate::analysis::AnalysisError>),
}

impl PaperParams {
    /// Checks every parameter (finite; positive masses, stiffnesses and
    /// times; α ≥ 0; a contact window inside the run).
    pub fn validate(&self) -> Result<(), ParamError> {
        let check = |name, value: f64, ok: bool, reason| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(ParamError {
                    name,
                    value,
                    reason,
                })
            }
        };
        check("m", self.m, self.m > 0.0, "mass must be positive")?;
        check("c", self.c, self.c >= 0.0, "damping must be non-negative")?;
        check(
            "ke",
            self.ke,
            self.ke >= 0.0,
            "stiffness must be non-negative",
        )?;
        check("kp", self.kp, self.kp >= 0.0, "gain must be non-negative")?;
        check("kd", self.kd, self.kd >= 0.0, "gain must be non-negative")?;
        check(
            "speed",
            self.speed,
            self.speed > 0.0,
            "path speed must be positive",
        )?;
        check(
            "alpha",
            self.alpha,
            self.alpha >= 0.0,
            "α must be non-negative",
        )?;
        check("dt", self.dt, self.dt > 0.0, "time step must be positive")?;
        check(
            "duration",
            self.duration,
            self.duration > 0.0,
            "duration must be positive",
        )?;
        check(
            "path_duration",
            self.path_duration,
            self.path_duration > 0.0,
            "path duration must be positive",
        )?;
        check(
            "contact_start",
            self.contact_start,
            self.contact_start >= 0.0,
            "must be non-negative",
        )?;
        if self.contact_end.is_nan() || self.contact_end <= self.contact_start {
            return Err(ParamError {
                name: "contact_end",
                value: self.contact_end,
                reason: "must come after contact_start",
            });
        }
        Ok(())
    }

    /// The closed-form view of these parameters.
    pub fn sdof(&self) -> SdofDrc {
        SdofDrc {
            m: self.m,
            c: self.c,
            ke: self.ke,
            kp: self.kp,
            kd: self.kd,
            b: self.speed,
        }
    }
}
