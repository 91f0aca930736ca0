//! The torque limiter inside the DRC: the torque QP ([`crate::qp`]) with
//! its buffers, the joint limits' bounds, and torque-aware path timing's
//! catch-up law.

use nalgebra::{DMatrix, DVector};

use super::stage::{Block, StateLayout};
use crate::control::{ControlError, InnerInput, InnerLoop};
use crate::model::Model;
use crate::path::PathPoint;
use crate::qp::{viable_acceleration_bounds, Fallback, QpError, QpInput, QpSettings, TorqueQp};
use crate::spatial::linalg::{cholesky_in_place, cholesky_solve_columns_in_place};
use crate::Data;

/// Catch-up law of torque-aware timing: `ṙ_des = K_R (1 − r) + K_T T_τ`
/// (s⁻¹, s⁻²): after the limits stop binding the path rate returns to 1 and
/// the lost time is made up with a time constant of about 1 s. Faster
/// catch-up pushes the arm back into its limits sooner.
const CATCH_UP_RATE_GAIN: f64 = 1.0;
/// See [`CATCH_UP_RATE_GAIN`].
const CATCH_UP_DELAY_GAIN: f64 = 1.0;
/// Largest path rate when catching up.
pub(super) const MAX_PATH_RATE: f64 = 1.5;

/// The torque-limiting QP inside the DRC, with its buffers.
#[derive(Clone, Debug)]
pub(super) struct Limiter {
    qp: TorqueQp,
    /// Torque-aware timing: the path rate `r` is a state and `ṙ` a QP variable.
    pub(super) timing: bool,
    chol: DMatrix<f64>,
    minv: DMatrix<f64>,
    /// The inner loop's torque at `ṙ = 0`.
    pub(super) tau0: DVector<f64>,
    /// `∂τ/∂ṙ`.
    pub(super) tau1: DVector<f64>,
    bias: DVector<f64>,
    /// The joint limits' bounds, when on: the ranges and speeds, and the
    /// per-tick `(q̈_min, q̈_max)` buffers.
    joints: Option<JointBounds>,
    pub(super) last: Option<Fallback>,
    /// Torque-aware timing's states: the path rate `r` and the torque part
    /// of the delay `T_τ` (empty without timing).
    block: Block,
}

/// The joints' ranges (less the margin), speeds, deceleration and period
/// for [`viable_acceleration_bounds`], and its output.
#[derive(Clone, Debug)]
struct JointBounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
    speed: Vec<f64>,
    acceleration: f64,
    /// [`QpSettings::joint_acceleration_limit`] (∞ without one).
    cap: f64,
    period: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl JointBounds {
    /// The model's ranges and speeds, the settings' margin and
    /// deceleration (capped by the acceleration limit, if any), at the
    /// control period `period`.
    fn new(
        model: &Model,
        settings: &QpSettings,
        period: Option<f64>,
    ) -> Result<Option<Self>, QpError> {
        let Some(j) = settings.joint_limits else {
            return Ok(None);
        };
        let Some(period) = period.filter(|p| p.is_finite() && *p > 0.0) else {
            return Err(QpError::NeedsPeriod);
        };
        let lim = model.limits();
        let n = model.nv();
        let lower: Vec<f64> = lim.position_lower.iter().map(|l| l + j.margin).collect();
        let upper: Vec<f64> = lim.position_upper.iter().map(|u| u - j.margin).collect();
        if let Some(i) = (0..n).find(|&i| lower[i] > upper[i]) {
            return Err(QpError::EmptyRange {
                joint: model.joint_names()[i].to_string(),
                margin: j.margin,
                lower: lim.position_lower[i],
                upper: lim.position_upper[i],
            });
        }
        Ok(Some(Self {
            lower,
            upper,
            speed: lim.velocity.iter().copied().collect(),
            acceleration: settings
                .joint_acceleration_limit
                .map_or(j.acceleration, |a| a.min(j.acceleration)),
            cap: settings.joint_acceleration_limit.unwrap_or(f64::INFINITY),
            period,
            lo: vec![0.0; n],
            hi: vec![0.0; n],
        }))
    }

    /// The bounds at `(q, v)` into `lo` and `hi`.
    fn update(&mut self, q: &[f64], v: &[f64]) {
        for i in 0..self.lo.len() {
            let (lo, hi) = viable_acceleration_bounds(
                q[i],
                v[i],
                (self.lower[i], self.upper[i]),
                self.speed[i],
                self.acceleration,
                self.period,
            );
            // Within the acceleration limit, where one is set; where the
            // range needs harder braking than the limit, the braking wins.
            self.lo[i] = lo.max(-self.cap).min(hi);
            self.hi[i] = hi.min(self.cap).max(lo);
        }
    }
}

/// The path-timing states the limiter reads and the rates it writes.
pub(super) struct Timing<'a> {
    /// The path rate `r`.
    pub r: f64,
    /// The torque part of the delay, `T_τ`.
    pub torque_delay: f64,
    /// Where `ṙ` goes.
    pub rate_change: &'a mut f64,
    /// Where `Ṫ_τ = 1 − r` goes.
    pub torque_delay_rate: &'a mut f64,
}

impl Limiter {
    /// A limiter for `model`'s effort limits (symmetric, `±effort`), and
    /// with [`QpSettings::joint_limits`] its ranges and speeds, bounded
    /// once per control period `period` (which they need).
    pub(super) fn new(
        model: &Model,
        settings: QpSettings,
        timing: bool,
        period: Option<f64>,
        layout: &mut StateLayout,
    ) -> Result<Self, QpError> {
        let nv = model.nv();
        let effort = &model.limits().effort;
        let lo: Vec<f64> = effort.iter().map(|e| -e).collect();
        let hi: Vec<f64> = effort.iter().copied().collect();
        let joints = JointBounds::new(model, &settings, period)?;
        Ok(Self {
            joints,
            qp: TorqueQp::new(&lo, &hi, settings)?,
            timing,
            chol: DMatrix::zeros(nv, nv),
            minv: DMatrix::zeros(nv, nv),
            tau0: DVector::zeros(nv),
            tau1: DVector::zeros(nv),
            bias: DVector::zeros(nv),
            last: None,
            block: layout.block(if timing { 2 } else { 0 }),
        })
    }

    /// The QP's statistics.
    pub(super) fn qp(&self) -> &TorqueQp {
        &self.qp
    }

    /// Back to a new limiter's state: no fallback, no statistics.
    pub(super) fn reset(&mut self) {
        self.last = None;
        self.qp.reset_stats();
    }

    /// `M⁻¹` (one multi-column Cholesky solve) and `h` at the measured
    /// state; `computed` says the inner loop left `M` and `h` in `data`
    /// for this state already.
    pub(super) fn load_dynamics(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        v: &[f64],
        computed: bool,
    ) -> Result<(), ControlError> {
        if !computed {
            crate::dynamics::crba(model, data, q)?;
            crate::dynamics::nonlinear_effects(model, data, q, v)?;
        }
        self.chol.copy_from(data.mass_matrix());
        if !cholesky_in_place(&mut self.chol) {
            return Err(ControlError::NotPositiveDefinite {
                what: "the mass matrix",
            });
        }
        self.minv.fill_with_identity();
        cholesky_solve_columns_in_place(&self.chol, &mut self.minv);
        self.bias.copy_from(data.nle());
        Ok(())
    }

    /// Solves the QP around `tau0` and `tau1` and writes the limited torque
    /// into `tau`; with timing, also `ṙ` (kept inside `0 ≤ r ≤ r_max`) and
    /// `Ṫ_τ`.
    /// `(q, v)` is the measured state the joint limits' bounds start from.
    pub(super) fn solve(
        &mut self,
        tau: &mut DVector<f64>,
        timing: Option<Timing>,
        (q, v): (&[f64], &[f64]),
    ) {
        let r_des = match &timing {
            Some(t) => CATCH_UP_RATE_GAIN * (1.0 - t.r) + CATCH_UP_DELAY_GAIN * t.torque_delay,
            None => 0.0,
        };
        if let Some(j) = self.joints.as_mut() {
            j.update(q, v);
        }
        let out = self.qp.solve(
            &QpInput {
                mass_inverse: &self.minv,
                tau0: self.tau0.as_slice(),
                tau1: self.tau1.as_slice(),
                bias: self.bias.as_slice(),
                rate_change_desired: r_des,
                acceleration_bounds: self
                    .joints
                    .as_ref()
                    .map(|j| (j.lo.as_slice(), j.hi.as_slice())),
            },
            tau.as_mut_slice(),
        );
        self.last = out.fallback;
        if let Some(t) = timing {
            let blocked = (t.r <= 0.0 && out.rate_change < 0.0)
                || (t.r >= MAX_PATH_RATE && out.rate_change > 0.0);
            *t.rate_change = if blocked { 0.0 } else { out.rate_change };
            *t.torque_delay_rate = 1.0 - t.r;
        }
    }
}

impl Limiter {
    /// The torques' path rate `r` (1 without timing).
    #[inline]
    pub(super) fn path_rate(&self, state: &[f64]) -> f64 {
        if self.timing {
            self.block.of(state)[0]
        } else {
            1.0
        }
    }

    /// Its initial states: `r = 1`, `T_τ = 0`.
    pub(super) fn initial_state(&self, state: &mut [f64]) {
        if self.timing {
            self.block.of_mut(state).copy_from_slice(&[1.0, 0.0]);
        }
    }

    /// The limiter's part of a tick: `∂τ/∂ṙ` when the torques set the path
    /// rate (`binding`: the inner loop again, its reference accelerated by
    /// the path's `g′(l)`), `M⁻¹` and `h`, then the QP on `tau`. `inner` is
    /// what the inner loop was given and `inner_start` where its states
    /// begin in the controller's; `state` and `state_rate` are the
    /// controller's.
    pub(super) fn apply(
        &mut self,
        (model, data, inner_loop): (&Model, &mut Data, &mut dyn InnerLoop),
        (inner, inner_start): (&InnerInput, usize),
        (g, binding): (&PathPoint, bool),
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        self.tau0.copy_from(tau);
        if binding {
            let mut shifted = *inner.reference;
            shifted.acceleration += g.velocity;
            shifted.angular_acceleration += g.angular_velocity;
            let again = InnerInput {
                reference: &shifted,
                ..*inner
            };
            // The inner loop writes its state rates again, for the shifted
            // reference: the same as the first call's, since no inner loop's
            // state rate depends on the reference's acceleration (the IK
            // integrators follow its velocity).
            inner_loop.torque(
                model,
                data,
                &again,
                &mut self.tau1,
                &mut state_rate[inner_start..],
            )?;
            self.tau1 -= &self.tau0;
        } else {
            // Without timing, or while the contacts set the path rate, ṙ
            // does not move the reference.
            self.tau1.fill(0.0);
        }
        let computed = inner_loop.leaves_mass_matrix_and_bias();
        self.load_dynamics(model, data, inner.q, inner.v, computed)?;
        let timing = if self.timing {
            let (r, torque_delay) = (self.block.of(state)[0], self.block.of(state)[1]);
            let (rate_change, torque_delay_rate) = self.block.of_mut(state_rate).split_at_mut(1);
            Some(Timing {
                r,
                torque_delay,
                rate_change: &mut rate_change[0],
                torque_delay_rate: &mut torque_delay_rate[0],
            })
        } else {
            None
        };
        self.solve(tau, timing, (inner.q, inner.v));
        Ok(())
    }
}
