//! The experiment as a [`Cell`]: the rig, its surface, a run reduced to
//! the paper's figures of merit, and the linearised loop.

use nalgebra::{Matrix3, Vector3};

use super::{PaperError, PaperParams};
use crate::cell::{Cell, CellBuilder};
use crate::contact::{EnvObject, EnvShape};
use crate::control::{InnerLoopConfig, TaskPdGains};
use crate::drc::LawConfig;
use crate::model::Model;
use crate::path::StraightLine;
use crate::sim::{ControlRate, Recorder, SimSettings};
use crate::spatial::{Inertia, Se3};

/// Radius of the rig's tool sphere, m (in `robots/paper_sdof.urdf`).
pub const TOOL_RADIUS: f64 = 0.01;
/// Name of the surface contact.
pub const SURFACE: &str = "surface";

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
        ..SimSettings::default()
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
        // The paper's DRC reads the force as measured, and its reference
        // velocity is g′(l) l̇ with the l̇ of that force.
        .force_filter(None)
        .rate_filter(None)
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
