//! The position-streaming inner loop: joint targets for an arm whose own
//! servo is the inner loop (UR servoJ, KUKA RSI, ABB EGM).

use nalgebra::DVector;

use super::diff_ik::DiffIk;
use super::{CommandKind, ControlError, InnerInput, InnerLoop, JointCtGains};
use crate::dynamics;
use crate::model::{FrameId, Model};
use crate::spatial::Se3;
use crate::Data;

/// Settings of [`PositionStream`]. Defaults (documented choices):
/// the differential IK of [`JointCtGains::default`] (`ik_gain = 50 s⁻¹`,
/// `ik_damping = 0.02`, `null_gain = 2 s⁻¹`, `max_ik_error = 0.05`);
/// `velocity_scale = 1` (the URDF velocity limits as they are);
/// `acceleration_limit = 10 rad/s²` (m/s²) on every joint, the order of
/// what UR's and KUKA's controllers accept for a streamed target without a
/// protective stop (URDFs carry no acceleration limit); the stream
/// period 1 ms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionStreamSettings {
    /// Closed-loop IK gain on the target's pose error, s⁻¹.
    pub ik_gain: f64,
    /// Damped-least-squares λ.
    pub ik_damping: f64,
    /// Null-space gain towards the posture, s⁻¹.
    pub null_gain: f64,
    /// Cap on the fed-back position error, m (10× in rad).
    pub max_ik_error: f64,
    /// Fraction of the URDF velocity limits the targets may move at.
    pub velocity_scale: f64,
    /// On every joint, rad/s² (m/s² for prismatic joints).
    pub acceleration_limit: f64,
    /// The stream's period, s: one target per control tick.
    pub period: f64,
}

impl Default for PositionStreamSettings {
    fn default() -> Self {
        let g = JointCtGains::default();
        Self {
            ik_gain: g.ik_gain,
            ik_damping: g.ik_damping,
            null_gain: g.null_gain,
            max_ik_error: g.max_ik_error,
            velocity_scale: 1.0,
            acceleration_limit: 10.0,
            period: 1e-3,
        }
    }
}

/// How often the streamed targets were shaped, in ticks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamLimitHits {
    /// Ticks whose IK rate was scaled down to the velocity limits.
    pub velocity: u64,
    /// Ticks whose change of rate was scaled down to the acceleration limits.
    pub acceleration: u64,
    /// Ticks with a target held at a joint's position limit.
    pub joint_limit: u64,
}

/// Reference streaming: each tick, the delayed SE(3) target (with its
/// twist) becomes a joint-position target by closed-loop differential IK
/// ([`JointComputedTorque`](super::JointComputedTorque)'s, at the previous
/// target `q_t`, not at the measured `q`: the servo's lag does not feed
/// back into the IK), shaped so that the robot accepts it:
///
/// 1. `q̇_t` scaled down uniformly to `velocity_scale ×` the URDF
///    velocity limits;
/// 2. its change since the last tick scaled down uniformly so that no joint
///    accelerates faster than its limit (`|Δq̇_t| ≤ a_max · period`);
/// 3. each joint's target kept inside its position limits;
/// 4. the command `q_t + period · q̇_t` (the next target).
///
/// The loop's state is `(q_t, q̇_t)`, starting at the measured `q` and at
/// rest: a smooth start from the measured state. The command buffer holds
/// joint positions ([`CommandKind::JointPosition`]): the plant needs a
/// servo ([`crate::sim::ServoSettings`]), and a torque limiter cannot
/// follow it. The IK residual `|e|` at `q_t` is reported
/// ([`InnerLoop::ik_residual`]) for the watchdog.
#[derive(Clone, Debug)]
pub struct PositionStream {
    settings: PositionStreamSettings,
    gains: JointCtGains,
    frame: FrameId,
    posture: DVector<f64>,
    ik: DiffIk,
    acceleration: DVector<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
    tool: Se3,
    hits: StreamLimitHits,
}

impl PositionStream {
    /// On the origin of `frame`, with null-space posture `posture`.
    pub fn new(
        model: &Model,
        frame: FrameId,
        settings: PositionStreamSettings,
        posture: &[f64],
    ) -> Result<Self, ControlError> {
        let s = &settings;
        let nv = model.nv();
        super::check_gains(
            &[
                ("ik_gain", &[s.ik_gain]),
                ("null_gain", &[s.null_gain]),
                ("max_ik_error", &[s.max_ik_error]),
            ],
            &[
                ("ik_damping", s.ik_damping),
                ("velocity_scale", s.velocity_scale),
                ("period", s.period),
                ("acceleration_limit", s.acceleration_limit),
            ],
        )?;
        let acceleration = DVector::from_element(nv, s.acceleration_limit);
        super::check_setup(model, frame, Some(posture))?;
        let mut ik = DiffIk::new(model);
        ik.velocity_limit *= s.velocity_scale;
        let lim = model.limits();
        Ok(Self {
            gains: JointCtGains {
                ik_gain: s.ik_gain,
                ik_damping: s.ik_damping,
                null_gain: s.null_gain,
                max_ik_error: s.max_ik_error,
                ..JointCtGains::default()
            },
            settings,
            frame,
            posture: DVector::from_column_slice(posture),
            ik,
            acceleration,
            lower: lim.position_lower.clone(),
            upper: lim.position_upper.clone(),
            tool: Se3::identity(),
            hits: StreamLimitHits::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &PositionStreamSettings {
        &self.settings
    }

    /// The shaping's counts since the loop was built or [`reset_hits`](Self::reset_hits).
    pub fn hits(&self) -> StreamLimitHits {
        self.hits
    }

    /// Clears the counts.
    pub fn reset_hits(&mut self) {
        self.hits = StreamLimitHits::default();
    }

    /// Steps 2 and 3 of the shaping on the IK rate, from the last rate `last`.
    fn shape(&mut self, qt: &[f64], last: &[f64]) {
        let p = self.settings.period;
        let rate = &mut self.ik.qd_dot;
        let scale = (0..rate.len()).fold(1.0f64, |m, i| {
            let change = (rate[i] - last[i]).abs();
            if change > self.acceleration[i] * p {
                m.min(self.acceleration[i] * p / change)
            } else {
                m
            }
        });
        if scale < 1.0 {
            self.hits.acceleration += 1;
            for i in 0..rate.len() {
                rate[i] = last[i] + scale * (rate[i] - last[i]);
            }
        }
        let mut held = false;
        for i in 0..rate.len() {
            let next = qt[i] + p * rate[i];
            if next > self.upper[i] {
                rate[i] = ((self.upper[i] - qt[i]) / p).min(rate[i]).max(0.0);
                held = true;
            } else if next < self.lower[i] {
                rate[i] = ((self.lower[i] - qt[i]) / p).max(rate[i]).min(0.0);
                held = true;
            }
        }
        if held {
            self.hits.joint_limit += 1;
        }
    }
}

impl InnerLoop for PositionStream {
    fn state_len(&self) -> usize {
        2 * self.posture.len()
    }

    fn initial_state(&self, q: &[f64], state: &mut [f64]) {
        let nv = q.len();
        state[..nv].copy_from_slice(q);
        state[nv..].fill(0.0);
    }

    fn tool_placement(&self) -> Se3 {
        self.tool
    }

    fn ik_residual(&self) -> f64 {
        self.ik.residual
    }

    fn command(&self) -> CommandKind {
        CommandKind::JointPosition
    }

    fn stream_hits(&self) -> Option<StreamLimitHits> {
        Some(self.hits)
    }

    fn reset(&mut self) {
        self.reset_hits();
    }

    fn torque(
        &mut self,
        model: &Model,
        data: &mut Data,
        input: &InnerInput,
        target: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        let nv = model.nv();
        dynamics::check_len("inner state", input.state.len(), 2 * nv)?;
        let (qt, last) = input.state.split_at(nv);
        let scaled = self.ik.step(
            model,
            data,
            self.frame,
            (&self.gains, &self.posture),
            input.reference,
            qt,
        )?;
        if scaled {
            self.hits.velocity += 1;
        }
        self.shape(qt, last);
        let p = self.settings.period;
        let (q_rate, v_rate) = state_rate.split_at_mut(nv);
        for i in 0..nv {
            let rate = self.ik.qd_dot[i];
            target[i] = qt[i] + p * rate;
            q_rate[i] = rate;
            // The sampled Euler step leaves q̇_t at this tick's rate.
            v_rate[i] = (rate - last[i]) / p;
        }
        dynamics::forward_kinematics(model, data, input.q)?;
        self.tool = dynamics::frame_placement(model, data, self.frame)?;
        Ok(())
    }
}
