//! Stiff contacts: how many substeps a step takes, the implicit damping
//! matrix, and the record of what the contacts asked of the integrator
//! ([`Numerics`]). The module doc of [`crate::sim`] gives the scheme and
//! its bound.

use nalgebra::Vector6;
use serde::Serialize;

use super::{ContactIntegration, Integrator, SimError, Simulator, JOINT_FRICTION_VELOCITY};
use crate::contact::linearize::lambda_max;
use crate::contact::{ContactLinearization, Linearized};
use crate::dynamics;
use crate::spatial::linalg::{cholesky_in_place, cholesky_right_solve_in_place, product_transpose};

/// How much more coarsely than a spring's period a damper's time constant
/// is resolved: its substeps keep `(c/m) h ≤ 4 · max_omega_h`. The fitted
/// θ ([`fitted_theta`]) is exact for a scalar damper at any `h`, so only
/// the coupling of several is at stake. On the grid of
/// `docs/stiff_contacts.md` a factor of 1 cost 2.5 substeps a step on the
/// bundled polishing task (10⁴ N/m, μ = 0.3: its friction at stick) for no
/// cell's gain over 12 s; 4 costs 1.3, and none resolves one cell (3·10⁶
/// N/m, ζ = 0.05, μ = 0.6, a stick-slip limit cycle) 36 % off in its time
/// out of contact over 6 s, against 30 % with 4 and 21 % with 1.
pub const FRICTION_RESOLUTION: f64 = 4.0;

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
/// substeps it took ([`Simulator::numerics`]); `summary.json`'s `numerics`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Numerics {
    /// The integrator.
    pub integrator: Integrator,
    /// The step, s.
    pub dt: f64,
    /// The accuracy bound of a substep, `ω h`.
    pub max_omega_h: f64,
    /// Steps taken.
    pub steps: u64,
    /// Steps divided into substeps.
    pub substepped_steps: u64,
    /// The most substeps of one step.
    pub most_substeps: u32,
    /// Substeps taken in all (a step not divided counts one).
    pub substeps: u64,
    /// Per contact, in the contact model's order.
    #[serde(skip)]
    pub contacts: Vec<ContactNumerics>,
}

impl Numerics {
    pub(super) fn new(integrator: Integrator, dt: f64, max_omega_h: f64, contacts: usize) -> Self {
        Self {
            integrator,
            dt,
            max_omega_h,
            steps: 0,
            substepped_steps: 0,
            most_substeps: 1,
            substeps: 0,
            contacts: vec![ContactNumerics::default(); contacts],
        }
    }

    pub(super) fn reset(&mut self) {
        self.steps = 0;
        self.substepped_steps = 0;
        self.most_substeps = 1;
        self.substeps = 0;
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
    if !(x > 1e-4) {
        // The series 1/2 + x/12 + O(x³) (and ½ for x ≤ 0 or NaN).
        return 0.5 + x.max(0.0) / 12.0;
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
    /// with `ω h ≤ max_omega_h` for every contact (with RK4 also
    /// `(b + c_f)/m · h`), and as many as the dampers' `(b + c_f)/m · h ≤`
    /// [`FRICTION_RESOLUTION`]` · max_omega_h` asks for, up to
    /// `max_substeps`. Records the numerics;
    /// refuses a contact that needs more than `max_substeps`. Explicit
    /// contact integration records them and takes one step.
    pub(super) fn plan_substeps(&mut self) -> Result<u32, SimError> {
        let lins = self.contacts.linearizations();
        if lins.iter().all(|l| l.state == Linearized::Off) {
            self.numerics.count(1);
            return Ok(1);
        }
        let nv = self.model.nv();
        let q = &self.x.as_slice()[..nv];
        self.mass_factor
            .copy_from(dynamics::crba(&self.model, &mut self.data, q)?);
        for (i, a) in self.plant.armature.iter().enumerate() {
            self.mass_factor[(i, i)] += a;
        }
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
                // The dampers are implicit: only the spring can refuse; the
                // friction's slope asks for accuracy, up to the cap.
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
            let wanted = (accuracy * s.dt / (FRICTION_RESOLUTION * s.max_omega_h))
                .ceil()
                .min(f64::from(s.max_substeps));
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
        SimError::StiffContact {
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
        }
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
        q: &[f64],
        v: &[f64],
        h: f64,
    ) -> Result<bool, SimError> {
        mass.copy_from(dynamics::crba(self.model, data, q)?);
        let nv = self.model.nv();
        let lim = self.model.limits();
        for i in 0..nv {
            let x = v[i] / JOINT_FRICTION_VELOCITY;
            let sech2 = 1.0 - x.tanh().powi(2);
            let mut d = lim.damping[i] + lim.friction[i] * sech2 / JOINT_FRICTION_VELOCITY;
            d += self.plant.viscous.get(i).copied().unwrap_or(0.0);
            let m = mass[(i, i)] + self.plant.armature.get(i).copied().unwrap_or(0.0);
            mass[(i, i)] = m + h * fitted_theta(d * h / m) * d;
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
            for c in 0..nv {
                let w: Vector6<f64> = law * j.column(c);
                for r in 0..nv {
                    mass[(r, c)] += j.column(r).dot(&w);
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
        for x in [1e-6, 1e-3, 0.1, 1.0, 7.5, 100.0] {
            let theta = fitted_theta(x);
            let z = (1.0 - (1.0 - theta) * x) / (1.0 + theta * x);
            assert!((z - (-x).exp()).abs() < 1e-12, "x = {x}: {z}");
        }
        assert_eq!(fitted_theta(0.0), 0.5);
        assert!((fitted_theta(1e9) - 1.0).abs() < 1e-8);
    }
}
