//! The paper's section-4 experiment, built from the generic parts: the
//! 1-DOF URDF rig, a task-space PD on its tool point, a straight-line path,
//! a linear delay law and a surface present between two instants.
//!
//! Nothing here is specific to one degree of freedom except the choice of
//! robot: the experiment is a [`Cell`] assembled by the same
//! [`CellBuilder`] that assembles the arms' cells, with the same
//! [`DrcController`](crate::drc::DrcController), [`TaskPd`](crate::control::TaskPd)
//! and [`Simulator`](crate::sim::Simulator).
//!
//! The surface is a plane with outward normal `−x`, placed so that contact
//! starts at `x = 0` (the tool is a 1 cm sphere at the cart origin, the
//! plane sits at `x = 1 cm`): the penetration is the paper's `x` and
//! `F_e = k_e x`.

use nalgebra::{Matrix3, Vector3};

use crate::analysis::SdofDrc;
use crate::cell::{Cell, CellBuilder};
use crate::contact::{EnvObject, EnvShape};
use crate::control::{InnerLoopConfig, TaskPdGains};
use crate::drc::LawConfig;
use crate::model::Model;
use crate::path::StraightLine;
use crate::sim::{ControlRate, Integrator, Recorder, SimSettings};
use crate::spatial::{Inertia, Se3};

/// Radius of the rig's tool sphere, m (in `robots/paper_sdof.urdf`).
pub const TOOL_RADIUS: f64 = 0.01;
/// Name of the surface contact.
pub const SURFACE: &str = "surface";

/// The experiment's parameters. Defaults are the paper's section 4 where it
/// gives them; the path speed `b` and length are not given there and are
/// chosen here (0.1 m/s for 10 s of path time).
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
    fn default() -> Self {
        Self {
            m: 19.0,
            c: 20.0,
            ke: 10.0,
            kp: 4000.0,
            kd: 370.0,
            speed: 0.1,
            alpha: 1.0,
            contact_start: 3.0,
            contact_end: 6.0,
            path_duration: 10.0,
            duration: 25.0,
            dt: 1e-3,
            control: ControlRate::Period(1e-3),
            integrator: Integrator::Rk4,
        }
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

/// The rig's model with mass `m` and damping `c`.
pub fn model(m: f64, c: f64) -> Result<Model, PaperError> {
    let mut model = Model::from_urdf_str(crate::robots::PAPER_SDOF_URDF)?;
    let side: f64 = 0.2;
    let i = m * 2.0 * side * side / 12.0;
    model.set_body_inertia(
        1,
        Inertia::from_com(m, Vector3::zeros(), Matrix3::from_diagonal_element(i)),
    )?;
    model.set_damping(0, c)?;
    Ok(model)
}

/// The surface.
pub fn surface(p: &PaperParams) -> EnvObject {
    EnvObject::new(
        SURFACE,
        EnvShape::Plane {
            normal: -Vector3::x(),
        },
        Se3::new(Matrix3::identity(), Vector3::new(TOOL_RADIUS, 0.0, 0.0)),
        p.ke,
    )
    .active_between(p.contact_start, p.contact_end)
}

/// Builds the experiment as a [`Cell`], at rest at `x = 0`, `t = 0`.
pub fn build(p: &PaperParams) -> Result<Cell, PaperError> {
    p.validate()?;
    let model = model(p.m, p.c)?;
    let tool = model.frame_id("tool")?;
    let settings = SimSettings {
        dt: p.dt,
        duration: p.duration,
        integrator: p.integrator,
        control: p.control,
    };
    let path = StraightLine::new(
        Vector3::zeros(),
        Vector3::new(p.speed * p.path_duration, 0.0, 0.0),
        p.path_duration,
        Matrix3::identity(),
    )?;
    // The path runs along the rig's one prismatic axis: the workspace
    // check (an IK along the path) has nothing to find.
    CellBuilder::new(model, tool, &[0.0])
        .object(surface(p))
        .path(Box::new(path), 0.0)
        .law(SURFACE, LawConfig::Linear { alpha: p.alpha })
        .inner_loop(InnerLoopConfig::TaskPd(TaskPdGains::position(p.kp, p.kd)))
        .sim(settings)
        // The paper's DRC reads the force as measured.
        .force_filter(None)
        .skip_workspace_check()
        .build()
        .map_err(PaperError::Cell)
}

/// What a run measured, next to the closed forms.
#[derive(Clone, Debug)]
pub struct PaperRun {
    /// Every signal.
    pub recorder: Recorder,
    /// Mean contact force over the last 10 % of the contact, N.
    pub steady_force: f64,
    /// Mean penetration over the same span, m.
    pub steady_penetration: f64,
    /// Delay `T` at the removal of the surface, s.
    pub delay_at_removal: f64,
    /// Delay at the end of the run, s.
    pub final_delay: f64,
    /// `α k_e ∫ x dt` over the contact (trapezoids between recorded samples in contact), s.
    pub delay_formula: f64,
    /// First time with `l ≥ l_f`, s (None: not completed within the run).
    pub completion_time: Option<f64>,
    /// Largest contact force, N.
    pub max_force: f64,
    /// Largest |control force|, N.
    pub max_control: f64,
    /// Reference and path variable averaged over the same span as `steady_force`.
    pub steady_reference: f64,
    /// See `steady_reference`.
    pub steady_path_variable: f64,
}

/// Runs the experiment and reduces the record.
pub fn run(p: &PaperParams) -> Result<PaperRun, PaperError> {
    let out = build(p)?.run().map_err(PaperError::Cell)?;
    Ok(reduce(p, out.recorder))
}

fn reduce(p: &PaperParams, rec: Recorder) -> PaperRun {
    let col = |n: &str| rec.column(n).expect("recorder column");
    let t = col("t");
    let f = col(&format!("F_{SURFACE}"));
    let depth = col(&format!("depth_{SURFACE}"));
    let delay = col("T");
    let l = col("l");
    let xd = col("xd_x");
    let tau = col("tau0");
    let span = 0.1 * (p.contact_end - p.contact_start);
    let mean_over = |v: &[f64]| {
        let (s, n) = t
            .iter()
            .zip(v)
            .filter(|(ti, _)| **ti >= p.contact_end - span && **ti < p.contact_end)
            .fold((0.0, 0usize), |(s, n), (_, x)| (s + x, n + 1));
        if n == 0 {
            f64::NAN
        } else {
            s / n as f64
        }
    };
    let at = |target: f64, v: &[f64]| {
        let i = t.iter().position(|ti| *ti >= target).unwrap_or(t.len() - 1);
        v[i]
    };
    // ∫ x dt over the contact: trapezoids between samples both in contact,
    // plus the part of a sample interval in which the surface appears or
    // goes (it does so between samples), held at the in-contact sample.
    let mut integral = 0.0;
    for k in 1..t.len() {
        let (a, b) = (t[k - 1], t[k]);
        match (depth[k - 1] > 0.0, depth[k] > 0.0) {
            (true, true) => integral += 0.5 * (depth[k] + depth[k - 1]) * (b - a),
            (true, false) if p.contact_end > a && p.contact_end <= b => {
                integral += depth[k - 1] * (p.contact_end - a)
            }
            (false, true) if p.contact_start > a && p.contact_start <= b => {
                integral += depth[k] * (b - p.contact_start)
            }
            _ => {}
        }
    }
    PaperRun {
        steady_force: mean_over(&f),
        steady_penetration: mean_over(&depth),
        steady_reference: mean_over(&xd),
        steady_path_variable: mean_over(&l),
        delay_at_removal: at(p.contact_end, &delay),
        final_delay: *delay.last().unwrap_or(&f64::NAN),
        delay_formula: p.alpha * p.ke * integral,
        completion_time: t
            .iter()
            .zip(&l)
            .find(|(_, li)| **li >= p.path_duration)
            .map(|(ti, _)| *ti),
        max_force: f.iter().fold(0.0, |m: f64, x| m.max(*x)),
        max_control: tau.iter().fold(0.0, |m: f64, x| m.max(x.abs())),
        recorder: rec,
    }
}

/// The closed loop linearised at its contact equilibrium.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Equilibrium `(x, ẋ, l)`.
    pub equilibrium: Vec<f64>,
    /// `∂F/∂w` there.
    pub jacobian: nalgebra::DMatrix<f64>,
    /// Its eigenvalues `(re, im)`, largest real part first.
    pub eigenvalues: Vec<(f64, f64)>,
    /// `det(sI − A)` scaled by `m` (eq. 13's form), highest power first.
    pub characteristic_polynomial: Vec<f64>,
}

/// Linearises the simulated closed loop (continuous control, surface
/// always present) at the equilibrium Newton finds from the closed-form
/// guess `(x_eq, 0, l_eq)`.
pub fn linearize(p: &PaperParams) -> Result<Linearization, PaperError> {
    let q = PaperParams {
        control: ControlRate::Continuous,
        contact_start: 0.0,
        contact_end: f64::INFINITY,
        path_duration: p
            .path_duration
            .max(10.0 * p.sdof().equilibrium_path_variable(p.alpha)),
        ..*p
    };
    let mut cell = build(&q)?;
    let s = q.sdof();
    let (sim, controller) = cell.parts_mut();
    let mut lin = crate::analysis::DrcClosedLoop::new(sim, controller, 1.0)
        .map_err(|e| PaperError::Analysis(Box::new(e)))?;
    let guess = [
        s.equilibrium_position(p.alpha),
        0.0,
        s.equilibrium_path_variable(p.alpha),
    ];
    let w = lin
        .equilibrium(&guess, 1e-12)
        .map_err(|e| PaperError::Analysis(Box::new(e)))?;
    let a = lin
        .linearize(&w)
        .map_err(|e| PaperError::Analysis(Box::new(e)))?;
    let poly = crate::analysis::characteristic_polynomial(&a)
        .into_iter()
        .map(|c| c * p.m)
        .collect();
    Ok(Linearization {
        eigenvalues: crate::analysis::eigenvalues(&a),
        characteristic_polynomial: poly,
        jacobian: a,
        equilibrium: w,
    })
}
