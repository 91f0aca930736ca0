//! The joint-space computed-torque inner loop, fed by differential IK of
//! the task reference.

use nalgebra::{DVector, Vector3};

use super::diff_ik::DiffIk;
use super::{ControlError, InnerInput, InnerLoop};
use crate::dynamics;
use crate::model::{FrameId, Model};
use crate::spatial::linalg::dls_solve;
use crate::spatial::Se3;
use crate::Data;

/// Gains of the joint-space computed torque and its differential IK.
///
/// Defaults (documented choices, tuned for 1 kHz arms):
/// `kp = 400 s⁻²`, `kd = 40 s⁻¹` (critically damped, ω = 20 rad/s);
/// `ik_gain = 50 s⁻¹` (the IK solution converges to the reference with a
/// 20 ms time constant); `ik_damping = 0.02` (λ of the damped least squares,
/// m/rad: negligible away from singularities, bounded joint rates at them);
/// `null_gain = 2 s⁻¹` (redundant arms drift slowly back to the posture);
/// `max_ik_error = 0.05` (the pose error fed back is capped at 5 cm and
/// 0.05·10 = 0.5 rad, so a far target does not ask for huge joint rates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointCtGains {
    /// Joint stiffness per unit inertia, s⁻².
    pub kp: f64,
    /// Joint damping per unit inertia, s⁻¹.
    pub kd: f64,
    /// Closed-loop IK gain on the pose error, s⁻¹.
    pub ik_gain: f64,
    /// Damped-least-squares λ.
    pub ik_damping: f64,
    /// Null-space gain towards the posture, s⁻¹.
    pub null_gain: f64,
    /// Cap on the fed-back position error, m (the rotation error is capped at 10× this in rad).
    pub max_ik_error: f64,
}

impl Default for JointCtGains {
    fn default() -> Self {
        Self {
            kp: 400.0,
            kd: 40.0,
            ik_gain: 50.0,
            ik_damping: 0.02,
            null_gain: 2.0,
            max_ik_error: 0.05,
        }
    }
}

/// Joint-space computed torque `τ = M(q) (q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q)) + h(q, q̇)`
/// with `q_d` from closed-loop differential IK of the task reference:
///
/// `q̇_d = J⁺ (ξ_d + K_ik e) + (I − J⁺J) k_null (q_posture − q_d)`,
/// `q̈_d = J⁺ (ξ̇_d − J̇ q̇_d)`,
///
/// with `J⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹` (damped least squares), `J` the
/// world-aligned Jacobian of the tool frame at `q_d`, `e` the 6-D pose
/// error of `q_d`, `ξ_d = (ẋ_d, ω_d)`. `q_d` is the loop's continuous
/// state (initialised to the starting `q`).
///
/// **Unreachable poses and singularities** give a damped behaviour: the
/// fed-back error is capped (`max_ik_error`), DLS bounds the joint rates
/// near singularities, and `q̇_d` is scaled down uniformly to respect the
/// URDF velocity limits; `q_d` stops where the error can no longer be
/// reduced, torques stay finite, and the IK residual `|e|` is reported in
/// [`InnerLoop::ik_residual`] (and the recorder).
#[derive(Clone, Debug)]
pub struct JointComputedTorque {
    gains: JointCtGains,
    frame: FrameId,
    posture: DVector<f64>,
    ik: DiffIk,
    qd_ddot: DVector<f64>,
    scratch: DVector<f64>,
    zeros: DVector<f64>,
    tool: Se3,
    prepared: super::PreparedAt,
}

impl JointComputedTorque {
    /// On the origin of `frame`, with null-space posture `posture` (joint order).
    pub fn new(
        model: &Model,
        frame: FrameId,
        gains: JointCtGains,
        posture: &[f64],
    ) -> Result<Self, ControlError> {
        super::check_gains(
            &[
                ("kp", &[gains.kp]),
                ("kd", &[gains.kd]),
                ("ik_gain", &[gains.ik_gain]),
                ("null_gain", &[gains.null_gain]),
            ],
            &[("ik_damping", gains.ik_damping)],
        )?;
        super::check_setup(model, frame, Some(posture))?;
        let nv = model.nv();
        Ok(Self {
            gains,
            frame,
            posture: DVector::from_column_slice(posture),
            ik: DiffIk::new(model),
            qd_ddot: DVector::zeros(nv),
            scratch: DVector::zeros(nv),
            zeros: DVector::zeros(nv),
            tool: Se3::identity(),
            prepared: super::PreparedAt::new(nv),
        })
    }

    /// `M(q)` and `h(q, q̇)` at the measured state, into `data`, and the
    /// tool's placement from the placements `h`'s pass leaves.
    fn measure(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        v: &[f64],
    ) -> Result<(), ControlError> {
        dynamics::crba(model, data, q)?;
        dynamics::nonlinear_effects(model, data, q, v)?;
        self.tool = dynamics::frame_placement(model, data, self.frame)?;
        Ok(())
    }
}

impl InnerLoop for JointComputedTorque {
    fn leaves_mass_matrix_and_bias(&self) -> bool {
        true
    }

    fn state_len(&self) -> usize {
        self.posture.len()
    }

    fn initial_state(&self, q: &[f64], state: &mut [f64]) {
        state.copy_from_slice(q);
    }

    fn tool_placement(&self) -> Se3 {
        self.tool
    }

    fn ik_residual(&self) -> f64 {
        self.ik.residual
    }

    fn prepare(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        v: &[f64],
    ) -> Result<bool, ControlError> {
        self.measure(model, data, q, v)?;
        self.prepared.mark(q, v);
        Ok(true)
    }

    fn torque(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &InnerInput,
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let prepared = self.prepared.take(input.q, input.v);
        let g = self.gains;
        let r = input.reference;
        let qd = input.state;
        dynamics::check_len("inner state", qd.len(), model.nv())?;
        // 1. Differential IK at q_d.
        self.ik
            .step(model, data, self.frame, (&g, &self.posture), r, qd)?;
        // q̈_d = J⁺ (ξ̇_d − J̇ q̇_d) at (q_d, q̇_d).
        dynamics::forward_kinematics_acceleration(
            model,
            data,
            qd,
            self.ik.qd_dot.as_slice(),
            self.zeros.as_slice(),
        )?;
        let jdot = dynamics::point_bias_acceleration(model, data, self.frame, &Vector3::zeros())?;
        let acc = r.twist_rate() - jdot;
        dls_solve(
            &self.ik.jacobian,
            g.ik_damping,
            &acc,
            self.qd_ddot.as_mut_slice(),
        )
        .ok_or(ControlError::NotPositiveDefinite {
            what: "the damped IK matrix",
        })?;
        state_rate.copy_from_slice(self.ik.qd_dot.as_slice());
        // 2. Computed torque at the measured state.
        for (i, qdi) in qd.iter().enumerate() {
            self.scratch[i] = self.qd_ddot[i]
                + g.kd * (self.ik.qd_dot[i] - input.v[i])
                + g.kp * (qdi - input.q[i]);
        }
        // M and h at the measured state: from `prepare` (before the IK
        // moved the placements to q_d), or now. The IK touches neither.
        if !prepared {
            self.measure(model, data, input.q, input.v)?;
        }
        tau.gemv(1.0, data.mass_matrix(), &self.scratch, 0.0);
        *tau += data.nle();
        Ok(())
    }
}
