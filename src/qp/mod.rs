//! Torque limits as a quadratic programme, solved every control tick with
//! Clarabel.
//!
//! # Formulation
//!
//! Decision variables `x = (τ, ṙ)`: the joint torques and, with
//! torque-aware path timing, the rate of change `ṙ` of the path rate (the
//! "path acceleration" `l̈` when no contact delays the path). The inner
//! loop's torque is affine in the path acceleration,
//! `τ_des(ṙ) = τ₀ + τ₁ ṙ`, and the objective is Gauss's principle of least
//! constraint around it plus a pull of `ṙ` towards a catch-up law:
//!
//! `min ½ (τ − τ₀ − τ₁ ṙ)ᵀ M⁻¹ (τ − τ₀ − τ₁ ṙ) + ½ w (ṙ − ṙ_des)²`
//!
//! i.e. the joint-acceleration error weighted by the mass matrix (the
//! kinetic-energy metric). Constraints: `τ_min ≤ τ ≤ τ_max` (simple
//! bounds — the reason τ is the variable), optional joint-acceleration
//! bounds `a_min ≤ M⁻¹ (τ − h) ≤ a_max`, and `ṙ_min ≤ ṙ ≤ ṙ_max`.
//! When no limit is active the optimum is `τ = τ₀` exactly.
//!
//! # Real-time shape
//!
//! The solver is built once with a fixed sparsity pattern (dense upper
//! triangle of `P`, dense constraint block, explicit zeros kept) and
//! presolve off; every tick only the values are updated in place
//! (`update_P`, `update_q`, `update_A`, `update_b`). When the solver does
//! not return `Solved` within its iteration limit (and its wall-clock
//! deadline, when one is set; `AlmostSolved` is not accepted), or an input
//! is not finite, the command falls back to the unconstrained torque
//! clamped to the limits, and the fallback is counted.
//!
//! With the joint limits, the QP without its (dense) acceleration rows is
//! solved first, and its optimum is kept where it meets every bound: it is
//! then the whole QP's optimum. The whole QP is solved only where a bound
//! binds, and at once on the tick after one where a bound was active
//! ([`TorqueQp::solve`]). The choice depends on the inputs alone, so runs
//! stay deterministic.
//!
//! # Files
//!
//! * this file: the settings ([`QpSettings`], [`Deadline`]) and [`QpError`];
//! * `bounds.rs`: the joint limits as viable acceleration bounds;
//! * `formulation.rs`: [`QpInput`] and how it becomes Clarabel's `P`, `q`,
//!   `A`, `b` (sparsity pattern built once, values written in place);
//! * `solver.rs`: [`TorqueQp`], the solver wrapper with its fallback;
//! * `stats.rs`: [`QpStats`] and the solve-time histogram.

mod bounds;
mod formulation;
mod solver;
mod stats;

pub use bounds::viable_acceleration_bounds;
pub use formulation::QpInput;
pub use solver::{Fallback, QpOutcome, TorqueQp};
pub use stats::QpStats;

/// How a tick's solve is cut short.
///
/// A simulation wants [`Deadline::Iterations`]: its signals then depend
/// only on its inputs, so two runs of the same cell are bit-identical on
/// any machine under any load. A real-time loop wants
/// [`Deadline::WallClock`], which falls back to the clamped torque when a
/// solve overruns, at the cost of results that depend on the machine.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Deadline {
    /// Only the iteration limit [`QpSettings::max_iter`] stops a solve
    /// (deterministic). The default, and what `delayref run` uses.
    #[default]
    Iterations,
    /// The iteration limit and a wall-clock limit per solve, s.
    WallClock(f64),
}

/// QP settings. `Default` is the one source of the defaults:
/// regularisation weight `w = 1e-3` (a path-rate change costs as much as a
/// 0.03 rad/s² acceleration error), iteration limit 50 (a solve on the
/// bundled arms takes 8–15), no wall-clock deadline (deterministic, see
/// [`Deadline`]), tolerances 1e-9, path-rate change limited to ±5 s⁻¹, no
/// joint-acceleration bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings {
    /// Weight `w` of the path-rate term.
    pub regularization: f64,
    /// Solver iteration limit.
    pub max_iter: u32,
    /// What else cuts a solve short.
    pub deadline: Deadline,
    /// Solver feasibility and gap tolerance.
    pub tolerance: f64,
    /// Bounds on `ṙ`, 1/s.
    pub path_rate_change_limit: f64,
    /// Joint-acceleration bound `|q̈| ≤ a`, rad/s² (None: no bound).
    pub joint_acceleration_limit: Option<f64>,
    /// Joint position and velocity limits as viable acceleration bounds
    /// ([`JointLimitSettings`], module `bounds`); None: the torque QP does
    /// not know the joints' ranges.
    pub joint_limits: Option<JointLimitSettings>,
}

/// The joints' position and velocity limits in the QP, as bounds on the
/// next control period's acceleration that stay **viable** (Del Prete,
/// "Joint position and velocity bounds in discrete-time acceleration/torque
/// control of robot manipulators", IEEE RA-L 3(1), 2018): the joint can
/// always stop within its range, less `margin`, at `acceleration`. The
/// ranges and speeds are the URDF's. `Default` is the one source of the
/// defaults: a margin of 0.02 rad (m) and 10 rad/s² (m/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimitSettings {
    /// Kept clear of each end of a joint's range, rad (m).
    pub margin: f64,
    /// The deceleration the bound plans to stop with, rad/s² (m/s²). It is
    /// not a cap on `|q̈|` ([`QpSettings::joint_acceleration_limit`] is). It
    /// must be within what the torque limits allow, or the QP falls back
    /// where the bound binds.
    pub acceleration: f64,
}

impl Default for JointLimitSettings {
    fn default() -> Self {
        Self {
            margin: 0.02,
            acceleration: 10.0,
        }
    }
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            regularization: 1e-3,
            max_iter: 50,
            deadline: Deadline::Iterations,
            tolerance: 1e-9,
            path_rate_change_limit: 5.0,
            joint_acceleration_limit: None,
            joint_limits: None,
        }
    }
}

/// A QP that cannot be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum QpError {
    /// A setting out of its range.
    #[error("{field} {value} must be {rule}")]
    Setting {
        /// Which.
        field: QpField,
        /// Its value.
        value: f64,
        /// Its range, in words.
        rule: &'static str,
    },
    /// The torque limits' vectors differ in length, or are empty.
    #[error("torque limits have lengths {min} and {max}")]
    LimitLengths {
        /// `tau_min`'s length.
        min: usize,
        /// `tau_max`'s length.
        max: usize,
    },
    /// A torque limit with `tau_min > tau_max`, or one that is NaN.
    #[error("every torque limit needs tau_min ≤ tau_max")]
    LimitOrder,
    /// The joint-limit margin leaves nothing of a joint's range.
    #[error("joint limit margin {margin} leaves nothing of {joint}'s range [{lower}, {upper}]")]
    EmptyRange {
        /// The joint.
        joint: String,
        /// The margin, rad (m).
        margin: f64,
        /// Its lower limit.
        lower: f64,
        /// Its upper limit.
        upper: f64,
    },
    /// Joint limits without a control period: their bounds are per period.
    #[error("joint limits: the bounds are per control period, which needs sampled control (a control period, not \"continuous\")")]
    NeedsPeriod,
    /// Clarabel refused the problem (its error's text: Clarabel's type is
    /// not `Clone`).
    #[error("the QP solver could not be set up: {0}")]
    Solver(String),
}

impl QpError {
    /// The setting at fault, where one is.
    pub fn field(&self) -> Option<QpField> {
        match self {
            Self::Setting { field, .. } => Some(*field),
            Self::EmptyRange { .. } => Some(QpField::JointLimitMargin),
            Self::LimitLengths { .. } | Self::LimitOrder => Some(QpField::TorqueLimits),
            Self::NeedsPeriod | Self::Solver(_) => None,
        }
    }
}

/// A [`QpSettings`] field (or the torque limits), as [`QpError`] names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum QpField {
    /// [`QpSettings::regularization`].
    Regularization,
    /// [`QpSettings::max_iter`].
    MaxIter,
    /// [`QpSettings::deadline`].
    Deadline,
    /// [`QpSettings::tolerance`].
    Tolerance,
    /// [`QpSettings::path_rate_change_limit`].
    PathRateChangeLimit,
    /// [`QpSettings::joint_acceleration_limit`].
    JointAccelerationLimit,
    /// [`JointLimitSettings::margin`].
    JointLimitMargin,
    /// [`JointLimitSettings::acceleration`].
    JointLimitAcceleration,
    /// The torque limits `tau_min`, `tau_max`.
    TorqueLimits,
}

impl std::fmt::Display for QpField {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Regularization => "regularization",
            Self::MaxIter => "iteration limit",
            Self::Deadline => "deadline",
            Self::Tolerance => "tolerance",
            Self::PathRateChangeLimit => "path-rate change limit",
            Self::JointAccelerationLimit => "joint acceleration limit",
            Self::JointLimitMargin => "joint limit margin",
            Self::JointLimitAcceleration => "joint limit acceleration",
            Self::TorqueLimits => "torque limits",
        })
    }
}

impl QpSettings {
    /// Checks every setting: positive weight, tolerance and deadline, a
    /// non-negative path-rate limit, at least one iteration, and a positive
    /// acceleration bound when there is one.
    pub fn validate(&self) -> Result<(), QpError> {
        let s = self;
        let bad = |field, value, rule| Err(QpError::Setting { field, value, rule });
        let deadline = match s.deadline {
            Deadline::WallClock(t) => t,
            Deadline::Iterations => 1.0,
        };
        // (field, value, within its range, the range in words)
        for (field, value, ok, rule) in [
            (
                QpField::Regularization,
                s.regularization,
                s.regularization > 0.0,
                "positive",
            ),
            (QpField::Deadline, deadline, deadline > 0.0, "positive (s)"),
            (
                QpField::Tolerance,
                s.tolerance,
                s.tolerance > 0.0,
                "positive",
            ),
            (
                QpField::PathRateChangeLimit,
                s.path_rate_change_limit,
                s.path_rate_change_limit >= 0.0,
                "non-negative",
            ),
        ] {
            if !ok {
                return bad(field, value, rule);
            }
        }
        if s.max_iter == 0 {
            return bad(QpField::MaxIter, 0.0, "at least 1");
        }
        if let Some(a) = s.joint_acceleration_limit {
            if a.is_nan() || a <= 0.0 {
                return bad(QpField::JointAccelerationLimit, a, "positive");
            }
        }
        if let Some(j) = s.joint_limits {
            if !(j.margin.is_finite() && j.margin >= 0.0) {
                return bad(
                    QpField::JointLimitMargin,
                    j.margin,
                    "finite and non-negative",
                );
            }
            if !(j.acceleration.is_finite() && j.acceleration > 0.0) {
                return bad(
                    QpField::JointLimitAcceleration,
                    j.acceleration,
                    "finite and positive",
                );
            }
        }
        Ok(())
    }
}
