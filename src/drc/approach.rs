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
//! * **No contact**: without a force of [`TOUCH_FRACTION`] of the budget
//!   on the approach's contact by the band's end, the watchdog holds the
//!   path with the reason `no_contact` (the surface is farther than the
//!   plan allows).
//! * **The speed**: `v = a F_budget / √(k_bound m)`, with `m = 1 / (nᵀ J M⁻¹ Jᵀ n)`
//!   at the planned contact point and pose (IK along the path), `n` the
//!   planned surface's normal, `k_bound` the stated stiffness bound,
//!   `F_budget` the contact's force limit (its law's force at rate 1, 1/α
//!   for `c(F) = αF`) and `a` the `impact` ratio (1.3 by default): the
//!   impact alone at most `a` times the limit on the hardest surface
//!   allowed, less on softer ones (`√(k/k_bound)`).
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
//! The first force of [`TOUCH_FRACTION`] of the budget on the approach's
//! contact (the DRC builder's `approach(plan, contact)`; with a wrist
//! sensor, the sensed force) marks the touch: a force on another contact
//! first, such as a hole's wall grazed on the way to its bottom, does not
//! end the band. From then:
//!
//! * the plan's clock returns to its speed over `ramp` s (the passes start
//!   on time after a surface met early or late);
//! * the delayed path variable's factor becomes
//!   `max(r, min(1, G_k / (c′ |g′(l)|)))`, with `c′` the law's slope at the
//!   budget (α for `c = αF`): the reference then moves into the surface at
//!   most `G_k` m/s per newton of force error.
//!
//! `G_k` makes the force loop's rate the `force_loop_rate` setting on every
//! surface and for every inner loop. A reference step moves the force by
//! the series stiffness `(1/K + 1/k)⁻¹` of the inner loop's stiffness
//! along the normal `K` (`m kp` for the OSC, 3805 N/m on the bundled UR5e;
//! [`InnerLoopConfig::normal_stiffness`]) and the surface's `k`, so
//! `G_k = rate · (1/K + 1/k)`. `k` is estimated from the link side
//! ([`ApproachPlan::stiffness_estimate`]): the force's rise over the tool's
//! travel into the surface since the touch, trusted once the travel is over
//! [`ESTIMATE_DEPTH`] and otherwise the bound, so that a stiff or unknown
//! surface gets the slow loop. Without `K` (a position stream's servo) the
//! servo counts as infinitely stiff. The factor never exceeds 1: the
//! regulated loop is never faster than the paper's, whose rate `K α v` is
//! 38 s⁻¹ at 5 cm/s and 1/α = 5 N on the UR5e, and bounces on 10⁶–3·10⁶
//! N/m.
//!
//! The rate, 9 s⁻¹, was set on issue 21's grid (`examples/polish_grid`)
//! with the bundled OSC gains, where it was first a fixed gain of 2.25
//! mm/(N·s) (8.55 s⁻¹ there): at 2.0 mm/(N·s) the 20 N corners on μ = 0.6
//! reach 1.33/α; from 8.5 to 9.5 s⁻¹ they sit at 1.299–1.301/α. A fixed gain
//! did not carry over to other gains: at `kp` = 6400 s⁻² (K four times the
//! bundled) it made the loop 34 s⁻¹ and a 10⁶ N/m table bounced (12 % out
//! of contact), at 400 s⁻² 2.1 s⁻¹ and the pass means were 4.5 % low.
//!
//! [`InnerLoopConfig::normal_stiffness`]: crate::control::InnerLoopConfig::normal_stiffness
//!
//! # The rate filter (`drc.rate_filter = "auto"`)
//!
//! The rate filter (a first-order low-pass on the laws' path rate where it
//! enters the reference velocity) keeps the force's fast part out of the
//! reference: without it, a contact that answers within a tick (MuJoCo's
//! constraint, a rigid part) chatters. But its lag also enters the loop of
//! the contact's own mode: at 10⁶ N/m the bundled dome's 82 Hz tool-tilt
//! mode has ζ = −0.04 under the 20 Hz filter and is stable without a
//! filter or under 5 Hz (`delayref stability`, sampled). `"auto"` puts the
//! cut-off at [`AUTO_RATE_FILTER_FACTOR`] (3) times the regulated force
//! loop's rate ([`ApproachPlan::force_loop_rate`], 9 s⁻¹ by default),
//! 4.3 Hz: the filter then adds at most 18° of lag at the
//! force loop's crossover, and cuts a mode at 50 Hz or more by 10× or more
//! whatever the surface.
//!
//! [`InnerLoopConfig::normal_stiffness`]: crate::control::InnerLoopConfig::normal_stiffness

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
    /// Once in touch, the force loop's rate, s⁻¹ (default 9; module
    /// docs): the reference moves into the surface at most
    /// `rate · (1/K + 1/k)` m/s per newton of force error.
    pub force_loop_rate: f64,
    /// The impact the approach allows, as a multiple of the contact's
    /// force limit (default 1.3: the first-touch bar is 2× the limit, and
    /// the force loop's own rise after the touch adds up to 0.3×).
    pub impact: f64,
    /// Whether the force loop is regulated to `force_loop_rate` after the
    /// touch (default `true`). `false` keeps the delay law's own loop, the
    /// paper's, of rate `K α |g′|` (so α_max from `delayref stability`
    /// governs it): the approach then bounds the impact alone.
    pub regulate: bool,
}

impl Default for ApproachSettings {
    fn default() -> Self {
        Self {
            stiffness_bound: 3e6,
            surface_uncertainty: 0.005,
            ramp: 0.05,
            force_loop_rate: 9.0,
            impact: 1.3,
            regulate: true,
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
    /// The planned surface's outward normal (world).
    pub normal: [f64; 3],
    /// The inner loop's stiffness along the normal at the touch, N/m
    /// (`None`: unknown, e.g. a robot's own position servo; the regulation
    /// then keeps `G`). [`with_servo_stiffness`](Self::with_servo_stiffness).
    pub servo_stiffness: Option<f64>,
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
    #[error("the contact's law has no force limit to budget the impact by: its force at rate 1 is {0} N (a linear law needs alpha > 0)")]
    Budget(f64),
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

/// The cut-off of `drc.rate_filter = "auto"` over the regulated force
/// loop's rate (module docs, "The rate filter").
pub const AUTO_RATE_FILTER_FACTOR: f64 = 3.0;

/// The tool's travel into the surface after the touch below which the
/// stiffness estimate is not trusted, m: well above joint encoders' noise
/// at the tool (µm), and reached at 5 N on surfaces up to 2.5·10⁴ N/m.
pub const ESTIMATE_DEPTH: f64 = 2e-4;

/// The step at which the path is searched for the planned touch, s.
const SEARCH_STEP: f64 = 1e-3;

/// The most samples the search takes: a path longer than 1000 s is
/// searched at a coarser step, so that a long (or absurd) duration costs
/// bounded time.
const MAX_SEARCH_STEPS: f64 = 1e6;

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
        ("force_loop_rate", settings.force_loop_rate),
        ("impact", settings.impact),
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
    // The clearance to the planned surface every `step` of path, scanned
    // lazily (nothing stored, and it stops at the band's far end).
    let step = SEARCH_STEP.max(path.duration() / MAX_SEARCH_STEPS);
    let n = (path.duration() / step).ceil() as usize;
    let at = |k: usize| (k as f64 * step).min(path.duration());
    let clearance = |k: usize| {
        planned
            .clearance(tool, &pose_at(at(k)), 0, far)
            .map_or(far, |(d, _, _)| d)
    };
    // The last sample at least u above the surface before the touch.
    let mut start = 0.0;
    let Some(touch) = (0..=n).find(|&k| {
        let d = clearance(k);
        if d >= u {
            start = at(k);
        }
        d <= 0.0
    }) else {
        return Ok(None);
    };
    let expected = at(touch);
    // The far end half the uncertainty past it: a surface at −u still has
    // that much travel to reach the touch threshold before the hold.
    let end = (touch..=n)
        .find(|&k| clearance(k) <= -FAR_END * u)
        .map_or(path.duration(), at);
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
            speed: settings.impact * budget / (settings.stiffness_bound * effective_mass).sqrt(),
        },
        effective_mass,
        budget,
        law_slope: law.slope(budget),
        touch_threshold: TOUCH_FRACTION * budget,
        normal: normal.into(),
        servo_stiffness: None,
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
        let ramp = self.settings.ramp;
        match since_touch {
            // Back at its speed: the path's speed is not asked for.
            Some(s) if s >= ramp => 1.0,
            None => self.band(l, speed).0,
            Some(s) => {
                let (r, _) = self.band(l, speed);
                r + (1.0 - r) * (s / ramp).clamp(0.0, 1.0)
            }
        }
    }

    /// The delayed path variable's factor at `l`: the band's, and once
    /// touched at least `min(1, G_k / (c′ |g′(l)|))`, `G_k` the
    /// [`regulation`](Self::regulation) at the estimated stiffness
    /// `stiffness` (N/m; module docs).
    pub fn delayed_rate(
        &self,
        l: f64,
        speed: impl FnOnce() -> f64,
        since_touch: Option<f64>,
        stiffness: f64,
    ) -> f64 {
        let mut v = f64::NAN;
        let (r, windowed) = self.band(l, || {
            v = speed();
            v
        });
        if since_touch.is_none() || !windowed {
            return r;
        }
        if !self.settings.regulate {
            // The law's own loop: the band's hold ends at the touch.
            return 1.0;
        }
        let regulated = if self.law_slope * v > 0.0 {
            (self.regulation(stiffness) / (self.law_slope * v)).min(1.0)
        } else {
            1.0
        };
        r.max(regulated)
    }

    /// The regulation's gain at a surface of stiffness `k` (N/m), m/(N·s):
    /// `rate · (1/K + 1/k)`, the series compliance of the servo `K` and the
    /// surface, so that the force loop's rate is `rate` on every surface;
    /// `k` at most the bound, and `K` infinite (the stiffest servo: the
    /// slowest gain) when unknown.
    pub fn regulation(&self, k: f64) -> f64 {
        let bound = self.settings.stiffness_bound;
        let k = if k > 0.0 { k.min(bound) } else { bound };
        let servo = self.servo_stiffness.map_or(0.0, |servo| 1.0 / servo);
        self.settings.force_loop_rate * (servo + 1.0 / k)
    }

    /// The surface's stiffness as the link side sees it since the touch:
    /// `(F − F_touch) / d`, `d` the tool's travel into the planned surface
    /// (along −normal) since the touch, once `d` is over [`ESTIMATE_DEPTH`]
    /// and the force has grown; the stiffness bound until then and at most
    /// (the regulation is then the slowest).
    pub fn stiffness_estimate(
        &self,
        touch: &super::safety::Touch,
        tool_position: &Vector3<f64>,
        force: f64,
    ) -> f64 {
        let bound = self.settings.stiffness_bound;
        let n = Vector3::from(self.normal);
        let depth = n.dot(&(touch.tool_position - tool_position));
        let rise = force - touch.force;
        if depth > ESTIMATE_DEPTH && rise > 0.0 {
            (rise / depth).min(bound)
        } else {
            bound
        }
    }

    /// The regulated force loop's rate after the touch, s⁻¹ (the
    /// `force_loop_rate` setting, the same on every surface; module docs);
    /// `None` without the servo stiffness `K`, where the regulation assumes
    /// an infinitely stiff servo and the rate is lower, and where the loop
    /// is not regulated ([`ApproachSettings::regulate`]).
    pub fn force_loop_rate(&self) -> Option<f64> {
        self.servo_stiffness?;
        if !self.settings.regulate {
            return None;
        }
        Some(self.settings.force_loop_rate)
    }

    /// The rate filter's cut-off that `drc.rate_filter = "auto"` chooses,
    /// Hz: [`AUTO_RATE_FILTER_FACTOR`] times the
    /// [`force_loop_rate`](Self::force_loop_rate) (module docs, "The rate
    /// filter"); `None` without the servo stiffness or the regulation.
    pub fn auto_rate_filter(&self) -> Option<f64> {
        Some(AUTO_RATE_FILTER_FACTOR * self.force_loop_rate()? / (2.0 * std::f64::consts::PI))
    }

    /// The plan with the inner loop's stiffness along the normal, N/m
    /// ([`servo_stiffness`](Self::servo_stiffness)); a non-finite or
    /// non-positive value leaves it unknown.
    pub fn with_servo_stiffness(mut self, k: f64) -> Self {
        self.servo_stiffness = (k.is_finite() && k > 0.0).then_some(k);
        self
    }
}

/// Quintic smoothstep on [0, 1].
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

/// The approach's slowdown as a DRC stage: the plan, and the contact
/// whose force marks the touch. It keeps no state of its own: the plan's
/// own clock is the hold clock's (`t − t₀ − H`).
#[derive(Clone, Debug)]
pub(super) struct Approach {
    pub(super) plan: ApproachPlan,
    pub(super) contact: usize,
}

/// What the approach reads in a tick.
pub(super) struct ApproachTick<'a> {
    /// The controller's time, s.
    pub(super) t: f64,
    /// The plan's own clock `t − t₀ − H`, s.
    pub(super) on_time: f64,
    /// The delayed path variable `l`, s, and the path's point there.
    pub(super) at: (f64, &'a crate::path::PathPoint),
    /// The touch, once the watchdog has seen it.
    pub(super) touched: Option<super::safety::Touch>,
    /// The tool's position the inner loop computed last, m (world).
    pub(super) tool_position: Vector3<f64>,
    /// The touch force this tick, N.
    pub(super) touch_force: f64,
}

impl Approach {
    /// The factors of the plan's own clock and of the delayed path
    /// variable, `(slow_on, slow)`. The path's point at the plan's own clock
    /// is sampled only when the band needs its speed, and then kept in
    /// `on_time_point` for the reference.
    pub(super) fn factors(
        &self,
        tick: &ApproachTick,
        path: &dyn crate::path::Path,
        on_time_point: &mut Option<crate::path::PathPoint>,
    ) -> (f64, f64) {
        let a = &self.plan;
        let (l, g) = tick.at;
        let since = tick.touched.map(|m| tick.t - m.t);
        // The link side's stiffness since the touch, from the last tick's
        // tool position (the inner loop computes this one's).
        let k = tick.touched.map_or(a.settings.stiffness_bound, |m| {
            a.stiffness_estimate(&m, &tick.tool_position, tick.touch_force)
        });
        let on_time = tick.on_time;
        let on_rate = a.on_time_rate(
            on_time,
            || {
                let p = path.sample(on_time);
                *on_time_point = Some(p);
                p.velocity.norm()
            },
            since,
        );
        (on_rate, a.delayed_rate(l, || g.velocity.norm(), since, k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drc::Touch;

    fn plan(servo: Option<f64>) -> ApproachPlan {
        ApproachPlan {
            expected: 1.0,
            cap: SpeedCap {
                start: 0.9,
                end: 1.2,
                speed: 0.002,
            },
            effective_mass: 2.0,
            budget: 10.0,
            law_slope: 0.1,
            touch_threshold: 1.0,
            normal: [0.0, 0.0, 1.0],
            servo_stiffness: servo,
            settings: ApproachSettings::default(),
        }
    }

    #[test]
    fn the_regulated_loop_has_one_rate_on_every_surface() {
        // The force loop's rate is G_k over the series compliance 1/K + 1/k
        // (a reference step δ moves the force by δ/(1/K + 1/k)).
        let p = plan(Some(4000.0));
        let rate = |k: f64| p.regulation(k) / (1.0 / 4000.0 + 1.0 / k);
        for k in [1e3, 1e4, 1e5, 1e6, 3e6] {
            assert!((rate(k) / 9.0 - 1.0).abs() < 1e-12, "{k}");
        }
        assert_eq!(p.force_loop_rate(), Some(9.0));
        // Above the bound, or no estimate: the bound's gain.
        assert_eq!(p.regulation(1e7), p.regulation(3e6));
        assert_eq!(p.regulation(0.0), p.regulation(3e6));
        // Without K the servo counts as infinitely stiff: the slowest gain.
        assert!((plan(None).regulation(1e3) - 9.0 / 1e3).abs() < 1e-15);
        assert!(plan(None).regulation(1e3) < p.regulation(1e3));
        assert_eq!(plan(None).force_loop_rate(), None);
        assert_eq!(plan(None).auto_rate_filter(), None);
        let fc = p.auto_rate_filter().unwrap();
        assert!((fc * 2.0 * std::f64::consts::PI / 9.0 - 3.0).abs() < 1e-12);
    }

    #[test]
    fn unregulated_the_band_holds_until_the_touch_and_then_the_law_runs_alone() {
        let p = ApproachPlan {
            settings: ApproachSettings {
                regulate: false,
                ..Default::default()
            },
            ..plan(Some(4000.0))
        };
        // In the band at 5 cm/s of path speed the cap's share: 0.002/0.05.
        let speed = || 0.05;
        let before = p.delayed_rate(1.05, speed, None, 3e6);
        assert!((before - 0.04).abs() < 1e-12, "{before}");
        // Touched: the law's own rate (factor 1), where the regulated plan
        // slows it to rate · (1/K + 1/k) / (c′ |g′|).
        assert_eq!(p.delayed_rate(1.05, speed, Some(0.0), 3e6), 1.0);
        let regulated = plan(Some(4000.0)).delayed_rate(1.05, speed, Some(0.0), 3e6);
        let expected = 9.0 * (1.0 / 4000.0 + 1.0 / 3e6) / (0.1 * 0.05);
        assert!((regulated - expected).abs() < 1e-12, "{regulated}");
        assert_eq!(p.force_loop_rate(), None);
        assert_eq!(p.auto_rate_filter(), None);
    }

    #[test]
    fn the_stiffness_is_the_force_rise_over_the_travel_once_it_is_measurable() {
        let p = plan(Some(4000.0));
        let touch = Touch {
            t: 0.0,
            tool_position: Vector3::new(0.1, 0.2, 0.5),
            force: 1.0,
        };
        // 4 mm into the surface (along −normal), 4 N more: 1000 N/m, the
        // sideways motion not counted.
        let at = Vector3::new(0.13, 0.2, 0.496);
        assert!((p.stiffness_estimate(&touch, &at, 5.0) - 1000.0).abs() < 1e-9);
        // Below ESTIMATE_DEPTH, away from the surface, or no rise: the bound.
        let shallow = Vector3::new(0.1, 0.2, 0.5 - 0.5 * ESTIMATE_DEPTH);
        assert_eq!(p.stiffness_estimate(&touch, &shallow, 5.0), 3e6);
        let out = Vector3::new(0.1, 0.2, 0.51);
        assert_eq!(p.stiffness_estimate(&touch, &out, 5.0), 3e6);
        assert_eq!(p.stiffness_estimate(&touch, &at, 0.5), 3e6);
        // Never above the bound.
        let stiff = Vector3::new(0.1, 0.2, 0.5 - 2.0 * ESTIMATE_DEPTH);
        assert_eq!(p.stiffness_estimate(&touch, &stiff, 1e6), 3e6);
    }
}
