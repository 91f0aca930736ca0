//! Compact inertias for CRBA: symmetric 3×3 matrices stored as their six
//! distinct entries (two thirds of the loads, stores and additions of a full
//! `Matrix3`), a body in centre-of-mass form and a world composite inertia.

use nalgebra::{Matrix3, Vector3};

use super::{Inertia, Motion, Se3};

/// A body inertia in centre-of-mass form, in its joint frame: mass (kg),
/// centre of mass `c` (m) and rotational inertia about `c` (kg·m²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ComInertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_at_com: Sym3,
}

impl ComInertia {
    /// The centre-of-mass form of `y`.
    pub fn from_inertia(y: &Inertia) -> Self {
        ComInertia {
            mass: y.mass,
            com: y.com(),
            inertia_at_com: Sym3::from_matrix(&y.inertia_at_com()),
        }
    }

    /// The same body about the origin of frame `a`, expressed in `a`, where
    /// `x = a_from_body`: `c' = R c + t`, `I_o = R I_c Rᵀ + m (|c'|² I − c' c'ᵀ)`.
    #[inline(always)]
    pub fn transformed(&self, x: &Se3) -> CompactInertia {
        let c = x.rotation * self.com + x.translation;
        let [xx, yy, zz, xy, xz, yz] = self.inertia_at_com.rotated(&x.rotation).0;
        let h = c * self.mass;
        let d = h.dot(&c);
        CompactInertia {
            mass: self.mass,
            first_moment: h,
            about_origin: Sym3([
                xx + d - h.x * c.x,
                yy + d - h.y * c.y,
                zz + d - h.z * c.z,
                xy - h.x * c.y,
                xz - h.x * c.z,
                yz - h.y * c.z,
            ]),
        }
    }
}

/// An inertia about a frame's origin as [`Inertia`] stores it (mass, first
/// moment `h = m c`, rotational inertia about the origin), with the
/// rotational part as a [`Sym3`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct CompactInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub about_origin: Sym3,
}

impl CompactInertia {
    /// The wrench `Y v` as `[f; n]`.
    #[inline(always)]
    pub fn mul_motion(&self, v: &Motion) -> [f64; 6] {
        let h = &self.first_moment;
        let f = v.linear * self.mass - h.cross(&v.angular);
        let n = self.about_origin.mul_vec(&v.angular) + h.cross(&v.linear);
        [f.x, f.y, f.z, n.x, n.y, n.z]
    }

    /// `self += other` (both about the same origin).
    #[inline(always)]
    pub fn add_assign(&mut self, other: &CompactInertia) {
        self.mass += other.mass;
        self.first_moment += other.first_moment;
        self.about_origin.add_assign(&other.about_origin);
    }
}

/// A symmetric 3×3 matrix `[xx yy zz xy xz yz]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Sym3(pub [f64; 6]);

impl Sym3 {
    /// The symmetric part of `s` (its upper triangle, which for a symmetric
    /// matrix is all of it).
    #[inline]
    pub fn from_matrix(s: &Matrix3<f64>) -> Self {
        Sym3([
            s[(0, 0)],
            s[(1, 1)],
            s[(2, 2)],
            s[(0, 1)],
            s[(0, 2)],
            s[(1, 2)],
        ])
    }

    /// The full matrix.
    #[cfg(test)]
    pub fn to_matrix(self) -> Matrix3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
    }

    /// `R S Rᵀ`. Because `R` is a rotation, `R (S − λI) Rᵀ + λI` is the same
    /// matrix; with `λ = S_zz` the shifted matrix has a zero corner, which
    /// saves three products of each `(S − λI) r_k`.
    #[inline(always)]
    pub fn rotated(&self, r: &Matrix3<f64>) -> Sym3 {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        let (a, e) = (xx - zz, yy - zz);
        // u_k = (S − λI) r_k, r_k the k-th row of R.
        let row = |k: usize| [r[(k, 0)], r[(k, 1)], r[(k, 2)]];
        let shifted = |[x, y, z]: [f64; 3]| {
            [
                a * x + xy * y + xz * z,
                xy * x + e * y + yz * z,
                xz * x + yz * y,
            ]
        };
        let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
        let (r0, r1, r2) = (row(0), row(1), row(2));
        let (u0, u1, u2) = (shifted(r0), shifted(r1), shifted(r2));
        Sym3([
            dot(r0, u0) + zz,
            dot(r1, u1) + zz,
            dot(r2, u2) + zz,
            dot(r0, u1),
            dot(r0, u2),
            dot(r1, u2),
        ])
    }

    /// `S v`.
    #[inline(always)]
    pub fn mul_vec(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let [xx, yy, zz, xy, xz, yz] = self.0;
        Vector3::new(
            xx * v.x + xy * v.y + xz * v.z,
            xy * v.x + yy * v.y + yz * v.z,
            xz * v.x + yz * v.y + zz * v.z,
        )
    }

    /// `self += other`.
    #[inline(always)]
    pub fn add_assign(&mut self, other: &Sym3) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a += b;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn rotated_equals_r_s_rt() {
        let r = *Rotation3::from_scaled_axis(Vector3::new(0.3, -1.1, 0.7)).matrix();
        let s = Matrix3::new(2.0, 0.3, -0.1, 0.3, 1.5, 0.2, -0.1, 0.2, 0.9);
        let expect = r * s * r.transpose();
        let got = Sym3::from_matrix(&s).rotated(&r).to_matrix();
        assert!((got - expect).norm() < 1e-14, "{got} vs {expect}");
        let v = Vector3::new(0.4, -0.2, 1.3);
        assert!((Sym3::from_matrix(&s).mul_vec(&v) - s * v).norm() < 1e-15);
    }
}
