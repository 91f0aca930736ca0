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
