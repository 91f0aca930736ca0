//! [`CellError`]: why a cell could not be built or changed.
//!
//! A bad setting is [`CellError::Setting`]: the setting's [`FieldPath`] in
//! the cell's description (`drc.law[0].alpha`, `environment[1].stiffness`,
//! the scenario file's layout) and a typed [`Fault`]: the error of the
//! part that owns the value, unchanged, or one of the cell's own rules
//! ([`CellRule`]). No variant holds another error's text, so the scenario
//! layer adds `file:line` and nothing else, and a caller can match on the
//! cause.

use crate::contact::ContactError;
use crate::control::ControlError;
use crate::drc::approach::ApproachError;
use crate::drc::{DrcError, LawError};
use crate::dynamics::DynamicsError;
use crate::field::FieldPath;
use crate::sim::SimError;

/// A cell that could not be built, changed or run.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum CellError {
    /// A setting is invalid: `field` names it, `source` says why.
    #[error("{field}: {source}")]
    Setting {
        /// The setting, from the top of the cell's description.
        field: FieldPath,
        /// Why, as the owner of the value said it (boxed: the error stays
        /// small on the `Ok` path of every `Result` that carries it).
        source: Box<Fault>,
    },
    /// No contact or environment object has that name.
    #[error("no {what} named '{name}' (have: {})", known.join(", "))]
    UnknownName {
        /// `contact` or `object`.
        what: &'static str,
        /// The name asked for.
        name: String,
        /// The names there are.
        known: Vec<String>,
    },
    /// The run failed (divergence, a controller error).
    #[error(transparent)]
    Run(#[from] SimError),
    /// Writing a run's files failed.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// The writer's message (an I/O or a plotting error; neither type
        /// is `Clone`).
        reason: String,
    },
    /// Writing `run.mcap` failed (shared: the error is not `Clone`).
    #[error(transparent)]
    Mcap(std::sync::Arc<crate::mcap::McapError>),
}

impl CellError {
    /// A bad setting.
    pub fn setting(field: FieldPath, source: impl Into<Fault>) -> Self {
        Self::Setting {
            field,
            source: Box::new(source.into()),
        }
    }

    /// The setting at fault, for [`Setting`](Self::Setting).
    pub fn field(&self) -> Option<&FieldPath> {
        match self {
            Self::Setting { field, .. } => Some(field),
            _ => None,
        }
    }
}

/// Why a setting is invalid: the owning part's own error, or a rule of the
/// cell's.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum Fault {
    /// The DRC controller's builder refused it.
    #[error(transparent)]
    Drc(DrcError),
    /// The torque limiter's QP refused it.
    #[error(transparent)]
    Qp(crate::qp::QpError),
    /// A delay law could not be built or fails `check_law`.
    #[error(transparent)]
    Law(LawError),
    /// The inner loop refused it.
    #[error(transparent)]
    Control(ControlError),
    /// The contact model refused it (said without the object's name,
    /// which the field path gives).
    #[error("{}", contact_reason(.0))]
    Contact(ContactError),
    /// The approach cannot be planned.
    #[error(transparent)]
    Approach(ApproachError),
    /// The plant's model change (`PlantModel::apply`) refused it.
    #[error(transparent)]
    Plant(crate::sim::PlantModelError),
    /// A model lookup refused it (a frame that is not in the plant's model).
    #[error("{0}")]
    Model(std::sync::Arc<crate::model::ModelError>),
    /// Kinematics refused it (a frame that is not in the model).
    #[error(transparent)]
    Dynamics(DynamicsError),
    /// The simulator refused it.
    #[error(transparent)]
    Sim(SimError),
    /// The output settings refused it.
    #[error(transparent)]
    Output(super::OutputError),
    /// One of the cell's own rules.
    #[error(transparent)]
    Rule(CellRule),
}

macro_rules! fault_from {
    ($($t:ty => $v:ident),* $(,)?) => {$(
        impl From<$t> for Fault {
            fn from(e: $t) -> Self {
                Fault::$v(e)
            }
        }
    )*};
}
fault_from!(DrcError => Drc, LawError => Law, ControlError => Control, ContactError => Contact,
    ApproachError => Approach, DynamicsError => Dynamics, SimError => Sim, CellRule => Rule,
    super::OutputError => Output, crate::qp::QpError => Qp, crate::sim::PlantModelError => Plant);

fn contact_reason(e: &ContactError) -> String {
    match e {
        ContactError::Object { fault, .. } => fault.to_string(),
        other => other.to_string(),
    }
}

impl Fault {
    /// A [`DrcError`] as a fault of the field the cell names: the error of
    /// the part it wraps (the QP's, a law's), so that its context is said
    /// once, by the field path.
    pub fn from_drc(e: DrcError) -> Self {
        match e {
            DrcError::TorqueLimits(q) => Fault::Qp(q),
            DrcError::Law { source, .. } => Fault::Law(source),
            other => Fault::Drc(other),
        }
    }
}

impl From<crate::model::ModelError> for Fault {
    fn from(e: crate::model::ModelError) -> Self {
        Fault::Model(std::sync::Arc::new(e))
    }
}

/// The rules the cell checks itself, where no part below owns the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CellRule {
    /// The initial joint positions do not fit the model.
    #[error("has {len} values but the model has {} joints ({})", joints.len(), joints.join(", "))]
    InitialQ {
        /// How many were given.
        len: usize,
        /// The model's joints, in velocity order.
        joints: Vec<String>,
    },
    /// An initial joint position outside the joint's URDF range.
    #[error("{q} is outside joint '{joint}''s range [{}, {}]", range[0], range[1])]
    OutsideRange {
        /// The joint.
        joint: String,
        /// The position given, rad or m.
        q: f64,
        /// Its `[lower, upper]`, rad or m.
        range: [f64; 2],
    },
    /// No path was given.
    #[error("the cell has no path")]
    NoPath,
    /// A value that must be finite.
    #[error("{0} must be finite")]
    NotFinite(f64),
    /// The path leaves the robot's workspace.
    #[error("leaves the workspace of '{frame}': at l = {l:.3} s the point [{:.4}, {:.4}, {:.4}] m cannot be reached (IK residual {residual:.4})", point[0], point[1], point[2])]
    Unreachable {
        /// The tool frame.
        frame: String,
        /// The path variable, s.
        l: f64,
        /// The path's point there, m.
        point: [f64; 3],
        /// The IK's residual there.
        residual: f64,
    },
    /// A law for a contact the cell does not have.
    #[error(transparent)]
    UnknownContact(crate::drc::UnknownContact),
    /// Two laws for one contact.
    #[error("two delay laws for contact '{0}'")]
    DuplicateLaw(String),
    /// `rate_filter = "auto"` chose a cut-off too high for the period.
    #[error("\"auto\" chose {hz} Hz from the approach's force-loop rate (drc.approach.force_loop_rate = {rate} s⁻¹): too high for the control period {period} s (2π·f_c·period must be < 1)")]
    AutoTooHigh {
        /// The cut-off chosen, Hz.
        hz: f64,
        /// The force loop's rate it was chosen from, s⁻¹.
        rate: f64,
        /// The control period, s.
        period: f64,
    },
    /// `rate_filter = "auto"` without what it is chosen from.
    #[error("{}", .0.reason())]
    AutoUnavailable(AutoMissing),
    /// A feature that runs once per control tick, under continuous control.
    #[error("{0} runs once per control tick, which needs sampled control (a control period, not \"continuous\")")]
    NeedsSampledControl(&'static str),
}

/// What `rate_filter = "auto"` lacks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum AutoMissing {
    /// No `[drc.approach]`.
    Approach,
    /// The approach keeps the law's own loop (`regulate = false`).
    Regulation,
    /// A position stream states no stiffness.
    StreamStiffness,
    /// The inner loop's gains give no stiffness along the normal.
    Stiffness,
}

impl AutoMissing {
    fn reason(self) -> &'static str {
        match self {
            Self::Approach => "\"auto\" is chosen from the approach's regulated force loop: it needs [drc.approach] (a path that touches its planned surface)",
            Self::Regulation => "\"auto\" is chosen from the approach's regulated force loop, and [drc.approach] regulate = false keeps the law's own: give drc.rate_filter in Hz",
            Self::StreamStiffness => "\"auto\" needs the inner loop's stiffness along the surface's normal, which a position stream (the robot's own servo) does not state",
            Self::Stiffness => "\"auto\" needs the inner loop's stiffness along the surface's normal, and inner.kp gives none there (zero or not finite)",
        }
    }
}
