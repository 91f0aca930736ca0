//! The eigenvalues of the period map as multipliers `z`, their
//! continuous equivalents, and the dominant mode's shape.

use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

use crate::cell::Cell;

/// `|z − 1|` below which a multiplier is neutral (a drift the loop does
/// not restore, such as a redundant arm's undamped self-motion): listed,
/// but it does not decide stability.
pub const NEUTRAL_Z: f64 = 1e-6;

/// One multiplier of the period map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Multiplier {
    /// `z = [re, im]` per control period.
    pub z: [f64; 2],
    /// `|z|` (above 1: growing).
    pub magnitude: f64,
    /// The continuous equivalent `s = ln z / period`, `[re, im]`, 1/s.
    pub s: [f64; 2],
    /// `|Im s| / 2π`, Hz (at most half the control rate).
    pub frequency_hz: f64,
    /// `−Re s / |s|`.
    pub damping_ratio: f64,
}

impl Multiplier {
    /// The multiplier `z` of a map spanning `span` seconds, as per control
    /// period of `period` s (`z^(period/span)`, principal branch).
    pub fn new(z: Complex<f64>, span: f64, period: f64) -> Self {
        let s = if z.norm() > 0.0 {
            z.ln() / span
        } else {
            Complex::new(f64::NEG_INFINITY, 0.0)
        };
        let zt = (s * period).exp();
        let mag = s.norm();
        Self {
            z: [zt.re, zt.im],
            magnitude: zt.norm(),
            s: [s.re, s.im],
            frequency_hz: s.im.abs() / (2.0 * std::f64::consts::PI),
            damping_ratio: if mag.is_finite() && mag > 0.0 {
                -s.re / mag
            } else {
                1.0
            },
        }
    }

    /// Whether it is neutral ([`NEUTRAL_Z`]).
    pub fn neutral(&self) -> bool {
        ((self.z[0] - 1.0).powi(2) + self.z[1].powi(2)).sqrt() < NEUTRAL_Z
    }
}

/// Indices of `a` left after removing, repeatedly, each state whose
/// column is zero (a state the next period does not read, such as a
/// filter output overwritten each tick): each removal drops one zero
/// multiplier and keeps the others.
pub(super) fn read_states(a: &DMatrix<f64>) -> Vec<usize> {
    let mut keep: Vec<usize> = (0..a.nrows()).collect();
    loop {
        let before = keep.len();
        let k2 = keep.clone();
        keep.retain(|&j| k2.iter().any(|&i| a[(i, j)].abs() > 1e-13));
        if keep.len() == before {
            return keep;
        }
    }
}

/// The multipliers of `a` (a map over `span` s), largest `|z|` first, as
/// per period of `period` s; one NaN multiplier when the eigenvalues do
/// not converge.
pub fn multipliers(a: &DMatrix<f64>, span: f64, period: f64) -> Vec<Multiplier> {
    let keep = read_states(a);
    let r = DMatrix::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
    let mut v: Vec<Multiplier> = crate::analysis::eigenvalues(&r)
        .into_iter()
        .map(|(re, im)| Multiplier::new(Complex::new(re, im), span, period))
        .collect();
    v.sort_by(|x, y| y.magnitude.total_cmp(&x.magnitude));
    v
}

/// The largest `|z|` among the non-neutral multipliers (NaN if unknown;
/// 0 if none).
pub fn spectral_radius(m: &[Multiplier]) -> f64 {
    if m.iter().any(|x| x.magnitude.is_nan()) {
        return f64::NAN;
    }
    m.iter()
        .filter(|x| !x.neutral())
        .map(|x| x.magnitude)
        .fold(0.0, f64::max)
}

/// The dominant mode: the largest non-neutral multiplier and where it lives.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mode {
    /// The multiplier.
    pub multiplier: Multiplier,
    /// The joint that moves most in it.
    pub joint: String,
    /// The tool's motion in it, `[vx vy vz wx wy wz]` (world, normalised;
    /// metres and radians mixed as in the Jacobian).
    pub task_direction: [f64; 6],
    /// The share of the mode in the joints' positions, velocities and
    /// the rest of the state (the controller's, the delay lines'), by
    /// the squared magnitudes of its eigenvector.
    pub share: [f64; 3],
}

/// The eigenvector of `a` (a map over `span` s) for the multiplier `m`
/// (upper half-plane), unit norm, by inverse iteration on the shifted map.
pub(super) fn eigenvector(a: &DMatrix<f64>, m: &Multiplier, span: f64) -> DVector<Complex<f64>> {
    let n = a.nrows();
    let z = (Complex::new(m.s[0], m.s[1].abs()) * span).exp();
    let shift = z + Complex::new(1e-9, 1e-9) * (1.0 + z.norm());
    let mut mm = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(a[(i, j)], 0.0));
    for k in 0..n {
        mm[(k, k)] -= shift;
    }
    let lu = mm.lu();
    let mut x = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(1.0 + 0.1 * i as f64, 0.3));
    for _ in 0..4 {
        if let Some(y) = lu.solve(&x) {
            let norm = y.norm();
            if norm > 0.0 && norm.is_finite() {
                x = y / Complex::new(norm, 0.0);
            }
        }
    }
    x
}

/// The dominant mode of `a` at joint positions `q` (its eigenvector by
/// inverse iteration on the shifted map).
pub(super) fn dominant_mode(
    cell: &Cell,
    q: &[f64],
    a: &DMatrix<f64>,
    m: &[Multiplier],
    span: f64,
) -> Option<Mode> {
    let top = *m.iter().find(|x| !x.neutral())?;
    let nv = cell.model().nv();
    let n = a.nrows();
    let x = eigenvector(a, &top, span);
    let e = |r: std::ops::Range<usize>| r.map(|i| x[i].norm_sqr()).sum::<f64>();
    let total = e(0..n).max(1e-300);
    let share = [
        e(0..nv) / total,
        e(nv..2 * nv) / total,
        e(2 * nv..n) / total,
    ];
    let (joint, task_direction) = crate::analysis::stability::mode_shape(cell, q, &x);
    Some(Mode {
        multiplier: top,
        joint,
        task_direction,
        share,
    })
}
