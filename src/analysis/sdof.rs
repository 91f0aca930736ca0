//! Closed forms for the paper's single-degree-of-freedom DRC (section 2–3,
//! Appendix A), derived again here because the printed equations carry
//! typesetting errors (see `docs/paper.md`).
//!
//! Plant `m ẍ + c ẋ = u − F_e`, contact `F_e = k_e x` (x > 0), PD
//! `u = k_p (x_d − x) + k_D (ẋ_d − ẋ)`, reference `x_d = g(l)`,
//! `l̇ = 1 − α F_e`, and `g(l) ≈ x_d,eq + b (l − l_eq)` near equilibrium.
//! Differentiating the closed loop once gives the linear third-order ODE
//!
//! `m x⃛ + (c + k_D) ẍ + (k_p + k_D b α k_e + k_e) ẋ + k_p b α k_e x = k_p b`
//!
//! (the paper's eq. 13, whose first `ẋ` should read `ẍ`). Routh–Hurwitz on
//! `a₃ s³ + a₂ s² + a₁ s + a₀` (all positive) requires `a₂ a₁ > a₃ a₀`:
//! `(c + k_D)(k_p + k_e) > α b k_e [m k_p − k_D (c + k_D)]`. A bound on α
//! exists only if `m k_p > k_D (c + k_D)`, and is then
//!
//! `α_max = (c + k_D)(k_p + k_e) / (b k_e [m k_p − k_D (c + k_D)])`
//!
//! (Appendix A's form; eq. 13b in the body drops the `k_D` factor).

/// Parameters of the 1-DOF DRC loop (SI).
///
/// ```
/// use delayref::analysis::SdofDrc;
/// let paper = SdofDrc { m: 19.0, c: 20.0, ke: 10.0, kp: 4000.0, kd: 370.0, b: 0.1 };
/// assert_eq!(paper.equilibrium_force(1.0), 1.0);
/// // With the paper's printed gains, k_D (c + k_D) > k_p m: no α bound exists.
/// assert_eq!(paper.alpha_max(), None);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SdofDrc {
    /// Mass, kg.
    pub m: f64,
    /// Internal damping, N·s/m.
    pub c: f64,
    /// Contact stiffness, N/m.
    pub ke: f64,
    /// Proportional gain, N/m.
    pub kp: f64,
    /// Derivative gain, N·s/m.
    pub kd: f64,
    /// Path slope `b = dg/dl` at equilibrium, m/s.
    pub b: f64,
}

impl SdofDrc {
    /// Steady contact force `F_eq = 1/α` (eq. 7), N.
    pub fn equilibrium_force(&self, alpha: f64) -> f64 {
        1.0 / alpha
    }

    /// Steady penetration `x_eq = 1/(α k_e)` (eq. 7), m.
    pub fn equilibrium_position(&self, alpha: f64) -> f64 {
        1.0 / (alpha * self.ke)
    }

    /// Reference at equilibrium `x_d,eq = (1/α)(k_p + k_e)/(k_p k_e)` (eq. 10), m.
    pub fn equilibrium_reference(&self, alpha: f64) -> f64 {
        (self.kp + self.ke) / (alpha * self.kp * self.ke)
    }

    /// `l_eq = g⁻¹(x_d,eq)` (eq. 11) for the straight line `g(l) = b l`, s.
    pub fn equilibrium_path_variable(&self, alpha: f64) -> f64 {
        self.equilibrium_reference(alpha) / self.b
    }

    /// The delay left after the surface goes, `T_ev = α k_e ∫ x dt` over the
    /// contact (eq. 8), from the integral `∫ x dt` (m·s).
    pub fn delay_after_contact(&self, alpha: f64, integral_of_x: f64) -> f64 {
        alpha * self.ke * integral_of_x
    }

    /// Eq. 13's characteristic polynomial, highest power first:
    /// `[m, c + k_D, k_p + k_D b α k_e + k_e, k_p b α k_e]`.
    pub fn characteristic_polynomial(&self, alpha: f64) -> [f64; 4] {
        let g = self.b * alpha * self.ke;
        [
            self.m,
            self.c + self.kd,
            self.kp + self.kd * g + self.ke,
            self.kp * g,
        ]
    }

    /// Whether the linearised loop is stable at `alpha` (Routh–Hurwitz).
    pub fn is_stable(&self, alpha: f64) -> bool {
        let [a3, a2, a1, a0] = self.characteristic_polynomial(alpha);
        a3 > 0.0 && a2 > 0.0 && a1 > 0.0 && a0 > 0.0 && a2 * a1 > a3 * a0
    }

    /// `α_max` (Appendix A), or `None` when `m k_p ≤ k_D (c + k_D)` (stable for every α > 0).
    pub fn alpha_max(&self) -> Option<f64> {
        let den = self.m * self.kp - self.kd * (self.c + self.kd);
        (den > 0.0).then(|| (self.c + self.kd) * (self.kp + self.ke) / (self.b * self.ke * den))
    }

    /// The bound as eq. 13b in the body of the paper prints it (without
    /// the `k_D` factor) — wrong, kept to show where 40.57 comes from.
    pub fn alpha_max_as_printed_in_eq13b(&self) -> Option<f64> {
        let den = self.kp * self.m - (self.c + self.kd);
        (den > 0.0).then(|| (self.c + self.kd) * (self.ke + self.kp) / (self.ke * self.b * den))
    }
}
