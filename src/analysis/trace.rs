//! A contact's normal-force trace reduced to the figures that say whether
//! a loop settled, rang or chattered, and two traces compared: what the
//! stiff-contact checks hold a simulation to against a reference
//! (`tests/stiff_contacts.rs`, `examples/stiff_grid.rs`,
//! `docs/stiff_contacts.md`).
//!
//! # Definitions
//!
//! The trace is the normal force `F` at the control ticks (N), from a run
//! whose target is `1/α`. With `i₀` the first tick in touch (`F > 0`):
//!
//! * **chatter**: `α · RMS(F_{i+1} − F_i)` over the last half of the ticks
//!   from `i₀` (issue 20's measure; above 0.02 the loop is called
//!   unstable);
//! * **out of contact**: the fraction of the ticks from 0.5 s after `i₀`
//!   with `F ≤ 0`;
//! * a trace **settles** when its chatter is at most 0.02 and it is out of
//!   contact at most 1 % of the time (issue 20's criterion, inverted);
//! * the **persistent touch**: the first tick after the last one out of
//!   contact, from which the tool stays in touch to the end (`None` if it
//!   ends out of contact);
//! * the **mean**: over the last half of the ticks from `i₀`;
//! * the **peak**: the largest `F` of the run.

use serde::Serialize;

/// Chatter above which a loop is called unstable (issue 20).
pub const CHATTER_LIMIT: f64 = 0.02;
/// Time out of contact above which a loop is called unstable, as a
/// fraction of the contact time (issue 20).
pub const OUT_OF_CONTACT_LIMIT: f64 = 0.01;
/// From how long after the first touch the time out of contact counts, s.
pub const OUT_OF_CONTACT_FROM: f64 = 0.5;

/// One trace's figures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TraceStats {
    /// The first tick in touch.
    pub first_touch: usize,
    /// Its time, s.
    pub first_touch_time: f64,
    /// The first tick of the persistent touch.
    pub persistent_touch: Option<usize>,
    /// The largest force, N.
    pub peak: f64,
    /// The mean over the last half of the contact, N.
    pub mean: f64,
    /// `α · RMS(ΔF)` over the last half of the contact.
    pub chatter: f64,
    /// Fraction of the ticks out of contact from 0.5 s after the touch.
    pub out_of_contact: f64,
}

impl TraceStats {
    /// The figures of the trace `force` at times `t` (s, increasing) for
    /// the target `1/alpha`; `None` if it never touches or the lengths
    /// differ.
    pub fn new(t: &[f64], force: &[f64], alpha: f64) -> Option<Self> {
        if t.len() != force.len() {
            return None;
        }
        let i0 = force.iter().position(|f| *f > 0.0)?;
        let last_off = force[i0..].iter().rposition(|f| *f <= 0.0).map(|i| i + i0);
        let persistent_touch = match last_off {
            None => Some(i0),
            Some(i) if i + 1 < force.len() => Some(i + 1),
            Some(_) => None,
        };
        let contact = &force[i0..];
        let half = &contact[contact.len() / 2..];
        let mean = half.iter().sum::<f64>() / half.len() as f64;
        let steps = half.len().saturating_sub(1).max(1);
        let chatter = alpha
            * (half.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / steps as f64).sqrt();
        let from = t[i0] + OUT_OF_CONTACT_FROM;
        let late: Vec<f64> = t
            .iter()
            .zip(force)
            .filter(|(ti, _)| **ti >= from)
            .map(|(_, f)| *f)
            .collect();
        let out_of_contact = if late.is_empty() {
            0.0
        } else {
            late.iter().filter(|f| **f <= 0.0).count() as f64 / late.len() as f64
        };
        Some(Self {
            first_touch: i0,
            first_touch_time: t[i0],
            persistent_touch,
            peak: force.iter().cloned().fold(0.0, f64::max),
            mean,
            chatter,
            out_of_contact,
        })
    }

    /// Whether the trace settles (chatter and time out of contact within
    /// issue 20's limits).
    pub fn settles(&self) -> bool {
        self.chatter <= CHATTER_LIMIT && self.out_of_contact <= OUT_OF_CONTACT_LIMIT
    }
}

/// A run's trace against a reference's (the same cell, the same ticks).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TraceComparison {
    /// The run's figures.
    pub run: TraceStats,
    /// The reference's figures.
    pub reference: TraceStats,
    /// `α · RMS(F − F_ref)` from 20 ms after the later persistent touch
    /// (NaN when either never settles into touch).
    pub rms: f64,
}

/// What the stiff-contact check holds a run to against its reference
/// (issue 19). Where the reference settles: the trace within 5 % RMS of
/// `1/α`, the peak within a factor 1.5 either way, the mean within 1 %.
/// Where it does not: the mean, the chatter and the time out of contact
/// each within 10 %.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bars {
    /// The trace's RMS difference, as a fraction of `1/α`.
    pub rms: f64,
    /// The peak's ratio, either way.
    pub peak_ratio: f64,
    /// The mean's relative difference where the reference settles.
    pub mean: f64,
    /// The relative difference of the mean, the chatter and the time out
    /// of contact where it does not.
    pub unsettled: f64,
}

impl Default for Bars {
    fn default() -> Self {
        Self {
            rms: 0.05,
            peak_ratio: 1.5,
            mean: 0.01,
            unsettled: 0.10,
        }
    }
}

/// Which bar a comparison missed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Miss {
    /// The trace's RMS difference.
    Rms,
    /// The peak.
    Peak,
    /// The mean.
    Mean,
    /// The chatter (unsettled references).
    Chatter,
    /// The time out of contact (unsettled references).
    OutOfContact,
}

impl TraceComparison {
    /// Compares `run` with `reference`, sampled at the same ticks `t`.
    pub fn new(t: &[f64], run: &[f64], reference: &[f64], alpha: f64) -> Option<Self> {
        let a = TraceStats::new(t, run, alpha)?;
        let b = TraceStats::new(t, reference, alpha)?;
        let rms = match (a.persistent_touch, b.persistent_touch) {
            (Some(pa), Some(pb)) => {
                let start = pa.max(pb) + ticks(t, 0.02);
                let n = run.len().saturating_sub(start).max(1);
                alpha
                    * (run[start.min(run.len())..]
                        .iter()
                        .zip(&reference[start.min(reference.len())..])
                        .map(|(x, y)| (x - y).powi(2))
                        .sum::<f64>()
                        / n as f64)
                        .sqrt()
            }
            _ => f64::NAN,
        };
        Some(Self {
            run: a,
            reference: b,
            rms,
        })
    }

    /// The bars this comparison misses (empty: it passes).
    pub fn misses(&self, bars: &Bars) -> Vec<Miss> {
        let (a, b) = (&self.run, &self.reference);
        let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(f64::MIN_POSITIVE);
        let mut out = Vec::new();
        if b.settles() {
            if !within(self.rms, bars.rms) {
                out.push(Miss::Rms);
            }
            let ratio = a.peak / b.peak;
            if !(within(ratio, bars.peak_ratio) && within(1.0 / bars.peak_ratio, ratio)) {
                out.push(Miss::Peak);
            }
            if !within(rel(a.mean, b.mean), bars.mean) {
                out.push(Miss::Mean);
            }
        } else {
            if !within(rel(a.mean, b.mean), bars.unsettled) {
                out.push(Miss::Mean);
            }
            if !within(rel(a.chatter, b.chatter), bars.unsettled) {
                out.push(Miss::Chatter);
            }
            let off_ok = a.out_of_contact == b.out_of_contact
                || rel(a.out_of_contact, b.out_of_contact) <= bars.unsettled;
            if !off_ok {
                out.push(Miss::OutOfContact);
            }
        }
        out
    }
}

/// `x ≤ bar`, false for NaN.
fn within(x: f64, bar: f64) -> bool {
    x <= bar
}

/// How many ticks of `t` span `span` seconds.
fn ticks(t: &[f64], span: f64) -> usize {
    match t {
        [a, b, ..] if b > a => (span / (b - a)).round() as usize,
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_wave_chatters_and_a_constant_settles() {
        let t: Vec<f64> = (0..4000).map(|i| i as f64 * 1e-3).collect();
        // Touch at 1 s, then 10 N.
        let steady: Vec<f64> = t
            .iter()
            .map(|ti| if *ti < 1.0 { 0.0 } else { 10.0 })
            .collect();
        let s = TraceStats::new(&t, &steady, 0.1).unwrap();
        assert_eq!(s.first_touch, 1000);
        assert_eq!(s.persistent_touch, Some(1000));
        assert_eq!((s.mean, s.chatter, s.out_of_contact), (10.0, 0.0, 0.0));
        assert!(s.settles());
        // Alternating 0 and 20 N: ΔF = ±20 every tick, so chatter α·20 = 2;
        // half the ticks out of contact.
        let square: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, ti)| if *ti < 1.0 || i % 2 == 1 { 0.0 } else { 20.0 })
            .collect();
        let s = TraceStats::new(&t, &square, 0.1).unwrap();
        assert!((s.chatter - 2.0).abs() < 1e-12);
        assert!((s.out_of_contact - 0.5).abs() < 1e-3);
        assert_eq!(s.persistent_touch, None, "it ends out of contact");
        assert!(!s.settles());
        assert!(TraceStats::new(&t, &vec![0.0; t.len()], 0.1).is_none());
    }

    #[test]
    fn a_comparison_names_the_bar_it_misses() {
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 1e-3).collect();
        let reference: Vec<f64> = t
            .iter()
            .map(|ti| if *ti < 1.0 { 0.0 } else { 10.0 })
            .collect();
        // 2 % high everywhere: RMS 0.02, mean 2 % off (misses the 1 %).
        let high: Vec<f64> = reference.iter().map(|f| f * 1.02).collect();
        let c = TraceComparison::new(&t, &high, &reference, 0.1).unwrap();
        assert!((c.rms - 0.02).abs() < 1e-12);
        assert_eq!(c.misses(&Bars::default()), vec![Miss::Mean]);
        let same = TraceComparison::new(&t, &reference, &reference, 0.1).unwrap();
        assert!(same.misses(&Bars::default()).is_empty());
    }
}
