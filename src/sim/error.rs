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
}

impl std::fmt::Display for SimSetting {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SimSetting::Dt => "dt",
            SimSetting::Duration => "duration",
            SimSetting::ControlPeriod => "control period",
            SimSetting::InitialState => "initial state",
            SimSetting::Torque => "tau",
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
