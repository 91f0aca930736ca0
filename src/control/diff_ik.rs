//! [`DiffIk`]: one step of closed-loop differential IK, shared by the
//! joint-space computed torque and the position-streaming loop.

use nalgebra::{DVector, Matrix6xX, Vector3};

use super::{ControlError, JointCtGains, TaskReference};
use crate::dynamics;
use crate::model::{FrameId, Model};
use crate::spatial::linalg::{dls_solve, mul_slice, pose_error};
use crate::Data;

/// The buffers of the differential IK
/// `q̇_d = J⁺ (ξ_d + K_ik e) + (I − J⁺J) k_null (q_posture − q_d)`
/// at `q_d` (see [`JointComputedTorque`](super::JointComputedTorque) for the
/// gains), scaled down uniformly to the URDF velocity limits.
#[derive(Clone, Debug)]
pub(crate) struct DiffIk {
    pub(crate) jacobian: Matrix6xX<f64>,
    pub(crate) qd_dot: DVector<f64>,
    scratch: DVector<f64>,
    projection: DVector<f64>,
    pub(crate) velocity_limit: DVector<f64>,
    /// `|e|` at the last step (m + rad).
    pub(crate) residual: f64,
    /// The tool frame's position at `q_d`, m.
    pub(crate) tool: Vector3<f64>,
}

const NOT_PD: ControlError = ControlError::NotPositiveDefinite {
    what: "the damped IK matrix",
};

impl DiffIk {
    pub(crate) fn new(model: &Model) -> Self {
        let nv = model.nv();
        Self {
            jacobian: Matrix6xX::zeros(nv),
            qd_dot: DVector::zeros(nv),
            scratch: DVector::zeros(nv),
            projection: DVector::zeros(nv),
            velocity_limit: model.limits().velocity.clone(),
            residual: 0.0,
            tool: Vector3::zeros(),
        }
    }

    /// `q̇_d` into [`qd_dot`](Self::qd_dot) (and `J(q_d)` into
    /// [`jacobian`](Self::jacobian)); leaves the placements of `q_d` in
    /// `data`. Returns whether the velocity limits scaled `q̇_d` down.
    pub(crate) fn step(
        &mut self,
        model: &Model,
        data: &mut Data,
        frame: FrameId,
        setup: (&JointCtGains, &DVector<f64>),
        r: &TaskReference,
        qd: &[f64],
    ) -> Result<bool, ControlError> {
        let (g, posture) = setup;
        let nv = model.nv();
        dynamics::forward_kinematics(model, data, qd)?;
        let x = dynamics::frame_placement(model, data, frame)?;
        self.tool = x.translation;
        dynamics::frame_jacobian(model, data, frame, &mut self.jacobian)?;
        let mut e = pose_error(&r.position, &r.rotation, &x);
        self.residual = e.norm();
        let (cap_p, cap_r) = (g.max_ik_error, 10.0 * g.max_ik_error);
        let (np, nr) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        if np > cap_p {
            e.fixed_rows_mut::<3>(0).scale_mut(cap_p / np);
        }
        if nr > cap_r {
            e.fixed_rows_mut::<3>(3).scale_mut(cap_r / nr);
        }
        let xi = r.twist() + e * g.ik_gain;
        let lambda = g.ik_damping;
        dls_solve(&self.jacobian, lambda, &xi, self.qd_dot.as_mut_slice()).ok_or(NOT_PD)?;
        if g.null_gain > 0.0 {
            // (I − J⁺J) z with z = k (posture − q_d).
            for (i, qdi) in qd.iter().enumerate() {
                self.scratch[i] = g.null_gain * (posture[i] - qdi);
            }
            let jz = mul_slice(&self.jacobian, self.scratch.as_slice());
            dls_solve(&self.jacobian, lambda, &jz, self.projection.as_mut_slice()).ok_or(NOT_PD)?;
            for i in 0..nv {
                self.qd_dot[i] += self.scratch[i] - self.projection[i];
            }
        }
        // Respect the joint velocity limits by uniform scaling.
        let over = (0..nv).fold(1.0f64, |m, i| {
            m.max(self.qd_dot[i].abs() / self.velocity_limit[i])
        });
        if over > 1.0 {
            self.qd_dot.scale_mut(1.0 / over);
        }
        Ok(over > 1.0)
    }
}
