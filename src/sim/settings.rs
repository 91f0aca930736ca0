//! Simulation settings: step, duration, integrator and control rate.

use super::{SimError, SimSetting};

/// Fixed-step integration scheme.
///
/// The default, for the library and for scenario files alike, is
/// semi-implicit Euler: it is symplectic (no artificial energy gain),
/// costs one dynamics evaluation a step instead of RK4's four (the bundled
/// polishing run is 2.7× faster), and out of touch is the scheme MuJoCo
/// uses by default, which the cross-checks compare with; in touch its
/// step is linearly implicit and divided where a contact is stiff
/// ([`ContactIntegration`], [`crate::sim`]'s "Stiff contacts"). RK4 is the
/// choice for accuracy studies (energy, passive swings); in touch it is
/// divided too, with its explicit dampers counted for stability.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta (4 dynamics evaluations a step).
    Rk4,
    /// Semi-implicit (symplectic) Euler: `q̇ += dt q̈; q += dt q̇` (1 evaluation a step).
    #[default]
    SemiImplicitEuler,
}

/// How a step integrates the contacts' forces ([`crate::sim`]'s "Stiff
/// contacts").
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum ContactIntegration {
    /// In touch, the step is divided into substeps and the contacts'
    /// springs and dampers are linearly implicit: stable at any stiffness
    /// up to the stated bound, and refused past it.
    #[default]
    Implicit,
    /// The contacts' forces are explicit like every other force, in whole
    /// steps (the scheme before stiff contacts, bit for bit): stable only
    /// while `ω²dt² + 2(b/m)dt < 4`, which nothing checks. For references
    /// at a fine step; `numerics` still reports what the contacts asked.
    Explicit,
}

/// When the controller runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlRate {
    /// Inside every integrator stage (no sampling).
    Continuous,
    /// Every `period` s with a zero-order hold; `period` must be a whole
    /// number of simulation steps.
    Period(f64),
}

/// Simulation settings. `Default` is the one source of the defaults, for
/// the library and for scenario files: `dt` = 1 ms, semi-implicit Euler
/// (see [`Integrator`]), control at 1 kHz (the rate of a typical
/// torque-controlled arm), 10 s; a step in touch divided until each
/// contact's `ω h ≤ 0.5`, into at most 64 substeps ([`crate::sim`]'s
/// "Stiff contacts").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimSettings {
    /// Integration step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Integrator.
    pub integrator: Integrator,
    /// Control rate.
    pub control: ControlRate,
    /// The largest `ω h` a substep may take, `ω` the frequency of a
    /// contact's stiffest mode (rad/s) and `h` the substep (s); in
    /// (0, 1.5]. With RK4 the contact's damping and friction slope count
    /// too (`(b + c_f)/m · h`).
    pub max_omega_h: f64,
    /// The most substeps one step may be divided into (1 to 4096): a
    /// contact that needs more is refused ([`SimError::StiffContact`]).
    pub max_substeps: u32,
    /// How the contacts' forces are integrated.
    pub contact_integration: ContactIntegration,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            duration: 10.0,
            integrator: Integrator::SemiImplicitEuler,
            control: ControlRate::Period(1e-3),
            max_omega_h: 0.5,
            max_substeps: 64,
            contact_integration: ContactIntegration::Implicit,
        }
    }
}

/// Checks the substep settings (the one place they are checked).
pub(super) fn check_substeps(s: &SimSettings) -> Result<(), SimError> {
    if !(s.max_omega_h.is_finite() && s.max_omega_h > 0.0 && s.max_omega_h <= 1.5) {
        return Err(SimError::Setting {
            name: SimSetting::MaxOmegaH,
            reason: format!("{} must be in (0, 1.5]", s.max_omega_h),
        });
    }
    if !(1..=4096).contains(&s.max_substeps) {
        return Err(SimError::Setting {
            name: SimSetting::MaxSubsteps,
            reason: format!("{} must be from 1 to 4096", s.max_substeps),
        });
    }
    Ok(())
}

pub(super) fn check_duration(duration: f64) -> Result<(), SimError> {
    if duration.is_finite() && duration >= 0.0 {
        Ok(())
    } else {
        Err(SimError::Setting {
            name: SimSetting::Duration,
            reason: format!("{duration} must be finite and non-negative"),
        })
    }
}

/// Integration steps per control tick (1 when continuous).
pub(super) fn steps_per_control(dt: f64, control: ControlRate) -> Result<usize, SimError> {
    match control {
        ControlRate::Continuous => Ok(1),
        ControlRate::Period(p) => {
            let ratio = p / dt;
            if !(p.is_finite() && p > 0.0)
                || ratio < 0.999_999
                || (ratio - ratio.round()).abs() > 1e-6 * ratio
            {
                return Err(SimError::Setting {
                    name: SimSetting::ControlPeriod,
                    reason: format!("{p} s must be a positive whole multiple of dt = {dt} s"),
                });
            }
            Ok(ratio.round() as usize)
        }
    }
}
