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

#[cfg(feature = "parallel")]
use rayon::prelude::*;

use crate::analysis::montecarlo::{self, Outcome};
use crate::scenario::Scenario;

/// Where a one-axis sweep's verdict changes: the last value before, the
/// first after, and whether the points from there on are stable.
pub type Boundary = (f64, f64, bool);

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

/// How a point is judged; read from `runs` or `stability` (the command
/// line's `--measure`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    /// Run it and judge the run.
    Runs,
    /// Linearise at its final contact equilibrium.
    Stability,
}

/// A name that is not a [`Measure`]'s.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("'{0}' is not a measure (runs, stability)")]
pub struct UnknownMeasure(pub String);

impl std::str::FromStr for Measure {
    type Err = UnknownMeasure;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "runs" => Ok(Measure::Runs),
            "stability" => Ok(Measure::Stability),
            other => Err(UnknownMeasure(other.to_string())),
        }
    }
}

impl std::fmt::Display for Measure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Measure::Runs => "runs",
            Measure::Stability => "stability",
        })
    }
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

/// A field sweep's points (of one shard, or all), row-major over the axes.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldSweep {
    /// The axes.
    pub axes: Vec<Axis>,
    /// Each point: its index in the grid, its values (one per axis) and
    /// its result.
    pub points: Vec<(usize, Vec<f64>, PointResult)>,
}

/// Sweeps `scenario` over the grid of `axes` (one or two), judging each
/// point by `measure` with `force_tolerance`, in parallel; `tick` after
/// each point.
pub fn sweep_fields(
    scenario: &Scenario,
    axes: &[Axis],
    (measure, force_tolerance, shard): (Measure, f64, crate::analysis::montecarlo::Shard),
    tick: &(dyn Fn() + Sync),
) -> FieldSweep {
    let mut grid: Vec<Vec<f64>> = vec![Vec::new()];
    for a in axes {
        grid = grid
            .into_iter()
            .flat_map(|p| a.values.iter().map(move |v| [p.clone(), vec![*v]].concat()))
            .collect();
    }
    let law_contacts = montecarlo::law_contacts_of(scenario);
    let grid: Vec<(usize, Vec<f64>)> = grid
        .into_iter()
        .enumerate()
        .filter(|(i, _)| shard.contains(*i))
        .collect();
    let points = crate::analysis::par_iter!(grid)
        .map(|(index, values)| {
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
            (index, values, result)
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
        let mut text = String::from("point,");
        text += &self
            .axes
            .iter()
            .map(|a| a.field.clone())
            .collect::<Vec<_>>()
            .join(",");
        text += ",stable,force_error,ripple,peak_force,completion_time,max_re,error\n";
        for (index, values, r) in &self.points {
            let mut cells = vec![index.to_string()];
            cells.extend(values.iter().map(|v| v.to_string()));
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
    pub fn boundaries(&self) -> Vec<Boundary> {
        if self.axes.len() != 1 {
            return Vec::new();
        }
        let verdicts: Vec<(f64, Option<bool>)> = self
            .points
            .iter()
            .map(|(_, v, r)| (v[0], r.stable()))
            .collect();
        boundaries_of(&verdicts)
    }
}

/// Where the verdict changes between neighbours of `(value, verdict)`s in
/// axis order (undecided points skipped).
fn boundaries_of(points: &[(f64, Option<bool>)]) -> Vec<Boundary> {
    let decided: Vec<(f64, bool)> = points
        .iter()
        .filter_map(|(v, s)| s.map(|s| (*v, s)))
        .collect();
    decided
        .windows(2)
        .filter(|w| w[0].1 != w[1].1)
        .map(|w| (w[0].0, w[1].0, w[1].1))
        .collect()
}

/// Joins the `fields.csv` texts of a sweep's shards (any order) into the
/// whole sweep's, checking one header and each of the `points` grid
/// points once; with one axis also its boundaries.
pub fn merge_csv(parts: &[String], points: usize) -> Result<(String, Vec<Boundary>), String> {
    let mut header = None;
    let mut rows: Vec<(usize, &str)> = Vec::new();
    for text in parts {
        let mut lines = text.lines();
        let h = lines.next().unwrap_or_default();
        match header {
            None => header = Some(h),
            Some(first) if first != h => {
                return Err(format!(
                    "the shards are not of one sweep (header '{h}' against '{first}')"
                ))
            }
            Some(_) => {}
        }
        for line in lines {
            let index = line
                .split(',')
                .next()
                .and_then(|i| i.parse::<usize>().ok())
                .ok_or_else(|| format!("a row without its point index: '{line}'"))?;
            rows.push((index, line));
        }
    }
    rows.sort_by_key(|r| r.0);
    if rows.len() != points || rows.iter().enumerate().any(|(i, r)| r.0 != i) {
        return Err(format!(
            "the shards hold {} rows; the sweep's {points} points each need one",
            rows.len()
        ));
    }
    let header = header.unwrap_or_default();
    let one_axis = header.split(',').position(|c| c == "stable") == Some(2);
    let verdicts: Vec<(f64, Option<bool>)> = rows
        .iter()
        .filter_map(|(_, line)| {
            let cells: Vec<&str> = line.split(',').collect();
            Some((
                cells.get(1)?.parse().ok()?,
                cells.get(2)?.parse::<bool>().ok(),
            ))
        })
        .collect();
    let mut text = String::from(header) + "\n";
    for (_, line) in &rows {
        text += line;
        text += "\n";
    }
    Ok((
        text,
        if one_axis {
            boundaries_of(&verdicts)
        } else {
            Vec::new()
        },
    ))
}
