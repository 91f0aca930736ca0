//! External joint torques and a contact force without a wrist sensor: the
//! generalized-momentum observer (De Luca and Mattone, ICRA 2003;
//! Haddadin, De Luca and Albu-Schäffer, IEEE T-RO 33(6), 2017).
//!
//! # The discrete update implemented
//!
//! With the generalized momentum `p = M(q) q̇`, the rigid arm obeys
//! `ṗ = τ + β(q, q̇) + τ_ext` with `β = Cᵀ(q, q̇) q̇ − g(q) − τ_f(q̇)`: `τ` the
//! measured joint torque, `τ_f` the friction between where it is measured
//! and the link ([`ObserverFriction`]). The observer `r = K (p − p̂)`,
//! `p̂̇ = τ + β + r`, is the first-order lag `ṙ = K (τ_ext − r)`.
//!
//! In discrete time the momentum's increment splits as
//! `p_k − p_{k−1} = M_k (q̇_k − q̇_{k−1}) + (M_k − M_{k−1}) q̇_{k−1}`, and with
//! `Cᵀ q̇ = Ṁ q̇ − C q̇` (`Ṁ = C + Cᵀ`) the second part is the discrete
//! `∫ Ṁ q̇ dt` inside `∫ β dt`: the two cancel, and what is left needs only
//! `M` and `h = C q̇ + g` at the sample. Each sample `k`, `dt` apart:
//!
//! ```text
//! u_k = M(q_k) (q̇_k − q̇_{k−1}) / dt + h(q_k, q̇_k)    (inverse dynamics, q̈ by the difference)
//! r_k = r_{k−1} + K dt (u_k + τ_f(q̇_k) − τ_k − r_{k−1}),    r_0 = 0
//! ```
//!
//! with `τ_k` the torque measured at sample `k`, taken as the torque
//! applied since sample `k − 1`: what a sensor reads at a tick when the
//! command is held between ticks (the simulator's
//! [`crate::sim::torque_sensor`], a real arm's 1 kHz torque reading). An
//! observer that paired `τ_k` with the step from `k` to `k + 1` would be a
//! tick late on every torque change, and a 37 N step of the paper's PD
//! would read as a `K dt × 37` N external force.
//!
//! The velocity's difference is never divided by `dt` alone: it enters
//! `r` as `K M (q̇_k − q̇_{k−1})`, so a velocity error `δ` moves `r` by
//! `K M δ`, as in the momentum form `K (M q̇ − p̂)`; no `q̈` is measured.
//! It is the momentum observer written as a first-order filter of the
//! inverse dynamics' residual, sampled so that it needs nothing the inner
//! loop has not computed: an operational-space or
//! computed-torque loop leaves `M` and `h` at the measured state
//! ([`crate::control::InnerLoop::prepare`]), and
//! [`MomentumObserver::update_from_dynamics`] takes them; without them,
//! [`MomentumObserver::update`] gets `u_k` from one RNEA pass.
//!
//! For a constant `τ_ext` from sample 0 on, and a plant for which
//! `M (q̇_k − q̇_{k−1}) = dt (τ_k − h + τ_ext)` exactly (a constant-torque
//! free mass), `r_k = (1 − (1 − K dt)^k) τ_ext`: a first-order lag of
//! bandwidth `K` (rad/s) in discrete time, stable for `0 < K dt < 2`
//! (`tests/force_estimate.rs` checks the form to 1e-9). Held still, `r`
//! settles on `g(q) − τ`, the external torque, exactly.
//!
//! # The contact force
//!
//! [`MomentumObserver::contact_force`] maps the residual to a wrench at a
//! point of a frame by the damped pseudo-inverse of the point's Jacobian,
//! `w = (J Jᵀ + λ² I)⁻¹ J r` with `J` the world-aligned 6 × n Jacobian
//! (rows vx vy vz wx wy wz), and returns its force: a moment about the
//! point (a payload's weight off the point, a tool's lever) goes into the
//! wrench's moment rows, not into the force. It assumes the whole of
//! `τ_ext` comes from that one contact: several simultaneous contacts
//! cannot be told apart from joint torques alone.
//!
//! # Real-time shape
//!
//! Every buffer is sized by [`MomentumObserver::new`];
//! [`MomentumObserver::update`] and [`MomentumObserver::contact_force`]
//! allocate nothing (`tests/no_alloc.rs`) and are deterministic. Joint
//! order is the model's velocity order.

use nalgebra::{DVector, Matrix6, Matrix6xX, Vector3, Vector6};

use crate::dynamics::{self, DynamicsError};
use crate::model::{FrameId, Model};
use crate::Data;

/// The friction the observer subtracts: between where the torque is
/// measured and the link. A link-side torque sensor (after the gear, as
/// on the Panda and the iiwa) sees none of the gear's friction, so none is
/// needed; a torque from motor currents sees all of it.
///
/// `τ_f = viscous ∘ q̇ + coulomb ∘ tanh(q̇ / coulomb_velocity)` per joint
/// (N·m or N), the Coulomb part smoothed over `coulomb_velocity` (rad/s or
/// m/s). `Default` is no friction.
#[derive(
    Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields)]
pub struct ObserverFriction {
    /// Viscous coefficient per joint, N·m·s/rad or N·s/m (empty: none).
    #[serde(default)]
    pub viscous: Vec<f64>,
    /// Coulomb level per joint, N·m or N (empty: none).
    #[serde(default)]
    pub coulomb: Vec<f64>,
    /// The velocity over which the Coulomb part changes sign, rad/s or
    /// m/s (0 is taken as 1e-3).
    #[serde(default)]
    pub coulomb_velocity: f64,
}

/// Why an observer cannot be built, or a sample cannot be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ObserverError {
    /// The gain is not finite and positive, or `K dt` is not below 2
    /// (the discrete update diverges).
    #[error("observer gain K = {gain} 1/s at dt = {dt} s: K must be positive and K·dt below 2")]
    Gain {
        /// `K`, 1/s.
        gain: f64,
        /// The sample period, s.
        dt: f64,
    },
    /// The sample period is not finite and positive.
    #[error("observer period dt = {0} s: must be finite and positive")]
    Period(f64),
    /// A friction list has the wrong length or a value that is negative
    /// or not finite.
    #[error("observer friction {field}: {reason}")]
    Friction {
        /// `viscous`, `coulomb` or `coulomb_velocity`.
        field: &'static str,
        /// What is wrong.
        reason: FrictionFault,
    },
    /// A measurement is not finite: its name (`q`, `v`, `tau`) and joint.
    #[error("observer input {what}[{joint}] = {value}: not finite")]
    NotFinite {
        /// `q`, `v` or `tau`.
        what: &'static str,
        /// The joint (velocity order).
        joint: usize,
        /// The value.
        value: f64,
    },
    /// A measurement has the wrong length.
    #[error("observer input {what} has length {got}, expected {expected}")]
    Length {
        /// `q`, `v`, `tau` or `jacobian columns`.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The model's `nv`.
        expected: usize,
    },
    /// The dynamics refused the model or a frame.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

/// What is wrong with an [`ObserverFriction`] field.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FrictionFault {
    /// The list is neither empty nor one value per joint.
    #[error("{got} values for {nv} joints (give none or one per joint)")]
    Length {
        /// Its length.
        got: usize,
        /// The model's `nv`.
        nv: usize,
    },
    /// A value is negative or not finite.
    #[error("[{index}] = {value}: must be finite and non-negative")]
    Value {
        /// Its index (0 for `coulomb_velocity`).
        index: usize,
        /// The value.
        value: f64,
    },
}

impl ObserverFriction {
    fn check(&self, nv: usize) -> Result<(), ObserverError> {
        for (field, list) in [("viscous", &self.viscous), ("coulomb", &self.coulomb)] {
            if !list.is_empty() && list.len() != nv {
                let reason = FrictionFault::Length {
                    got: list.len(),
                    nv,
                };
                return Err(ObserverError::Friction { field, reason });
            }
            if let Some((index, &value)) = list
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
            {
                let reason = FrictionFault::Value { index, value };
                return Err(ObserverError::Friction { field, reason });
            }
        }
        let value = self.coulomb_velocity;
        if !(value.is_finite() && value >= 0.0) {
            let reason = FrictionFault::Value { index: 0, value };
            let field = "coulomb_velocity";
            return Err(ObserverError::Friction { field, reason });
        }
        Ok(())
    }

    /// `τ_f` of joint `j` at velocity `v`.
    #[inline]
    fn torque(&self, j: usize, v: f64) -> f64 {
        let viscous = self.viscous.get(j).map_or(0.0, |c| c * v);
        let smooth = if self.coulomb_velocity > 0.0 {
            self.coulomb_velocity
        } else {
            1e-3
        };
        let coulomb = self.coulomb.get(j).map_or(0.0, |c| c * (v / smooth).tanh());
        viscous + coulomb
    }
}

/// The generalized-momentum observer of one arm, sampled every `dt`
/// (module docs).
#[derive(Clone, Debug)]
pub struct MomentumObserver {
    gain: f64,
    dt: f64,
    friction: ObserverFriction,
    /// Its own dynamics, for [`update`](Self::update)'s RNEA pass.
    data: Data,
    /// `r`, the external-torque estimate.
    residual: DVector<f64>,
    /// `q̇` of the last sample.
    last_velocity: DVector<f64>,
    /// `u_k`, and the difference of the velocities before it.
    inverse_dynamics: DVector<f64>,
    acceleration: DVector<f64>,
    /// `q` of the last sample, if `data`'s placements are at it.
    placed_at: DVector<f64>,
    jacobian: Matrix6xX<f64>,
    started: bool,
}

impl MomentumObserver {
    /// An observer of `model` with gain `gain` (`K`, 1/s: the bandwidth of
    /// its first-order lag, rad/s) sampled every `dt` s, subtracting
    /// `friction`.
    pub fn new(
        model: &Model,
        gain: f64,
        dt: f64,
        friction: ObserverFriction,
    ) -> Result<Self, ObserverError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ObserverError::Period(dt));
        }
        if !(gain.is_finite() && gain > 0.0 && gain * dt < 2.0) {
            return Err(ObserverError::Gain { gain, dt });
        }
        let nv = model.nv();
        friction.check(nv)?;
        Ok(Self {
            gain,
            dt,
            friction,
            data: Data::new(model),
            residual: DVector::zeros(nv),
            last_velocity: DVector::zeros(nv),
            inverse_dynamics: DVector::zeros(nv),
            acceleration: DVector::zeros(nv),
            placed_at: DVector::from_element(nv, f64::NAN),
            jacobian: Matrix6xX::zeros(nv),
            started: false,
        })
    }

    /// The gain `K`, 1/s.
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// Forgets the past: the next [`update`](Self::update) starts the
    /// observer (`r_0 = 0`).
    pub fn reset(&mut self) {
        self.started = false;
        self.residual.fill(0.0);
    }

    /// The external-torque estimate `r` of the last sample, joint order.
    pub fn residual(&self) -> &DVector<f64> {
        &self.residual
    }

    /// Takes sample `k`: the joint positions `q` and velocities `v` at that
    /// instant and the measured torques `tau` (joint order), taken as the
    /// torque applied since the last sample (ignored at the first);
    /// returns `r_k`. `u_k` comes from one RNEA pass in the observer's own
    /// `Data`, which leaves its placements at `q` for
    /// [`contact_force`](Self::contact_force).
    pub fn update(
        &mut self,
        model: &Model,
        q: &[f64],
        v: &[f64],
        tau: &[f64],
    ) -> Result<&DVector<f64>, ObserverError> {
        let nv = model.nv();
        check_input(nv, [("q", q), ("v", v), ("tau", tau)])?;
        if self.start(v) {
            for ((a, vk), vl) in self.acceleration.iter_mut().zip(v).zip(&self.last_velocity) {
                *a = (vk - vl) / self.dt;
            }
            let u = dynamics::rnea(model, &mut self.data, q, v, self.acceleration.as_slice())?;
            self.inverse_dynamics.copy_from(u);
            self.filter(v, tau);
        } else {
            dynamics::forward_kinematics(model, &mut self.data, q)?;
        }
        self.placed_at.copy_from_slice(q);
        Ok(&self.residual)
    }

    /// Takes sample `k` as [`update`](Self::update) does, from the mass
    /// matrix `mass` = `M(q_k)` and the bias `bias` = `h(q_k, q̇_k)` that the
    /// caller has computed at the sample (an inner loop's
    /// [`prepare`](crate::control::InnerLoop::prepare)): no dynamics of its
    /// own. The contact force then needs placements at `q_k`
    /// ([`contact_force_in`](Self::contact_force_in)).
    pub fn update_from_dynamics(
        &mut self,
        mass: &nalgebra::DMatrix<f64>,
        bias: &DVector<f64>,
        v: &[f64],
        tau: &[f64],
    ) -> Result<&DVector<f64>, ObserverError> {
        let nv = self.residual.len();
        check_input(nv, [("v", v), ("tau", tau), ("bias", bias.as_slice())])?;
        if mass.nrows() != nv || mass.ncols() != nv {
            return Err(ObserverError::Length {
                what: "mass",
                got: mass.nrows() * mass.ncols(),
                expected: nv * nv,
            });
        }
        if self.start(v) {
            for ((a, vk), vl) in self.acceleration.iter_mut().zip(v).zip(&self.last_velocity) {
                *a = vk - vl;
            }
            self.inverse_dynamics
                .gemv(1.0 / self.dt, mass, &self.acceleration, 0.0);
            self.inverse_dynamics += bias;
            self.filter(v, tau);
        }
        self.placed_at.fill(f64::NAN);
        Ok(&self.residual)
    }

    /// `false` at the first sample (which only starts the observer: `r_0 =
    /// 0`, `q̇_0` kept); `true` after it, with `q̇_{k−1}` still kept.
    fn start(&mut self, v: &[f64]) -> bool {
        if self.started {
            return true;
        }
        self.residual.fill(0.0);
        self.last_velocity.copy_from_slice(v);
        self.started = true;
        false
    }

    /// `r_k = r_{k−1} + K dt (u_k + τ_f(q̇_k) − τ_k − r_{k−1})`, and `q̇_k`
    /// kept for the next sample.
    fn filter(&mut self, v: &[f64], tau: &[f64]) {
        let step = self.gain * self.dt;
        for (j, r) in self.residual.iter_mut().enumerate() {
            let u = self.inverse_dynamics[j] + self.friction.torque(j, v[j]);
            *r += step * (u - tau[j] - *r);
        }
        self.last_velocity.copy_from_slice(v);
    }

    /// The force (world, N) at `point` of `frame` (in the frame's
    /// coordinates) that explains the last residual: the force of the
    /// wrench given by the damped pseudo-inverse of the point's Jacobian
    /// (damping `lambda`, which biases the force by `λ²/(σ² + λ²)` along a
    /// direction of singular value `σ`), at the joint positions `q` of the
    /// last sample.
    pub fn contact_force(
        &mut self,
        model: &Model,
        q: &[f64],
        frame: FrameId,
        point: &Vector3<f64>,
        lambda: f64,
    ) -> Result<Vector3<f64>, ObserverError> {
        // The last sample's pass placed the joints; other q, again.
        if self.placed_at.as_slice() != q {
            dynamics::forward_kinematics(model, &mut self.data, q)?;
            self.placed_at.copy_from_slice(q);
        }
        dynamics::point_jacobian(model, &self.data, frame, point, &mut self.jacobian)?;
        Ok(damped_force(&self.jacobian, &self.residual, lambda))
    }

    /// [`contact_force`](Self::contact_force) with the point's Jacobian
    /// from `placed`, a `Data` whose placements are at the last sample's
    /// `q` (the inner loop's, after [`update_from_dynamics`](Self::update_from_dynamics)).
    pub fn contact_force_in(
        &mut self,
        model: &Model,
        placed: &Data,
        frame: FrameId,
        point: &Vector3<f64>,
        lambda: f64,
    ) -> Result<Vector3<f64>, ObserverError> {
        dynamics::point_jacobian(model, placed, frame, point, &mut self.jacobian)?;
        Ok(damped_force(&self.jacobian, &self.residual, lambda))
    }

    /// [`contact_force`](Self::contact_force) with the point's Jacobian
    /// given: `jacobian` (6 × nv, world-aligned, rows `vx vy vz wx wy wz`)
    /// at the last sample's `q`, which the caller already holds (an
    /// operational-space loop's tool Jacobian,
    /// [`crate::control::InnerLoop::prepared_jacobian`]).
    pub fn contact_force_from_jacobian(
        &self,
        jacobian: &Matrix6xX<f64>,
        lambda: f64,
    ) -> Result<Vector3<f64>, ObserverError> {
        if jacobian.ncols() != self.residual.len() {
            return Err(ObserverError::Length {
                what: "jacobian columns",
                got: jacobian.ncols(),
                expected: self.residual.len(),
            });
        }
        Ok(damped_force(jacobian, &self.residual, lambda))
    }

    /// The placement (world) of `frame` at the joint positions of the last
    /// [`contact_force`](Self::contact_force), from its kinematics (none
    /// computed again).
    pub fn frame_placement(
        &self,
        model: &Model,
        frame: FrameId,
    ) -> Result<crate::spatial::Se3, ObserverError> {
        Ok(dynamics::frame_placement(model, &self.data, frame)?)
    }

    /// The states one sample carries to the next (`r` and `q̇_{k−1}`), for
    /// the sampled-loop analysis
    /// ([`crate::sim::Simulator::visit_tick_state`]).
    pub fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        for x in self
            .residual
            .iter_mut()
            .chain(self.last_velocity.iter_mut())
        {
            f(x);
        }
    }
}

/// Lengths and finiteness of the sample's inputs.
fn check_input<const N: usize>(
    nv: usize,
    inputs: [(&'static str, &[f64]); N],
) -> Result<(), ObserverError> {
    for (what, x) in inputs {
        if x.len() != nv {
            return Err(ObserverError::Length {
                what,
                got: x.len(),
                expected: nv,
            });
        }
        if let Some((joint, &value)) = x.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ObserverError::NotFinite { what, joint, value });
        }
    }
    Ok(())
}

/// The force of `w = (J Jᵀ + λ² I)⁻¹ J r`.
fn damped_force(jacobian: &Matrix6xX<f64>, residual: &DVector<f64>, lambda: f64) -> Vector3<f64> {
    // J Jᵀ + λ² I and J r, column by column (a transposed view would be
    // copied). Only the lower triangle of J Jᵀ, the one nalgebra's Cholesky
    // reads: 21 of the 36 products.
    let mut a = Matrix6::identity() * (lambda * lambda);
    let mut b = Vector6::zeros();
    for (c, r) in jacobian.column_iter().zip(residual.iter()) {
        let jc = Vector6::from_column_slice(c.as_slice());
        for col in 0..6 {
            for row in col..6 {
                a[(row, col)] += jc[row] * jc[col];
            }
        }
        b += jc * *r;
    }
    let w = a.cholesky().map_or_else(Vector6::zeros, |c| c.solve(&b));
    Vector3::new(w[0], w[1], w[2])
}
