//! [`InnerLoopConfig`]: which inner loop a cell uses, with its gains.

use super::{
    ControlError, InnerLoop, JointComputedTorque, JointCtGains, OperationalSpace,
    OperationalSpaceGains, PositionStream, PositionStreamSettings, TaskPd, TaskPdGains,
};
use crate::model::{FrameId, Model};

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
