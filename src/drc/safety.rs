//! The DRC's safety layer: the [`Watchdog`] that holds the path, and the
//! torque-rate limit on its command.

use nalgebra::DVector;

/// When the watchdog holds the path. Each trigger is off (`None`) by
/// default: a simulation with a perfect sensor needs none, and a cell sets
/// the ones its hardware calls for. The scenario file's `[drc.watchdog]`
/// reads this type itself (without `no_contact`, which the approach sets).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct WatchdogSettings {
    /// The force signal is stale: the sensor's latest reading is older than
    /// this, s (or there is no reading at all), with a force sensor.
    pub stale_after: Option<f64>,
    /// The sensor saturates: a raw force component reaches this, N (the
    /// sensor's range).
    pub sensor_range: Option<f64>,
    /// The normal force exceeds this hard limit, N (any contact).
    pub force_limit: Option<f64>,
    /// An unexpected contact pushes more than this, N: a contact on a link
    /// that carries no delay law (with `robot.contact_links = "all"`, a
    /// forearm on a fixture; [`DrcBuilder::unexpected_contacts`]).
    ///
    /// [`DrcBuilder::unexpected_contacts`]: super::DrcBuilder::unexpected_contacts
    pub unexpected_contact: Option<f64>,
    /// The inner loop's IK residual exceeds this (m + rad).
    pub ik_residual: Option<f64>,
    /// A jam: the path stalled by force, with no progress ([`StallSettings`]).
    pub stall: Option<StallSettings>,
    /// The surface did not come: no contact force reached the threshold
    /// before the path reached the end of the approach's band
    /// ([`NoContactSettings`], set by [`crate::drc::approach`]).
    #[serde(skip)]
    pub no_contact: Option<NoContactSettings>,
}

/// The no-contact trigger: the path variable reached `band_end` before
/// any contact's normal force reached `threshold`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoContactSettings {
    /// The end of the slowed approach band, path time (s, of the path the
    /// controller runs).
    pub band_end: f64,
    /// The force that marks the contact, N.
    pub threshold: f64,
}

/// The jam trigger: for `window` seconds the contacts have stalled the
/// path (its rate `l̇` at most [`STALLED_RATE`], before the plan is done),
/// their laws' force is at least `force`, and the tool has moved less than
/// `distance` from where the stall began. A tool that moves further starts
/// the window again: in the directional modes the delayed part stalls by
/// design while the on-time part carries the tool on, which is progress.
///
/// `force` has no default (it is the task's: above the force that seats a
/// peg, so that seating is not a jam); `Default` gives `window` = 1 s and
/// `distance` = 0.5 mm, a fifth of a typical chamfer, with `force` = 0
/// (which the watchdog's check refuses: a file that leaves `force` out is
/// told so by `drc.watchdog.stall.force`).
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct StallSettings {
    /// How long the stall must last, s.
    pub window: f64,
    /// Least force of the laws' contacts, N.
    pub force: f64,
    /// Least motion of the tool that counts as progress, m.
    pub distance: f64,
}

impl Default for StallSettings {
    fn default() -> Self {
        Self {
            window: 1.0,
            force: 0.0,
            distance: 5e-4,
        }
    }
}

/// The path rate at or below which the path counts as stalled (5 % of the
/// plan's).
pub const STALLED_RATE: f64 = 0.05;

/// Why the watchdog holds the path.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "trigger", rename_all = "snake_case")]
pub enum HoldReason {
    /// The force signal's latest reading is `age` s old (∞: none yet).
    StaleForce {
        /// s.
        age: f64,
    },
    /// A measured joint torque that the force estimate reads is not finite
    /// (a NaN from a driver, a dropped field).
    BadTorque {
        /// The joint, velocity order.
        joint: usize,
        /// The reading.
        value: f64,
    },
    /// A raw sensor force component reached the range.
    SensorSaturated {
        /// 0, 1, 2 for x, y, z of the sensor frame.
        axis: usize,
        /// The reading, N.
        value: f64,
    },
    /// A normal force above the hard limit.
    ForceLimit {
        /// Contact index.
        contact: usize,
        /// N.
        force: f64,
    },
    /// An unexpected contact (on a link with no delay law) pushing above
    /// [`WatchdogSettings::unexpected_contact`].
    UnexpectedContact {
        /// Contact index.
        contact: usize,
        /// N.
        force: f64,
    },
    /// The inner loop's IK residual above its limit.
    IkResidual {
        /// m + rad.
        residual: f64,
    },
    /// Jammed: the path stalled by force with no progress ([`StallSettings`]).
    Jammed {
        /// How long it had stalled, s.
        duration: f64,
        /// The laws' force, N.
        force: f64,
        /// How far the tool moved meanwhile, m.
        moved: f64,
        /// The path variable where it stalled, s.
        path_variable: f64,
    },
    /// The approach reached the end of its band without a contact
    /// ([`NoContactSettings`]): the surface is farther than the plan's
    /// uncertainty.
    NoContact {
        /// The band's end, path time, s.
        band_end: f64,
    },
    /// The hole search reached its radius without finding the hole
    /// ([`SpiralSearch`](super::SpiralSearch)).
    SearchExhausted {
        /// The spiral's radius, m.
        radius: f64,
        /// The length searched along it, m.
        searched: f64,
    },
}

impl std::fmt::Display for HoldReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HoldReason::StaleForce { age } if age.is_infinite() => {
                write!(f, "no force reading has arrived")
            }
            HoldReason::StaleForce { age } => {
                write!(f, "the force signal is stale ({:.1} ms old)", age * 1e3)
            }
            HoldReason::BadTorque { joint, value } => {
                write!(f, "the measured torque of joint {joint} is {value}")
            }
            HoldReason::SensorSaturated { axis, value } => write!(
                f,
                "the force sensor saturates ({} = {value:.1} N)",
                ["fx", "fy", "fz"][*axis]
            ),
            HoldReason::ForceLimit { contact, force } => {
                write!(
                    f,
                    "contact {contact} pushes {force:.1} N, above the hard limit"
                )
            }
            HoldReason::UnexpectedContact { contact, force } => write!(
                f,
                "contact {contact}, on a link with no delay law, pushes {force:.1} N"
            ),
            HoldReason::IkResidual { residual } => {
                write!(
                    f,
                    "the IK residual is {residual:.4} (m + rad), above its limit"
                )
            }
            HoldReason::Jammed {
                duration,
                force,
                moved,
                path_variable,
            } => write!(
                f,
                "jammed: the path stalled at l = {path_variable:.3} s with {force:.1} N for {duration:.2} s while the tool moved {:.2} mm",
                moved * 1e3
            ),
            HoldReason::NoContact { band_end } => write!(
                f,
                "no contact: the approach reached the end of its band (l = {band_end:.3} s) without touching"
            ),
            HoldReason::SearchExhausted { radius, searched } => write!(
                f,
                "the hole search found nothing within {:.1} mm of the planned axis ({:.0} mm searched)",
                radius * 1e3,
                searched * 1e3
            ),
        }
    }
}

/// How many control ticks each trigger's condition held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TriggerCounts {
    /// Stale force signal.
    pub stale_force: u64,
    /// A measured joint torque not finite.
    pub bad_torque: u64,
    /// Sensor saturated.
    pub sensor_saturated: u64,
    /// Force above the hard limit.
    pub force_limit: u64,
    /// An unexpected contact pushing.
    pub unexpected_contact: u64,
    /// IK residual above its limit.
    pub ik_residual: u64,
    /// Jammed.
    pub jammed: u64,
    /// The search exhausted.
    pub search_exhausted: u64,
    /// No contact by the end of the approach.
    pub no_contact: u64,
}

/// The watchdog's state: latched once tripped, until
/// [`DrcController::reset`](super::DrcController::reset) (an operator's
/// reset on a real cell).
///
/// Holding the path: from the tick it trips, the path variable stops
/// (`l̇ = 0`: the delay grows at `Ṫ = 1`, whatever the force), and the
/// reference holds where it was, at zero velocity — in the directional mode
/// the on-time part too. The inner loop keeps tracking that still
/// reference. The update returns `Ok`: holding is the loop's defined safe
/// behaviour, reported here, not a failure.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Watchdog {
    /// The settings.
    pub settings: WatchdogSettings,
    /// The first trip: its time, s, and why.
    pub trip: Option<(f64, HoldReason)>,
    /// Ticks in which each condition held.
    pub counts: TriggerCounts,
    /// Where and when the current stall began: its time, s, the tool's
    /// position, m, and the path variable, s.
    pub stall_start: Option<(f64, nalgebra::Vector3<f64>, f64)>,
    /// When and where a law's force first reached the no-contact
    /// trigger's threshold (the contact mark; `None`: not yet).
    pub touched: Option<Touch>,
}

/// The contact mark of an approach ([`crate::drc::approach`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touch {
    /// Its time, s.
    pub t: f64,
    /// The tool frame's origin then (measured, world), m.
    pub tool_position: nalgebra::Vector3<f64>,
    /// The law force then, N.
    pub force: f64,
}

impl Watchdog {
    /// Counts a condition and latches the first trip.
    pub(super) fn raise(&mut self, t: f64, reason: HoldReason) {
        let c = &mut self.counts;
        match reason {
            HoldReason::StaleForce { .. } => c.stale_force += 1,
            HoldReason::BadTorque { .. } => c.bad_torque += 1,
            HoldReason::SensorSaturated { .. } => c.sensor_saturated += 1,
            HoldReason::ForceLimit { .. } => c.force_limit += 1,
            HoldReason::UnexpectedContact { .. } => c.unexpected_contact += 1,
            HoldReason::IkResidual { .. } => c.ik_residual += 1,
            HoldReason::Jammed { .. } => c.jammed += 1,
            HoldReason::SearchExhausted { .. } => c.search_exhausted += 1,
            HoldReason::NoContact { .. } => c.no_contact += 1,
        }
        self.trip.get_or_insert((t, reason));
    }

    /// The stale-signal reason to hold for a reading taken at `time`, at
    /// `t` (`stale_after`; none without it).
    pub(super) fn stale(&self, t: f64, time: f64) -> Option<HoldReason> {
        let age = t - time;
        let limit = self.settings.stale_after?;
        (age > limit || !age.is_finite()).then_some(HoldReason::StaleForce { age })
    }

    /// Whether the path is held.
    pub fn holding(&self) -> bool {
        self.trip.is_some()
    }

    /// Back to untripped, counts cleared.
    pub fn reset(&mut self) {
        self.trip = None;
        self.counts = TriggerCounts::default();
        self.stall_start = None;
        self.touched = None;
    }

    /// The no-contact trigger's tick: `force`, the largest measured
    /// normal force, the tool frame's origin and the path variable `l`.
    pub(super) fn watch_contact(
        &mut self,
        t: f64,
        force: f64,
        tool_position: &nalgebra::Vector3<f64>,
        l: f64,
    ) {
        let Some(s) = self.settings.no_contact else {
            return;
        };
        if self.touched.is_none() && force >= s.threshold {
            self.touched = Some(Touch {
                t,
                tool_position: *tool_position,
                force,
            });
        }
        if self.touched.is_none() && l >= s.band_end {
            self.raise(
                t,
                HoldReason::NoContact {
                    band_end: s.band_end,
                },
            );
        }
    }

    /// The jam trigger's tick at time `t`: whether the path is stalled by
    /// force now (`stalled`: `l̇ ≤` [`STALLED_RATE`], the plan not done, not
    /// held), the laws' force, the tool's position and the path variable.
    pub(super) fn watch_stall(
        &mut self,
        t: f64,
        stalled: bool,
        force: f64,
        tool: &nalgebra::Vector3<f64>,
        l: f64,
    ) {
        let Some(s) = self.settings.stall else {
            return;
        };
        if !(stalled && force >= s.force) {
            self.stall_start = None;
            return;
        }
        let (t0, p0, l0) = *self.stall_start.get_or_insert((t, *tool, l));
        let moved = (tool - p0).norm();
        if moved > s.distance {
            self.stall_start = Some((t, *tool, l));
        } else if t - t0 >= s.window {
            self.raise(
                t,
                HoldReason::Jammed {
                    duration: t - t0,
                    force,
                    moved,
                    path_variable: l0,
                },
            );
        }
    }
}

/// The torque-rate limit on the DRC's command (Franka aborts above about
/// 1000 N·m/s): per joint, `|τ_k − τ_{k−1}| ≤ rate · period`.
///
/// The previous command is a continuous state of the controller, `τ_p`,
/// with rate `(τ − τ_p)/period`: under sampled control (the
/// simulator's, or a robot loop's `z += period · ż`) it is exactly the
/// previous tick's command. The first tick's "previous command" is the
/// gravity torque at the measured `q`: what an arm holding itself already
/// applies, so the command starts from the measured state (a second state,
/// 0 before the first tick and 1 after, tells the first tick apart).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TorqueRateLimit {
    /// N·m/s (N/s for prismatic joints), every joint.
    pub rate: f64,
    /// The control period, s.
    pub period: f64,
}

impl TorqueRateLimit {
    /// Clamps `tau` towards `previous`; true if any joint was clamped.
    pub(super) fn apply(&self, previous: &[f64], tau: &mut DVector<f64>) -> bool {
        let step = self.rate * self.period;
        let mut hit = false;
        for (t, p) in tau.iter_mut().zip(previous) {
            let c = t.clamp(p - step, p + step);
            hit |= c != *t;
            *t = c;
        }
        hit
    }
}

/// The torque-rate limit as a DRC stage: the limit, its state block (the
/// previous command `τ_p`, one per joint, then the started flag `s`) and
/// the ticks it clamped.
#[derive(Clone, Debug)]
pub(super) struct TorqueRate {
    pub(super) limit: TorqueRateLimit,
    pub(super) hits: u64,
    block: super::stage::Block,
}

impl TorqueRate {
    /// The stage on `nv` joints, its `nv + 1` states next in `layout`.
    pub(super) fn new(
        limit: TorqueRateLimit,
        nv: usize,
        layout: &mut super::stage::StateLayout,
    ) -> Self {
        Self {
            limit,
            hits: 0,
            block: layout.block(nv + 1),
        }
    }

    /// The limit on the command `tau`, against the previous command `τ_p`
    /// (whose rate it writes); on the first tick against the gravity torque
    /// at the measured `q`, what an arm holding itself already applies.
    pub(super) fn shape(
        &mut self,
        (model, data): (&crate::model::Model, &mut crate::Data),
        q: &[f64],
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), crate::control::ControlError> {
        let limit = self.limit;
        let (previous, started) = self.block.of(state).split_at(tau.len());
        let first = started[0] < 0.5;
        let hit = if first {
            let g = crate::dynamics::gravity_torques(model, data, q)?;
            limit.apply(g.as_slice(), tau)
        } else {
            limit.apply(previous, tau)
        };
        if hit {
            self.hits += 1;
        }
        let (rates, started_rate) = self.block.of_mut(state_rate).split_at_mut(tau.len());
        for ((r, t), p) in rates.iter_mut().zip(tau.iter()).zip(previous) {
            *r = (t - p) / limit.period;
        }
        started_rate[0] = if first { 1.0 / limit.period } else { 0.0 };
        Ok(())
    }
}

/// The hold clock as a DRC stage: its one state, the held time `H` (the
/// on-time clock `t − t₀ − H` stops while the path is held, and runs
/// slower in the approach's band). Declared when anything can hold or
/// slow the path: a wrist sensor, a watchdog trigger, a hole search or an
/// approach.
#[derive(Clone, Copy, Debug)]
pub(super) struct HoldClock {
    block: super::stage::Block,
}

impl HoldClock {
    /// The clock, `H` the next state of `layout`.
    pub(super) fn new(layout: &mut super::stage::StateLayout) -> Self {
        Self {
            block: layout.block(1),
        }
    }

    /// `H` at `state`.
    #[inline]
    pub(super) fn held_time(&self, state: &[f64]) -> f64 {
        self.block.of(state)[0]
    }

    /// Adds `dt` to `H` (a hold outside the controller's updates).
    pub(super) fn hold_over(&self, dt: f64, state: &mut [f64]) {
        self.block.of_mut(state)[0] += dt;
    }

    /// Writes `Ḣ`: 1 while held, else `1 − slow_on`, the approach's
    /// slowdown of the plan's own clock. Returns `H`.
    #[inline]
    pub(super) fn tick(
        &self,
        hold: bool,
        slow_on: f64,
        state: &[f64],
        state_rate: &mut [f64],
    ) -> f64 {
        self.block.of_mut(state_rate)[0] = if hold { 1.0 } else { 1.0 - slow_on };
        self.held_time(state)
    }
}

/// The safety stage: the watchdog, the hold clock (when anything can hold
/// or slow the path) and the torque-rate limit (when set).
#[derive(Clone, Debug)]
pub(super) struct Safety {
    /// The watchdog (no trigger set: never holds).
    pub(super) watchdog: Watchdog,
    /// The hold clock `H`.
    pub(super) clock: Option<HoldClock>,
    /// The torque-rate limit.
    pub(super) torque_rate: Option<TorqueRate>,
    /// The contacts on links with no delay law, by index.
    pub(super) unexpected: Vec<usize>,
}
