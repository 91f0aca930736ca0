//! The DRC's two first-order low-passes, each a stage with its state block:
//! the force filter on the measured normal forces (`F̄`, one per contact),
//! and the rate filter on the contacts' path rate where it enters the
//! reference's velocity and acceleration (`ρ̄`). Both are
//! `dx/dt = (u − x)/τ`, `τ = 1/(2π f_c)`; why each exists and when to use
//! it: [`DrcController::force_filter_time_constant`](super::DrcController::force_filter_time_constant)
//! and [`DrcController::rate_filter_time_constant`](super::DrcController::rate_filter_time_constant).

use super::stage::{Block, StateLayout};

/// The force filter: `dF̄ₖ/dt = (Fₖ − F̄ₖ)/τ` per contact `k`, `Fₖ` the
/// sum of the tick's measurements of contact `k` (0 when it has none).
#[derive(Clone, Debug)]
pub(super) struct ForceFilter {
    pub(super) tau: f64,
    block: Block,
    /// Per contact: its slot in the block, if it has a law (a contact
    /// without one delays nothing, and its force is not filtered).
    slots: Box<[Option<usize>]>,
}

impl ForceFilter {
    /// A filter of time constant `tau` on the contacts that have a law
    /// (`has_law`, by contact index).
    pub(super) fn new(
        tau: f64,
        has_law: impl Iterator<Item = bool>,
        layout: &mut StateLayout,
    ) -> Self {
        let mut n = 0;
        let slots = has_law
            .map(|law| {
                law.then(|| {
                    n += 1;
                    n - 1
                })
            })
            .collect();
        Self {
            tau,
            block: layout.block(n),
            slots,
        }
    }

    /// The start of a tick: every rate is `−F̄ₖ/τ`, before the
    /// measurements add theirs ([`add`](Self::add)).
    #[inline]
    pub(super) fn begin(&self, state: &[f64], state_rate: &mut [f64]) {
        let filtered = self.block.of(state);
        for (r, f) in self.block.of_mut(state_rate).iter_mut().zip(filtered) {
            *r = -f / self.tau;
        }
    }

    /// One measurement of `force` on contact `k` (nothing for a contact
    /// without a law).
    #[inline]
    pub(super) fn add(&self, k: usize, force: f64, state_rate: &mut [f64]) {
        if let Some(Some(slot)) = self.slots.get(k) {
            self.block.of_mut(state_rate)[*slot] += force / self.tau;
        }
    }

    /// The filtered force `F̄` of contact `k`, if it has a law.
    #[inline]
    pub(super) fn filtered(&self, k: usize, state: &[f64]) -> Option<f64> {
        let slot = (*self.slots.get(k)?)?;
        Some(self.block.of(state)[slot])
    }
}

/// The rate filter: `dρ̄/dt = (ρ − ρ̄)/τ` with `ρ = 1 − Σ c(F)` the
/// contacts' path rate; `ρ̄` starts at 1 (no contact).
#[derive(Clone, Copy, Debug)]
pub(super) struct RateFilter {
    pub(super) tau: f64,
    pub(super) block: Block,
}

impl RateFilter {
    /// A filter of time constant `tau`.
    pub(super) fn new(tau: f64, layout: &mut StateLayout) -> Self {
        Self {
            tau,
            block: layout.block(1),
        }
    }

    /// Its initial state: `ρ̄ = 1`.
    pub(super) fn initial_state(&self, state: &mut [f64]) {
        self.block.of_mut(state)[0] = 1.0;
    }

    /// The reference's path rate `min(ρ̄ · slow, r)` from the contacts'
    /// delay rate `Σ c(F)` (`force_rate`), the approach's factor `slow` and
    /// the torques' rate `r`; writes `ρ̄`'s rate. While the path is held
    /// (`hold`) `ρ̄` stays where it is (its rate is 0), and the reference's
    /// rate is the held path's, `ldot`.
    #[inline]
    pub(super) fn reference_rate(
        &self,
        (force_rate, slow, r): (f64, f64, f64),
        (hold, ldot): (bool, f64),
        state: &[f64],
        state_rate: &mut [f64],
    ) -> f64 {
        if hold {
            self.block.of_mut(state_rate)[0] = 0.0;
            return ldot;
        }
        let filtered = self.block.of(state)[0];
        self.block.of_mut(state_rate)[0] = (1.0 - force_rate - filtered) / self.tau;
        (filtered * slow).min(r)
    }
}
