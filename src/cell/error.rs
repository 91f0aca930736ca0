//! [`CellError`]: why a cell could not be built or changed. Each variant
//! names the part at fault by a typed id (an index, a setting), so that
//! the scenario layer can turn it into `file:line: field: reason` without
//! reading the message.

use crate::contact::ContactError;

/// A cell that could not be built, changed or run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CellError {
    /// The initial joint positions do not fit the model.
    #[error("{0}")]
    InitialQ(String),
    /// The approach to the expected contact cannot be planned
    /// ([`crate::drc::approach`]).
    #[error("approach: {0}")]
    Approach(crate::drc::approach::ApproachError),
    /// An environment object parameter is invalid; `object` indexes the
    /// objects in the order they were added.
    #[error("environment object {object} ('{name}'): {field}: {reason}")]
    Object {
        /// Index of the object.
        object: usize,
        /// Its name.
        name: String,
        /// The parameter (`stiffness`, `damping`, `friction`, `position`).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The contact model could not be built; `object` is the object at
    /// fault when the error names one.
    #[error("{source}")]
    Contacts {
        /// Index of the object at fault, if one.
        object: Option<usize>,
        /// Why.
        source: ContactError,
    },
    /// No path was given, or it is invalid.
    #[error("{0}")]
    Path(String),
    /// The path leaves the robot's workspace.
    #[error("{0}")]
    Workspace(String),
    /// The inner loop could not be built.
    #[error("{0}")]
    Inner(String),
    /// A delay law is invalid; `law` indexes the laws in the order given.
    #[error("delay law {law} (contact '{contact}'): {field}: {reason}")]
    Law {
        /// Index of the law.
        law: usize,
        /// Its contact.
        contact: String,
        /// The parameter at fault (`contact`, `alpha`, or `law` for the whole).
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The delay mode is invalid (a directional normal that is zero).
    #[error("{0}")]
    Mode(String),
    /// The force filter's cut-off is invalid.
    #[error("{0}")]
    ForceFilter(String),
    /// The reference-rate filter's cut-off is invalid.
    #[error("{0}")]
    RateFilter(String),
    /// The plant's model changes are invalid (a payload on the base, a
    /// mass scale that is not positive).
    #[error("plant: {0}")]
    Plant(String),
    /// The torque limits or QP settings are invalid.
    #[error("{0}")]
    TorqueLimits(String),
    /// The force sensor's processing, the watchdog or the torque-rate limit.
    #[error("{0}")]
    Safety(String),
    /// A simulation setting is invalid.
    #[error("{reason}")]
    Sim {
        /// Which.
        setting: crate::sim::SimSetting,
        /// The simulator's message.
        reason: String,
    },
    /// No contact or environment object has that name.
    #[error("no {what} named '{name}' (have: {known})")]
    UnknownName {
        /// `contact` or `object`.
        what: &'static str,
        /// The name asked for.
        name: String,
        /// The names there are.
        known: String,
    },
    /// A frame (the tool) that is not in the robot model.
    #[error(transparent)]
    Model(#[from] crate::dynamics::DynamicsError),
    /// The run failed (divergence, a controller error).
    #[error(transparent)]
    Run(#[from] crate::sim::SimError),
    /// Writing a run's files failed.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
}
