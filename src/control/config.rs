//! [`InnerLoopConfig`]: which inner loop a cell uses, with its gains.

use super::{
    ControlError, InnerLoop, JointComputedTorque, JointCtGains, OperationalSpace,
    OperationalSpaceGains, PositionStream, PositionStreamSettings, TaskPd, TaskPdGains,
};
use crate::model::{FrameId, Model};
use nalgebra::Vector3;

/// An inner loop and its gains: the settings type of the
/// [`Cell`](crate::cell::Cell) builder and of scenario files' `[inner]`.
/// Each gains type's `Default` is the one source of its defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InnerLoopConfig {
    /// [`TaskPd`]: Jacobian-transpose PD in task space (the paper's loop).
    TaskPd(TaskPdGains),
    /// [`JointComputedTorque`]: joint-space computed torque on differential IK.
    JointCt(JointCtGains),
    /// [`OperationalSpace`]: operational-space control.
    Osc(OperationalSpaceGains),
    /// [`PositionStream`]: joint-position targets for the robot's own servo.
    PositionStream(PositionStreamSettings),
}

impl InnerLoopConfig {
    /// Builds the loop for `tool` of `model`, starting at joint positions `q0`
    /// (the posture of the loops that have one).
    pub fn build(
        &self,
        model: &Model,
        tool: FrameId,
        q0: &[f64],
    ) -> Result<Box<dyn InnerLoop>, ControlError> {
        Ok(match self {
            InnerLoopConfig::TaskPd(g) => Box::new(TaskPd::new(model, tool, *g)?),
            InnerLoopConfig::JointCt(g) => Box::new(JointComputedTorque::new(model, tool, *g, q0)?),
            InnerLoopConfig::Osc(g) => Box::new(OperationalSpace::new(model, tool, *g, q0)?),
            InnerLoopConfig::PositionStream(s) => {
                Box::new(PositionStream::new(model, tool, *s, q0)?)
            }
        })
    }

    /// The loop's static stiffness along the unit direction `n` (world) at
    /// the tool, N/m, for an effective mass `mass` (kg, `1/(nᵀ J M⁻¹ Jᵀ
    /// n)`) there: `m / Σ nᵢ²/kpᵢ` for the OSC (its `kp` per unit task
    /// inertia) and the joint computed torque (a tool force `f` leaves the
    /// joint error `M⁻¹Jᵀf / kp`, i.e. `f/(m kp)` along `n`), `1 / Σ
    /// nᵢ²/kpᵢ` for the task PD (`kp` in N/m). `None` for the robot's own
    /// position servo, whose gains delayref does not know, or zero gains.
    pub fn normal_stiffness(&self, mass: f64, n: &Vector3<f64>) -> Option<f64> {
        let compliance = |kp: [f64; 3]| -> f64 {
            (0..3)
                .map(|i| n[i] * n[i] / kp[i])
                .filter(|c| !c.is_nan())
                .sum()
        };
        let k = match self {
            InnerLoopConfig::TaskPd(g) => 1.0 / compliance([g.kp.x, g.kp.y, g.kp.z]),
            InnerLoopConfig::JointCt(g) => mass * g.kp,
            InnerLoopConfig::Osc(g) => mass / compliance([g.kp[0], g.kp[1], g.kp[2]]),
            InnerLoopConfig::PositionStream(_) => return None,
        };
        (k.is_finite() && k > 0.0).then_some(k)
    }

    /// Whether the loop tracks the reference orientation (the task PD only
    /// with a rotational gain).
    pub fn controls_orientation(&self) -> bool {
        match self {
            InnerLoopConfig::TaskPd(g) => g.kr.norm() > 0.0,
            InnerLoopConfig::JointCt(_)
            | InnerLoopConfig::Osc(_)
            | InnerLoopConfig::PositionStream(_) => true,
        }
    }
}
