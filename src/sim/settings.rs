//! Simulation settings: step, duration, integrator and control rate.

use super::{SimError, SimSetting};

/// Fixed-step integration scheme.
///
/// The default, for the library and for scenario files alike, is
/// semi-implicit Euler: it is symplectic (no artificial energy gain on
/// the penalty contacts), costs one dynamics evaluation a step instead of
/// RK4's four (the bundled polishing run is 2.7× faster), is stable for
/// the bundled contact stiffnesses at 1 ms (`ω dt ≈ 0.1`), and is the
/// scheme MuJoCo uses by default, which the cross-checks compare with.
/// RK4 is the choice for accuracy studies (energy, passive swings).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta (4 dynamics evaluations a step).
    Rk4,
    /// Semi-implicit (symplectic) Euler: `q̇ += dt q̈; q += dt q̇` (1 evaluation a step).
    #[default]
    SemiImplicitEuler,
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
/// torque-controlled arm), 10 s.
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
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            duration: 10.0,
            integrator: Integrator::SemiImplicitEuler,
            control: ControlRate::Period(1e-3),
        }
    }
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
