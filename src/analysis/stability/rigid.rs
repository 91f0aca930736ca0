//! The sampled-data loop gain of a contact that answers within a tick
//! ([`RigidContactGain`]): the chatter condition against rigid-like
//! surfaces.

use super::*;

/// The tick-to-tick loop of one contact's measured force through a contact
/// that answers the commanded torque within a control period, as a rigid
/// surface does (MuJoCo's contact does; delayref's penalty contact lags):
/// the force a rigid contact would need at the next tick, per newton more
/// measured now, `G = ∂F_{k+1}/∂F_k`. `|G| < 1` is the sampled-data
/// condition for no chatter; it does not depend on the control period.
///
/// With `A = J_p M⁻¹ J_pᵀ` at the contact point and `a = J_p M⁻¹ ∂τ/∂F`
/// (the controller's torque answer to the measured force, by finite
/// differences), a sliding contact (normal constraint only) gives
/// `G = −nᵀa / nᵀAn`, a sticking one (the point held in all three
/// directions) `G = −nᵀ A⁻¹ a`. For the operational-space loop pressing
/// along a path of normal speed `g′_n` this is `α k_d |g′_n| m_n` with
/// `m_n` the contact point's effective mass along `n`.
///
/// The rate filter ([`crate::drc::DrcBuilder::rate_filter`])
/// and the force filter remove the direct dependence: then the force
/// reaches the torque through the filter's state `ρ̄`, with `G` the same
/// gain taken through the filter (`∂ρ/∂F · ∂F_{k+1}/∂ρ̄`); the
/// `*_unfiltered` fields keep `G` itself. The multipliers
/// [`sliding`](Self::sliding) and [`sticking`](Self::sticking) are those of
/// the whole tick-to-tick recursion of `(F, ρ̄, T)` (the struct
/// `Recursion` in this file): the direct path, the filter, and the
/// delay's own channel (`T` integrates `c(F)` and moves the reference a
/// tick later). An earlier closed form, `1 − a + a G` with `a =
/// period/τ`, left out the delay's channel and the direct path's timing:
/// 0.759 on the bundled polishing cell where the recursion gives 0.693,
/// and the sampled map's force-loop multiplier on a 10⁸ N/m table 0.691
/// (`tests/sampled_stability.rs`). With neither filter the direct loop
/// chatters where `|G| > 1`; the multiplier then includes the delay's
/// channel too. (A force filter's lag is left to the eigenvalues: with it
/// alone both are 0.)
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RigidContactGain {
    /// The contact.
    pub contact: String,
    /// The loop's tick-to-tick multiplier `|·|` with the contact sliding
    /// (frictionless): above 1, the force chatters.
    pub sliding: f64,
    /// The same with the contact sticking.
    pub sticking: f64,
    /// The sliding multiplier itself, `[re, im]` (its modulus is
    /// [`sliding`](Self::sliding)): with the rate filter the recursion's
    /// force loop can be a complex pair.
    pub sliding_z: [f64; 2],
    /// The sticking multiplier itself, `[re, im]`.
    pub sticking_z: [f64; 2],
    /// `|G|` sliding, the direct loop without the rate filter.
    pub sliding_unfiltered: f64,
    /// `|G|` sticking, the direct loop without the rate filter.
    pub sticking_unfiltered: f64,
    /// Where the unfiltered loop chatters (`G > 1` sliding or sticking):
    /// the rate filter's highest cut-off, Hz, at which the filtered
    /// multiplier `1 − a(1 + G)` stays above −1 at this control period
    /// (`a = 2π f_c · period`). `None` where no filter is needed.
    pub rate_filter_bound_hz: Option<f64>,
}

/// [`RigidContactGain`] of every contact with a law in touch at `eq`.
pub fn rigid_contact_gains(
    cell: &Cell,
    eq: &Equilibrium,
) -> Result<Vec<RigidContactGain>, StabilityError> {
    let mut probe = Probe::at(cell, eq)?;
    let states = probe.cell.simulator().contacts().states().to_vec();
    let mut out = Vec::new();
    for (k, s) in states.iter().enumerate() {
        if !(s.active && s.normal_force > 0.0) || probe.cell.controller().law(k).is_none() {
            continue;
        }
        let Some(frame) = probe.cell.simulator().contacts().contact_frame(k) else {
            continue;
        };
        out.push(probe.gain(k, s, frame)?);
    }
    Ok(out)
}

/// The cell at an equilibrium, with what the finite differences of its
/// controller need: the state (the delay as `T` again), the mass matrix's
/// factor, the contacts' measurements there and the rate filter's state.
struct Probe {
    cell: Cell,
    model: crate::Model,
    data: crate::Data,
    /// `(q, q̇, z)`, the controller's `T` as the simulation holds it.
    x: Vec<f64>,
    t: f64,
    period: f64,
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    measurements: Vec<crate::control::ContactMeasurement>,
    delay_index: usize,
    filter: Option<(usize, f64)>,
    jac: nalgebra::Matrix6xX<f64>,
}

impl Probe {
    /// The probe at `eq` (the closed loop evaluated there once, so that the
    /// simulator's contacts are those of `eq`'s state).
    fn at(cell: &Cell, eq: &Equilibrium) -> Result<Self, StabilityError> {
        let mut cell = cell.clone();
        let period = match cell.simulator().settings().control {
            crate::sim::ControlRate::Period(p) => p,
            crate::sim::ControlRate::Continuous => cell.simulator().settings().dt,
        };
        let nv = cell.model().nv();
        let delay = cell.controller().delay_state();
        let mut x = eq.state.clone();
        x[2 * nv + delay.index] = eq.t - delay.start_time - eq.state[2 * nv + delay.index];
        let mut xdot = vec![0.0; x.len()];
        {
            let (sim, controller) = cell.parts_mut();
            sim.closed_loop_derivative(controller, eq.t, &x, &mut xdot)?;
        }
        let model = cell.model().clone();
        let mut data = crate::Data::new(&model);
        let m = crate::dynamics::crba(&model, &mut data, &x[..nv])?.clone();
        let chol = m
            .cholesky()
            .ok_or(StabilityError::NoEquilibrium(AnalysisError::Singular))?;
        let mut measurements = Vec::new();
        cell.simulator().contacts().measurements(&mut measurements);
        let filter = cell
            .controller()
            .rate_filter_state()
            .zip(cell.controller().rate_filter_time_constant());
        Ok(Self {
            jac: nalgebra::Matrix6xX::zeros(nv),
            cell,
            model,
            data,
            x,
            t: eq.t,
            period,
            chol,
            measurements,
            delay_index: delay.index,
            filter,
        })
    }

    /// The controller's torque, the rate filter's rate and `Ṫ` with contact
    /// `k`'s force moved by `df`, `ρ̄` by `dz` and `T` by `dt`.
    fn torque(
        &mut self,
        k: usize,
        (df, dz, dt): (f64, f64, f64),
    ) -> Result<(nalgebra::DVector<f64>, f64, f64), StabilityError> {
        use crate::control::{ControlInput, Controller};
        let nv = self.model.nv();
        let mut meas = self.measurements.clone();
        for mm in meas.iter_mut().filter(|mm| mm.contact == k) {
            mm.normal_force += df;
        }
        let (qv, z) = self.x.split_at(2 * nv);
        let mut zz = z.to_vec();
        if let Some((i, _)) = self.filter {
            zz[i] += dz;
        }
        zz[self.delay_index] += dt;
        let mut tau = nalgebra::DVector::zeros(nv);
        let mut rate = vec![0.0; z.len()];
        let input = ControlInput {
            t: self.t,
            q: &qv[..nv],
            v: &qv[nv..],
            contacts: &meas,
            wrench: None,
            joint_torque: None,
        };
        let t = self.t;
        self.cell
            .controller_mut()
            .update(&input, &zz, &mut tau, &mut rate)
            .map_err(|source| crate::sim::SimError::Control { t, source })?;
        let filter_rate = self.filter.map_or(0.0, |(i, _)| rate[i]);
        Ok((tau, filter_rate, rate[self.delay_index]))
    }

    /// The contact point's `J_p` (its linear rows) and `A = J_p M⁻¹ J_pᵀ`.
    fn point(
        &mut self,
        s: &crate::contact::ContactState,
        frame: crate::model::FrameId,
    ) -> Result<(nalgebra::DMatrix<f64>, nalgebra::Matrix3<f64>), StabilityError> {
        let q = &self.x[..self.model.nv()];
        crate::dynamics::forward_kinematics(&self.model, &mut self.data, q)?;
        let world = crate::dynamics::frame_placement(&self.model, &self.data, frame)?;
        let local = world.inverse_transform_point(&s.point);
        crate::dynamics::point_jacobian(&self.model, &self.data, frame, &local, &mut self.jac)?;
        let jp = self.jac.rows(0, 3).into_owned();
        let minv_jt = self.chol.solve(&jp.transpose());
        let a_mat = (&jp * &minv_jt).fixed_view::<3, 3>(0, 0).into_owned();
        Ok((jp, a_mat))
    }

    /// Contact `k`'s gain, in touch with state `s` on `frame`.
    fn gain(
        &mut self,
        k: usize,
        s: &crate::contact::ContactState,
        frame: crate::model::FrameId,
    ) -> Result<RigidContactGain, StabilityError> {
        use nalgebra::{DVector, Vector3};
        let (jp, a_mat) = self.point(s, frame)?;
        let period = self.period;
        let name = self.cell.contact_names()[k].clone();
        // ∂τ/∂F (and the filter's ∂ρ/∂F) by central differences of the
        // controller; with the rate filter also ∂τ/∂ρ̄.
        let h = 1e-4 * s.normal_force.max(1.0);
        let (tp, rp, dp) = self.torque(k, (h, 0.0, 0.0))?;
        let (tm, rm, dm) = self.torque(k, (-h, 0.0, 0.0))?;
        let n = s.normal;
        let chol = self.chol.clone();
        // The signed gains ∂F_{k+1}/∂(·) of a torque change dτ, sliding and
        // sticking.
        let gains = |dtau: &DVector<f64>| -> (f64, f64) {
            let a: Vector3<f64> = (&jp * chol.solve(dtau)).fixed_rows::<3>(0).into_owned();
            let sliding = -n.dot(&a) / n.dot(&(a_mat * n));
            let sticking = a_mat
                .try_inverse()
                .map(|ai| -n.dot(&(ai * a)))
                .unwrap_or(f64::NEG_INFINITY);
            (sliding, sticking)
        };
        let direct = gains(&((tp - tm) / (2.0 * h)));
        // The delay's own channel: T moves the reference one tick later
        // (∂F_{k+1}/∂T), and T integrates c(F) (∂Ṫ/∂F).
        let ht = 1e-7;
        let (dtp, _, _) = self.torque(k, (0.0, 0.0, ht))?;
        let (dtm, _, _) = self.torque(k, (0.0, 0.0, -ht))?;
        let through_delay = gains(&((dtp - dtm) / (2.0 * ht)));
        let c_prime = (dp - dm) / (2.0 * h);
        // Per direction (sliding, sticking): the filter's channel (its gain
        // `g_ρ`, `ρ′` and `a`) when there is one, and the direct loop's gain
        // with the filter's path folded in.
        let (filtered, through) = match self.filter {
            Some((_, tau)) => {
                // ∂ρ/∂F from the filter's rate dρ̄/dt = (ρ − ρ̄)/τ.
                let drho = tau * (rp - rm) / (2.0 * h);
                let hz = 1e-6;
                let (zp, _, _) = self.torque(k, (0.0, hz, 0.0))?;
                let (zm, _, _) = self.torque(k, (0.0, -hz, 0.0))?;
                let (sl, st) = gains(&((zp - zm) / (2.0 * hz)));
                let a = period / tau;
                (
                    [Some((sl, drho, a)), Some((st, drho, a))],
                    (direct.0 + drho * sl, direct.1 + drho * st),
                )
            }
            None => ([None, None], direct),
        };
        let multiplier = |gf: f64, filter: Option<(f64, f64, f64)>, gt: f64| {
            Recursion {
                direct: gf,
                filter,
                delay: (gt, period * c_prime),
            }
            .multiplier()
        };
        let sliding = multiplier(direct.0, filtered[0], through_delay.0);
        let sticking = multiplier(direct.1, filtered[1], through_delay.1);
        Ok(RigidContactGain {
            contact: name,
            sliding: sliding.norm(),
            sticking: sticking.norm(),
            sliding_z: [sliding.re, sliding.im],
            sticking_z: [sticking.re, sticking.im],
            sliding_unfiltered: through.0.abs(),
            sticking_unfiltered: through.1.abs(),
            rate_filter_bound_hz: rate_filter_bound(through, period),
        })
    }
}

/// The tick-to-tick recursion of one contact's force through a contact
/// that answers within a tick: with `F` the measured force, `ρ̄` the
/// rate filter's state and `T` the delay (deviations),
///
/// `F_{k+1} = g_F F_k + g_ρ ρ̄_k + g_T T_k`,
/// `ρ̄_{k+1} = (1 − a) ρ̄_k + a ρ′ F_k`,
/// `T_{k+1} = T_k + P c′ F_k`,
///
/// (`a = P/τ`, `P` the period). Its eigenvalues are the force loop's
/// multipliers and the delay's own mode, which starts at 1 and is moved
/// by `P c′ g_T`; the force loop's are those continued from the recursion
/// without `T`.
struct Recursion {
    /// `g_F`.
    direct: f64,
    /// `(g_ρ, ρ′, a)`, with the rate filter.
    filter: Option<(f64, f64, f64)>,
    /// `(g_T, P c′)`.
    delay: (f64, f64),
}

impl Recursion {
    /// The force loop's multiplier of the largest `|λ|`.
    fn multiplier(&self) -> nalgebra::Complex<f64> {
        use nalgebra::{Complex, DMatrix};
        let (gt, pc) = self.delay;
        let (with, without) = match self.filter {
            Some((gr, rho, a)) => (
                DMatrix::from_row_slice(
                    3,
                    3,
                    &[self.direct, gr, gt, a * rho, 1.0 - a, 0.0, pc, 0.0, 1.0],
                ),
                DMatrix::from_row_slice(2, 2, &[self.direct, gr, a * rho, 1.0 - a]),
            ),
            None => (
                DMatrix::from_row_slice(2, 2, &[self.direct, gt, pc, 1.0]),
                DMatrix::from_row_slice(1, 1, &[self.direct]),
            ),
        };
        let eig = |m: &DMatrix<f64>| -> Vec<Complex<f64>> {
            crate::analysis::eigenvalues(m)
                .into_iter()
                .map(|(re, im)| Complex::new(re, im))
                .collect()
        };
        let all = eig(&with);
        eig(&without)
            .iter()
            .map(|l0| {
                all.iter()
                    .min_by(|a, b| (*a - l0).norm().total_cmp(&(*b - l0).norm()))
                    .copied()
                    .unwrap_or(Complex::new(f64::NAN, 0.0))
            })
            .fold(Complex::new(0.0, 0.0), |m, l| {
                if l.norm() > m.norm() || l.norm().is_nan() {
                    l
                } else {
                    m
                }
            })
    }
}

/// [`RigidContactGain::rate_filter_bound_hz`] from the signed gains
/// (sliding, sticking).
fn rate_filter_bound(gains: (f64, f64), period: f64) -> Option<f64> {
    let g = gains.0.abs().max(gains.1.abs());
    (g > 1.0).then(|| 2.0 / ((1.0 + g) * 2.0 * std::f64::consts::PI * period))
}
