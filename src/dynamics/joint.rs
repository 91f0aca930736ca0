//! Per-joint primitives: the joint transform and the motion subspace `S`.

use nalgebra::{Matrix3, Vector3};

use crate::model::{Joint, JointAxis, JointKind};
use crate::spatial::{Force, Motion, Se3};

/// `parent_from_joint(q) = placement · X_J(q)`, specialised for aligned axes.
#[inline]
pub(crate) fn parent_from_joint(joint: &Joint, q: f64) -> Se3 {
    let p = &joint.placement;
    match joint.kind {
        JointKind::Revolute { axis } => {
            let (s, c) = q.sin_cos();
            let r = &p.rotation;
            let (c0, c1, c2) = (r.column(0), r.column(1), r.column(2));
            let rotation = match axis {
                JointAxis::Z => {
                    Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into_owned()])
                }
                JointAxis::X => {
                    Matrix3::from_columns(&[c0.into_owned(), c1 * c + c2 * s, c2 * c - c1 * s])
                }
                JointAxis::Y => {
                    Matrix3::from_columns(&[c0 * c - c2 * s, c1.into_owned(), c0 * s + c2 * c])
                }
                JointAxis::Unaligned(a) => r * rodrigues(&a, s, c),
            };
            Se3 {
                rotation,
                translation: p.translation,
            }
        }
        JointKind::Prismatic { axis } => Se3 {
            rotation: p.rotation,
            translation: p.translation + p.rotation * (axis.vector() * q),
        },
    }
}

/// Rotation by angle θ (given as sin, cos) about unit axis `a`.
#[inline]
fn rodrigues(a: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let k = 1.0 - c;
    let (x, y, z) = (a.x, a.y, a.z);
    Matrix3::new(
        c + x * x * k,
        x * y * k - z * s,
        x * z * k + y * s,
        y * x * k + z * s,
        c + y * y * k,
        y * z * k - x * s,
        z * x * k - y * s,
        z * y * k + x * s,
        c + z * z * k,
    )
}

/// `S · x`: the joint twist for joint rate `x`.
#[inline]
pub(crate) fn motion(kind: &JointKind, x: f64) -> Motion {
    match kind {
        JointKind::Revolute { axis } => Motion {
            linear: Vector3::zeros(),
            angular: axis.vector() * x,
        },
        JointKind::Prismatic { axis } => Motion {
            linear: axis.vector() * x,
            angular: Vector3::zeros(),
        },
    }
}

/// `Sᵀ f`: the generalised force of wrench `f` on this joint.
#[inline]
pub(crate) fn project(kind: &JointKind, f: &Force) -> f64 {
    match kind {
        JointKind::Revolute { axis } => dot_axis(axis, &f.torque),
        JointKind::Prismatic { axis } => dot_axis(axis, &f.force),
    }
}

#[inline]
fn dot_axis(axis: &JointAxis, v: &Vector3<f64>) -> f64 {
    match axis {
        JointAxis::X => v.x,
        JointAxis::Y => v.y,
        JointAxis::Z => v.z,
        JointAxis::Unaligned(a) => a.dot(v),
    }
}

/// The joint's unit motion `S` expressed in the frame `x` maps from
/// (`x = world_from_joint` gives the world-frame axis taken at the world origin).
#[inline]
pub(crate) fn unit_motion_in(kind: &JointKind, x: &Se3) -> Motion {
    let (axis, prismatic) = match kind {
        JointKind::Revolute { axis } => (axis, false),
        JointKind::Prismatic { axis } => (axis, true),
    };
    let w = match axis {
        JointAxis::X => x.rotation.column(0).into_owned(),
        JointAxis::Y => x.rotation.column(1).into_owned(),
        JointAxis::Z => x.rotation.column(2).into_owned(),
        JointAxis::Unaligned(a) => x.rotation * a,
    };
    if prismatic {
        Motion {
            linear: w,
            angular: Vector3::zeros(),
        }
    } else {
        Motion {
            linear: x.translation.cross(&w),
            angular: w,
        }
    }
}
