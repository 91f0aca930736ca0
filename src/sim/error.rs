//! [`SimError`]: why a simulation could not be set up or run.

use crate::control::ControlError;
use crate::dynamics::DynamicsError;

/// A simulation failure.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is invalid.
    #[error("simulation setting {name}: {reason}")]
    Setting {
        /// Which.
        name: &'static str,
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
