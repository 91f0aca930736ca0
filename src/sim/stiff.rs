//! Stiff contacts: how many substeps a step takes, the implicit damping
//! matrix, and the record of what the contacts asked of the integrator
//! ([`Numerics`]). The module doc of [`crate::sim`] gives the scheme and
//! its bound.

use nalgebra::Vector6;
use serde::Serialize;

use super::SimSettings;
use super::{ContactIntegration, Integrator, SimError, Simulator, JOINT_FRICTION_VELOCITY};
use crate::contact::linearize::lambda_max;
use crate::contact::{ContactLinearization, Linearized};
use crate::dynamics;
use crate::spatial::linalg::{cholesky_in_place, cholesky_right_solve_in_place, product_transpose};

/// How much more coarsely than a spring's period a damper's time constant
/// is resolved in a contact whose spring already needs substeps: there
/// the substeps also keep `(b + c_f)/m · h ≤ 4 max_omega_h`. The fitted θ
/// ([`fitted_theta`]) is exact for a scalar damper at any `h`, so only the
/// interplay of the friction's stick with a fast normal mode is at stake.
/// On the grid of `docs/stiff_contacts.md` without it the 10⁷ N/m,
/// ζ = 0.05, μ = 0.6 stick-slip cycle came out at a twelfth of its chatter
/// and the 3·10⁶ N/m one 10.6 % off in its time out of contact; applied to
/// every contact (soft ones too) it cost 2.5 substeps a step on the
/// bundled polishing task for no cell's gain.
pub const DAMPER_RESOLUTION: f64 = 4.0;

/// A largest value met over a run, and when.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Peak {
    /// The value.
    pub value: f64,
    /// When it was first met, s.
    pub t: f64,
}

impl Peak {
    fn update(&mut self, value: f64, t: f64) {
        if value > self.value {
            *self = Peak { value, t };
        }
    }
}

/// What one contact asked of the integrator over a run, each at the
/// user's step `dt` (not the substep) and at the start of a step in touch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ContactNumerics {
    /// `ω dt`, `ω` the frequency of the contact's stiffest mode (rad/s),
    /// `ω² = λ_max(M⁻¹ Jᵀ K J)`.
    pub omega_dt: Peak,
    /// `(b/m) dt`: the normal damping over the effective mass,
    /// `λ_max(M⁻¹ Jᵀ B J) dt`.
    pub damping_dt: Peak,
    /// `(c_f/m) dt`: the friction's regularised slope over the effective
    /// mass, `λ_max(M⁻¹ Jᵀ F J) dt`.
    pub friction_dt: Peak,
    /// `k / ω²` where `ω dt` peaked, kg.
    pub effective_mass: f64,
    /// Whether the contact touched at a step's start.
    #[serde(skip)]
    pub touched: bool,
}

/// What the contacts asked of the integrator over a run, and how many
/// substeps it took ([`Simulator::numerics`]); `summary.json`'s `numerics`
/// with the settings it ran at ([`NumericsSettings`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Numerics {
    /// Steps taken.
    pub steps: u64,
    /// Steps divided into substeps.
    pub substepped_steps: u64,
    /// The most substeps of one step.
    pub most_substeps: u32,
    /// Substeps taken in all (a step not divided counts one).
    pub substeps: u64,
    /// Dry-friction solves (`plant.coulomb`) that reached the solver's
    /// sweep cap before its tolerance: their last iterate was used.
    pub friction_unconverged: u64,
    /// Per contact, in the contact model's order.
    #[serde(skip)]
    pub contacts: Vec<ContactNumerics>,
}

/// The settings `numerics` ran at, as `summary.json` gives them beside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NumericsSettings {
    /// The integrator.
    pub integrator: Integrator,
    /// The step, s.
    pub dt: f64,
    /// The accuracy bound of a substep, `ω h`.
    pub max_omega_h: f64,
    /// The most substeps allowed in a step.
    pub max_substeps: u32,
    /// How the contacts were integrated.
    pub contact_integration: ContactIntegration,
}

impl From<&SimSettings> for NumericsSettings {
    fn from(s: &SimSettings) -> Self {
        Self {
            integrator: s.integrator,
            dt: s.dt,
            max_omega_h: s.max_omega_h,
            max_substeps: s.max_substeps,
            contact_integration: s.contact_integration,
        }
    }
}

impl Numerics {
    pub(super) fn new(contacts: usize) -> Self {
        Self {
            steps: 0,
            substepped_steps: 0,
            most_substeps: 1,
            substeps: 0,
            friction_unconverged: 0,
            contacts: vec![ContactNumerics::default(); contacts],
        }
    }

    pub(super) fn reset(&mut self) {
        self.steps = 0;
        self.substepped_steps = 0;
        self.most_substeps = 1;
        self.substeps = 0;
        self.friction_unconverged = 0;
        self.contacts.fill(ContactNumerics::default());
    }

    fn count(&mut self, substeps: u32) {
        self.steps += 1;
        self.substeps += u64::from(substeps);
        if substeps > 1 {
            self.substepped_steps += 1;
        }
        self.most_substeps = self.most_substeps.max(substeps);
    }
}

/// The implicit weight of a damper whose rate over a step is
/// `x = (c/m) h`: the θ-method `(m + θ c h) Δv = h (f − c v)` then decays
/// as `e^{−x}` exactly, `θ = (e^{−x} − 1 + x) / (x (1 − e^{−x}))`. It is ½
/// (the trapezoidal rule, second order) as `x → 0` and tends to 1
/// (backward Euler, L-stable) as `x → ∞`, so a stiff friction slope is
/// damped out instead of ringing.
pub fn fitted_theta(x: f64) -> f64 {
    if x.is_nan() || x <= 0.05 {
        // Its series, 1/2 + x/12 − x³/720 + x⁵/30240 − O(x⁷), closer than
        // the closed form's rounding below 0.05 (and ½ for x ≤ 0 or NaN).
        let x = x.max(0.0);
        let x2 = x * x;
        return 0.5 + x * (1.0 / 12.0 - x2 * (1.0 / 720.0 - x2 / 30240.0));
    }
    let em1 = (-x).exp_m1();
    (em1 + x) / (-x * em1)
}

/// One contact's rates at a state: `ω²`, `b/m` and `c_f/m` (s⁻², s⁻¹, s⁻¹).
struct Rates {
    omega2: f64,
    damping: f64,
    friction: f64,
}

/// A point contact's friction rate `λ_max(Λ⁻¹ F)`: its slope `G` lies in
/// the tangent plane (`F`'s linear block), so it is the larger eigenvalue
/// of the 2×2 product `A G` in a tangent basis (`A` the plane's block of
/// `Λ⁻¹`), in closed form.
fn point_friction_rate(
    n: &nalgebra::Vector3<f64>,
    lin: &ContactLinearization,
    lambda_inv: &nalgebra::Matrix6<f64>,
) -> f64 {
    let seed = if n.x.abs() < 0.9 {
        nalgebra::Vector3::x()
    } else {
        nalgebra::Vector3::y()
    };
    let t1 = n.cross(&seed).normalize();
    let basis = [t1, n.cross(&t1)];
    let a_inv = lambda_inv.fixed_view::<3, 3>(0, 0);
    let g = lin.friction.fixed_view::<3, 3>(0, 0);
    let a = nalgebra::Matrix2::from_fn(|i, j| basis[i].dot(&(a_inv * basis[j])));
    let gt = nalgebra::Matrix2::from_fn(|i, j| basis[i].dot(&(g * basis[j])));
    let p = a * gt;
    let (tr, det) = (p.trace(), p.determinant());
    (0.5 * tr + (0.25 * tr * tr - det).max(0.0).sqrt()).max(0.0)
}

/// The rates of `lin` with `Λ⁻¹ = J M⁻¹ Jᵀ` (`lambda_inv`).
fn rates(lin: &ContactLinearization, lambda_inv: &nalgebra::Matrix6<f64>) -> Rates {
    let (omega2, damping) = match lin.single_normal {
        // Rank one along s = [n; 0]: λ = (sᵀ X s)(sᵀ Λ⁻¹ s).
        Some(n) => {
            let s = Vector6::new(n.x, n.y, n.z, 0.0, 0.0, 0.0);
            let inv_mass = s.dot(&(lambda_inv * s));
            (
                s.dot(&(lin.stiffness * s)) * inv_mass,
                s.dot(&(lin.damping * s)) * inv_mass,
            )
        }
        None => (
            lambda_max(lambda_inv, &lin.stiffness),
            lambda_max(lambda_inv, &lin.damping),
        ),
    };
    let friction = if lin.friction == nalgebra::Matrix6::zeros() {
        0.0
    } else if let Some(n) = lin.single_normal {
        point_friction_rate(&n, lin, lambda_inv)
    } else {
        lambda_max(lambda_inv, &lin.friction)
    };
    Rates {
        omega2,
        damping,
        friction,
    }
}

impl Simulator {
    /// Whether a contact touches at the last evaluation.
    pub(super) fn contacts_touch(&self) -> bool {
        self.contacts
            .linearizations()
            .iter()
            .any(|l| l.state == Linearized::Active)
    }

    /// The substeps of the step starting now, from the contacts'
    /// linearisations at this state (touching or about to): the fewest
    /// with `ω h ≤ max_omega_h` for every contact (with RK4, whose
    /// dampers are explicit, also `(b + c_f)/m · h`), and, for a contact
    /// whose spring needs substeps, as many as its dampers ask for
    /// ([`DAMPER_RESOLUTION`]) up to the cap. Records the numerics;
    /// refuses a contact that needs more than `max_substeps`.
    /// Explicit contact integration records them and takes one step.
    /// Leaves `M + diag(armature)` in `mass_plain` for the first substep.
    pub(super) fn plan_substeps(&mut self) -> Result<u32, SimError> {
        let lins = self.contacts.linearizations();
        if lins.iter().all(|l| l.state == Linearized::Off) {
            self.numerics.count(1);
            return Ok(1);
        }
        let nv = self.model.nv();
        let q = &self.x.as_slice()[..nv];
        self.mass_plain
            .copy_from(dynamics::crba(&self.model, &mut self.data, q)?);
        for (i, a) in self.plant.armature.iter().enumerate() {
            self.mass_plain[(i, i)] += a;
        }
        self.mass_plain_valid = true;
        self.mass_factor.copy_from(&self.mass_plain);
        if !cholesky_in_place(&mut self.mass_factor) {
            return Err(SimError::Diverged { t: self.t });
        }
        let s = self.settings;
        let mut substeps = 1u32;
        for (k, lin) in lins.iter().enumerate() {
            self.damping_rates[k] = 0.0;
            if lin.state == Linearized::Off {
                continue;
            }
            self.jm.copy_from(&lin.jacobian);
            cholesky_right_solve_in_place(&self.mass_factor, &mut self.jm);
            let r = rates(lin, &product_transpose(&self.jm, &lin.jacobian));
            let omega = r.omega2.max(0.0).sqrt();
            let (stability, accuracy) = match s.integrator {
                // The dampers are implicit (fitted θ): only the spring
                // counts for stability.
                Integrator::SemiImplicitEuler => (omega, r.damping + r.friction),
                Integrator::Rk4 => (omega.max(r.damping + r.friction), 0.0),
            };
            let needed = (stability * s.dt / s.max_omega_h).ceil().max(1.0);
            let explicit = s.contact_integration == ContactIntegration::Explicit;
            if needed > f64::from(s.max_substeps) && !explicit {
                let friction = match s.integrator {
                    Integrator::Rk4 => r.friction,
                    Integrator::SemiImplicitEuler => 0.0,
                };
                return Err(self.stiff_contact_error(
                    k,
                    (omega, r.damping, friction),
                    stability,
                    needed,
                ));
            }
            // Where the spring needs substeps the contact's own mode is
            // fast against the step, and a stick-slip cycle there turns on
            // the dampers' time constants too: they set the substeps as
            // well, more coarsely, up to the cap (never a refusal: the
            // fitted dampers stay stable).
            let wanted = if needed > 1.0 {
                (accuracy * s.dt / (DAMPER_RESOLUTION * s.max_omega_h))
                    .ceil()
                    .min(f64::from(s.max_substeps))
            } else {
                1.0
            };
            substeps = substeps.max(needed.max(wanted) as u32);
            self.damping_rates[k] = r.damping + r.friction;
            if lin.state == Linearized::Active {
                let object = self.contacts.contact_object(k);
                let c = &mut self.numerics.contacts[k];
                c.touched = true;
                if omega * s.dt > c.omega_dt.value {
                    c.effective_mass =
                        object.map_or(0.0, |o| o.stiffness) / r.omega2.max(f64::MIN_POSITIVE);
                }
                c.omega_dt.update(omega * s.dt, self.t);
                c.damping_dt.update(r.damping * s.dt, self.t);
                c.friction_dt.update(r.friction * s.dt, self.t);
            }
        }
        if s.contact_integration == ContactIntegration::Explicit {
            substeps = 1;
        }
        self.numerics.count(substeps);
        let h = s.dt / f64::from(substeps);
        for rate in &mut self.damping_rates {
            *rate = fitted_theta(*rate * h);
        }
        Ok(substeps)
    }

    /// The refusal of contact `k`: its rates `ω`, `b/m` and the friction's
    /// `c_f/m` where it counts (RK4), the rate that set the substeps.
    fn stiff_contact_error(
        &self,
        k: usize,
        (omega, damping, friction): (f64, f64, f64),
        rate: f64,
        needed: f64,
    ) -> SimError {
        let s = self.settings;
        let (stiffness, b) = self
            .contacts
            .contact_object(k)
            .map_or((0.0, 0.0), |o| (o.stiffness, o.damping));
        SimError::StiffContact(Box::new(super::error::StiffContact {
            contact: self
                .contacts
                .names()
                .get(k)
                .map_or_else(|| format!("#{k}"), |n| (*n).to_string()),
            t: self.t,
            stiffness,
            damping: b,
            effective_mass: stiffness / (omega * omega).max(f64::MIN_POSITIVE),
            omega,
            explicit_bound: (omega * s.dt).powi(2) + 2.0 * damping * s.dt,
            friction_dt: friction * s.dt,
            dt: s.dt,
            substeps_needed: needed as u64,
            max_substeps: s.max_substeps,
            max_omega_h: s.max_omega_h,
            resolving_step: s.max_omega_h / rate,
        }))
    }
}

/// What the implicit step's matrix is made of (borrowed from the
/// simulator while its state is).
pub(super) struct ImplicitParts<'a> {
    pub model: &'a crate::model::Model,
    pub plant: &'a super::PlantSettings,
    pub contacts: &'a crate::contact::ContactModel,
    /// Per contact, the weight θ of its dampers in this step.
    pub thetas: &'a [f64],
}

impl ImplicitParts<'_> {
    /// The step's matrix and right-hand side correction at `(q, v)` for a
    /// substep `h` ([`crate::sim`]'s "Stiff contacts"):
    /// `mass ← M + diag(armature) + h Σ θ_i D_i + (h²/4) K`, factored in
    /// place (`false`: not positive definite), and `correction ← (h/2) K v`.
    /// The `D_i` are every damping the plant has, linearised, each with its
    /// [`fitted_theta`]: the touching contacts' `Jᵀ (B + F) J` (θ from the
    /// plan), the URDF damping and the slope of its regularised joint
    /// friction and the plant's viscous friction (θ from `d h / M_ii`);
    /// `K` the touching contacts' `Jᵀ K J`.
    pub fn system(
        &self,
        data: &mut crate::Data,
        (mass, correction): (&mut nalgebra::DMatrix<f64>, &mut nalgebra::DVector<f64>),
        (q, v, h): (&[f64], &[f64], f64),
        planned: Option<&nalgebra::DMatrix<f64>>,
    ) -> Result<bool, SimError> {
        match planned {
            // The plan's `M + diag(armature)` at this very state.
            Some(m) => mass.copy_from(m),
            None => {
                mass.copy_from(dynamics::crba(self.model, data, q)?);
                for (i, a) in self.plant.armature.iter().enumerate() {
                    mass[(i, i)] += a;
                }
            }
        }
        let nv = self.model.nv();
        let lim = self.model.limits();
        for i in 0..nv {
            let mut d = lim.damping[i];
            if lim.friction[i] != 0.0 {
                let x = v[i] / JOINT_FRICTION_VELOCITY;
                let sech2 = 1.0 - x.tanh().powi(2);
                d += lim.friction[i] * sech2 / JOINT_FRICTION_VELOCITY;
            }
            d += self.plant.viscous.get(i).copied().unwrap_or(0.0);
            if d > 0.0 {
                let m = mass[(i, i)];
                mass[(i, i)] = m + h * fitted_theta(d * h / m) * d;
            }
        }
        correction.fill(0.0);
        let vv = nalgebra::DVectorView::from_slice(v, nv);
        for (lin, theta) in self.contacts.linearizations().iter().zip(self.thetas) {
            if lin.state != Linearized::Active {
                continue;
            }
            let j = &lin.jacobian;
            // The whole 6×6 law of the step: θ h (B + F) + (h²/4) K.
            let law = (lin.damping + lin.friction) * (theta * h) + lin.stiffness * (0.25 * h * h);
            if lin.single_normal.is_some() {
                // A point contact's law is its 3×3 linear block.
                let law3 = law.fixed_view::<3, 3>(0, 0);
                for c in 0..nv {
                    let w = law3 * j.fixed_view::<3, 1>(0, c);
                    for r in c..nv {
                        let x = j.fixed_view::<3, 1>(0, r).dot(&w);
                        mass[(r, c)] += x;
                        if r != c {
                            mass[(c, r)] += x;
                        }
                    }
                }
            } else {
                for c in 0..nv {
                    let w: Vector6<f64> = law * j.column(c);
                    for r in 0..nv {
                        mass[(r, c)] += j.column(r).dot(&w);
                    }
                }
            }
            // (h/2) Jᵀ K J v.
            let kv: Vector6<f64> = lin.stiffness * (j * vv) * (0.5 * h);
            for (r, out) in correction.iter_mut().enumerate() {
                *out += j.column(r).dot(&kv);
            }
        }
        Ok(cholesky_in_place(mass))
    }

    /// The friction–normal coupling of the first touching point contact
    /// that has one ([`FrictionCoupling`](crate::contact::linearize::FrictionCoupling)),
    /// in the step's scaling: `u = Jᵀ c`, `w = ((h²/4) k + θ h b) Jᵀ n`
    /// (the step's matrix becomes `A − u wᵀ`), and the right-hand side's
    /// share `(h/2) k nᵀ J v` along `u`. `None`: no coupling.
    pub fn coupling(
        &self,
        v: &[f64],
        h: f64,
        (u, w): (&mut nalgebra::DVector<f64>, &mut nalgebra::DVector<f64>),
    ) -> Option<f64> {
        let (lin, theta) = self
            .contacts
            .linearizations()
            .iter()
            .zip(self.thetas)
            .find(|(l, _)| l.state == Linearized::Active && l.coupling.is_some())?;
        let c = lin.coupling?;
        let j = &lin.jacobian;
        let weight = 0.25 * h * h * c.stiffness + theta * h * c.damping;
        let mut n_v = 0.0;
        for (col, vi) in v.iter().enumerate() {
            let jc = j.column(col);
            let jn = jc[0] * c.normal.x + jc[1] * c.normal.y + jc[2] * c.normal.z;
            u[col] = jc[0] * c.drag.x + jc[1] * c.drag.y + jc[2] * c.drag.z;
            w[col] = weight * jn;
            n_v += jn * vi;
        }
        Some(0.5 * h * c.stiffness * n_v)
    }
}

#[cfg(test)]
mod tests {
    use super::fitted_theta;

    #[test]
    fn fitted_theta_decays_a_damper_exactly() {
        for x in [1e-6, 1e-3, 0.04, 0.06, 0.1, 1.0, 7.5, 100.0] {
            let theta = fitted_theta(x);
            let z = (1.0 - (1.0 - theta) * x) / (1.0 + theta * x);
            assert!((z - (-x).exp()).abs() < 1e-12, "x = {x}: {z}");
        }
        assert_eq!(fitted_theta(0.0), 0.5);
        assert!((fitted_theta(1e9) - 1.0).abs() < 1e-8);
    }
}
