//! Per-joint primitives: the joint transform and the motion subspace `S`.

use nalgebra::{Matrix3, Vector3};

use crate::model::{Joint, JointAxis, JointKind};
use crate::spatial::{Force, Motion, Se3};

/// A joint coordinate with, for a revolute joint, its sine and cosine.
/// Taking them for all joints in a loop of their own lets the processor
/// overlap the `sin_cos` calls, which otherwise sit on the critical path of
/// each joint's transform.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct JointValue {
    pub q: f64,
    pub sin: f64,
    pub cos: f64,
}

impl JointValue {
    /// Without a cache: the reference that [`cached`](Self::cached) is tested against.
    #[cfg(test)]
    pub fn new(kind: &JointKind, q: f64) -> Self {
        let (sin, cos) = match kind {
            JointKind::Revolute { .. } => q.sin_cos(),
            JointKind::Prismatic { .. } => (0.0, 1.0),
        };
        JointValue { q, sin, cos }
    }

    /// [`new`](Self::new), the sine and cosine taken from `cache` when it
    /// holds them for these very bits of `q` (and stored there otherwise):
    /// the passes of one step (contacts, CRBA, RNEA or ABA) place the
    /// joints at the same `q`, and `sin_cos` is the largest part of a
    /// placement. The values are those `new` gives, bit for bit.
    #[inline(always)]
    pub fn cached(kind: &JointKind, q: f64, cache: &mut SinCos) -> Self {
        let (sin, cos) = match kind {
            JointKind::Revolute { .. } => {
                if cache.q_bits != q.to_bits() {
                    let (sin, cos) = q.sin_cos();
                    *cache = SinCos {
                        q_bits: q.to_bits(),
                        sin,
                        cos,
                    };
                }
                (cache.sin, cache.cos)
            }
            JointKind::Prismatic { .. } => (0.0, 1.0),
        };
        JointValue { q, sin, cos }
    }
}

/// One joint's last `sin_cos`: the bits of the coordinate it was taken of,
/// and the sine and cosine ([`JointValue::cached`]). It holds no model
/// values, so a [`Data`](super::Data) stays a valid workspace for any
/// model of its tree's shape.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SinCos {
    q_bits: u64,
    sin: f64,
    cos: f64,
}

impl Default for SinCos {
    /// Empty: a NaN's bits, whose sine and cosine are NaN too.
    fn default() -> Self {
        SinCos {
            q_bits: f64::NAN.to_bits(),
            sin: f64::NAN,
            cos: f64::NAN,
        }
    }
}

/// `parent_from_joint(q) = placement · X_J(q)`, specialised for aligned axes
/// and signed-permutation placements.
#[cfg(test)]
pub(crate) fn parent_from_joint(joint: &Joint, q: f64) -> Se3 {
    parent_from_joint_at(joint, &JointValue::new(&joint.kind, q))
}

/// [`parent_from_joint`] with the sine and cosine already taken.
#[inline(always)]
pub(crate) fn parent_from_joint_at(joint: &Joint, q: &JointValue) -> Se3 {
    let p = &joint.placement;
    match (joint.permutation, joint.kind) {
        (Some(perm), JointKind::Revolute { axis }) => {
            let (s, c) = (q.sin, q.cos);
            Se3 {
                rotation: perm.left_mul(&axis_rotation(axis, s, c)),
                translation: p.translation,
            }
        }
        _ => after_placement(joint, p.rotation, p.translation, q),
    }
}

/// `world_from_joint(q) = world_from_parent · placement · X_J(q)`, with the
/// product by a signed-permutation placement done as column moves.
#[inline(always)]
pub(crate) fn world_from_joint(world_from_parent: &Se3, joint: &Joint, q: &JointValue) -> Se3 {
    let r = &world_from_parent.rotation;
    let p = &joint.placement;
    let before = match &joint.permutation {
        Some(perm) => perm.right_mul(r),
        None => r * p.rotation,
    };
    let translation = r * p.translation + world_from_parent.translation;
    after_placement(joint, before, translation, q)
}

/// `(rotation, translation) · X_J(q)`: the joint's own motion applied after
/// a placement already composed.
#[inline(always)]
fn after_placement(
    joint: &Joint,
    r: Matrix3<f64>,
    translation: Vector3<f64>,
    q: &JointValue,
) -> Se3 {
    match joint.kind {
        JointKind::Revolute { axis } => {
            let (s, c) = (q.sin, q.cos);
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
                translation,
            }
        }
        JointKind::Prismatic { axis } => Se3 {
            rotation: r,
            translation: translation + r * (axis.vector() * q.q),
        },
    }
}

/// The joint rotation `R_J(q)` about `axis`, from `sin q` and `cos q`.
#[inline]
fn axis_rotation(axis: JointAxis, s: f64, c: f64) -> Matrix3<f64> {
    match axis {
        JointAxis::X => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        JointAxis::Y => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        JointAxis::Z => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
        JointAxis::Unaligned(a) => rodrigues(&a, s, c),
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
#[inline(always)]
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::SignedPermutation;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn quarter_turn_rotations() -> Vec<([f64; 3], Matrix3<f64>)> {
        let angles = [0.0, FRAC_PI_2, -FRAC_PI_2, PI];
        let mut out = Vec::new();
        for r in angles {
            for p in angles {
                for y in angles {
                    out.push(([r, p, y], Se3::from_rpy_xyz([r, p, y], [0.0; 3]).rotation));
                }
            }
        }
        out
    }

    #[test]
    fn quarter_turn_origins_are_stored_as_exact_signed_permutations() {
        let a = Matrix3::new(0.3, -1.2, 0.5, 2.0, 0.7, -0.4, 0.1, 0.9, 1.6);
        for (rpy, r) in quarter_turn_rotations() {
            let p = SignedPermutation::of(&r).unwrap_or_else(|| panic!("rpy {rpy:?}"));
            let exact = p.matrix();
            assert!((exact - r).amax() < 1e-15, "rpy {rpy:?}");
            assert!(exact.iter().all(|x| [-1.0, 0.0, 1.0].contains(x)));
            assert_eq!(p.right_mul(&a), a * exact, "a·P, rpy {rpy:?}");
            assert_eq!(p.left_mul(&a), exact * a, "P·a, rpy {rpy:?}");
        }
    }

    #[test]
    fn general_rotations_and_reflections_are_not_permutations() {
        let r = Se3::from_rpy_xyz([0.1, FRAC_PI_2, 0.0], [0.0; 3]).rotation;
        assert_eq!(SignedPermutation::of(&r), None);
        // 11-digit π/2 (as in some vendor URDFs) is 5e-12 off: kept as given.
        let eleven_digits: f64 = "1.57079632679".parse().unwrap();
        let r = Se3::from_rpy_xyz([0.0, eleven_digits, 0.0], [0.0; 3]).rotation;
        assert_eq!(SignedPermutation::of(&r), None);
        let reflection = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        assert_eq!(SignedPermutation::of(&reflection), None);
    }

    #[test]
    fn world_from_joint_equals_the_composition_for_every_kind() {
        let parent = Se3::new(
            *nalgebra::Rotation3::from_scaled_axis(Vector3::new(0.4, -0.9, 1.3)).matrix(),
            Vector3::new(0.2, -0.1, 0.7),
        );
        let unaligned = JointAxis::Unaligned(Vector3::new(0.6, 0.0, 0.8));
        let axes = [JointAxis::X, JointAxis::Y, JointAxis::Z, unaligned];
        let placements = [
            Se3::from_rpy_xyz([FRAC_PI_2, 0.0, PI], [0.1, 0.0, 0.3]),
            Se3::from_rpy_xyz([0.3, -0.2, 0.9], [0.0, 0.2, -0.1]),
        ];
        for placement in placements {
            let permutation = SignedPermutation::of(&placement.rotation);
            let placement = match &permutation {
                Some(p) => Se3::new(p.matrix(), placement.translation),
                None => placement,
            };
            for axis in axes {
                for kind in [JointKind::Revolute { axis }, JointKind::Prismatic { axis }] {
                    let joint = Joint {
                        name: "j".into(),
                        parent: 1,
                        placement,
                        kind,
                        mimic: None,
                        continuous: false,
                        permutation,
                    };
                    for q in [-2.5, 0.0, 0.7] {
                        let value = JointValue::new(&kind, q);
                        let local = parent_from_joint(&joint, q);
                        let mut general = joint.clone();
                        general.permutation = None;
                        let reference = placement.compose(&joint_motion_reference(&kind, q));
                        assert!(gap(&local, &reference) < 1e-15);
                        assert_eq!(local, parent_from_joint(&general, q));
                        let world = world_from_joint(&parent, &joint, &value);
                        let expect = parent.compose(&reference);
                        assert!(gap(&world, &expect) < 1e-15, "{kind:?} q = {q}");
                    }
                }
            }
        }
    }

    /// The cache gives `sin_cos`'s own bits for every coordinate, however
    /// the coordinates follow one another: repeated, changed by one ulp,
    /// a zero of either sign (whose sines differ in sign), NaN, and a
    /// prismatic joint between revolute ones.
    #[test]
    fn cached_sines_are_those_of_the_coordinate_given() {
        let revolute = JointKind::Revolute { axis: JointAxis::Z };
        let prismatic = JointKind::Prismatic { axis: JointAxis::Z };
        let mut cache = SinCos::default();
        let qs = [
            0.7,
            0.7,
            f64::from_bits(0.7f64.to_bits() + 1),
            0.0,
            -0.0,
            -0.0,
            f64::NAN,
            f64::NAN,
            -2.5,
        ];
        for (k, &q) in qs.iter().enumerate() {
            let kind = if k == 7 { prismatic } else { revolute };
            let value = JointValue::cached(&kind, q, &mut cache);
            let (sin, cos) = match kind {
                JointKind::Revolute { .. } => q.sin_cos(),
                JointKind::Prismatic { .. } => (0.0, 1.0),
            };
            assert_eq!(value.q.to_bits(), q.to_bits(), "q #{k}");
            assert_eq!(value.sin.to_bits(), sin.to_bits(), "sin #{k} ({q})");
            assert_eq!(value.cos.to_bits(), cos.to_bits(), "cos #{k} ({q})");
        }
    }

    fn gap(a: &Se3, b: &Se3) -> f64 {
        (a.rotation - b.rotation)
            .amax()
            .max((a.translation - b.translation).amax())
    }

    /// `X_J(q)` written out independently of the specialised code.
    fn joint_motion_reference(kind: &JointKind, q: f64) -> Se3 {
        match kind {
            JointKind::Revolute { axis } => Se3::new(
                *nalgebra::Rotation3::from_axis_angle(
                    &nalgebra::Unit::new_normalize(axis.vector()),
                    q,
                )
                .matrix(),
                Vector3::zeros(),
            ),
            JointKind::Prismatic { axis } => Se3::new(Matrix3::identity(), axis.vector() * q),
        }
    }
}
