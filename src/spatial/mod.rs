//! Spatial algebra: rigid transforms, twists, wrenches and rigid-body inertia.
//!
//! # Conventions
//!
//! * A spatial **motion** (twist, spatial acceleration) is stored as
//!   `(linear, angular)` = `(v, ω)`, the velocity of the point at the frame
//!   origin and the angular velocity, both expressed in that frame. This is
//!   the order of the Jacobian rows `vx vy vz wx wy wz` used in the whole crate.
//! * A spatial **force** (wrench) is `(force, torque)` = `(f, n)`, the torque
//!   taken about the frame origin.
//! * An [`Se3`] named `a_from_b` maps coordinates in frame `b` to frame `a`:
//!   `p_a = R p_b + t`. Its [`Se3::act_motion`] moves a motion from `b` to `a`,
//!   [`Se3::act_inv_motion`] moves it from `a` to `b`.
//! * [`Inertia`] is kept about the frame origin (mass, first moment `h = m c`,
//!   rotational inertia about the origin), a form in which adding bodies is a
//!   plain sum.
//!
//! All quantities are SI: metres, radians, kilograms, seconds.

mod inertia;
pub(crate) mod linalg;
mod motion;
mod se3;
mod symmetric;

pub use inertia::Inertia;
pub use motion::{Force, Motion};
pub use se3::Se3;
pub(crate) use symmetric::{ComInertia, CompactInertia};

use nalgebra::{Matrix3, Vector3};

/// The skew-symmetric matrix `[v]×` with `[v]× u = v × u`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation vector `θ u` of `R` (the log map of SO(3)), robust near 0
/// (where `acos` of a rounded trace slightly above 3 would give NaN) and
/// near π.
#[inline]
pub fn rotation_log(r: &Matrix3<f64>) -> Vector3<f64> {
    // sin θ · u from the skew part, cos θ from the trace.
    let s = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let c = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let sn = s.norm();
    let theta = sn.atan2(c);
    if c > -0.9 {
        // θ / sin θ → 1 as θ → 0.
        if sn < 1e-300 {
            return Vector3::zeros();
        }
        return s * (theta / sn);
    }
    // Near π: (R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ.
    let b = (r + r.transpose()) * 0.5 - Matrix3::identity() * c;
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let mut u = b.column(k).into_owned() / (b[(k, k)] * (1.0 - c)).max(f64::MIN_POSITIVE).sqrt();
    if u.dot(&s) < 0.0 {
        u = -u;
    }
    u.normalize() * theta
}
