//! Delay laws `c(F)`: how fast the delay grows with a contact's normal force.

/// Largest force, N, over which a law is checked ([`check_law`]) when it
/// is attached: beyond any contact force the bundled arms can produce.
pub const LAW_CHECK_FORCE: f64 = 1e4;

/// A delay law `c(F)` (1/s per N of normal force … in general 1/s): the rate
/// at which contact force `F` (N, normal, ≥ 0) delays the path.
///
/// A law must satisfy `c(0) = 0`, `c(F) ≥ 0` and be non-decreasing
/// (paper, section 2); [`check_law`] verifies that for any implementation.
/// Negative force readings (a unilateral contact cannot pull; a sensor can
/// read slightly below zero) are treated as zero by the built-in laws.
///
/// ```
/// use delayref::drc::{DelayLaw, Linear};
/// let law = Linear::new(2.0).unwrap();
/// assert_eq!(law.rate(0.5), 1.0); // F = 1/α stalls the path
/// assert_eq!(law.equilibrium_force(1.0), Some(0.5));
/// ```
pub trait DelayLaw: Send + Sync + std::fmt::Debug + dyn_clone::DynClone {
    /// `c(F)`, 1/s.
    fn rate(&self, force: f64) -> f64;
    /// `dc/dF` at `F`, 1/(s·N) (used by the linear analysis).
    fn slope(&self, force: f64) -> f64;
    /// The force `F` with `c(F) = total_rate`, if there is one (for
    /// `total_rate = 1` the steady force of a single contact).
    fn equilibrium_force(&self, total_rate: f64) -> Option<f64>;
}

dyn_clone::clone_trait_object!(DelayLaw);

/// A built-in law and its parameters: the settings type that scenario
/// files and the [`Cell`](crate::cell::Cell) builder use, and that analyses
/// change in place (α).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum LawConfig {
    /// [`Linear`]: `c = αF`.
    Linear {
        /// α, 1/(N·s).
        alpha: f64,
    },
    /// [`Deadband`]: `c = α max(0, F − F₀)`.
    Deadband {
        /// α, 1/(N·s).
        alpha: f64,
        /// `F₀`, N.
        threshold: f64,
    },
    /// [`Saturating`]: `c = r tanh(αF/r)`.
    Saturating {
        /// α, 1/(N·s).
        alpha: f64,
        /// `r`, 1.
        max_rate: f64,
    },
}

impl LawConfig {
    /// The law's α (its slope at zero force), 1/(N·s).
    pub fn alpha(&self) -> f64 {
        match *self {
            LawConfig::Linear { alpha }
            | LawConfig::Deadband { alpha, .. }
            | LawConfig::Saturating { alpha, .. } => alpha,
        }
    }

    /// The same law with α replaced.
    pub fn with_alpha(mut self, value: f64) -> Self {
        match &mut self {
            LawConfig::Linear { alpha }
            | LawConfig::Deadband { alpha, .. }
            | LawConfig::Saturating { alpha, .. } => *alpha = value,
        }
        self
    }

    /// The law, with its parameters checked.
    pub fn build(&self) -> Result<Box<dyn DelayLaw>, LawError> {
        Ok(match *self {
            LawConfig::Linear { alpha } => Box::new(Linear::new(alpha)?),
            LawConfig::Deadband { alpha, threshold } => Box::new(Deadband::new(alpha, threshold)?),
            LawConfig::Saturating { alpha, max_rate } => {
                Box::new(Saturating::new(alpha, max_rate)?)
            }
        })
    }
}

/// A law that breaks the DRC requirements.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LawError {
    /// A parameter is negative, zero where it must be positive, or not finite.
    #[error("delay law parameter {name} = {value} is invalid: {reason}")]
    Parameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The requirement.
        reason: &'static str,
    },
    /// `c(0) ≠ 0`: the path would be delayed without contact.
    #[error("delay law has c(0) = {0}, but a law must be zero at zero force")]
    NonzeroAtZero(f64),
    /// `c(F) < 0` somewhere.
    #[error("delay law is negative: c({force}) = {rate}")]
    Negative {
        /// Where.
        force: f64,
        /// The value.
        rate: f64,
    },
    /// `c` decreases somewhere.
    #[error("delay law decreases between F = {from} N and F = {to} N")]
    Decreasing {
        /// Lower force.
        from: f64,
        /// Higher force.
        to: f64,
    },
}

fn positive_finite(name: &'static str, value: f64, allow_zero: bool) -> Result<(), LawError> {
    if !value.is_finite() || value < 0.0 || (!allow_zero && value == 0.0) {
        return Err(LawError::Parameter {
            name,
            value,
            reason: if allow_zero {
                "must be finite and non-negative"
            } else {
                "must be finite and positive"
            },
        });
    }
    Ok(())
}

/// The paper's law (eq. 4): `c(F) = α F`. Steady force `1/α`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    /// α, 1/(N·s).
    pub alpha: f64,
}

impl Linear {
    /// `c(F) = αF` with `α ≥ 0` (α = 0 disables the delay).
    pub fn new(alpha: f64) -> Result<Self, LawError> {
        positive_finite("alpha", alpha, true)?;
        Ok(Self { alpha })
    }
}

impl DelayLaw for Linear {
    #[inline]
    fn rate(&self, force: f64) -> f64 {
        self.alpha * force.max(0.0)
    }
    fn slope(&self, force: f64) -> f64 {
        if force >= 0.0 {
            self.alpha
        } else {
            0.0
        }
    }
    fn equilibrium_force(&self, total_rate: f64) -> Option<f64> {
        (self.alpha > 0.0 && total_rate >= 0.0).then(|| total_rate / self.alpha)
    }
}

/// `c(F) = α · max(0, F − F₀)`: forces up to the threshold `F₀` do not delay
/// the path (light touches, sensor noise). Steady force `F₀ + 1/α`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deadband {
    /// α, 1/(N·s).
    pub alpha: f64,
    /// Threshold `F₀`, N.
    pub threshold: f64,
}

impl Deadband {
    /// A dead-band law; `α ≥ 0`, `F₀ ≥ 0`.
    pub fn new(alpha: f64, threshold: f64) -> Result<Self, LawError> {
        positive_finite("alpha", alpha, true)?;
        positive_finite("threshold", threshold, true)?;
        Ok(Self { alpha, threshold })
    }
}

impl DelayLaw for Deadband {
    #[inline]
    fn rate(&self, force: f64) -> f64 {
        self.alpha * (force - self.threshold).max(0.0)
    }
    fn slope(&self, force: f64) -> f64 {
        if force > self.threshold {
            self.alpha
        } else {
            0.0
        }
    }
    fn equilibrium_force(&self, total_rate: f64) -> Option<f64> {
        (self.alpha > 0.0 && total_rate >= 0.0).then(|| self.threshold + total_rate / self.alpha)
    }
}

/// `c(F) = r_max · tanh(α F / r_max)`: slope α at zero force, smoothly
/// saturating at `r_max`. With `r_max < 1` the path never stops (it moves at
/// least at `1 − r_max` of the planned speed); with `r_max > 1` the steady
/// force is `(r_max/α) · atanh(1/r_max)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saturating {
    /// α, 1/(N·s): the slope at zero force.
    pub alpha: f64,
    /// The largest delay rate `r_max`, dimensionless (s/s).
    pub max_rate: f64,
}

impl Saturating {
    /// A saturating law; `α ≥ 0`, `r_max > 0`.
    pub fn new(alpha: f64, max_rate: f64) -> Result<Self, LawError> {
        positive_finite("alpha", alpha, true)?;
        positive_finite("max_rate", max_rate, false)?;
        Ok(Self { alpha, max_rate })
    }
}

impl DelayLaw for Saturating {
    #[inline]
    fn rate(&self, force: f64) -> f64 {
        self.max_rate * (self.alpha * force.max(0.0) / self.max_rate).tanh()
    }
    fn slope(&self, force: f64) -> f64 {
        if force < 0.0 {
            return 0.0;
        }
        let th = (self.alpha * force / self.max_rate).tanh();
        self.alpha * (1.0 - th * th)
    }
    fn equilibrium_force(&self, total_rate: f64) -> Option<f64> {
        (self.alpha > 0.0 && total_rate >= 0.0 && total_rate < self.max_rate)
            .then(|| self.max_rate / self.alpha * (total_rate / self.max_rate).atanh())
    }
}

/// Checks the DRC requirements on any law: `c(0) = 0`, `c ≥ 0` and
/// non-decreasing, on a grid of forces from 0 to `max_force` N (and at
/// negative readings). Call it once when a law is configured.
pub fn check_law(law: &dyn DelayLaw, max_force: f64) -> Result<(), LawError> {
    let c0 = law.rate(0.0);
    if c0 != 0.0 {
        return Err(LawError::NonzeroAtZero(c0));
    }
    let n = 1000;
    let mut prev = (0.0, c0);
    for k in 1..=n {
        let f = max_force * k as f64 / n as f64;
        let c = law.rate(f);
        if c.is_nan() || c < 0.0 {
            return Err(LawError::Negative { force: f, rate: c });
        }
        if c < prev.1 {
            return Err(LawError::Decreasing {
                from: prev.0,
                to: f,
            });
        }
        prev = (f, c);
    }
    let neg = law.rate(-1.0);
    if neg.is_nan() || neg < 0.0 {
        return Err(LawError::Negative {
            force: -1.0,
            rate: neg,
        });
    }
    Ok(())
}
