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
// About 80 lines: two finite-difference passes and the two closed forms
// (sliding and sticking) over the same buffers.
pub fn rigid_contact_gains(
    cell: &Cell,
    eq: &Equilibrium,
) -> Result<Vec<RigidContactGain>, StabilityError> {
    use crate::control::{ControlInput, Controller};
    use nalgebra::{DVector, Matrix3, Vector3};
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
    let q = &x[..nv];
    let v = &x[nv..2 * nv];
    let z = x[2 * nv..].to_vec();
    let m = crate::dynamics::crba(&model, &mut data, q)?.clone();
    let chol = m
        .cholesky()
        .ok_or(StabilityError::NoEquilibrium(AnalysisError::Singular))?;
    let states = cell.simulator().contacts().states().to_vec();
    let mut measurements = Vec::new();
    cell.simulator().contacts().measurements(&mut measurements);
    let mut out = Vec::new();
    let mut jac = nalgebra::Matrix6xX::zeros(nv);
    for (k, s) in states.iter().enumerate() {
        if !(s.active && s.normal_force > 0.0) || cell.controller().law(k).is_none() {
            continue;
        }
        let Some(frame) = cell.simulator().contacts().contact_frame(k) else {
            continue;
        };
        crate::dynamics::forward_kinematics(&model, &mut data, q)?;
        let world = crate::dynamics::frame_placement(&model, &data, frame)?;
        let local = world.inverse_transform_point(&s.point);
        crate::dynamics::point_jacobian(&model, &data, frame, &local, &mut jac)?;
        let jp = jac.rows(0, 3).into_owned();
        let minv_jt = chol.solve(&jp.transpose());
        let a_mat: Matrix3<f64> = (&jp * &minv_jt).fixed_view::<3, 3>(0, 0).into_owned();
        // ∂τ/∂F (and the filter's ∂ρ/∂F) by central differences of the
        // controller; with the rate filter also ∂τ/∂ρ̄.
        let filter = cell.controller().rate_filter_state();
        let filter_tau = cell.controller().rate_filter_time_constant();
        let name = cell.contact_names()[k].clone();
        let h = 1e-4 * s.normal_force.max(1.0);
        let di = delay.index;
        let mut torque =
            |df: f64, dz: f64, dt: f64| -> Result<(DVector<f64>, f64, f64), StabilityError> {
                let mut meas = measurements.clone();
                for mm in meas.iter_mut().filter(|mm| mm.contact == k) {
                    mm.normal_force += df;
                }
                let mut zz = z.clone();
                if let Some(i) = filter {
                    zz[i] += dz;
                }
                zz[di] += dt;
                let mut tau = DVector::zeros(nv);
                let mut rate = vec![0.0; z.len()];
                let input = ControlInput {
                    t: eq.t,
                    q,
                    v,
                    contacts: &meas,
                    wrench: None,
                };
                cell.controller_mut()
                    .update(&input, &zz, &mut tau, &mut rate)
                    .map_err(|source| crate::sim::SimError::Control { t: eq.t, source })?;
                Ok((tau, filter.map_or(0.0, |i| rate[i]), rate[di]))
            };
        let (tp, rp, dp) = torque(h, 0.0, 0.0)?;
        let (tm, rm, dm) = torque(-h, 0.0, 0.0)?;
        let n = s.normal;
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
        let (dtp, _, _) = torque(0.0, 0.0, ht)?;
        let (dtm, _, _) = torque(0.0, 0.0, -ht)?;
        let through_delay = gains(&((dtp - dtm) / (2.0 * ht)));
        let c_prime = (dp - dm) / (2.0 * h);
        // Per direction (sliding, sticking): the filter's channel (its gain
        // `g_ρ`, `ρ′` and `a`) when there is one, and the direct loop's gain
        // with the filter's path folded in.
        let (filtered, through) = match (filter, filter_tau) {
            (Some(_), Some(tau)) => {
                // ∂ρ/∂F from the filter's rate dρ̄/dt = (ρ − ρ̄)/τ.
                let drho = tau * (rp - rm) / (2.0 * h);
                let hz = 1e-6;
                let (zp, _, _) = torque(0.0, hz, 0.0)?;
                let (zm, _, _) = torque(0.0, -hz, 0.0)?;
                let (sl, st) = gains(&((zp - zm) / (2.0 * hz)));
                let a = period / tau;
                (
                    [Some((sl, drho, a)), Some((st, drho, a))],
                    (direct.0 + drho * sl, direct.1 + drho * st),
                )
            }
            _ => ([None, None], direct),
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
        let gain = RigidContactGain {
            contact: name,
            sliding: sliding.norm(),
            sticking: sticking.norm(),
            sliding_z: [sliding.re, sliding.im],
            sticking_z: [sticking.re, sticking.im],
            sliding_unfiltered: through.0.abs(),
            sticking_unfiltered: through.1.abs(),
            rate_filter_bound_hz: rate_filter_bound(through, period),
        };
        out.push(gain);
    }
    Ok(out)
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
