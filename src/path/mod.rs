//! Task-space paths `g(l)` in SE(3), with analytic derivatives in the path
//! variable `l`.
//!
//! # Conventions
//!
//! * `l` is nominal path time (s): with no delay, `l = t − t₀`.
//! * Positions are world-frame (m); `velocity = dp/dl` (m/s),
//!   `acceleration = d²p/dl²` (m/s²).
//! * Orientations are world-frame rotation matrices `world_from_tool`;
//!   `angular_velocity` is the world-frame ω with `dR/dl = [ω]× R` (rad/s),
//!   `angular_acceleration = dω/dl`.
//! * Outside `[0, duration]` a path holds its end point with zero
//!   derivatives (before the start: the start; after the end: the end).
//!
//! The time derivative of the reference under DRC is `ẋ_d = g′(l) l̇`.

mod curve;
pub mod height_field;
mod line;
pub mod poses;
mod surface;
mod timed;
mod timing;

pub use curve::{Curve, Segment};
pub use height_field::{HeightField, Projection};
pub use line::StraightLine;
pub use poses::{Pose, PoseList, PoseListError, PosePath};
pub use surface::{Surface, SurfacePath, PROJECTED_STEP};
pub use timed::TimedPath;
pub use timing::{ConstantSpeed, MinimumJerk, TimingLaw, Trapezoidal};

use nalgebra::{Matrix3, Vector3};

/// One point of a path and its derivatives in `l` (see the module conventions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Orientation `world_from_tool`.
    pub rotation: Matrix3<f64>,
    /// `dp/dl`, m/s.
    pub velocity: Vector3<f64>,
    /// ω per unit `l`, rad/s.
    pub angular_velocity: Vector3<f64>,
    /// `d²p/dl²`, m/s².
    pub acceleration: Vector3<f64>,
    /// `dω/dl`, rad/s².
    pub angular_acceleration: Vector3<f64>,
}

impl PathPoint {
    /// A point at rest.
    pub fn at_rest(position: Vector3<f64>, rotation: Matrix3<f64>) -> Self {
        Self {
            position,
            rotation,
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            acceleration: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    }
}

/// A task-space path `g(l)`, `l ∈ [0, duration]`.
pub trait Path: Send + Sync + std::fmt::Debug + dyn_clone::DynClone {
    /// The final path variable `l_f`, s.
    fn duration(&self) -> f64;
    /// The point at `l` and its derivatives; holds the ends outside `[0, l_f]`.
    fn sample(&self, l: f64) -> PathPoint;
    /// For a path on a surface ([`SurfacePath`]): the point whose position
    /// on the surface is the one at `on_time` and whose height along the
    /// normal is the one at `delayed`, with time derivatives for
    /// `d(on_time)/dt = 1` and `d(delayed)/dt = rate`; `None` for a path
    /// that is not on a surface.
    fn split(&self, _on_time: f64, _delayed: f64, _rate: f64) -> Option<PathPoint> {
        None
    }
}

dyn_clone::clone_trait_object!(Path);

/// Errors in path parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PathError {
    /// A parameter is not finite or out of range.
    #[error("path parameter {name} is invalid: {reason}")]
    Parameter {
        /// Which.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

impl PathError {
    /// The parameter at fault, as the constructor names it (`width`,
    /// `blend_radius`, `u`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Parameter { name, .. } => name,
        }
    }
}
