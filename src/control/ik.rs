//! Damped-least-squares inverse kinematics, offline (the workspace check)
//! and for the joint-space loop.

use nalgebra::{Matrix6xX, Vector6};

use crate::dynamics::{self, DynamicsError};
use crate::model::{FrameId, Model};
use crate::spatial::linalg::{dls_solve, pose_error};
use crate::spatial::Se3;
use crate::Data;

/// Result of [`inverse_kinematics`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// The joint positions found.
    pub q: Vec<f64>,
    /// Final weighted pose error `|W e|`, m (+ rad × orientation weight).
    pub residual: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// Options of [`inverse_kinematics`]. Defaults: orientation weight 1 m/rad,
/// tolerance 1e-6, 200 iterations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Weight of the orientation error (m per rad); 0 solves for position only.
    pub orientation_weight: f64,
    /// Stop when the weighted error is below this.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iter: usize,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            orientation_weight: 1.0,
            tolerance: 1e-6,
            max_iter: 200,
        }
    }
}

/// Offline inverse kinematics of a frame (damped Newton / Levenberg–
/// Marquardt on the 6-D pose error, λ = 0.01): iterates from `seed` until
/// the weighted error is below `tolerance` or `max_iter` is reached, and
/// reports the residual either way, so that an unreachable pose is a large
/// residual, never NaN. Joint limits are not enforced.
pub fn inverse_kinematics(
    model: &Model,
    data: &mut Data,
    frame: FrameId,
    target: &Se3,
    seed: &[f64],
    options: &IkOptions,
) -> Result<IkSolution, DynamicsError> {
    let IkOptions {
        orientation_weight,
        tolerance,
        max_iter,
    } = *options;
    let nv = model.nv();
    dynamics::check_len("seed", seed.len(), nv)?;
    let mut q = seed.to_vec();
    let mut j = Matrix6xX::zeros(nv);
    let mut dq = vec![0.0; nv];
    let w = Vector6::new(
        1.0,
        1.0,
        1.0,
        orientation_weight,
        orientation_weight,
        orientation_weight,
    );
    let mut residual = f64::INFINITY;
    for it in 0..max_iter {
        dynamics::forward_kinematics(model, data, &q)?;
        let x = dynamics::frame_placement(model, data, frame)?;
        let e = pose_error(&target.translation, &target.rotation, &x).component_mul(&w);
        residual = e.norm();
        if residual <= tolerance {
            return Ok(IkSolution {
                q,
                residual,
                iterations: it,
            });
        }
        dynamics::frame_jacobian(model, data, frame, &mut j)?;
        for r in 3..6 {
            for c in 0..nv {
                j[(r, c)] *= orientation_weight;
            }
        }
        if dls_solve(&j, 0.01, &e, &mut dq).is_none() {
            break;
        }
        // Limit the step to 0.2 rad (or m) per joint.
        let big = dq.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let scale = if big > 0.2 { 0.2 / big } else { 1.0 };
        for (qi, di) in q.iter_mut().zip(&dq) {
            *qi += scale * di;
        }
    }
    Ok(IkSolution {
        q,
        residual,
        iterations: max_iter,
    })
}
