//! Composite-rigid-body algorithm for the joint-space mass matrix.

use nalgebra::DMatrix;

use super::joint::{motion, parent_from_joint, project};
use super::{check_len, Data, DynamicsError};
use crate::model::Model;

/// The joint-space mass matrix `M(q)` (full and symmetric, kg·m² / kg mixed
/// by joint type), by the composite-rigid-body algorithm, kept in
/// [`Data::mass_matrix`]. Placements are updated on the way.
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
        data.parent_from_joint[i] = x;
        data.world_from_joint[i] = if joint.parent == 0 {
            x
        } else {
            data.world_from_joint[joint.parent].compose(&x)
        };
        data.composite[i] = model.inertias[i];
    }
    data.mass_matrix.fill(0.0);
    for i in (1..n).rev() {
        let kind = model.joints[i].kind;
        // Wrench needed to accelerate the composite body i along S_i.
        let mut f = data.composite[i].mul_motion(&motion(&kind, 1.0));
        data.mass_matrix[(i - 1, i - 1)] = project(&kind, &f);
        let mut j = i;
        while model.joints[j].parent != 0 {
            f = data.parent_from_joint[j].act_force(&f);
            j = model.joints[j].parent;
            let mji = project(&model.joints[j].kind, &f);
            data.mass_matrix[(j - 1, i - 1)] = mji;
            data.mass_matrix[(i - 1, j - 1)] = mji;
        }
        let p = model.joints[i].parent;
        if p != 0 {
            let y = data.composite[i].transformed(&data.parent_from_joint[i]);
            data.composite[p].add_assign(&y);
        }
    }
    Ok(&data.mass_matrix)
}
