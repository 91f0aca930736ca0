//! Each contact's force law linearised at the state of the last
//! [`evaluate`](super::ContactModel::evaluate): what the simulator's
//! stiff-contact integration needs ([`crate::sim`]'s module doc).
//!
//! # What is kept, per contact
//!
//! A contact's force on the robot is a wrench `w` at a point `p` of its
//! link, moved by the world-aligned Jacobian `J` at `p` (rows
//! `vx vy vz wx wy wz`): `τ = Jᵀ w`, the twist at `p` being `J q̇`. Its
//! derivatives with respect to that twist and to a small displacement of
//! the link are three symmetric 6×6 matrices about `p`:
//!
//! * `stiffness` `K = Σ_i k_i s_i s_iᵀ`, `s_i = [n_i; r_i × n_i]` for each
//!   point `i` that pushes, at `r_i` from `p` with normal `n_i` and its
//!   share `k_i` of the object's stiffness (a stuck bore sample adds its
//!   bristle's tangential spring, `k_t (I − n nᵀ)` at the point);
//! * `damping` `B = Σ_i b_i s_i s_iᵀ` for the same points (a point whose
//!   force is cut off, `F_n = max(0, k d + b ḋ) = 0`, answers neither);
//! * `friction` `F = Σ_i P_iᵀ G_i P_i`, `P_i = [I, −[r_i]×]` the point's
//!   velocity from the twist, `G_i = −∂f_t/∂v` the slope of the
//!   regularised Coulomb law, `μ F_n / √σ · (I − n nᵀ − s sᵀ/σ)` with
//!   `σ = |s|² + v_ε²` and `s` the slip (a stuck bore sample's: its
//!   bristle damping `c_t (I − n nᵀ)`; a sliding one's, and frozen
//!   friction's, zero).
//!
//! A single-point contact's `p` is its contact point (`r = 0`); a
//! multi-point contact's and a bore surface's is the link frame's origin.
//! Then `Jᵀ (B + F) J` is the contact's part of the implicit damping matrix
//! and, with `Λ⁻¹ = J M⁻¹ Jᵀ`, `λ_max(Λ⁻¹ K)` is the squared frequency `ω²`
//! of its stiffest mode (for a point contact `k nᵀΛ⁻¹n = k / m_eff`).
//!
//! A contact that does not touch yet but will within the coming step at
//! its present approach speed is kept as **near** ([`Linearized::Near`]):
//! its point's stiffness and damping, so that the step which brings it
//! into touch is already divided finely enough (only for pairs parry
//! queries; a bore's samples are not anticipated).

use nalgebra::{Matrix3, Matrix6, Matrix6xX, Vector3, Vector6};

/// Whether a contact's linearisation holds anything.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Linearized {
    /// Not in touch and not about to be.
    #[default]
    Off,
    /// In touch: every matrix is the force law's.
    Active,
    /// Not in touch, but within the coming step's reach at its approach
    /// speed: `stiffness` and `damping` are those of its nearest point
    /// (`friction` is zero), for planning the step only.
    Near,
}

/// One contact's force law linearised at the last evaluation (see the
/// module doc for the conventions).
#[derive(Clone, Debug)]
pub struct ContactLinearization {
    /// What this holds.
    pub state: Linearized,
    /// The world-aligned Jacobian at the point the matrices are about.
    pub jacobian: Matrix6xX<f64>,
    /// `K`, N/m about that point (N·m/rad in its angular block).
    pub stiffness: Matrix6<f64>,
    /// `B` of the normal dampers, N·s/m.
    pub damping: Matrix6<f64>,
    /// `F`, the friction's slope, N·s/m.
    pub friction: Matrix6<f64>,
    /// The matrices are rank one along `[n; 0]` for `K` and `B` (a single
    /// point at the Jacobian's point): their frequency is `k nᵀΛ⁻¹n`.
    pub single_normal: Option<Vector3<f64>>,
    /// A single point's friction as it follows its normal force.
    pub coupling: Option<FrictionCoupling>,
}

/// How a point's friction follows its normal force: `f_t = −F_n c` with
/// `c = μ s / √(|s|² + v_ε²)`, so a change of the normal force
/// `ΔF_n = −k nᵀ Δx − b nᵀ Δv` changes the friction by `−c ΔF_n`. Not
/// symmetric (rank one, `c nᵀ`), so the simulator adds it to the implicit
/// step by Sherman–Morrison rather than to the symmetric matrices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionCoupling {
    /// `c`, the friction per newton of normal force (world).
    pub drag: Vector3<f64>,
    /// The point's normal.
    pub normal: Vector3<f64>,
    /// Its stiffness, N/m.
    pub stiffness: f64,
    /// Its damping, N·s/m.
    pub damping: f64,
}

impl ContactLinearization {
    pub(crate) fn new(nv: usize) -> Self {
        Self {
            state: Linearized::Off,
            jacobian: Matrix6xX::zeros(nv),
            stiffness: Matrix6::zeros(),
            damping: Matrix6::zeros(),
            friction: Matrix6::zeros(),
            single_normal: None,
            coupling: None,
        }
    }

    /// Starts a contact's linearisation about the point of `jacobian`.
    pub(crate) fn begin(&mut self, state: Linearized, jacobian: &Matrix6xX<f64>) {
        self.state = state;
        self.jacobian.copy_from(jacobian);
        self.stiffness.fill(0.0);
        self.damping.fill(0.0);
        self.friction.fill(0.0);
        self.single_normal = None;
        self.coupling = None;
    }

    /// Clears it (not in touch).
    pub(crate) fn clear(&mut self) {
        self.state = Linearized::Off;
        self.single_normal = None;
        self.coupling = None;
    }

    /// Adds a point at `r` from the Jacobian's point: its normal `n`, its
    /// share of the stiffness `k`, of the damping `b` (0 when its force is
    /// cut off) and its friction slope `g` (3×3, world).
    pub(crate) fn add_point(
        &mut self,
        r: &Vector3<f64>,
        n: &Vector3<f64>,
        k: f64,
        b: f64,
        g: Option<&Matrix3<f64>>,
    ) {
        let s = spatial(r, n);
        if k > 0.0 {
            self.stiffness.ger(k, &s, &s, 1.0);
        }
        if b > 0.0 {
            self.damping.ger(b, &s, &s, 1.0);
        }
        if let Some(g) = g {
            add_sandwich(&mut self.friction, r, g);
        }
    }

    /// Adds a stuck bore sample's bristle at `r`: a tangential spring `k`
    /// and damper `c` in the plane normal to `n`.
    pub(crate) fn add_bristle(&mut self, r: &Vector3<f64>, n: &Vector3<f64>, k: f64, c: f64) {
        let tangent = Matrix3::identity() - n * n.transpose();
        add_sandwich(&mut self.stiffness, r, &(tangent * k));
        add_sandwich(&mut self.friction, r, &(tangent * c));
    }
}

/// `[n; r × n]`: a force along `n` at `r`, as a wrench about the origin.
#[inline]
fn spatial(r: &Vector3<f64>, n: &Vector3<f64>) -> Vector6<f64> {
    let m = r.cross(n);
    Vector6::new(n.x, n.y, n.z, m.x, m.y, m.z)
}

/// `out += Pᵀ g P` with `P = [I, −[r]×]` (the velocity at `r` from a twist
/// about the origin): a 3×3 point law as a 6×6 one about the origin.
fn add_sandwich(out: &mut Matrix6<f64>, r: &Vector3<f64>, g: &Matrix3<f64>) {
    let rx = crate::spatial::skew(r);
    // P = [I, −rx]; Pᵀ g P = [[g, −g rx], [rx g, −rx g rx]] (rxᵀ = −rx).
    let g_rx = g * rx;
    let rx_g = rx * g;
    let mut block = |i: usize, j: usize, m: &Matrix3<f64>| {
        let mut v = out.fixed_view_mut::<3, 3>(i, j);
        v += m;
    };
    block(0, 0, g);
    block(0, 3, &(-g_rx));
    block(3, 0, &rx_g);
    block(3, 3, &(-(rx_g * rx)));
}

/// The slope `G = −∂f_t/∂v` of the regularised Coulomb law
/// `f_t = −μ F_n s / √(|s|² + v_ε²)` at slip `s` (normal `n`), symmetric
/// and positive semi-definite.
pub(crate) fn coulomb_slope(
    mu_fn: f64,
    slip: &Vector3<f64>,
    n: &Vector3<f64>,
    v_eps: f64,
) -> Matrix3<f64> {
    let sigma = slip.norm_squared() + v_eps * v_eps;
    let scale = mu_fn / sigma.sqrt();
    (Matrix3::identity() - n * n.transpose() - slip * slip.transpose() / sigma) * scale
}

/// `λ_max(A X)` for symmetric positive semi-definite `A` and `X` (6×6): the
/// largest generalised eigenvalue, by power iteration in the `X` inner
/// product (in which `A X` is self-adjoint, so the Rayleigh quotient
/// converges to it from below, quadratically). Zero when `X` is.
pub fn lambda_max(a: &Matrix6<f64>, x: &Matrix6<f64>) -> f64 {
    let ax = a * x;
    // Start from X·1 (in X's range, and orthogonal to the top mode only
    // by accident); X's heaviest column if that is zero.
    let mut y: Vector6<f64> = x * Vector6::repeat(1.0);
    if y.amax() == 0.0 {
        let j = (0..6).fold(0, |b, i| if x[(i, i)] > x[(b, b)] { i } else { b });
        y = x.column(j).into_owned();
    }
    let mut lambda = 0.0;
    for _ in 0..64 {
        let xy = x * y;
        let norm = y.dot(&xy);
        if norm <= 0.0 {
            return lambda;
        }
        let z = ax * y;
        let next = z.dot(&xy) / norm;
        let converged = (next - lambda).abs() <= 1e-9 * next.abs();
        lambda = next;
        let size = z.amax();
        if converged || size == 0.0 {
            break;
        }
        y = z / size;
    }
    lambda.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambda_max_matches_a_closed_form() {
        // A = diag(1, 2, 3, 4, 5, 6), X = diag(6, 5, 4, 3, 2, 1):
        // A X = diag(6, 10, 12, 12, 10, 6).
        let a = Matrix6::from_diagonal(&Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
        let x = Matrix6::from_diagonal(&Vector6::new(6.0, 5.0, 4.0, 3.0, 2.0, 1.0));
        assert!((lambda_max(&a, &x) - 12.0).abs() < 1e-4 * 12.0);
        // Rank one: λ = k sᵀ A s.
        let s = Vector6::new(0.3, -0.2, 0.9, 0.1, 0.0, 0.4);
        let m = Matrix6::from_fn(|i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 1.7 + if i == j { 3.0 } else { 0.0 }
        });
        let a = m * m.transpose();
        let x = s * s.transpose() * 7.0;
        let exact = 7.0 * s.dot(&(a * s));
        assert!((lambda_max(&a, &x) - exact).abs() < 1e-9 * exact);
        assert_eq!(lambda_max(&a, &Matrix6::zeros()), 0.0);
    }

    #[test]
    fn coulomb_slope_is_the_derivative() {
        let n = Vector3::new(0.0, 0.0, 1.0);
        let law = |v: &Vector3<f64>| {
            let s = v - n * n.dot(v);
            -s * (3.0 / (s.norm_squared() + 1e-6).sqrt())
        };
        for v in [Vector3::new(2e-3, -1e-3, 0.5), Vector3::new(0.05, 0.0, 0.0)] {
            let g = coulomb_slope(3.0, &(v - n * n.dot(&v)), &n, 1e-3);
            for j in 0..3 {
                let mut e = Vector3::zeros();
                e[j] = 1e-9;
                let fd = (law(&(v + e)) - law(&(v - e))) / 2e-9;
                for i in 0..3 {
                    assert!((-fd[i] - g[(i, j)]).abs() < 1e-3 * g.amax(), "{i}{j}");
                }
            }
        }
    }

    #[test]
    fn sandwich_is_the_point_law_about_the_origin() {
        // A damper g at r: the force at r for a twist (v, w) is −g (v + w × r);
        // as a wrench about the origin it is (f, r × f), which must equal −Pᵀ g P t.
        let r = Vector3::new(0.1, -0.05, 0.2);
        let g = Matrix3::new(2.0, 0.3, 0.0, 0.3, 1.0, 0.1, 0.0, 0.1, 4.0);
        let mut out = Matrix6::zeros();
        add_sandwich(&mut out, &r, &g);
        let t = Vector6::new(0.2, -0.1, 0.3, 1.0, 0.5, -2.0);
        let v = Vector3::new(t[0], t[1], t[2]) + Vector3::new(t[3], t[4], t[5]).cross(&r);
        let f = -(g * v);
        let m = r.cross(&f);
        let w = -(out * t);
        for (i, e) in [f.x, f.y, f.z, m.x, m.y, m.z].iter().enumerate() {
            assert!((w[i] - e).abs() < 1e-12);
        }
    }
}
