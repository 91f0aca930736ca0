//! `α_max` and the latency margin: the fixed point continued along α and
//! along an added actuator latency, and where `|z|_max` reaches 1.

use super::fixed::{linearize, radius_at, Linearized};
use super::{LatencyMargin, SampledError, SampledOptions, TickMap};
use crate::cell::Cell;

/// `α_max` by a scan up and down from α, continuing the fixed point, and
/// bisection of the first crossing; the curve `[α, |z|_max]`.
pub(super) fn alpha_bound(
    map: &mut TickMap,
    lin: &Linearized,
    alpha0: f64,
    (lo, hi): (f64, f64),
    options: &SampledOptions,
) -> Result<(Option<f64>, Vec<[f64; 2]>), SampledError> {
    let base = map.base().clone();
    let n = options.scan_points.max(2);
    let grid: Vec<f64> = (0..n)
        .map(|k| lo * (hi / lo).powf(k as f64 / (n - 1) as f64))
        .collect();
    let mut results: Vec<Option<(f64, Vec<f64>)>> = vec![None; n];
    let start = grid.iter().position(|a| *a >= alpha0).unwrap_or(n - 1);
    for dir in [1i64, -1] {
        let mut guess = lin.w.clone();
        let mut k = if dir > 0 {
            start as i64
        } else {
            start as i64 - 1
        };
        while (0..n as i64).contains(&k) {
            let ku = k as usize;
            match radius_at(map, &base, grid[ku] / alpha0, &guess)? {
                Some(l) => {
                    results[ku] = Some((l.radius, l.w.clone()));
                    guess = l.w;
                }
                None => break,
            }
            k += dir;
        }
    }
    let mut curve: Vec<[f64; 2]> = (0..n)
        .filter_map(|k| results[k].as_ref().map(|r| [grid[k], r.0]))
        .collect();
    let bracket = (1..n).find(|&k| {
        matches!((&results[k - 1], &results[k]), (Some(a), Some(b)) if a.0 < 1.0 && b.0 >= 1.0)
    });
    let alpha_max = match bracket {
        None => None,
        Some(k) => {
            let (mut a, mut b) = (grid[k - 1], grid[k]);
            let mut g = results[k - 1]
                .as_ref()
                .map(|r| r.1.clone())
                .unwrap_or_default();
            while (b - a) / a > options.tolerance {
                let mid = (a * b).sqrt();
                match radius_at(map, &base, mid / alpha0, &g)? {
                    Some(l) => {
                        curve.push([mid, l.radius]);
                        if l.radius < 1.0 {
                            a = mid;
                            g = l.w;
                        } else {
                            b = mid;
                        }
                    }
                    None => b = mid,
                }
            }
            Some((a * b).sqrt())
        }
    };
    curve.sort_by(|x, y| x[0].total_cmp(&y[0]));
    *map.base_mut() = base;
    map.refresh();
    Ok((alpha_max, curve))
}

/// `|z|_max` with `d` control periods of actuator latency added.
fn radius_with_latency(
    map: &mut TickMap,
    base: &Cell,
    w: &[f64],
    d: usize,
) -> Result<Option<f64>, SampledError> {
    let mut cell = base.clone();
    let period = cell.simulator().control_period();
    let mut plant = cell.simulator().plant().clone();
    plant.torque_latency += d as f64 * period;
    cell.simulator_mut().set_plant(plant)?;
    *map.base_mut() = cell;
    map.refresh();
    // The new line fills with the fixed point's command in one period,
    // taken for real, so that the base's line is primed.
    let mut guess = map.state();
    guess[..w.len()].copy_from_slice(w);
    let guess = map.advance_base(&guess)?;
    Ok(linearize(map, &guess)?.map(|l| l.radius))
}

/// The latency margin (module docs); None for a servo cell, whose margin
/// is [`servo_latency_margin`].
pub(super) fn latency_margin(
    map: &mut TickMap,
    lin: &Linearized,
    options: &SampledOptions,
) -> Result<Option<LatencyMargin>, SampledError> {
    if map.base().simulator().servo_rate().is_some() {
        return Ok(None);
    }
    let period = map.base().simulator().control_period();
    let base = map.base().clone();
    let nx = base.simulator().state_len();
    let w: Vec<f64> = lin.w[..nx].to_vec();
    let cap = latency_cap(base.simulator().plant().torque_latency, period, options);
    let result = search(cap, period, (lin.radius < 1.0, lin.radius), |d| {
        let r = radius_with_latency(map, &base, &w, d)?.unwrap_or(f64::INFINITY);
        Ok((r < 1.0, r))
    });
    *map.base_mut() = base;
    map.refresh();
    Ok(Some(result?))
}

/// The largest latency tried, control periods: the option's cap, within
/// what the plant accepts (it refuses a latency past MAX_LATENCY) beyond
/// the `latency` it has, and at least 1.
fn latency_cap(latency: f64, period: f64, options: &SampledOptions) -> usize {
    let room = (crate::sim::MAX_LATENCY - latency) / period;
    options
        .latency_cap
        .min(room.max(0.0).floor() as usize)
        .max(1)
}

/// The margin's search: `trial(d)` gives whether the loop is stable with
/// `d` periods added and its largest `|z|`; `own` is the cell's as
/// configured. Doubling, then bisection between the last stable and the
/// first unstable, up to `cap`.
fn search(
    cap: usize,
    period: f64,
    own: (bool, f64),
    mut trial: impl FnMut(usize) -> Result<(bool, f64), SampledError>,
) -> Result<LatencyMargin, SampledError> {
    let margin = |d: Option<usize>, r: f64| LatencyMargin {
        periods: d,
        seconds: d.map(|d| d as f64 * period),
        cap,
        spectral_radius: r,
    };
    if !own.0 {
        return Ok(margin(Some(0), own.1));
    }
    let (mut stable, mut unstable) = (0usize, None);
    let (mut r_unstable, mut r_cap) = (f64::NAN, own.1);
    let mut d = 1;
    while d <= cap {
        let (ok, r) = trial(d)?;
        if !ok {
            unstable = Some(d);
            r_unstable = r;
            break;
        }
        stable = d;
        r_cap = r;
        if d == cap {
            break;
        }
        d = (2 * d).min(cap);
    }
    let Some(mut u) = unstable else {
        return Ok(margin(None, r_cap));
    };
    while u - stable > 1 {
        let mid = (u + stable) / 2;
        let (ok, r) = trial(mid)?;
        if ok {
            stable = mid;
        } else {
            u = mid;
            r_unstable = r;
        }
    }
    Ok(margin(Some(u), r_unstable))
}

/// A position-streaming cell's latency margin (module docs of
/// [`super`]): the cell analysed again, without its bounds, with the
/// servo's latency raised by whole control periods; `stable` and `radius`
/// are the cell's own verdict and largest `|z|`. Returns the margin and
/// the map evaluations it made.
pub(super) fn servo_latency_margin(
    cell: &Cell,
    options: &SampledOptions,
    stable: bool,
    radius: f64,
) -> Result<(LatencyMargin, u64), SampledError> {
    let period = cell.simulator().control_period();
    let latency = cell.simulator().plant().servo.map_or(0.0, |s| s.latency);
    let cap = latency_cap(latency, period, options);
    let mut evaluations = 0;
    // An error of the analysis (a budget) is the caller's; no fixed point
    // is unstable.
    let result = search(cap, period, (stable, radius), |d| {
        let mut c = cell.clone();
        let mut plant = c.simulator().plant().clone();
        if let Some(s) = plant.servo.as_mut() {
            s.latency += d as f64 * period;
        }
        c.simulator_mut().set_plant(plant)?;
        let o = SampledOptions {
            budget: options.budget.saturating_sub(evaluations),
            ..*options
        };
        let r = super::analyze_with(&c, &o, false)?;
        evaluations += r.evaluations;
        Ok((
            r.stable,
            r.decided().spectral_radius.unwrap_or(f64::INFINITY),
        ))
    })?;
    Ok((result, evaluations))
}
