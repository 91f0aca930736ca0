//! The task-space PD inner loop (the paper's eq. 2 per task axis), with
//! optional gravity compensation.

use nalgebra::{DVector, Matrix6xX, Vector3, Vector6};

use super::{ControlError, InnerInput, InnerLoop};
use crate::dynamics;
use crate::model::{FrameId, Model};
use crate::spatial::rotation_log;
use crate::spatial::Se3;
use crate::Data;

/// Gains of the task-space PD (paper eq. 2 per task axis).
///
/// Defaults: zero everywhere (a controller with default gains does nothing
/// but compensate gravity), so every gain is a deliberate choice.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TaskPdGains {
    /// Position stiffness per world axis `k_p`, N/m.
    pub kp: Vector3<f64>,
    /// Position damping per world axis `k_D`, N·s/m.
    pub kd: Vector3<f64>,
    /// Orientation stiffness, N·m/rad (per world axis).
    pub kr: Vector3<f64>,
    /// Orientation damping, N·m·s/rad.
    pub kw: Vector3<f64>,
    /// Joint-space damping `−k_q q̇`, N·m·s/rad, which damps the null-space
    /// motion of redundant arms (zero for the paper's 1-DOF rig).
    pub joint_damping: f64,
    /// Add the gravity torques `g(q)`.
    pub gravity_compensation: bool,
}

impl TaskPdGains {
    /// The paper's PD on position only: `k_p`, `k_D` on every axis, no
    /// orientation gains, gravity compensated.
    pub fn position(kp: f64, kd: f64) -> Self {
        Self {
            kp: Vector3::repeat(kp),
            kd: Vector3::repeat(kd),
            gravity_compensation: true,
            ..Self::default()
        }
    }
}

/// The paper's PD in task space: a Jacobian-transpose PD on a tool point
/// plus gravity compensation,
/// `τ = Jᵀ [K_p (x_d − x) + K_D (ẋ_d − ẋ); K_r log(R_d Rᵀ) + K_ω (ω_d − ω)] + g(q) − k_q q̇`,
/// with `J` the world-aligned Jacobian of the tool point.
///
/// For the 1-DOF rig (`J = [1 0 0 0 0 0]ᵀ`, `g = 0`) it is exactly the
/// paper's `u = k_p (x_d − x) + k_D (ẋ_d − ẋ)` (eq. 2).
///
/// The gains are absolute (not scaled by inertia): with a sampled loop of
/// period `h`, a damping `d` acting on a joint of inertia `I` is stable only
/// if `d h / I < 2`. URDF wrist links are light (≈ 3·10⁻⁴ kg·m² for the
/// last UR5e link, rotor inertia not modelled), so at 1 kHz the orientation
/// damping and joint damping must stay below ≈ 0.6 N·m·s/rad there.
#[derive(Clone, Debug)]
pub struct TaskPd {
    gains: TaskPdGains,
    frame: FrameId,
    jacobian: Matrix6xX<f64>,
    tool: Se3,
}

impl TaskPd {
    /// A task PD on the origin of `frame`.
    pub fn new(model: &Model, frame: FrameId, gains: TaskPdGains) -> Result<Self, ControlError> {
        super::check_gains(
            &[
                ("kp", gains.kp.as_slice()),
                ("kd", gains.kd.as_slice()),
                ("kr", gains.kr.as_slice()),
                ("kw", gains.kw.as_slice()),
                ("joint_damping", &[gains.joint_damping]),
            ],
            &[],
        )?;
        super::check_setup(model, frame, None)?;
        Ok(Self {
            gains,
            frame,
            jacobian: Matrix6xX::zeros(model.nv()),
            tool: Se3::identity(),
        })
    }

    /// The gains.
    pub fn gains(&self) -> &TaskPdGains {
        &self.gains
    }
}

impl InnerLoop for TaskPd {
    fn tool_placement(&self) -> Se3 {
        self.tool
    }

    fn torque(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &InnerInput,
        tau: &mut DVector<f64>,
        _state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let (r, q, v) = (input.reference, input.q, input.v);
        let g = &self.gains;
        if g.gravity_compensation {
            dynamics::gravity_torques(model, data, q)?;
            tau.copy_from(data.g());
        } else {
            dynamics::forward_kinematics(model, data, q)?;
            tau.fill(0.0);
        }
        let x = dynamics::frame_placement(model, data, self.frame)?;
        dynamics::frame_jacobian(model, data, self.frame, &mut self.jacobian)?;
        self.tool = x;
        let twist: Vector6<f64> = &self.jacobian * nalgebra::DVectorView::from_slice(v, v.len());
        let lin = Vector3::new(twist[0], twist[1], twist[2]);
        let ang = Vector3::new(twist[3], twist[4], twist[5]);
        let f = g.kp.component_mul(&(r.position - x.translation))
            + g.kd.component_mul(&(r.velocity - lin));
        let e_r = rotation_log(&(r.rotation * x.rotation.transpose()));
        let n = g.kr.component_mul(&e_r) + g.kw.component_mul(&(r.angular_velocity - ang));
        let w = Vector6::new(f.x, f.y, f.z, n.x, n.y, n.z);
        tau.gemv_tr(1.0, &self.jacobian, &w, 1.0);
        if g.joint_damping > 0.0 {
            for (t, vi) in tau.iter_mut().zip(v) {
                *t -= g.joint_damping * vi;
            }
        }
        Ok(())
    }
}
