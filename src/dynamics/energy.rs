//! Kinetic and potential energy.

use super::kinematics::{first_and_second_order, forward_kinematics};
use super::{check_len, Data, DynamicsError};
use crate::model::Model;
use crate::spatial::Motion;

/// Kinetic energy `½ q̇ᵀ M(q) q̇`, J. Updates placements and twists.
pub fn kinetic_energy(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<f64, DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    check_len("v", v.len(), model.nv())?;
    first_and_second_order(model, data, q, Some(v), None, Motion::zero());
    Ok((1..model.joints.len())
        .map(|i| model.inertias[i].kinetic_energy(&data.v[i]))
        .sum())
}

/// Potential energy `−Σ mᵢ gᵀ cᵢ` (world centres of mass), J; zero at the
/// world origin's height. Updates placements.
pub fn potential_energy(model: &Model, data: &mut Data, q: &[f64]) -> Result<f64, DynamicsError> {
    forward_kinematics(model, data, q)?;
    let g = model.gravity;
    Ok((1..model.joints.len())
        .map(|i| {
            let x = &data.world_from_joint[i];
            let y = &model.inertias[i];
            let mc_world = x.rotation * y.first_moment + x.translation * y.mass;
            -g.dot(&mc_world)
        })
        .sum())
}
