//! The operational-space inner loop (OSC): task-space computed torque
//! through the task inertia `Λ`, with a joint posture in the null space.

use nalgebra::{DMatrix, DVector, Matrix6, Matrix6xX, Vector3, Vector6};

use super::{ControlError, InnerInput, InnerLoop};
use crate::dynamics;
use crate::model::{FrameId, Model};
use crate::spatial::linalg::{
    cholesky_in_place, cholesky_right_solve_in_place, mul_slice, pose_error, transpose_mul,
};
use crate::spatial::Se3;
use crate::Data;

/// Gains of the operational-space (task-space computed torque) loop.
///
/// Defaults: `kp = 400 s⁻²`, `kd = 40 s⁻¹` on all six task axes
/// (critically damped, ω = 20 rad/s, so the task behaves as a unit-mass
/// spring-damper in every direction); null-space posture `kp_null =
/// 25 s⁻²`, `kd_null = 10 s⁻¹`; `regularization = 1e-9`: only when
/// `Λ⁻¹` is not numerically positive definite (a singular configuration),
/// that fraction of its mean diagonal is added to it, keeping `Λ` finite;
/// away from singularities `Λ` is exact and the null space is exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperationalSpaceGains {
    /// Task stiffness per unit task inertia, s⁻² (position and orientation).
    pub kp: Vector6<f64>,
    /// Task damping per unit task inertia, s⁻¹.
    pub kd: Vector6<f64>,
    /// Null-space posture stiffness, s⁻².
    pub kp_null: f64,
    /// Null-space posture damping, s⁻¹.
    pub kd_null: f64,
    /// Relative regularisation of `Λ⁻¹ = J M⁻¹ Jᵀ` (fraction of its mean diagonal).
    pub regularization: f64,
}

impl Default for OperationalSpaceGains {
    fn default() -> Self {
        Self {
            kp: Vector6::repeat(400.0),
            kd: Vector6::repeat(40.0),
            kp_null: 25.0,
            kd_null: 10.0,
            regularization: 1e-9,
        }
    }
}

/// Task-space computed torque (operational-space control, Khatib):
///
/// `τ = Jᵀ Λ (a_cmd − J̇ q̇) + h(q, q̇) + Nᵀ M (k_n (q_posture − q) − d_n q̇)`,
/// `a_cmd = ξ̇_d + K_d (ξ_d − J q̇) + K_p e`, `Λ = (J M⁻¹ Jᵀ)⁻¹`,
/// `Nᵀ = I − Jᵀ Λ J M⁻¹` (the dynamically consistent null-space projector),
///
/// with `J` the world-aligned 6-D Jacobian of the tool frame and `e` the
/// pose error `[p_d − p; log(R_d Rᵀ)]`. The task closes as
/// `ë = −K_d ė − K_p e` on every axis; the posture task acts only in the
/// null space (nothing for a 6-DOF arm away from singularities).
#[derive(Clone, Debug)]
pub struct OperationalSpace {
    gains: OperationalSpaceGains,
    frame: FrameId,
    posture: DVector<f64>,
    jacobian: Matrix6xX<f64>,
    /// `J M⁻¹` (6 × n).
    jm: Matrix6xX<f64>,
    chol: DMatrix<f64>,
    column: DVector<f64>,
    tau0: DVector<f64>,
    tool: Se3,
    /// `J̇ q̇` of the tool frame (gravity's offset taken out).
    jdot: Vector6<f64>,
    prepared: super::PreparedAt,
}

impl OperationalSpace {
    /// On the origin of `frame`, with null-space posture `posture` (joint order).
    pub fn new(
        model: &Model,
        frame: FrameId,
        gains: OperationalSpaceGains,
        posture: &[f64],
    ) -> Result<Self, ControlError> {
        super::check_gains(
            &[
                ("kp", gains.kp.as_slice()),
                ("kd", gains.kd.as_slice()),
                ("kp_null", &[gains.kp_null]),
                ("kd_null", &[gains.kd_null]),
                ("regularization", &[gains.regularization]),
            ],
            &[],
        )?;
        super::check_setup(model, frame, Some(posture))?;
        let nv = model.nv();
        Ok(Self {
            gains,
            frame,
            posture: DVector::from_column_slice(posture),
            jacobian: Matrix6xX::zeros(nv),
            jm: Matrix6xX::zeros(nv),
            chol: DMatrix::zeros(nv, nv),
            column: DVector::zeros(nv),
            tau0: DVector::zeros(nv),
            tool: Se3::identity(),
            jdot: Vector6::zeros(),
            prepared: super::PreparedAt::new(nv),
        })
    }

    /// What the command takes from the measured state alone: `h` (left in
    /// `data.nle()`), `J̇ q̇`, the tool's placement and Jacobian, `M` (left
    /// in `data.mass_matrix()`), its Cholesky factor and `J M⁻¹`.
    fn measure(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        v: &[f64],
    ) -> Result<(), ControlError> {
        // h(q, q̇) by RNEA; its forward pass at q̈ = 0 also gives J̇ q̇, offset
        // by the base acceleration −g that RNEA folds in (a linear term).
        dynamics::nonlinear_effects(model, data, q, v)?;
        self.jdot = dynamics::point_bias_acceleration(model, data, self.frame, &Vector3::zeros())?;
        let gravity = model.gravity();
        for k in 0..3 {
            self.jdot[k] += gravity[k];
        }
        self.tool = dynamics::frame_placement(model, data, self.frame)?;
        dynamics::frame_jacobian(model, data, self.frame, &mut self.jacobian)?;
        // The mass matrix (h stays in data.nle()).
        dynamics::crba(model, data, q)?;
        self.chol.copy_from(data.mass_matrix());
        if !cholesky_in_place(&mut self.chol) {
            return Err(ControlError::NotPositiveDefinite {
                what: "the mass matrix",
            });
        }
        // J M⁻¹, its six rows solved together.
        self.jm.copy_from(&self.jacobian);
        cholesky_right_solve_in_place(&self.chol, &mut self.jm);
        Ok(())
    }
}

impl InnerLoop for OperationalSpace {
    fn leaves_mass_matrix_and_bias(&self) -> bool {
        true
    }

    fn tool_placement(&self) -> Se3 {
        self.tool
    }

    fn prepared_jacobian(&self) -> Option<(FrameId, &Matrix6xX<f64>)> {
        Some((self.frame, &self.jacobian))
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

    // The OSC tick in the order it runs (the measured state's terms, Λ,
    // task force, null space), each buffer used once.
    fn torque(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &InnerInput,
        tau: &mut DVector<f64>,
        _state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let g = self.gains;
        let (r, q, v) = (input.reference, input.q, input.v);
        let nv = model.nv();
        if !self.prepared.take(q, v) {
            self.measure(model, data, q, v)?;
        }
        let (x, jdot) = (self.tool, self.jdot);
        let mut lambda_inv: Matrix6<f64> =
            crate::spatial::linalg::product_transpose(&self.jacobian, &self.jm);
        let lambda_chol = match lambda_inv.cholesky() {
            Some(c) => c,
            None => {
                let eps = g.regularization * lambda_inv.trace() / 6.0;
                for k in 0..6 {
                    lambda_inv[(k, k)] += eps;
                }
                lambda_inv
                    .cholesky()
                    .ok_or(ControlError::NotPositiveDefinite {
                        what: "the task inertia",
                    })?
            }
        };
        // Task acceleration command.
        let e = pose_error(&r.position, &r.rotation, &x);
        let twist = mul_slice(&self.jacobian, v);
        let xi_d = r.twist();
        let xi_dot = r.twist_rate();
        let a_cmd = xi_dot + g.kd.component_mul(&(xi_d - twist)) + g.kp.component_mul(&e);
        let force = lambda_chol.solve(&(a_cmd - jdot));
        transpose_mul(&self.jacobian, &force, tau.as_mut_slice());
        // Null-space posture: τ₀ = M (k (q_p − q) − d q̇), projected by Nᵀ.
        if g.kp_null > 0.0 || g.kd_null > 0.0 {
            for i in 0..nv {
                self.column[i] = g.kp_null * (self.posture[i] - q[i]) - g.kd_null * v[i];
            }
            self.tau0.gemv(1.0, data.mass_matrix(), &self.column, 0.0);
            // Nᵀ τ₀ = τ₀ − Jᵀ Λ (J M⁻¹ τ₀)
            let y = mul_slice(&self.jm, self.tau0.as_slice());
            let z = lambda_chol.solve(&y);
            transpose_mul(&self.jacobian, &z, self.column.as_mut_slice());
            for i in 0..nv {
                tau[i] += self.tau0[i] - self.column[i];
            }
        }
        *tau += data.nle();
        Ok(())
    }
}
