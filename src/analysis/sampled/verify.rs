//! `--verify`: the prediction checked against the simulator two ways.

use serde::Serialize;

use super::{SampledError, SampledOptions, SampledReport};
use crate::cell::Cell;

/// The dominant mode's predicted and measured rate per control period.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DecayCheck {
    /// `ln |z|` of the dominant mode, per control period.
    pub predicted: f64,
    /// The measured `ln(|δ_k| / |δ_{k/2}|) / (k/2)` of a perturbation along
    /// the mode's eigenvector, per control period.
    pub measured: f64,
    /// Periods simulated.
    pub periods: usize,
}

/// One run at a multiple of the predicted `α_max`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RunCheck {
    /// The multiple of `α_max`.
    pub factor: f64,
    /// The α run, 1/(N·s).
    pub alpha: f64,
    /// Whether the run settles (issue 20's criterion).
    pub settles: bool,
    /// Its chatter.
    pub chatter: f64,
    /// Its time out of contact, fraction.
    pub out_of_contact: f64,
    /// Whether that agrees with the prediction (settles below `α_max`, not above).
    pub agrees: bool,
}

/// What `--verify` found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verification {
    /// The decay (or growth) of the dominant mode in the map itself.
    pub decay: Option<DecayCheck>,
    /// The cell at 0.9× and 1.1× `α_max` (empty without a bound).
    pub runs: Vec<RunCheck>,
}

/// Checks `report` (of `cell`): the dominant mode's rate by iterating the
/// linearised point's map from a small perturbation, and full runs at
/// 0.9× and 1.1× the predicted `α_max`.
pub fn verify(
    cell: &Cell,
    report: &SampledReport,
    options: &SampledOptions,
) -> Result<Verification, SampledError> {
    let point = report.decided();
    let decay = match (&point.operating_point, &point.dominant_mode) {
        (Some(_), Some(_)) => {
            let at = SampledOptions {
                at: Some(point.t),
                ..*options
            };
            decay_check(cell, &at)?
        }
        _ => None,
    };
    let mut runs = Vec::new();
    if let Some(amax) = report.alpha_max {
        for factor in [0.9, 1.1] {
            let mut c = cell.clone();
            c.scale_alphas(factor * amax / report.alpha)?;
            let alpha = factor * amax;
            let run = super::operating::Run::simulate(&c, alpha)?;
            let settles = run.failure.is_none() && run.stats.is_some_and(|s| s.settles());
            runs.push(RunCheck {
                factor,
                alpha,
                settles,
                chatter: run.stats.map_or(f64::NAN, |s| s.chatter),
                out_of_contact: run.stats.map_or(f64::NAN, |s| s.out_of_contact),
                agrees: settles == (factor < 1.0),
            });
        }
    }
    Ok(Verification { decay, runs })
}

/// Iterates the map from the fixed point plus a small perturbation along
/// every state (the dominant mode takes over), and measures its rate.
fn decay_check(cell: &Cell, options: &SampledOptions) -> Result<Option<DecayCheck>, SampledError> {
    let run = super::operating::Run::simulate(cell, super::first_alpha_of(cell)?)?;
    let Some(&(i, kind)) = run.points(options.at)?.first() else {
        return Ok(None);
    };
    let (mut map, guess) = super::map_at(&run, i, kind, options)?;
    let Some(lin) = super::robust_fixed_point(&mut map, &guess)? else {
        return Ok(None);
    };
    let (w, a) = (lin.w, lin.a);
    let predicted = {
        let period = map.base().simulator().control_period();
        super::multipliers(&a, map.span(), period)
            .iter()
            .find(|m| !m.neutral())
            .map_or(f64::NAN, |m| m.magnitude.ln())
    };
    // Periods for the mode to grow or decay by e^±4 (20 to 2000), or 200
    // where it is neutral.
    let per_map = map.ticks();
    let periods = if predicted.abs() > 1e-9 {
        (4.0 / predicted.abs()).clamp(20.0, 2000.0) as usize
    } else {
        200
    };
    let steps = periods.div_ceil(per_map).max(4);
    // The perturbation: the dominant mode's eigenvector (its real part),
    // scaled to 1e-6 of the state.
    let n = w.len();
    let period = map.base().simulator().control_period();
    let ms = super::multipliers(&a, map.span(), period);
    let Some(top) = ms.iter().find(|m| !m.neutral()) else {
        return Ok(None);
    };
    let v = super::spectrum::eigenvector(&a, top, map.span());
    let mut x: Vec<f64> = (0..n).map(|i| v[i].re + v[i].im).collect();
    let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
    let scale = 1e-6 * w.iter().fold(1.0f64, |m, v| m.max(v.abs())) / norm;
    for (xi, wi) in x.iter_mut().zip(&w) {
        *xi = wi + *xi * scale;
    }
    let mut out = Vec::new();
    let mut dev = Vec::with_capacity(steps);
    for _ in 0..steps {
        map.apply(&x, &mut out)?;
        x.clone_from(&out);
        let d = x
            .iter()
            .zip(&w)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        dev.push(d);
    }
    let half = steps / 2;
    let (d1, d2) = (dev[half - 1], dev[steps - 1]);
    let measured = if d1 > 0.0 && d2 > 0.0 {
        (d2 / d1).ln() / ((steps - half) * per_map) as f64
    } else {
        f64::NAN
    };
    Ok(Some(DecayCheck {
        predicted,
        measured,
        periods: steps * per_map,
    }))
}
