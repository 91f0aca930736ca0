//! [`Se3`]: rigid transforms and their action on points, motions and forces.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use super::{Force, Motion};

/// A rigid transform `a_from_b`: `p_a = rotation · p_b + translation`.
///
/// The rotation is stored as a plain 3×3 matrix because every algorithm of
/// the crate multiplies with it; it is kept orthonormal by construction
/// (products of rotations and axis–angle rotations).
///
/// ```
/// use delayref::spatial::Se3;
/// use nalgebra::Vector3;
/// let a_from_b = Se3::from_rpy_xyz([0.0, 0.0, std::f64::consts::FRAC_PI_2], [1.0, 0.0, 0.0]);
/// let p_a = a_from_b.transform_point(&Vector3::new(1.0, 0.0, 0.0));
/// assert!((p_a - Vector3::new(1.0, 1.0, 0.0)).norm() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// Rotation `R` from `b` to `a` coordinates.
    pub rotation: Matrix3<f64>,
    /// Position of the origin of `b` in `a`, metres.
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity transform.
    #[inline]
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// A transform from a rotation matrix and a translation.
    #[inline]
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A URDF `<origin rpy xyz>`: rotation `Rz(yaw)·Ry(pitch)·Rx(roll)` (fixed
    /// axes roll, then pitch, then yaw), then the translation.
    pub fn from_rpy_xyz(rpy: [f64; 3], xyz: [f64; 3]) -> Self {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        Self {
            rotation: *r.matrix(),
            translation: Vector3::new(xyz[0], xyz[1], xyz[2]),
        }
    }

    /// Composition `a_from_c = self(a_from_b) · b_from_c`.
    #[inline]
    pub fn compose(&self, b_from_c: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * b_from_c.rotation,
            translation: self.rotation * b_from_c.translation + self.translation,
        }
    }

    /// The inverse `b_from_a`.
    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// Maps a point from `b` to `a` coordinates.
    #[inline]
    pub fn transform_point(&self, p_b: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p_b + self.translation
    }

    /// Maps a point from `a` to `b` coordinates.
    #[inline]
    pub fn inverse_transform_point(&self, p_a: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.tr_mul(&(p_a - self.translation))
    }

    /// Moves a motion expressed in `b` to `a`.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let angular = self.rotation * m.angular;
        let linear = self.rotation * m.linear + self.translation.cross(&angular);
        Motion { linear, angular }
    }

    /// Moves a motion expressed in `a` to `b`.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let linear = self
            .rotation
            .tr_mul(&(m.linear - self.translation.cross(&m.angular)));
        let angular = self.rotation.tr_mul(&m.angular);
        Motion { linear, angular }
    }

    /// Moves a force expressed in `b` to `a` (torque re-taken about `a`'s origin).
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let force = self.rotation * f.force;
        let torque = self.rotation * f.torque + self.translation.cross(&force);
        Force { force, torque }
    }

    /// Moves a force expressed in `a` to `b`.
    #[inline]
    pub fn act_inv_force(&self, f: &Force) -> Force {
        let force = self.rotation.tr_mul(&f.force);
        let torque = self
            .rotation
            .tr_mul(&(f.torque - self.translation.cross(&f.force)));
        Force { force, torque }
    }

    /// Converts to an `nalgebra` isometry (re-orthonormalising the rotation).
    pub fn to_isometry(&self) -> Isometry3<f64> {
        let rot = Rotation3::from_matrix(&self.rotation);
        Isometry3::from_parts(
            Translation3::from(self.translation),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Builds from an `nalgebra` isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        Self {
            rotation: *iso.rotation.to_rotation_matrix().matrix(),
            translation: iso.translation.vector,
        }
    }
}
