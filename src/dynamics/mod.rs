//! Rigid-body algorithms over a [`Model`](crate::model::Model) and its
//! preallocated [`Data`] workspace, in the style of Pinocchio: the model is
//! immutable, the workspace holds every intermediate, and each algorithm is a
//! plain function in a file of its own.
//!
//! | function | computes |
//! | --- | --- |
//! | [`forward_kinematics`] | joint placements; then [`frame_placement`] for any frame |
//! | [`forward_kinematics_acceleration`] | placements, body twists and spatial accelerations |
//! | [`frame_jacobian`], [`point_jacobian`] | world-aligned geometric Jacobian, rows `vx vy vz wx wy wz` |
//! | [`point_velocity`] | world-aligned velocity `[ṗ; ω]` of a point of a frame, same rows |
//! | [`frame_bias_acceleration`], [`point_bias_acceleration`] | `J̇ q̇` of a frame origin or a point, same rows |
//! | [`rnea`] | inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`, in [`Data::tau`] |
//! | [`gravity_torques`], [`nonlinear_effects`] | `g(q)` in [`Data::g`] and `h(q, q̇) = C q̇ + g` in [`Data::nle`] |
//! | [`crba`] | the joint-space mass matrix `M(q)`, full and symmetric, in [`Data::mass_matrix`] |
//! | [`aba`] | forward dynamics `q̈ = M⁻¹ (τ − h)` by the articulated-body algorithm, in [`Data::ddq`] |
//! | [`kinetic_energy`], [`potential_energy`] | energies, J |
//!
//! # Conventions
//!
//! * `q`, `q̇`, `q̈`, `τ` are slices of length [`Model::nv`](crate::model::Model::nv)
//!   in joint order ([`Model::joint_names`](crate::model::Model::joint_names)).
//!   A wrong length is a [`DynamicsError::Dimension`]; values are not checked
//!   for NaN here (the controllers do that once per tick).
//! * Jacobians are *world-aligned* (Pinocchio's `LOCAL_WORLD_ALIGNED`): the
//!   linear rows are the world-frame velocity of the chosen point, the angular
//!   rows the world-frame angular velocity.
//! * Bias accelerations are *classical* accelerations (the second derivative
//!   of the point's world position), not spatial ones.
//! * Joint damping and friction are not part of these rigid-body quantities;
//!   the simulator adds them.
//! * A [`Data`] sized for another model is a [`DynamicsError::DataMismatch`],
//!   and a [`FrameId`](crate::model::FrameId) out of the model's range a
//!   [`DynamicsError::Frame`].
//! * After [`Data::new`] none of these functions allocates.

mod aba;
mod crba;
mod data;
mod energy;
mod jacobian;
mod joint;
mod kinematics;
mod rnea;

pub use aba::aba;
pub use crba::crba;
pub use data::Data;
pub use energy::{kinetic_energy, potential_energy};
pub use jacobian::{
    frame_bias_acceleration, frame_jacobian, point_bias_acceleration, point_jacobian,
    point_velocity,
};
pub use kinematics::{forward_kinematics, forward_kinematics_acceleration, frame_placement};
pub use rnea::{gravity_torques, nonlinear_effects, rnea};

/// A call with vectors or matrices of the wrong size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// A vector or matrix of the wrong size.
    #[error("{what} has length {got}, the model needs {expected}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Its required length.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// A frame index that is not in the model.
    #[error("frame index {0} is out of range")]
    Frame(usize),
    /// A [`Data`] built for another model.
    #[error("the Data workspace was built for a model with {data_joints} joints, this model has {model_joints}: build it with Data::new(&model)")]
    DataMismatch {
        /// Joints (with the universe) of the model given.
        model_joints: usize,
        /// Joints the workspace was sized for.
        data_joints: usize,
    },
}

#[inline]
pub(crate) fn check_len(
    what: &'static str,
    got: usize,
    expected: usize,
) -> Result<(), DynamicsError> {
    if got == expected {
        Ok(())
    } else {
        Err(DynamicsError::Dimension {
            what,
            expected,
            got,
        })
    }
}
