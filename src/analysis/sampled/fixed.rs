//! The fixed point of the period map at an operating point: the map set
//! up at a tick of the run, Newton with its fallbacks, and the check that
//! the point found is the DRC's.

use nalgebra::{DMatrix, Vector3};

use super::operating::{OperatingKind, Run};
use super::{multipliers, spectral_radius, Multiplier, SampledError, SampledOptions, TickMap};
use crate::cell::Cell;

/// The fixed point and the Jacobian of a map, with its multipliers.
pub(super) struct Linearized {
    /// The fixed point.
    pub(super) w: Vec<f64>,
    /// `∂Φ/∂w` there.
    pub(super) a: DMatrix<f64>,
    /// Its multipliers, largest `|z|` first.
    pub(super) multipliers: Vec<Multiplier>,
    /// `|z|_max` over the non-neutral ones.
    pub(super) radius: f64,
}

pub(super) fn linearize(
    map: &mut TickMap,
    guess: &[f64],
) -> Result<Option<Linearized>, SampledError> {
    let mut found = map.fixed_point(guess)?;
    if !found.as_ref().is_some_and(|(_, a)| regulates(map, a)) && map.prefers_held() {
        // A held `l` was tried first (the last point's path set its
        // force) and is not this cell's: the full fixed point instead.
        map.forget_held();
        found = map.fixed_point(guess)?;
    }
    let Some((w, a)) = found else {
        return Ok(None);
    };
    if !regulates(map, &a) {
        return Ok(None);
    }
    let period = map.base().simulator().control_period();
    let multipliers = multipliers(&a, map.span(), period);
    let radius = spectral_radius(&multipliers);
    Ok(Some(Linearized {
        w,
        a,
        multipliers,
        radius,
    }))
}

/// Whether a fixed point is the DRC's: `Σ c(F) = 1` there (within
/// 1e-3); or the force is the path's (`Σ c < 1`: the path presses less
/// than `1/α`, or has ended) and nothing but `l` itself depends on `l`,
/// which then only drifts forward, a neutral multiplier. A point held by
/// a stretch of the path that does not move the reference along the
/// normal while `Σ c > 1` (where `l` would back up into the descent) is
/// not one.
fn regulates(map: &TickMap, a: &DMatrix<f64>) -> bool {
    let total = total_rate(map);
    let li = map.path_index();
    let decoupled = (0..a.nrows()).all(|i| i == li || a[(i, li)].abs() < 1e-9);
    (total - 1.0).abs() < 1e-3 || (total < 1.0 && decoupled)
}

/// `Σ c(F)` over the forces of the map's last evaluation.
pub(super) fn total_rate(map: &TickMap) -> f64 {
    let c = map.base().controller();
    map.forces()
        .iter()
        .filter_map(|(k, f)| c.law(*k).map(|l| l.rate(*f)))
        .sum()
}

/// Control periods after which a slower sensor's or servo's phase
/// repeats (1 when both run at the control rate or faster), at most 10.
fn periods_per_map(cell: &Cell) -> usize {
    let sim = cell.simulator();
    let p = sim.control_period();
    let mut n = 1usize;
    let mut join = |rate: Option<f64>| {
        if let Some(r) = rate.filter(|r| r.is_finite() && *r > 0.0) {
            let k = (1.0 / (r * p)).round().max(1.0) as usize;
            n = n * k / gcd(n, k);
        }
    };
    join(sim.sensor().and_then(|s| s.rate));
    join(sim.servo_rate());
    n.min(10)
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The map at the tick `i` of `run`: the cell there, the surface sliding
/// for a sliding point, and the state with the joints at rest.
pub(super) fn map_at(
    run: &Run,
    i: usize,
    kind: OperatingKind,
    options: &SampledOptions,
) -> Result<(TickMap, Vec<f64>), SampledError> {
    let mut base = run.cell_at(i)?;
    let n = base.contact_names().len();
    if let OperatingKind::Sliding { velocity } = kind {
        let v = -Vector3::from(velocity);
        base.simulator_mut()
            .contacts_mut()
            .set_surface_velocities(Some(vec![v; n]));
    }
    let ticks = periods_per_map(&base);
    let nv = base.model().nv();
    let mut map = TickMap::new(base, ticks, options.budget)?;
    // A fixed point of the frozen map is at rest (sliding: relative to
    // the moving surface), so Newton starts from the run's q̇ less the
    // joint rates of the pass's velocity (damped least squares through
    // the tool Jacobian): the run's own motion across the surface, which
    // a stiff contact's transient does not see.
    let mut guess = map.state();
    let pass = match kind {
        OperatingKind::Sliding { velocity } => Vector3::from(velocity),
        OperatingKind::AtRest => Vector3::zeros(),
    };
    let q = guess[..nv].to_vec();
    let mut rates = vec![0.0; nv];
    let model = map.base().model().clone();
    let mut data = crate::Data::new(&model);
    let mut jac = nalgebra::Matrix6xX::zeros(nv);
    let twist = nalgebra::Vector6::new(pass.x, pass.y, pass.z, 0.0, 0.0, 0.0);
    let solved = crate::dynamics::forward_kinematics(&model, &mut data, &q).is_ok()
        && crate::dynamics::frame_jacobian(&model, &data, map.base().tool(), &mut jac).is_ok()
        && crate::spatial::linalg::dls_solve(&jac, 1e-6, &twist, &mut rates).is_some();
    for i in 0..nv {
        guess[nv + i] = if solved {
            guess[nv + i] - rates[i]
        } else {
            0.0
        };
    }
    Ok((map, guess))
}

/// The fixed point by Newton from `guess`; where that fails (a guess from
/// a chattering run, out of touch), the frozen loop at the configured α
/// and then at a smaller one (½, ¼, ⅛ of it) is iterated to rest from
/// `guess` (up to 3000 periods),
/// Newton finishes there, and the fixed point is continued back to the
/// configured α in steps of 1.25×. None when none of that reaches it.
pub(super) fn robust_fixed_point(
    map: &mut TickMap,
    guess: &[f64],
) -> Result<Option<Linearized>, SampledError> {
    if let Some(l) = linearize(map, guess)? {
        return Ok(Some(l));
    }
    let base = map.base().clone();
    let mut found = None;
    // At the configured α first: a stable loop whose Newton failed from
    // the run's state (a stiff, rubbing contact at 10⁷ N/m and μ = 0.6)
    // relaxes to its fixed point by itself.
    'scales: for s in [1.0, 0.5, 0.25, 0.125] {
        let mut scaled = base.clone();
        scaled.scale_alphas(s)?;
        *map.base_mut() = scaled;
        map.refresh();
        let mut w = guess.to_vec();
        let mut out = Vec::new();
        for _ in 0..3000 {
            if map.apply(&w, &mut out).is_err() {
                continue 'scales;
            }
            let r = out
                .iter()
                .zip(&w)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() / b.abs().max(1.0)));
            std::mem::swap(&mut w, &mut out);
            if r < 1e-8 {
                break;
            }
        }
        let Some(mut l) = linearize(map, &w)? else {
            continue;
        };
        let mut cur = s;
        while cur < 1.0 {
            cur = (cur * 1.25).min(1.0);
            match radius_at(map, &base, cur, &l.w)? {
                Some(next) => l = next,
                None => continue 'scales,
            }
        }
        found = Some(l);
        break;
    }
    *map.base_mut() = base;
    map.refresh();
    Ok(found)
}

/// `|z|_max` at law scale `scale`, continuing the fixed point from `guess`.
pub(super) fn radius_at(
    map: &mut TickMap,
    base: &Cell,
    scale: f64,
    guess: &[f64],
) -> Result<Option<Linearized>, SampledError> {
    let mut scaled = base.clone();
    scaled.scale_alphas(scale)?;
    *map.base_mut() = scaled;
    map.refresh();
    linearize(map, guess)
}
