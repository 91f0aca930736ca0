//! Rigid-body spatial inertia about a frame origin.

use nalgebra::{Matrix3, Matrix6, Vector3};

use super::{skew, Force, Motion, Se3};

/// Rigid-body inertia about a frame's origin, expressed in that frame.
///
/// Stored as mass `m` (kg), first moment `h = m·c` (kg·m, `c` the centre of
/// mass) and the rotational inertia about the **origin** `I_o = I_c − m[c]×²`
/// (kg·m²). In this form the inertia of two bodies rigidly joined is the sum
/// of theirs, which is what fixed-joint merging and the composite inertias of
/// CRBA need.
///
/// ```
/// use delayref::spatial::Inertia;
/// use nalgebra::{Matrix3, Vector3};
/// // A 2 kg point mass 1 m along x: I_o about z is m·x² = 2 kg·m².
/// let i = Inertia::from_com(2.0, Vector3::new(1.0, 0.0, 0.0), Matrix3::zeros());
/// assert!((i.rotational_about_origin[(2, 2)] - 2.0).abs() < 1e-12);
/// assert!((i.com() - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass, kg.
    pub mass: f64,
    /// First moment of mass `m·c`, kg·m.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the frame origin, kg·m².
    pub rotational_about_origin: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// A massless body.
    #[inline]
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            rotational_about_origin: Matrix3::zeros(),
        }
    }

    /// From mass, centre of mass `c` and the rotational inertia about the
    /// centre of mass (all in this frame).
    pub fn from_com(mass: f64, com: Vector3<f64>, inertia_at_com: Matrix3<f64>) -> Self {
        let sc = skew(&com);
        Self {
            mass,
            first_moment: com * mass,
            rotational_about_origin: inertia_at_com - sc * sc * mass,
        }
    }

    /// Centre of mass (the origin for a massless body).
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// Rotational inertia about the centre of mass.
    pub fn inertia_at_com(&self) -> Matrix3<f64> {
        if self.mass > 0.0 {
            let sh = skew(&self.first_moment);
            self.rotational_about_origin + sh * sh / self.mass
        } else {
            self.rotational_about_origin
        }
    }

    /// The momentum `I·v` of a body moving with twist `v`.
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            force: v.linear * self.mass - self.first_moment.cross(&v.angular),
            torque: self.rotational_about_origin * v.angular + self.first_moment.cross(&v.linear),
        }
    }

    /// Kinetic energy `½ vᵀ I v`, J.
    #[inline]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }

    /// This inertia (given in frame `b`) expressed in frame `a`, where `a_from_b` is `x`.
    #[inline]
    pub fn transformed(&self, x: &Se3) -> Inertia {
        let r = &x.rotation;
        let t = &x.translation;
        let h = r * self.first_moment;
        let io = rotate_symmetric(r, &self.rotational_about_origin);
        // I_o' = R I_o Rᵀ − [h']×[t]× − [t]×[h']× − m[t]×², h' = R h; with
        // [a]×[b]× = b aᵀ − (a·b) I the last three terms are outer products:
        // (2 h'·t + m |t|²) I − t h'ᵀ − h' tᵀ − m t tᵀ.
        let mt = t * self.mass;
        let diag = 2.0 * h.dot(t) + mt.dot(t);
        let mut out = io - t * h.transpose() - (h + mt) * t.transpose();
        out[(0, 0)] += diag;
        out[(1, 1)] += diag;
        out[(2, 2)] += diag;
        Inertia {
            mass: self.mass,
            first_moment: h + mt,
            rotational_about_origin: out,
        }
    }

    /// The inertia of a body given by mass, centre of mass `c` and
    /// rotational inertia `I_c` about it in frame `b`, expressed about the
    /// origin of frame `a` (`x = a_from_b`): the com-form route, cheaper
    /// than [`Inertia::transformed`] when `c` and `I_c` are at hand.
    #[inline]
    pub fn from_com_transformed(
        mass: f64,
        com: &Vector3<f64>,
        inertia_at_com: &Matrix3<f64>,
        x: &Se3,
    ) -> Inertia {
        let cw = x.rotation * com + x.translation;
        let mut io = rotate_symmetric(&x.rotation, inertia_at_com);
        // I_o = I_c − m [c]×² = I_c + m (|c|² I − c cᵀ)
        let mc = cw * mass;
        let d = mc.dot(&cw);
        io -= mc * cw.transpose();
        io[(0, 0)] += d;
        io[(1, 1)] += d;
        io[(2, 2)] += d;
        Inertia {
            mass,
            first_moment: mc,
            rotational_about_origin: io,
        }
    }

    /// Adds another inertia expressed in the same frame.
    #[inline]
    pub fn add_assign(&mut self, other: &Inertia) {
        self.mass += other.mass;
        self.first_moment += other.first_moment;
        self.rotational_about_origin += other.rotational_about_origin;
    }

    /// The 6×6 spatial inertia matrix in `(linear, angular)` order.
    #[inline]
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut out = Matrix6::zeros();
        let sh = skew(&self.first_moment);
        out.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sh));
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&sh);
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&self.rotational_about_origin);
        out
    }
}

/// `R S Rᵀ` for a symmetric `S`, computing only the upper triangle.
#[inline]
pub(crate) fn rotate_symmetric(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    let b = r * s;
    let e =
        |i: usize, j: usize| b[(i, 0)] * r[(j, 0)] + b[(i, 1)] * r[(j, 1)] + b[(i, 2)] * r[(j, 2)];
    let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}
