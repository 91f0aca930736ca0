//! [`SpiralSearch`]: the hole search of peg-in-hole, driven by the delay.
//!
//! (how it works is on the type).

use super::contact_name::UnknownContact;
use nalgebra::Vector3;

/// A spiral hole search across the insertion axis, driven by the delay.
///
/// When a peg lands beside the hole (a lateral error beyond the chamfer's
/// reach), the top face stops it and the DRC stalls the insertion: the
/// delay `T` then grows at `Ṫ = Σ c(F) ≈ 1`, the time the contact takes
/// from the plan. The search gives that time to a spiral: its phase `σ`
/// (s) integrates the delay rate of the contacts named for it,
/// `σ̇ = Σ_{k ∈ search} c_k(F_k)`, and the reference is offset across the
/// insertion axis by an Archimedean spiral at arc length `v σ`. While the
/// peg presses on the top face the spiral runs at its planned speed; when
/// the peg finds the chamfer the top face lets go, `σ` stops where it
/// found the hole, and the insertion resumes from there. A peg that
/// enters cleanly never touches the top face, so the search never starts.
/// No state other than `σ` is added, and nothing is ray-cast or planned at
/// run time.
///
/// Reached its radius without finding the hole, the search has failed:
/// the watchdog holds the path with
/// [`HoldReason::SearchExhausted`](super::HoldReason::SearchExhausted).
///
/// Defaults: none (every field is the task's); [`SpiralSearch::new`]
/// checks them.
#[derive(Clone, Debug, PartialEq)]
pub struct SpiralSearch {
    axis: Vector3<f64>,
    across: [Vector3<f64>; 2],
    pitch: f64,
    speed: f64,
    radius: f64,
    /// The contacts whose delay drives the search, by index.
    pub(super) contacts: Vec<usize>,
}

/// What is wrong with the search's settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SearchFault {
    /// A setting that must be finite and positive (`pitch`, `speed`, `radius`).
    #[error("{name} = {value} must be finite and positive")]
    NotPositive {
        /// Which.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An axis that is zero or not finite.
    #[error("axis must be a finite non-zero vector")]
    Axis,
    /// No contact to drive it.
    #[error("needs at least one contact to drive it")]
    NoContacts,
    /// A contact the controller does not have.
    #[error("contact: {0}")]
    UnknownContact(UnknownContact),
    /// A contact without a delay law.
    #[error("contact '{0}' has no delay law, so it cannot drive the search")]
    NoLaw(String),
}

/// Newton steps of the arc-length inversion (from above on a convex
/// function: 6 reach rounding for any phase in practice).
const NEWTON_STEPS: usize = 8;

impl SpiralSearch {
    /// A spiral across the unit insertion `axis` (world), `pitch` m between
    /// turns (at most the hole's capture width, chamfer plus clearance, so
    /// that no hole within `radius` is stepped over), at `speed` m/s along
    /// the spiral per second of search, out to `radius` m, driven by the
    /// delay of the contacts `contacts` (indices). The spiral starts along
    /// `across[0]`, the world x (or y, for an axis along x) made normal to
    /// the axis, and turns positively about the axis.
    pub fn new(
        axis: Vector3<f64>,
        pitch: f64,
        speed: f64,
        radius: f64,
        contacts: Vec<usize>,
    ) -> Result<Self, SearchFault> {
        let axis = axis
            .try_normalize(1e-12)
            .filter(|a| a.iter().all(|x| x.is_finite()))
            .ok_or(SearchFault::Axis)?;
        for (name, value) in [("pitch", pitch), ("speed", speed), ("radius", radius)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SearchFault::NotPositive { name, value });
            }
        }
        if contacts.is_empty() {
            return Err(SearchFault::NoContacts);
        }
        let seed = if axis.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = (seed - axis * axis.dot(&seed)).normalize();
        let e2 = axis.cross(&e1);
        Ok(Self {
            axis,
            across: [e1, e2],
            pitch,
            speed,
            radius,
            contacts,
        })
    }

    /// The unit insertion axis.
    pub fn axis(&self) -> Vector3<f64> {
        self.axis
    }

    /// The spiral's largest radius, m.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The spiral's angle `φ` at arc length `s` (m): `ρ = bφ`, `b =
    /// pitch/2π`, and `s = (b/2)(φ√(1+φ²) + asinh φ)`, inverted by Newton.
    fn angle(&self, s: f64) -> f64 {
        let b = self.pitch / std::f64::consts::TAU;
        if s <= 0.0 {
            return 0.0;
        }
        let mut phi = (s / b).min((2.0 * s / b).sqrt());
        for _ in 0..NEWTON_STEPS {
            let root = (1.0 + phi * phi).sqrt();
            let f = 0.5 * b * (phi * root + phi.asinh()) - s;
            phi -= f / (b * root);
        }
        phi.max(0.0)
    }

    /// The reference's offset at phase `sigma` (s), m, and its unit
    /// direction of travel along the spiral.
    pub fn offset(&self, sigma: f64) -> (Vector3<f64>, Vector3<f64>) {
        let phi = self.angle(self.speed * sigma);
        let b = self.pitch / std::f64::consts::TAU;
        let (s, c) = phi.sin_cos();
        let [e1, e2] = &self.across;
        let offset = (e1 * c + e2 * s) * (b * phi);
        let root = (1.0 + phi * phi).sqrt();
        let tangent = (e1 * (c - phi * s) + e2 * (s + phi * c)) / root;
        (offset, tangent)
    }

    /// Whether the spiral has reached its radius at phase `sigma` (the
    /// length of [`offset`](Self::offset) against [`radius`](Self::radius)).
    pub fn exhausted(&self, sigma: f64) -> bool {
        self.offset(sigma).0.norm() >= self.radius
    }

    /// Its speed along the spiral, m/s of search.
    pub fn speed(&self) -> f64 {
        self.speed
    }
}

/// The hole search as a DRC stage: the spiral and its state block, the
/// phase `σ`.
#[derive(Clone, Debug)]
pub(super) struct Search {
    pub(super) spiral: SpiralSearch,
    block: super::stage::Block,
}

impl Search {
    /// The stage, with `σ` the next state of `layout`.
    pub(super) fn new(spiral: SpiralSearch, layout: &mut super::stage::StateLayout) -> Self {
        Self {
            spiral,
            block: layout.block(1),
        }
    }

    /// The search's part of a tick at time `t`: `σ̇` is `rate`, the delay
    /// rate of the contacts that drive it (those the laws see: with a wrist
    /// sensor, the sensed one; with the force filter, their filtered
    /// forces'), zero while held or once the spiral has reached its radius
    /// (which trips `watchdog`); the spiral's offset is added to the
    /// reference. Returns the offset.
    pub(super) fn apply(
        &self,
        (t, rate, hold): (f64, f64, bool),
        (state, state_rate): (&[f64], &mut [f64]),
        reference: &mut crate::control::TaskReference,
        watchdog: &mut super::safety::Watchdog,
    ) -> Vector3<f64> {
        let search = &self.spiral;
        let sigma = self.block.of(state)[0];
        let (offset, tangent) = search.offset(sigma);
        let exhausted = offset.norm() >= search.radius();
        let rate = if !hold && !exhausted { rate } else { 0.0 };
        if exhausted {
            let reason = super::HoldReason::SearchExhausted {
                radius: search.radius(),
                searched: search.speed() * sigma,
            };
            watchdog.raise(t, reason);
        }
        self.block.of_mut(state_rate)[0] = rate;
        reference.position += offset;
        reference.velocity += tangent * (search.speed() * rate);
        offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spiral_keeps_its_pitch_and_speed() {
        let s = SpiralSearch::new(Vector3::new(0.0, 0.0, -1.0), 2e-3, 0.01, 6e-3, vec![0]).unwrap();
        // Arc length by finite differences of the offset equals v σ.
        let mut length = 0.0;
        let mut last = s.offset(0.0).0;
        let n = 200_000;
        for k in 1..=n {
            let p = s.offset(1.5 * k as f64 / n as f64).0;
            length += (p - last).norm();
            last = p;
        }
        assert!((length - 0.015).abs() < 1e-7, "{length}");
        // One turn on, the radius grew by the pitch; the plane is normal to the axis.
        let phi = s.angle(0.015);
        let r = |phi: f64| 2e-3 / std::f64::consts::TAU * phi;
        assert!((s.offset(1.5).0.norm() - r(phi)).abs() < 1e-12);
        assert!(s.offset(1.5).0.z.abs() < 1e-15);
        // The tangent is the derivative's direction.
        let (p0, t) = s.offset(1.0);
        let p1 = s.offset(1.0 + 1e-6).0;
        assert!(((p1 - p0) / (1e-6 * 0.01) - t).norm() < 1e-4);
        assert!(!s.exhausted(1.5) && s.exhausted(10.0));
        assert!(SpiralSearch::new(Vector3::zeros(), 1e-3, 0.01, 1e-2, vec![0]).is_err());
        assert!(SpiralSearch::new(Vector3::z(), 0.0, 0.01, 1e-2, vec![0]).is_err());
        assert!(SpiralSearch::new(Vector3::z(), 1e-3, 0.01, 1e-2, vec![]).is_err());
    }
}
