//! [`SimError`]: why a simulation could not be set up or run.

use crate::control::ControlError;
use crate::dynamics::DynamicsError;

/// Which simulation setting or input is at fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimSetting {
    /// The integration step.
    Dt,
    /// The simulated duration.
    Duration,
    /// The control period.
    ControlPeriod,
    /// The state given to [`Simulator::set_state`](super::Simulator::set_state).
    InitialState,
    /// The torque given to [`Simulator::step_plant`](super::Simulator::step_plant).
    Torque,
    /// A field of the [`PlantSettings`](super::PlantSettings).
    Plant(&'static str),
    /// A field of the [`SensorSettings`](super::SensorSettings).
    Sensor(&'static str),
    /// [`SimSettings::max_omega_h`](super::SimSettings::max_omega_h).
    MaxOmegaH,
    /// [`SimSettings::max_substeps`](super::SimSettings::max_substeps).
    MaxSubsteps,
}

impl std::fmt::Display for SimSetting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SimSetting::Dt => "dt",
            SimSetting::Duration => "duration",
            SimSetting::ControlPeriod => "control period",
            SimSetting::InitialState => "initial state",
            SimSetting::Torque => "tau",
            SimSetting::MaxOmegaH => "max_omega_h",
            SimSetting::MaxSubsteps => "max_substeps",
            SimSetting::Plant(field) | SimSetting::Sensor(field) => field,
        })
    }
}

/// A simulation failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is invalid.
    #[error("simulation setting {name}: {reason}")]
    Setting {
        /// Which.
        name: SimSetting,
        /// Why.
        reason: String,
    },
    /// A contact too stiff for the step: it would need more substeps than
    /// [`SimSettings::max_substeps`](super::SimSettings::max_substeps)
    /// allows ([`crate::sim`]'s "Stiff contacts" states the bound).
    #[error(transparent)]
    StiffContact(Box<StiffContact>),
    /// The state became NaN or infinite (the closed loop diverged).
    #[error("the simulation diverged at t = {t} s (state not finite)")]
    Diverged {
        /// When.
        t: f64,
    },
    /// The controller failed.
    #[error("controller failed at t = {t} s: {source}")]
    Control {
        /// When.
        t: f64,
        /// Why.
        source: ControlError,
    },
    /// A dynamics call failed (sizes).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

/// The friction's share of a refusal, when it has one.
fn friction_note(friction_dt: f64) -> String {
    if friction_dt > 0.0 {
        format!(", and RK4's explicit friction (c_f/m) dt = {friction_dt:.4e}")
    } else {
        String::new()
    }
}

/// Why a contact was refused ([`SimError::StiffContact`]): everything a
/// user needs to fix the cell, by name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "contact '{contact}' at t = {t} s: k = {stiffness:.4e} N/m, b = {damping:.4e} N·s/m against an effective mass of {effective_mass:.4e} kg \
     (ω = {omega:.4e} rad/s): ω²dt² + 2(b/m)dt = {explicit_bound:.4e} at dt = {dt} s (explicit Euler needs < 4){}; \
     it needs {substeps_needed} substeps of ω h ≤ {max_omega_h}, more than sim.max_substeps = {max_substeps}: \
     a step of {resolving_step:.3e} s resolves it (sim.dt), or raise sim.max_substeps",
    friction_note(*friction_dt)
)]
pub struct StiffContact {
    /// The contact's name.
    pub contact: String,
    /// When it was met, s.
    pub t: f64,
    /// Its stiffness `k`, N/m.
    pub stiffness: f64,
    /// Its damping `b`, N·s/m.
    pub damping: f64,
    /// `k / ω²`, kg: the effective mass of its stiffest mode (for a point
    /// contact `1 / (nᵀ J M⁻¹ Jᵀ n)`).
    pub effective_mass: f64,
    /// `ω`, rad/s.
    pub omega: f64,
    /// `ω² dt² + 2 (b/m) dt` at the step `dt`.
    pub explicit_bound: f64,
    /// `(c_f/m) dt`, the friction's slope, where it limits the step (RK4,
    /// whose friction is explicit; 0 otherwise).
    pub friction_dt: f64,
    /// The step, s.
    pub dt: f64,
    /// The substeps it needs.
    pub substeps_needed: u64,
    /// The substeps allowed.
    pub max_substeps: u32,
    /// The accuracy bound per substep.
    pub max_omega_h: f64,
    /// The largest step that needs no substep: `max_omega_h / ω`, s.
    pub resolving_step: f64,
}
