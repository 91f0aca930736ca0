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
/// `m_n` the contact point's effective mass along `n`. A force filter
/// removes the direct dependence (`G = 0`): its lag is in the eigenvalues.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RigidContactGain {
    /// The contact.
    pub contact: String,
    /// `|G|` with the contact sliding (frictionless).
    pub sliding: f64,
    /// `|G|` with the contact sticking.
    pub sticking: f64,
}

/// [`RigidContactGain`] of every contact with a law in touch at `eq`.
// About 80 lines: two finite-difference passes and the two closed forms
// (sliding and sticking) over the same buffers.
pub fn rigid_contact_gains(
    cell: &Cell,
    eq: &Equilibrium,
) -> Result<Vec<RigidContactGain>, StabilityError> {
    use crate::control::{ControlInput, Controller};
    use nalgebra::{Matrix3, Vector3};
    let mut cell = cell.clone();
    let nv = cell.model().nv();
    let delay = cell
        .controller()
        .delay_state()
        .ok_or(StabilityError::NoLaw)?;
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
        // ∂τ/∂F by central differences of the controller.
        let h = 1e-4 * s.normal_force.max(1.0);
        let mut torque = |df: f64| -> Result<nalgebra::DVector<f64>, StabilityError> {
            let mut meas = measurements.clone();
            for mm in meas.iter_mut().filter(|mm| mm.contact == k) {
                mm.normal_force += df;
            }
            let mut tau = nalgebra::DVector::zeros(nv);
            let mut rate = vec![0.0; z.len()];
            let input = ControlInput {
                t: eq.t,
                q,
                v,
                contacts: &meas,
            };
            cell.controller_mut()
                .update(&input, &z, &mut tau, &mut rate)
                .map_err(|source| crate::sim::SimError::Control { t: eq.t, source })?;
            Ok(tau)
        };
        let dtau = (torque(h)? - torque(-h)?) / (2.0 * h);
        let a: Vector3<f64> = (&jp * chol.solve(&dtau)).fixed_rows::<3>(0).into_owned();
        let n = s.normal;
        let sliding = (n.dot(&a) / n.dot(&(a_mat * n))).abs();
        let sticking = a_mat
            .try_inverse()
            .map(|ai| n.dot(&(ai * a)).abs())
            .unwrap_or(f64::INFINITY);
        out.push(RigidContactGain {
            contact: cell.contact_names()[k].clone(),
            sliding,
            sticking,
        });
    }
    Ok(out)
}
