//! Sweeps of the stability analysis over a grid of α (every law scaled
//! together) and one environment object's stiffness, in parallel, with
//! continuation: what `delayref sweep` computes.
//!
//! The anchor column is the grid α nearest the configured one (where the
//! cell is known to work). Down it, in order of stiffness, each
//! equilibrium continues from the previous one (one settling run in all
//! while Newton keeps up); then each row runs in parallel along α both ways
//! from its anchor. Newton stays on the contact branch even where the loop
//! is unstable and a simulation would lose contact.
//!
//! [`fields`] sweeps any dotted fields instead, judging each point by a run
//! or by the stability analysis (`delayref sweep --field`).

pub mod fields;
#[cfg(feature = "plot")]
mod plot;

pub use fields::{sweep_fields, Axis, FieldSweep, Measure};
#[cfg(feature = "plot")]
pub use plot::heat_map;

/// Without the `plot` feature: [`PlotError::no_plot_feature`](crate::plot::PlotError::no_plot_feature).
#[cfg(not(feature = "plot"))]
pub fn heat_map(_sweep: &Sweep, path: &std::path::Path) -> Result<(), crate::plot::PlotError> {
    Err(crate::plot::PlotError::no_plot_feature(path))
}

use std::path::Path;

#[cfg(feature = "parallel")]
use rayon::prelude::*;

use super::stability::{self, StabilityError};
use crate::cell::{Cell, CellError};

/// A log-spaced grid of `n` points from `a` to `b` (None unless
/// `0 < a ≤ b < ∞` and `n ≥ 1`).
pub fn log_grid(a: f64, b: f64, n: usize) -> Option<Vec<f64>> {
    if !(a > 0.0 && b >= a && n >= 1 && b.is_finite()) {
        return None;
    }
    Some(
        (0..n)
            .map(|k| {
                if n == 1 {
                    a
                } else {
                    a * (b / a).powf(k as f64 / (n - 1) as f64)
                }
            })
            .collect(),
    )
}

/// What one grid point found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SweepOutcome {
    /// A DRC equilibrium and the largest deciding real part there, 1/s.
    Equilibrium(f64),
    /// The run settles with `Σ c(F) < 1`: the force is set by the path
    /// (its press depth or its end), not by the law, so there is no DRC
    /// equilibrium to analyse.
    NotRegulating,
    /// No equilibrium, confirmed by the settling run not settling.
    NotSettled,
    /// No equilibrium found, although the run settles (the analysis failed).
    Unresolved,
}

impl SweepOutcome {
    /// The CSV label: `true` (stable), `false`, `not_regulating`,
    /// `no_equilibrium` or `unresolved`.
    pub fn label(&self) -> String {
        match self {
            SweepOutcome::Equilibrium(re) => (*re < 0.0).to_string(),
            SweepOutcome::NotRegulating => "not_regulating".into(),
            SweepOutcome::NotSettled => "no_equilibrium".into(),
            SweepOutcome::Unresolved => "unresolved".into(),
        }
    }
}

/// The settling criterion, as printed with the results.
pub const SETTLE_CRITERION: &str = "no_equilibrium = Newton finds no equilibrium and the settling run (continuous control) does not settle: over the last 20 % of its duration the first law's contact leaves the surface, or its normal force moves by more than 2 % of the law's equilibrium force, or the run diverges";

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The cell has no law to scale, or its stiffness cannot be set.
    #[error(transparent)]
    Stability(#[from] StabilityError),
    /// A stiffness could not be set.
    #[error(transparent)]
    Cell(#[from] CellError),
    /// The CSV could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
}

/// A sweep's results.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The α grid of the first law, 1/(N·s).
    pub alphas: Vec<f64>,
    /// The stiffness grid, N/m (the object's own stiffness alone when not swept).
    pub stiffnesses: Vec<f64>,
    /// `outcomes[i][j]`: stiffness `i`, α `j`.
    pub outcomes: Vec<Vec<SweepOutcome>>,
}

impl Sweep {
    /// Every point as (stiffness index, α index, outcome), row by row.
    pub fn points(&self) -> impl Iterator<Item = (usize, usize, SweepOutcome)> + '_ {
        self.outcomes
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.iter().enumerate().map(move |(j, o)| (i, j, *o)))
    }

    /// How many points `f` accepts.
    pub fn count(&self, f: impl Fn(&SweepOutcome) -> bool) -> usize {
        self.points().filter(|p| f(&p.2)).count()
    }

    /// Writes `alpha, stiffness, max_real_part, stable` per point.
    pub fn write_csv(&self, path: &Path) -> Result<(), SweepError> {
        let err = |e: &dyn std::fmt::Display| SweepError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let mut w = csv::Writer::from_path(path).map_err(|e| err(&e))?;
        w.write_record(["alpha", "stiffness", "max_real_part", "stable"])
            .map_err(|e| err(&e))?;
        for (i, j, o) in self.points() {
            let re = match o {
                SweepOutcome::Equilibrium(r) => format!("{r:.9e}"),
                _ => String::new(),
            };
            w.write_record([
                format!("{}", self.alphas[j]),
                format!("{}", self.stiffnesses[i]),
                re,
                o.label(),
            ])
            .map_err(|e| err(&e))?;
        }
        w.flush().map_err(|e| err(&e))
    }
}

/// Sweeps `base` (continuous control, as [`stability::analyze`] uses) over
/// `alphas` (of the first law) and, when a grid is given, the stiffnesses
/// of the named object (`stiffness = (object, grid)`; without a grid the
/// one row is at that object's own stiffness); `tick` is called once per
/// point done (from any thread).
pub fn sweep(
    base: &Cell,
    alphas: &[f64],
    stiffness: (&str, Option<&[f64]>),
    tick: &(dyn Fn() + Sync),
) -> Result<Sweep, SweepError> {
    let alpha0 = stability::first_alpha(base)?;
    let (object, grid) = stiffness;
    let (row_cells, stiffnesses) = match grid {
        Some(ks) => {
            let cells = ks
                .iter()
                .map(|k| {
                    let mut c = base.clone();
                    c.set_stiffness(object, *k).map(|_| c)
                })
                .collect::<Result<Vec<_>, _>>()?;
            (cells, ks.to_vec())
        }
        None => {
            let k = base
                .simulator()
                .contacts()
                .objects()
                .iter()
                .find(|o| o.name == object)
                .map(|o| o.stiffness)
                .unwrap_or(f64::NAN);
            (vec![base.clone()], vec![k])
        }
    };
    let j0 = (0..alphas.len())
        .min_by(|a, b| {
            let d = |j: &usize| (alphas[*j] / alpha0).ln().abs();
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(0);
    let mut anchors = Vec::with_capacity(row_cells.len());
    let mut guess: Option<stability::Equilibrium> = None;
    for cell in &row_cells {
        let (o, eq) = point(cell, alphas[j0] / alpha0, guess.as_ref());
        if eq.is_some() {
            guess = eq.clone();
        }
        anchors.push((o, eq));
        tick();
    }
    let outcomes: Vec<Vec<SweepOutcome>> = super::par_iter!(row_cells)
        .zip(super::par_iter!(anchors))
        .map(|(cell, anchor)| row(&cell, alphas, alpha0, j0, anchor, tick))
        .collect();
    Ok(Sweep {
        alphas: alphas.to_vec(),
        stiffnesses,
        outcomes,
    })
}

/// One grid point: α scaled by `scale` on `cell`, by Newton from `guess`
/// when there is one, else (or when Newton fails) from a settling run,
/// which also judges a point without an equilibrium.
fn point(
    cell: &Cell,
    scale: f64,
    guess: Option<&stability::Equilibrium>,
) -> (SweepOutcome, Option<stability::Equilibrium>) {
    if let Some(g) = guess {
        if let Ok((re, _, eq)) = stability::continue_from(cell, scale, g) {
            return (SweepOutcome::Equilibrium(re), Some(eq));
        }
    }
    let mut scaled = cell.clone();
    if scaled.scale_alphas(scale).is_err() {
        return (SweepOutcome::Unresolved, None);
    }
    let (r, verdict) = stability::settle_judged(&scaled, None);
    let r = r.and_then(|(mut c, eq)| {
        let (_, ev) = stability::linearize_at(&mut c, &eq)?;
        Ok((stability::deciding_real_part(&ev), eq))
    });
    match r {
        Ok((re, eq)) => (SweepOutcome::Equilibrium(re), Some(eq)),
        Err(StabilityError::NotRegulating { .. }) => (SweepOutcome::NotRegulating, None),
        Err(_) if verdict.settled => (SweepOutcome::Unresolved, None),
        Err(_) => (SweepOutcome::NotSettled, None),
    }
}

/// A row's points, going both ways along α from the anchor column `j0`,
/// whose outcome is given, each continuing from its neighbour's equilibrium.
fn row(
    cell: &Cell,
    alphas: &[f64],
    alpha0: f64,
    j0: usize,
    anchor: (SweepOutcome, Option<stability::Equilibrium>),
    tick: &(dyn Fn() + Sync),
) -> Vec<SweepOutcome> {
    let mut out = vec![SweepOutcome::Unresolved; alphas.len()];
    out[j0] = anchor.0;
    let mut walk = |range: &mut dyn Iterator<Item = usize>| {
        let mut guess = anchor.1.clone();
        let mut previous = anchor.0;
        for j in range {
            // Past a point that does not regulate, the next one along is
            // settled directly: Newton from the last equilibrium, two or
            // more steps back, would only spend its iterations first.
            let from = (previous != SweepOutcome::NotRegulating)
                .then_some(())
                .and(guess.as_ref());
            let (o, eq) = point(cell, alphas[j] / alpha0, from);
            if eq.is_some() {
                guess = eq;
            }
            previous = o;
            out[j] = o;
            tick();
        }
    };
    walk(&mut (j0 + 1..alphas.len()));
    walk(&mut (0..j0).rev());
    out
}
