//! Recursive Newton–Euler inverse dynamics.

use nalgebra::DVector;

use super::joint::project;
use super::kinematics::first_and_second_order;
use super::{check_len, Data, DynamicsError};
use crate::model::Model;
use crate::spatial::Motion;

/// Inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)` (N·m or N, joint order),
/// by the recursive Newton–Euler algorithm. The result is kept in
/// [`Data::tau`]; placements, twists and accelerations are updated on the way.
///
/// Gravity enters as a base acceleration `a₀ = −g`.
///
/// ```
/// use delayref::{dynamics, model::Model};
/// let model = Model::from_urdf_file(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/paper_sdof.urdf")).unwrap();
/// let mut data = dynamics::Data::new(&model);
/// // The paper's cart: m = 19 kg on a horizontal rail, so τ = m ẍ.
/// let tau = dynamics::rnea(&model, &mut data, &[0.0], &[0.0], &[2.0]).unwrap();
/// assert!((tau[0] - 38.0).abs() < 1e-12);
/// ```
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    check_len("v", v.len(), model.nv())?;
    check_len("a", a.len(), model.nv())?;
    first_and_second_order(model, data, q, Some(v), Some(a), gravity_base(model));
    backward(model, data, Output::Tau);
    Ok(&data.tau)
}

/// Gravity torques `g(q) = rnea(q, 0, 0)`, in [`Data::g`].
pub fn gravity_torques<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    first_and_second_order(model, data, q, None, None, gravity_base(model));
    backward(model, data, Output::Gravity);
    Ok(&data.g)
}

/// Nonlinear effects `h(q, q̇) = C(q, q̇) q̇ + g(q) = rnea(q, q̇, 0)`, in [`Data::nle`].
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
) -> Result<&'d DVector<f64>, DynamicsError> {
    data.check(model)?;
    check_len("q", q.len(), model.nv())?;
    check_len("v", v.len(), model.nv())?;
    first_and_second_order(model, data, q, Some(v), None, gravity_base(model));
    backward(model, data, Output::NonlinearEffects);
    Ok(&data.nle)
}

#[inline]
pub(crate) fn gravity_base(model: &Model) -> Motion {
    Motion {
        linear: -model.gravity,
        angular: nalgebra::Vector3::zeros(),
    }
}

/// Which result buffer the backward sweep writes.
#[derive(Clone, Copy)]
enum Output {
    Tau,
    Gravity,
    NonlinearEffects,
}

/// Body wrenches from the accelerations, then the backward sweep into the
/// result buffer `out` names.
#[inline]
fn backward(model: &Model, data: &mut Data, out: Output) {
    let n = model.joints.len();
    for i in 1..n {
        let inertia = &model.inertias[i];
        let vi = &data.v[i];
        data.f[i] = inertia.mul_motion(&data.a[i]) + vi.cross_force(&inertia.mul_motion(vi));
    }
    let result = match out {
        Output::Tau => &mut data.tau,
        Output::Gravity => &mut data.g,
        Output::NonlinearEffects => &mut data.nle,
    };
    for i in (1..n).rev() {
        let joint = &model.joints[i];
        let fi = data.f[i];
        result[i - 1] = project(&joint.kind, &fi);
        if joint.parent != 0 {
            let fp = data.parent_from_joint[i].act_force(&fi);
            data.f[joint.parent] += fp;
        }
    }
}
