//! The tick's one walk over the contacts the laws see: each measurement
//! through the force stages ([`ForceStage`](super::ForceStage)) into the
//! force filter, the approach's touch and the watchdog's force limit, and
//! each delay law evaluated once, on the force it sees: the measurement's
//! (one evaluation per measurement), or with the force filter its
//! contact's filtered force (one per contact, after the walk).

use super::filter::ForceFilter;
use super::stage::Placed;
use super::DelayLaw;
use crate::control::ContactMeasurement;

/// One contact's part in a tick's delay: the force its law saw and the
/// rate `c(F)` the law gave (both 0 for a contact without a law, or not
/// measured this tick) ([`DrcController::contact_delays`]).
///
/// [`DrcController::contact_delays`]: super::DrcController::contact_delays
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactDelay {
    /// The force the law saw, N: the measurements' sum, after the force
    /// stages (with the force filter, its filtered force).
    pub force: f64,
    /// Its delay rate `c(F)`, 1/s.
    pub rate: f64,
}

/// What the walk gives.
#[derive(Clone, Copy, Debug)]
pub(super) struct Forces {
    /// `Σ c(F)` over the contacts with a law, 1/s.
    pub(super) delay_rate: f64,
    /// `Σ F` over the measurements of contacts with a law, N.
    pub(super) law_force: f64,
    /// The approach's touch force, N: its own contact's measurements
    /// (when it has one), else `law_force`.
    pub(super) touch_force: f64,
    /// `Σ c(F)` over the contacts that drive the hole search, 1/s.
    pub(super) search_rate: f64,
    /// The first measurement over the watchdog's force limit, before the
    /// stages: its contact and force.
    pub(super) over_limit: Option<(usize, f64)>,
    /// The first unexpected contact over the watchdog's limit for them:
    /// its contact and force.
    pub(super) unexpected: Option<(usize, f64)>,
}

/// The parts of the controller the walk reads.
pub(super) struct Walk<'a> {
    /// The laws by contact index.
    pub(super) laws: &'a [Option<Box<dyn DelayLaw>>],
    /// Each contact's force and rate, written by the walk (as long as
    /// `laws`).
    pub(super) seen: &'a mut [ContactDelay],
    /// The force stages, in order.
    pub(super) stages: &'a mut [Placed],
    /// The force filter, when on.
    pub(super) filter: Option<&'a ForceFilter>,
    /// The contacts that drive the hole search (empty without one).
    pub(super) search: &'a [usize],
    /// The approach's own contact, when its touch is that contact's force.
    pub(super) touch: Option<usize>,
    /// The watchdog's force limit, N.
    pub(super) force_limit: Option<f64>,
    /// The contacts on links with no delay law, and the watchdog's limit
    /// for them, N.
    pub(super) unexpected: (&'a [usize], Option<f64>),
}

impl Walk<'_> {
    /// The walk over `contacts` at time `t`; writes the force stages' and
    /// the force filter's rates.
    pub(super) fn run(
        self,
        t: f64,
        contacts: &[ContactMeasurement],
        state: &[f64],
        state_rate: &mut [f64],
    ) -> Forces {
        for p in self.stages.iter_mut() {
            p.stage
                .begin(t, p.block.of(state), p.block.of_mut(state_rate));
        }
        if let Some(f) = &self.filter {
            f.begin(state, state_rate);
        }
        self.seen.fill(ContactDelay::default());
        // The sums of forces start at −0, the neutral element of f64's
        // `Sum`, as the iterator sums before them did.
        let mut out = Forces {
            delay_rate: 0.0,
            law_force: -0.0,
            touch_force: -0.0,
            search_rate: 0.0,
            over_limit: None,
            unexpected: None,
        };
        for c in contacts {
            if out.over_limit.is_none() && self.force_limit.is_some_and(|l| c.normal_force > l) {
                out.over_limit = Some((c.contact, c.normal_force));
            }
            if let (None, Some(limit)) = (out.unexpected, self.unexpected.1) {
                if c.normal_force > limit && self.unexpected.0.contains(&c.contact) {
                    out.unexpected = Some((c.contact, c.normal_force));
                }
            }
            let mut force = c.normal_force;
            for p in self.stages.iter_mut() {
                force = p
                    .stage
                    .force(c, force, p.block.of(state), p.block.of_mut(state_rate));
            }
            if self.touch == Some(c.contact) {
                out.touch_force += force;
            }
            if let Some(f) = &self.filter {
                // Every law's force is filtered (the others delay nothing).
                f.add(c.contact, force, state_rate);
            }
            let Some(law) = &self.laws[c.contact] else {
                continue;
            };
            out.law_force += force;
            self.seen[c.contact].force += force;
            if self.filter.is_none() {
                let rate = law.rate(force);
                self.seen[c.contact].rate += rate;
                out.delay_rate += rate;
                if self.search.contains(&c.contact) {
                    out.search_rate += rate;
                }
            }
        }
        if let Some(f) = &self.filter {
            for (k, law) in self.laws.iter().enumerate() {
                if let (Some(law), Some(force)) = (law, f.filtered(k, state)) {
                    let rate = law.rate(force);
                    self.seen[k] = ContactDelay { force, rate };
                    out.delay_rate += rate;
                    if self.search.contains(&k) {
                        out.search_rate += rate;
                    }
                }
            }
        }
        if self.touch.is_none() {
            out.touch_force = out.law_force;
        }
        out
    }
}
