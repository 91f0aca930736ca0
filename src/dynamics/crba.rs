//! Composite-rigid-body algorithm for the joint-space mass matrix.
//!
//! What makes it fast (measured against Pinocchio in `docs/performance.md`):
//! the kinematics run as a separate pass ([`world_placements`]) whose sines
//! and cosines are taken in a loop of their own and whose quarter-turn
//! placements are column moves; every helper on the path is inlined, since
//! a transform returned through memory and read back at once stalls on
//! store forwarding (that alone was a fifth of the time); the world
//! inertias are kept with symmetric 3×3 parts; and each column of `M` over
//! a subtree is a contiguous run of 6-vector dot products.
//!
//! [`world_placements`]: super::kinematics::world_placements

use nalgebra::DMatrix;

use super::joint::unit_motion_in;
use super::{check_len, Data, DynamicsError};
use crate::model::Model;

/// The joint-space mass matrix `M(q)` (full and symmetric; kg·m², kg·m or kg
/// by joint types), by the composite-rigid-body algorithm, kept in
/// [`Data::mass_matrix`]. The world placements of the joints are updated on
/// the way (not the parent-relative ones, which CRBA does not need).
///
/// The composite inertias `Y_i` and joint axes `S_i` are taken in the world
/// frame, about the world origin, so each entry is one 6-vector dot product
/// with no wrench carried up the chain: for `k` in the subtree of `i`
/// (joints are numbered depth first, so a subtree is a contiguous range),
/// `M[k, i] = M[i, k] = S_iᵀ (Y_k S_k)`. Entries between joints of different
/// branches are zero.
pub fn crba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    let n = model.joints.len();
    super::kinematics::world_placements(model, data, q);
    // Independent per body, so these overlap freely.
    for i in 1..n {
        let world = &data.world_from_joint[i];
        data.composite[i] = model.com_form[i].transformed(world);
        data.bias_accel[i] = unit_motion_in(&model.joints[i].kind, world);
    }
    let nv = n - 1;
    let m = data.mass_matrix.as_mut_slice(); // column-major nv × nv
    if !model.is_chain {
        m.fill(0.0); // a branched tree leaves entries between branches unwritten
    }
    let forces = &mut data.axis_force[..n];
    for i in (1..n).rev() {
        let s = data.bias_accel[i];
        let y = data.composite[i];
        forces[i] = y.mul_motion(&s);
        let end = model.subtree_end[i];
        let s = [
            s.linear.x,
            s.linear.y,
            s.linear.z,
            s.angular.x,
            s.angular.y,
            s.angular.z,
        ];
        let c = i - 1;
        for (k, f) in (c..).zip(&forces[i..end]) {
            let mki =
                s[0] * f[0] + s[1] * f[1] + s[2] * f[2] + s[3] * f[3] + s[4] * f[4] + s[5] * f[5];
            m[c * nv + k] = mki;
            m[k * nv + c] = mki;
        }
        let p = model.joints[i].parent;
        if p != 0 {
            data.composite[p].add_assign(&y);
        }
    }
    Ok(&data.mass_matrix)
}
