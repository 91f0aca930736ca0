//! Composite-rigid-body algorithm for the joint-space mass matrix.

use nalgebra::DMatrix;

use super::joint::{parent_from_joint, unit_motion_in};
use super::{check_len, Data, DynamicsError};
use crate::model::Model;
use crate::spatial::Inertia;

/// The joint-space mass matrix `M(q)` (full and symmetric; kg·m², kg·m or kg
/// by joint types), by the composite-rigid-body algorithm, kept in
/// [`Data::mass_matrix`]. The world placements of the joints are updated on
/// the way (not the parent-relative ones, which CRBA does not need).
///
/// The composite inertias and joint axes are taken in the world frame, so
/// that each entry `M[j, i] = S_jᵀ (Y_i S_i)` is a single 6-vector dot
/// product, with no wrench transported up the chain.
pub fn crba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_len("q", q.len(), model.nv())?;
    let n = model.joints.len();
    for i in 1..n {
        let joint = &model.joints[i];
        let x = parent_from_joint(joint, q[i - 1]);
        let world = if joint.parent == 0 {
            x
        } else {
            data.world_from_joint[joint.parent].compose(&x)
        };
        data.world_from_joint[i] = world;
        // World-frame inertia and joint motion subspace (taken at the world origin).
        let (mass, com, ic) = &model.com_form[i];
        data.composite[i] = Inertia::from_com_transformed(*mass, com, ic, &world);
        data.bias_accel[i] = unit_motion_in(&joint.kind, &world);
    }
    let nv = n - 1;
    let m = data.mass_matrix.as_mut_slice(); // column-major nv × nv
                                             // Entries between joints of different branches stay zero.
    m.fill(0.0);
    for i in (1..n).rev() {
        // Wrench needed to accelerate the composite body i along S_i.
        let f = data.composite[i].mul_motion(&data.bias_accel[i]);
        let mut j = i;
        while j != 0 {
            let mji = data.bias_accel[j].dot(&f);
            m[(i - 1) * nv + (j - 1)] = mji;
            m[(j - 1) * nv + (i - 1)] = mji;
            j = model.joints[j].parent;
        }
        let p = model.joints[i].parent;
        if p != 0 {
            let y = data.composite[i];
            data.composite[p].add_assign(&y);
        }
    }
    Ok(&data.mass_matrix)
}
