//! Articulated-body algorithm for forward dynamics.

use nalgebra::{DVector, Matrix3, Matrix6, Vector6};

use super::joint::motion;
use super::kinematics::place_joint;
use super::rnea::gravity_base;
use super::{check_len, Data, DynamicsError};
use crate::model::Model;
use crate::spatial::{skew, Force, Motion, Se3};

/// Forward dynamics `q̈ = M(q)⁻¹ (τ − h(q, q̇))` by Featherstone's
/// articulated-body algorithm (O(n)), kept in [`Data::ddq`].
///
/// A massless terminal body makes `M` singular; the result is then not finite.
///
/// ```
/// use delayref::{dynamics, model::Model};
/// let model = Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/paper_sdof.urdf")).unwrap();
/// let mut data = dynamics::Data::new(&model);
/// let ddq = dynamics::aba(&model, &mut data, &[0.0], &[0.0], &[19.0]).unwrap();
/// assert!((ddq[0] - 1.0).abs() < 1e-12); // 19 N on 19 kg
/// ```
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    let nv = model.nv();
    check_len("q", q.len(), nv)?;
    check_len("v", v.len(), nv)?;
    check_len("tau", tau.len(), nv)?;
    data.check(model)?;
    let n = model.joints.len();

    // Pass 1: kinematics, bias accelerations and the bodies' own inertias.
    for i in 1..n {
        let joint = &model.joints[i];
        let x = place_joint(model, data, i, q[i - 1]);
        let p = joint.parent;
        let vj = motion(&joint.kind, v[i - 1]);
        let vi = x.act_inv_motion(&data.v[p]) + vj;
        data.v[i] = vi;
        data.bias_accel[i] = vi.cross_motion(&vj);
        let inertia = &model.inertias[i];
        data.articulated[i] = inertia.to_matrix();
        data.bias_force[i] = vi.cross_force(&inertia.mul_motion(&vi)).to_vector();
    }
    data.v[0] = Motion::zero();

    // Pass 2: articulated inertias and bias forces, leaves to root.
    for i in (1..n).rev() {
        let joint = &model.joints[i];
        let s = motion(&joint.kind, 1.0).to_vector();
        let ia = data.articulated[i];
        let u_col = ia * s;
        let d_inv = 1.0 / s.dot(&u_col);
        let u = tau[i - 1] - s.dot(&data.bias_force[i]);
        data.u_force[i] = u_col;
        data.d_inv[i] = d_inv;
        data.u[i] = u;
        let p = joint.parent;
        if p != 0 {
            let ia_reduced = ia - u_col * u_col.transpose() * d_inv;
            let c = data.bias_accel[i].to_vector();
            let pa = data.bias_force[i] + ia_reduced * c + u_col * (u * d_inv);
            let x = &data.parent_from_joint[i];
            data.articulated[p] += transform_articulated(x, &ia_reduced);
            let fp = x.act_force(&force_from(&pa));
            data.bias_force[p] += fp.to_vector();
        }
    }

    // Pass 3: accelerations, root to leaves.
    data.a[0] = gravity_base(model);
    for i in 1..n {
        let joint = &model.joints[i];
        let x = &data.parent_from_joint[i];
        let ai = x.act_inv_motion(&data.a[joint.parent]) + data.bias_accel[i];
        let qdd = (data.u[i] - data.u_force[i].dot(&ai.to_vector())) * data.d_inv[i];
        data.ddq[i - 1] = qdd;
        data.a[i] = ai + motion(&joint.kind, qdd);
    }
    Ok(&data.ddq)
}

#[inline]
fn force_from(v: &Vector6<f64>) -> Force {
    Force {
        force: v.fixed_rows::<3>(0).into_owned(),
        torque: v.fixed_rows::<3>(3).into_owned(),
    }
}

/// `X_f · I · X_fᵀ`: a 6×6 inertia given in the child frame, expressed in
/// the parent frame, with `x = parent_from_child`; computed by 3×3 blocks.
#[inline]
fn transform_articulated(x: &Se3, ia: &Matrix6<f64>) -> Matrix6<f64> {
    let r = &x.rotation;
    let rt = r.transpose();
    let a: Matrix3<f64> = r * ia.fixed_view::<3, 3>(0, 0) * rt;
    let b: Matrix3<f64> = r * ia.fixed_view::<3, 3>(0, 3) * rt;
    let c: Matrix3<f64> = r * ia.fixed_view::<3, 3>(3, 3) * rt;
    let t = skew(&x.translation);
    let at = a * t;
    let tb = t * b;
    let b2 = b - at;
    let c2 = c - t * at + tb + tb.transpose();
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a);
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&b2);
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&b2.transpose());
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c2);
    out
}
