//! Sweeps over any dotted field (one or two axes, the values given): each
//! grid point is the scenario with those fields set, judged by a run or by
//! the stability analysis. What `delayref sweep --field` computes.
//!
//! Criteria, stated where they are used:
//! * [`Measure::Runs`]: a point is **stable** when its run ends without
//!   error, the force's ripple (RMS of the tick-to-tick change of
//!   `Σ c(F)` over the last half of the contact, [`RIPPLE_LIMIT`]) stays
//!   below 0.02, and the force error `Σ c(F̄) − 1` is within the
//!   tolerance. This sees what the linearisation does not: actuator
//!   latency, dry friction, joint stops, contact loss.
//! * [`Measure::Stability`]: the largest deciding real part of the closed
//!   loop linearised at the run's final contact equilibrium (continuous
//!   control, an ideal actuator): stable below 0.

use rayon::prelude::*;

use crate::analysis::montecarlo::{self, Outcome};
use crate::scenario::Scenario;

/// A run's ripple above this is chatter (issue 14's measure and bound).
pub const RIPPLE_LIMIT: f64 = 0.02;

/// One axis: a field and its values, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The dotted path.
    pub field: String,
    /// The values.
    pub values: Vec<f64>,
}

impl Axis {
    /// Parses `PATH=V1,V2,…`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (field, values) = s
            .split_once('=')
            .ok_or_else(|| format!("--field {s}: expected PATH=V1,V2,…"))?;
        let values = values
            .split(',')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("--field {s}: '{v}' is not a finite number"))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            field: field.trim().to_string(),
            values,
        })
    }
}

/// How a point is judged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Measure {
    /// Run it and judge the run.
    Runs,
    /// Linearise at its final contact equilibrium.
    Stability,
}

/// What one point gave.
#[derive(Clone, Debug, PartialEq)]
pub enum PointResult {
    /// [`Measure::Runs`]: the run and whether it counts as stable.
    Run {
        /// The run.
        outcome: Outcome,
        /// The criterion's verdict.
        stable: bool,
    },
    /// [`Measure::Stability`]: the largest deciding real part, 1/s (None:
    /// no contact equilibrium found, or the cell did not build).
    Stability(Option<f64>),
}

impl PointResult {
    /// Stable by the criterion of its measure (None: undecided).
    pub fn stable(&self) -> Option<bool> {
        match self {
            PointResult::Run { stable, .. } => Some(*stable),
            PointResult::Stability(re) => re.map(|r| r < 0.0),
        }
    }
}

/// A field sweep's points, row-major over the axes.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldSweep {
    /// The axes.
    pub axes: Vec<Axis>,
    /// Each point's values (one per axis) and result.
    pub points: Vec<(Vec<f64>, PointResult)>,
}

/// Sweeps `scenario` over the grid of `axes` (one or two), judging each
/// point by `measure` with `force_tolerance`, in parallel; `tick` after
/// each point.
pub fn sweep_fields(
    scenario: &Scenario,
    axes: &[Axis],
    (measure, force_tolerance): (Measure, f64),
    tick: &(dyn Fn() + Sync),
) -> FieldSweep {
    let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
    for a in axes {
        grid = grid
            .into_iter()
            .flat_map(|p| a.values.iter().map(move |v| [p.clone(), vec![*v]].concat()))
            .collect();
    }
    let law_contacts: Vec<String> = scenario
        .spec
        .drc
        .get_ref()
        .law
        .iter()
        .map(|l| l.contact().to_string())
        .collect();
    let points = grid
        .into_par_iter()
        .map(|values| {
            let sets: Vec<(&str, f64)> = axes
                .iter()
                .map(|a| a.field.as_str())
                .zip(values.iter().copied())
                .collect();
            let result = match measure {
                Measure::Runs => {
                    let outcome = montecarlo::evaluate(scenario, &sets, &law_contacts);
                    let stable = match &outcome {
                        Outcome::Finished(f) => {
                            f.ripple.is_some_and(|r| r <= RIPPLE_LIMIT)
                                && f.force_error.is_some_and(|e| e.abs() <= force_tolerance)
                        }
                        Outcome::Error(_) => false,
                    };
                    PointResult::Run { outcome, stable }
                }
                Measure::Stability => {
                    let mut s = scenario.clone();
                    let built = sets
                        .iter()
                        .try_for_each(|(f, x)| s.set_f64(f, *x).map(|_| ()))
                        .ok()
                        .and_then(|_| s.build().ok());
                    PointResult::Stability(
                        built.and_then(crate::analysis::stability::final_equilibrium_real_part),
                    )
                }
            };
            tick();
            (values, result)
        })
        .collect();
    FieldSweep {
        axes: axes.to_vec(),
        points,
    }
}

impl FieldSweep {
    /// The CSV: the axes' values, `stable` (`true`, `false`, `undecided`),
    /// and per measure the run's figures or the real part.
    pub fn csv(&self) -> String {
        let mut text = self
            .axes
            .iter()
            .map(|a| a.field.clone())
            .collect::<Vec<_>>()
            .join(",");
        text += ",stable,force_error,ripple,peak_force,completion_time,max_re,error\n";
        for (values, r) in &self.points {
            let mut cells: Vec<String> = values.iter().map(|v| v.to_string()).collect();
            cells.push(match r.stable() {
                Some(s) => s.to_string(),
                None => "undecided".into(),
            });
            let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
            match r {
                PointResult::Run {
                    outcome: Outcome::Finished(f),
                    ..
                } => cells.extend([
                    opt(f.force_error),
                    opt(f.ripple),
                    f.peak_force.to_string(),
                    opt(f.completion_time),
                    String::new(),
                    String::new(),
                ]),
                PointResult::Run {
                    outcome: Outcome::Error(e),
                    ..
                } => {
                    cells.extend(std::iter::repeat_n(String::new(), 5));
                    cells.push(format!("\"{}\"", e.replace('"', "'")));
                }
                PointResult::Stability(re) => {
                    cells.extend(std::iter::repeat_n(String::new(), 4));
                    cells.push(opt(*re));
                    cells.push(String::new());
                }
            }
            text += &(cells.join(",") + "\n");
        }
        text
    }

    /// Along a one-axis sweep, each place where the verdict changes
    /// between neighbouring values: `(last value before, first after,
    /// stable after)`.
    pub fn boundaries(&self) -> Vec<(f64, f64, bool)> {
        if self.axes.len() != 1 {
            return Vec::new();
        }
        self.points
            .windows(2)
            .filter_map(|w| {
                let (a, b) = (w[0].1.stable()?, w[1].1.stable()?);
                (a != b).then_some((w[0].0[0], w[1].0[0], b))
            })
            .collect()
    }
}
