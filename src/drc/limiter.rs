//! The torque limiter inside the DRC: the torque QP ([`crate::qp`]) with
//! its buffers, and torque-aware path timing's catch-up law.

use nalgebra::{DMatrix, DVector};

use crate::control::ControlError;
use crate::model::Model;
use crate::qp::{Fallback, QpInput, QpSettings, TorqueQp};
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
    pub(super) last: Option<Fallback>,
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
    /// A limiter for `model`'s effort limits (symmetric, `±effort`).
    pub(super) fn new(
        model: &Model,
        settings: QpSettings,
        timing: bool,
    ) -> Result<Self, crate::qp::QpError> {
        let nv = model.nv();
        let effort = &model.limits().effort;
        let lo: Vec<f64> = effort.iter().map(|e| -e).collect();
        let hi: Vec<f64> = effort.iter().copied().collect();
        Ok(Self {
            qp: TorqueQp::new(&lo, &hi, settings)?,
            timing,
            chol: DMatrix::zeros(nv, nv),
            minv: DMatrix::zeros(nv, nv),
            tau0: DVector::zeros(nv),
            tau1: DVector::zeros(nv),
            bias: DVector::zeros(nv),
            last: None,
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
    pub(super) fn solve(&mut self, tau: &mut DVector<f64>, timing: Option<Timing>) {
        let r_des = match &timing {
            Some(t) => CATCH_UP_RATE_GAIN * (1.0 - t.r) + CATCH_UP_DELAY_GAIN * t.torque_delay,
            None => 0.0,
        };
        let out = self.qp.solve(
            &QpInput {
                mass_inverse: &self.minv,
                tau0: self.tau0.as_slice(),
                tau1: self.tau1.as_slice(),
                bias: self.bias.as_slice(),
                rate_change_desired: r_des,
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
