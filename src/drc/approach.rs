//! The approach to an expected contact, slowed so that the impact stays
//! within a force budget whatever the surface's stiffness up to a bound.
//!
//! # Why
//!
//! A tool that meets a surface at speed `v` is stopped by the contact's
//! spring before any 1 ms control tick can react: the impact peaks at
//! about `v √(k m)`, with `m` the arm's effective mass along the normal
//! (87 N at 5 cm/s, 10⁶ N/m and 3 kg). The only remedy within the
//! controller's reach is to arrive slowly.
//!
//! # What it computes ([`plan`])
//!
//! * **Where the plan expects the contact**: along the path, the first
//!   time `l_c` the tool's shapes at the reference pose touch the planned
//!   surface (a surface the plan defines, e.g. a raster's plane, not the
//!   environment as it really is, which the controller does not know).
//! * **The band**: the stretch of the path over which the tool's
//!   clearance to the planned surface is from `+u` to `−1.5 u`
//!   (`u = surface_uncertainty`): where the real surface may be, and half
//!   `u` more for a surface at `−u` to build the touch force.
//! * **No contact**: without a law's force of [`TOUCH_FRACTION`] of the
//!   budget by the band's end, the watchdog holds the path with the reason
//!   `no_contact` (the surface is farther than the plan allows).
//! * **The speed**: `v = F_budget / √(k_bound m)`, with `m = 1 / (nᵀ J M⁻¹ Jᵀ n)`
//!   at the planned contact point and pose (IK along the path), `n` the
//!   planned surface's normal, `k_bound` the stated stiffness bound and
//!   `F_budget` the contact's force limit (its law's force at rate 1, 1/α
//!   for `c(F) = αF`): the impact alone at most the limit.
//!
//! # How the controller slows it ([`ApproachPlan::on_time_rate`], [`ApproachPlan::delayed_rate`])
//!
//! Over the band the DRC holds the path in part, on its two clocks: the
//! plan's own (the on-time path variable `t − H − t₀`, which carries the
//! passes in the directional modes) and the delayed path variable `l`
//! (which carries the motion into the surface). Each advances at
//! `r = 1 − w (1 − min(1, v / |g′|))` times its usual rate, `w` the band's
//! window (1 on it, a quintic smoothstep over `ramp` s of path either
//! side); the shares go into the held time `H` and the delay as a
//! watchdog hold's do.
//!
//! The first law force of [`TOUCH_FRACTION`] of the budget marks the
//! touch. From then:
//!
//! * the plan's clock returns to its speed over `ramp` s (the passes start
//!   on time after a surface met early or late);
//! * the delayed path variable's factor becomes
//!   `max(r, min(1, G / (c′ |g′(l)|)))`, with `c′` the law's slope at the
//!   budget (α for `c = αF`) and `G` the `regulation_gain`: the reference
//!   then moves into the surface at most `G` m/s per newton of force
//!   error. With the arm's servo stiffness `K` along the normal (Λ kp,
//!   about 4800 N/m for the bundled UR5e's OSC), `K G` is the force
//!   loop's rate: 11 s⁻¹ at the default `G` = 2.25 mm/(N·s), where the
//!   plan's own speed (5 cm/s at 1/α = 5 N: `K α v` = 48 s⁻¹) bounces on
//!   10⁶–3·10⁶ N/m.
//!
//! `G` was set on issue 21's grid (`examples/polish_grid`): at 2.5
//! mm/(N·s) the 10⁶ N/m, μ = 0.6, 5 N cells hop (2.1/α, 0.9 % out of
//! contact), at 2.0 the 20 N corners on μ = 0.6 reach 1.33/α and the
//! 10³ N/m passes are 3 % low; 2.25 meets both bars on every cell (the
//! corners at 1.2994/α against 1.3: no margin).

use nalgebra::{DMatrix, Vector3};

use crate::contact::ContactModel;
use crate::control::{inverse_kinematics, IkOptions};
use crate::model::{FrameId, Model};
use crate::path::Path;
use crate::spatial::Se3;
use crate::Data;

/// A stretch `[start, end]` of the path's time where the tool's speed is
/// at most `speed` (m/s).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SpeedCap {
    /// Start, s of path.
    pub start: f64,
    /// End, s of path.
    pub end: f64,
    /// The largest speed of the tool frame's origin, m/s.
    pub speed: f64,
}

/// How the approach is bounded (scenario table `[drc.approach]`).
/// `Default` is the one source of the defaults.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ApproachSettings {
    /// The hardest surface the cell may meet, N/m (default 3·10⁶: steel
    /// on a rigid tool mount, the top of the range `docs/validation.md`
    /// covers).
    pub stiffness_bound: f64,
    /// How far the real surface may be from the planned one, either way,
    /// m (default 5 mm).
    pub surface_uncertainty: f64,
    /// The slow stretch's ramps in and out, s of the path (default 0.05).
    pub ramp: f64,
    /// Once in touch, how fast the reference may move into the surface per
    /// newton of force error, m/(N·s) (default 0.00225; module docs).
    pub regulation_gain: f64,
}

impl Default for ApproachSettings {
    fn default() -> Self {
        Self {
            stiffness_bound: 3e6,
            surface_uncertainty: 0.005,
            ramp: 0.05,
            regulation_gain: 0.00225,
        }
    }
}

/// The approach [`plan`] chose; the DRC slows its path by it
/// ([`DrcBuilder::approach`](super::DrcBuilder::approach), module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ApproachPlan {
    /// Path time of the planned first touch, s.
    pub expected: f64,
    /// The band (path times) and its speed cap.
    pub cap: SpeedCap,
    /// The effective mass along the surface normal at the touch, kg.
    pub effective_mass: f64,
    /// The impact budget: the law's force at rate 1, N.
    pub budget: f64,
    /// The law's slope `c′` at the budget, 1/N.
    pub law_slope: f64,
    /// The force that marks the contact, N ([`TOUCH_FRACTION`] of the budget).
    pub touch_threshold: f64,
    /// The settings it used.
    pub settings: ApproachSettings,
}

/// Why an approach cannot be planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ApproachError {
    /// A setting is out of range.
    #[error("approach setting {name}: {value} must be finite and > 0")]
    Setting {
        /// Which.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The force budget is not a positive force.
    #[error("the contact's force limit {0} N must be finite and > 0")]
    Budget(f64),
    /// The contact's law does not build.
    #[error("the contact's law: {0}")]
    Law(super::LawError),
    /// The effective mass at the planned touch could not be computed.
    #[error("the effective mass at the planned touch (l = {l} s): {reason}")]
    Mass {
        /// Path time.
        l: f64,
        /// Why.
        reason: &'static str,
    },
    /// The planned surface cannot be a contact model.
    #[error("the planned surface: {0}")]
    Surface(crate::contact::ContactError),
    /// No delay law names the contact that sets the budget.
    #[error("no delay law for the contact '{0}'")]
    NoLaw(String),
    /// The inverse kinematics at the touch failed.
    #[error("no IK at the planned touch (l = {l} s): {reason}")]
    Ik {
        /// Path time.
        l: f64,
        /// Why.
        reason: String,
    },
}

/// The band's far end, in surface uncertainties past the planned surface.
pub const FAR_END: f64 = 1.5;

/// The share of the force limit at which a contact counts as made.
pub const TOUCH_FRACTION: f64 = 0.1;

/// The step at which the path is searched for the planned touch, s.
const SEARCH_STEP: f64 = 1e-3;

/// The approach to the first contact of `path` (the tool frame `tool` of
/// `model` at the reference pose) with object 0 of `planned` (the planned
/// surface), or `None` when the path never touches it. `law` is the
/// contact's delay law: its force at rate 1 is the impact's budget.
pub fn plan(
    model: &Model,
    tool: FrameId,
    q0: &[f64],
    path: &dyn Path,
    planned: &ContactModel,
    law: &dyn super::DelayLaw,
    settings: &ApproachSettings,
) -> Result<Option<ApproachPlan>, ApproachError> {
    for (name, value) in [
        ("stiffness_bound", settings.stiffness_bound),
        ("surface_uncertainty", settings.surface_uncertainty),
        ("regulation_gain", settings.regulation_gain),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(ApproachError::Setting { name, value });
        }
    }
    if !(settings.ramp.is_finite() && settings.ramp >= 0.0) {
        return Err(ApproachError::Setting {
            name: "ramp",
            value: settings.ramp,
        });
    }
    let budget = law.equilibrium_force(1.0).unwrap_or(f64::NAN);
    if !(budget.is_finite() && budget > 0.0) {
        return Err(ApproachError::Budget(budget));
    }
    let u = settings.surface_uncertainty;
    let far = 10.0;
    let pose_at = |l: f64| {
        let g = path.sample(l);
        Se3::new(g.rotation, g.position)
    };
    // The clearance to the planned surface every SEARCH_STEP of path.
    let n = (path.duration() / SEARCH_STEP).ceil() as usize;
    let at = |k: usize| (k as f64 * SEARCH_STEP).min(path.duration());
    let clearance: Vec<f64> = (0..=n)
        .map(|k| {
            planned
                .clearance(tool, &pose_at(at(k)), 0, far)
                .map_or(far, |(d, _, _)| d)
        })
        .collect();
    let Some(touch) = clearance.iter().position(|d| *d <= 0.0) else {
        return Ok(None);
    };
    let expected = at(touch);
    let start = clearance[..touch]
        .iter()
        .rposition(|d| *d >= u)
        .map_or(0.0, at);
    // The far end half the uncertainty past it: a surface at −u still has
    // that much travel to reach the touch threshold before the hold.
    let end = clearance[touch..]
        .iter()
        .position(|d| *d <= -FAR_END * u)
        .map_or(path.duration(), |k| at(touch + k));
    let pose = pose_at(expected);
    let mass_error = |reason| ApproachError::Mass {
        l: expected,
        reason,
    };
    let (_, normal, point) = planned
        .clearance(tool, &pose, 0, far)
        .ok_or_else(|| mass_error("no contact point"))?;
    let q = ik_along(model, tool, q0, path, expected)?;
    let effective_mass = effective_mass(
        model,
        tool,
        &q,
        &pose.inverse_transform_point(&point),
        &normal,
    )
    .ok_or_else(|| mass_error("the mass matrix is not positive definite there"))?;
    Ok(Some(ApproachPlan {
        expected,
        cap: SpeedCap {
            start,
            end,
            speed: budget / (settings.stiffness_bound * effective_mass).sqrt(),
        },
        effective_mass,
        budget,
        law_slope: law.slope(budget),
        touch_threshold: TOUCH_FRACTION * budget,
        settings: *settings,
    }))
}

/// The joint positions at path time `l`: IK walked along the path from
/// `q0` in 20 steps, each seeded with the last.
fn ik_along(
    model: &Model,
    tool: FrameId,
    q0: &[f64],
    path: &dyn Path,
    l: f64,
) -> Result<Vec<f64>, ApproachError> {
    let mut data = Data::new(model);
    let mut q = q0.to_vec();
    let opts = IkOptions {
        orientation_weight: 1.0,
        tolerance: 1e-9,
        max_iter: 300,
    };
    for k in 1..=20 {
        let g = path.sample(l * k as f64 / 20.0);
        let sol = inverse_kinematics(
            model,
            &mut data,
            tool,
            &Se3::new(g.rotation, g.position),
            &q,
            &opts,
        )
        .map_err(|e| ApproachError::Ik {
            l,
            reason: e.to_string(),
        })?;
        q = sol.q;
    }
    Ok(q)
}

/// `1 / (nᵀ J M⁻¹ Jᵀ n)` for the point `point` of frame `tool` (frame
/// coordinates), `J` its translational Jacobian (world-aligned); `None`
/// when `M` is not positive definite or `n` is not reached.
fn effective_mass(
    model: &Model,
    tool: FrameId,
    q: &[f64],
    point: &Vector3<f64>,
    n: &Vector3<f64>,
) -> Option<f64> {
    let mut data = Data::new(model);
    let m = crate::dynamics::crba(model, &mut data, q).ok()?.clone();
    crate::dynamics::forward_kinematics(model, &mut data, q).ok()?;
    let mut j = nalgebra::Matrix6xX::zeros(model.nv());
    crate::dynamics::point_jacobian(model, &data, tool, point, &mut j).ok()?;
    let jn: nalgebra::DVector<f64> = j.fixed_rows::<3>(0).transpose() * n;
    let inverse = jn.dot(&DMatrix::cholesky(m)?.solve(&jn));
    (inverse.is_finite() && inverse > 0.0).then(|| 1.0 / inverse)
}

impl ApproachPlan {
    /// The band's window at path time `l`: 1 on the band, a quintic
    /// smoothstep to 0 over `ramp` s of path either side.
    fn window(&self, l: f64) -> f64 {
        let ramp = self.settings.ramp;
        let outside = if l < self.cap.start {
            self.cap.start - l
        } else if l > self.cap.end {
            l - self.cap.end
        } else {
            return 1.0;
        };
        if ramp > 0.0 {
            smoothstep(1.0 - outside / ramp)
        } else {
            0.0
        }
    }

    /// The band's factor `1 − w (1 − min(1, v / |g′|))` at path time `l`,
    /// and whether `l` is in the window at all; `speed` gives `|g′(l)|`
    /// (m/s), asked for only there.
    fn band(&self, l: f64, speed: impl FnOnce() -> f64) -> (f64, bool) {
        let w = self.window(l);
        if w == 0.0 {
            return (1.0, false);
        }
        let speed = speed();
        let cap = if speed > self.cap.speed {
            self.cap.speed / speed
        } else {
            1.0
        };
        (1.0 - w * (1.0 - cap), true)
    }

    /// The plan's clock's factor at on-time path time `l`, `since_touch` s
    /// after the touch (`None`: not yet).
    pub fn on_time_rate(
        &self,
        l: f64,
        speed: impl FnOnce() -> f64,
        since_touch: Option<f64>,
    ) -> f64 {
        let (r, _) = self.band(l, speed);
        let ramp = self.settings.ramp;
        match since_touch {
            None => r,
            Some(_) if ramp <= 0.0 => 1.0,
            Some(s) => r + (1.0 - r) * (s / ramp).clamp(0.0, 1.0),
        }
    }

    /// The delayed path variable's factor at `l`: the band's, and once
    /// touched at least `min(1, G / (c′ |g′(l)|))` (module docs).
    pub fn delayed_rate(
        &self,
        l: f64,
        speed: impl FnOnce() -> f64,
        since_touch: Option<f64>,
    ) -> f64 {
        let mut v = f64::NAN;
        let (r, windowed) = self.band(l, || {
            v = speed();
            v
        });
        if since_touch.is_none() || !windowed {
            return r;
        }
        let regulated = if self.law_slope * v > 0.0 {
            (self.settings.regulation_gain / (self.law_slope * v)).min(1.0)
        } else {
            1.0
        };
        r.max(regulated)
    }
}

/// Quintic smoothstep on [0, 1].
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}
