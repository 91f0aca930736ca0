//! Monte-Carlo studies: a scenario run many times with fields drawn from
//! distributions, each run judged against tolerances; what
//! `delayref montecarlo` and `delayref merge` compute.
//!
//! * A study file (`scenarios/README.md`) lists the varied fields
//!   (`[[vary]]`, any numeric dotted path) and the tolerances
//!   (`[success]`): [`Study`].
//! * Run `i`'s draws come from its own generator, seeded with
//!   [`run_seed`]`(seed, i)` alone, so a run does not depend on threads,
//!   shards or the other runs; the runs go in parallel (rayon).
//! * Each run gives a [`Row`]: its draws and its figures, or the error
//!   that stopped it (counted as a failure, never dropped). The draws are
//!   written with full precision, so `delayref run SCENARIO --set …` with a
//!   row's values repeats that run bit for bit.
//! * The report ([`report`]) is computed from the rows as written, so a
//!   run in shards merged ([`report::merge`]) gives the same files as the
//!   run in one piece.
//!
//! The force measure: over the last half of the time in which any contact
//! with a law touches, each law's contact's mean force `F̄ᵢ` (zero where it
//! does not touch); the force error is `Σ cᵢ(F̄ᵢ) − 1`, the laws'
//! equilibrium condition (`α F̄ − 1`, the relative error of `1/α`, for one
//! linear law). A run succeeds when it ends without error, the force error
//! is within the tolerance, and the path completes within the factor of its
//! planned time (its start plus its duration). A run that the watchdog
//! holds (a jam, an exhausted search) fails by the last: a held path does
//! not complete. The hold's reason is in the run's own `summary.json`
//! (`delayref run` with the row's `--set`s).

pub mod report;
mod study;

use rand::{RngExt as _, SeedableRng};
use rand_distr::Distribution as _;
#[cfg(feature = "parallel")]
use rayon::prelude::*;

pub use study::{Apply, Distribution, Study, StudyError, Success, Vary};

use crate::scenario::Scenario;
use crate::sim::{Observer, SimSample};

/// The `K`-th of `N` disjoint parts of a study: the runs `i` with
/// `i mod N = K − 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// `K`, 1-based.
    pub index: usize,
    /// `N`.
    pub count: usize,
}

impl Shard {
    /// The whole study.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parses `K/N` with `1 ≤ K ≤ N`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard '{s}': expected K/N"))?;
        let (k, n): (usize, usize) = (
            k.trim()
                .parse()
                .map_err(|_| format!("shard '{s}': K is not a number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("shard '{s}': N is not a number"))?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(format!("shard '{s}': need 1 ≤ K ≤ N"));
        }
        Ok(Self { index: k, count: n })
    }

    /// Whether run `i` is in this shard.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

/// The seed of run `index` of a study seeded with `seed`.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    splitmix(seed ^ splitmix(index as u64 ^ 0xD1B5_4A32_D192_ED03))
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One run's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct Figures {
    /// `Σ cᵢ(F̄ᵢ) − 1` (None: no law's contact touched).
    pub force_error: Option<f64>,
    /// `F̄ᵢ` per law's contact, N, in [`MonteCarlo::law_contacts`] order.
    pub forces: Vec<f64>,
    /// When the path completed, s (None: not within the run).
    pub completion_time: Option<f64>,
    /// Its planned time: start plus duration, s.
    pub planned_time: f64,
    /// Largest normal force of any contact, N.
    pub peak_force: f64,
    /// Largest |commanded torque| of any joint, N·m.
    pub peak_torque: f64,
    /// Ticks the torque QP fell back (0 without the QP).
    pub qp_fallbacks: u64,
    /// Ticks at which some commanded torque was at its joint's effort
    /// limit (within 1e-9 of it).
    pub limit_hits: u64,
    /// Arrivals at joint stops.
    pub joint_stop_hits: u64,
    /// RMS of the tick-to-tick change of `Σ cᵢ(Fᵢ)` over the same window
    /// (`α ΔF` for one linear law: issue 14's chatter measure, relative to
    /// `1/α`; None: no contact touched).
    pub ripple: Option<f64>,
}

/// What a run gave.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// It ran to the end.
    Finished(Figures),
    /// An override, the build or the run failed: the message.
    Error(String),
}

/// One run.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Its index in the study.
    pub run: usize,
    /// Its seed ([`run_seed`]).
    pub seed: u64,
    /// The value each varied field was set to, in [`Study::vary`] order.
    pub values: Vec<f64>,
    /// What it gave.
    pub outcome: Outcome,
}

impl Row {
    /// Whether the run succeeded by `success`, and if not, why.
    pub fn judge(&self, success: &Success) -> Result<(), String> {
        let f = match &self.outcome {
            Outcome::Error(e) => return Err(format!("error: {e}")),
            Outcome::Finished(f) => f,
        };
        match f.force_error {
            None => return Err("no contact with a law was touched".into()),
            Some(e) if e.abs() > success.force_tolerance => {
                return Err(format!(
                    "force error {:+.2} % (tolerance ±{:.1} %)",
                    100.0 * e,
                    100.0 * success.force_tolerance
                ))
            }
            Some(_) => {}
        }
        let limit = success.completion_factor * f.planned_time;
        match f.completion_time {
            None => Err(format!("did not complete (allowed {limit:.3} s)")),
            Some(t) if t > limit => Err(format!("completed at {t:.3} s, after {limit:.3} s")),
            Some(_) => Ok(()),
        }
    }
}

/// A study's runs (of one shard, or merged).
#[derive(Clone, Debug, PartialEq)]
pub struct MonteCarlo {
    /// The scenario file.
    pub scenario: String,
    /// The scenario's overrides before the study's draws, as command-line
    /// words (`--set PATH=VALUE`, `--unset PATH`), in order.
    pub overrides: Vec<String>,
    /// The study's varied fields.
    pub fields: Vec<String>,
    /// The contacts with a law, in the rows' force order.
    pub law_contacts: Vec<String>,
    /// The tolerances.
    pub success: Success,
    /// The study's seed.
    pub seed: u64,
    /// The study's number of runs (all shards).
    pub runs: usize,
    /// The rows, by run index.
    pub rows: Vec<Row>,
}

/// The draws of run `index`: one value per varied field, applied to the
/// scenario's own value where the entry says so.
pub fn draws(
    scenario: &Scenario,
    study: &Study,
    seed: u64,
    index: usize,
) -> Result<Vec<f64>, String> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(run_seed(seed, index));
    study
        .vary
        .iter()
        .map(|v| {
            let x = match v.dist {
                Distribution::Uniform { low, high } => low + (high - low) * rng.random::<f64>(),
                Distribution::Normal { mean, std } => {
                    let z: f64 = rand_distr::StandardNormal.sample(&mut rng);
                    mean + std * z
                }
                Distribution::LogUniform { low, high } => {
                    (low.ln() + (high.ln() - low.ln()) * rng.random::<f64>()).exp()
                }
            };
            let base = || {
                scenario
                    .get(&v.field)
                    .and_then(|b| b.as_float().or_else(|| b.as_integer().map(|i| i as f64)))
                    .ok_or_else(|| {
                        format!(
                            "{}: not a number in the scenario (needed to {:?} it)",
                            v.field, v.apply
                        )
                    })
            };
            Ok(match v.apply {
                Apply::Value => x,
                Apply::Scale => base()? * x,
                Apply::Offset => base()? + x,
            })
        })
        .collect()
}

/// The runs of `shard` of a study of `runs` runs seeded with `seed`, in
/// parallel; `tick` is called after each run.
pub fn run(
    scenario: &Scenario,
    study: &Study,
    (runs, seed, shard): (usize, u64, Shard),
    tick: &(dyn Fn() + Sync),
) -> MonteCarlo {
    let law_contacts = law_contacts_of(scenario);
    let indices: Vec<usize> = (0..runs).filter(|i| shard.contains(*i)).collect();
    let rows = super::par_iter!(indices)
        .map(|i| {
            let row = one_run(scenario, study, seed, i, &law_contacts);
            tick();
            row
        })
        .collect();
    MonteCarlo {
        scenario: scenario.path.display().to_string(),
        overrides: overrides_of(scenario),
        fields: study.vary.iter().map(|v| v.field.clone()).collect(),
        law_contacts,
        success: study.success,
        seed,
        runs,
        rows,
    }
}

/// The scenario's overrides as command-line words, for the study's record
/// and the command that repeats a run.
pub fn overrides_of(scenario: &Scenario) -> Vec<String> {
    scenario
        .overrides()
        .iter()
        .map(ToString::to_string)
        .collect()
}

/// Run `index` of a study seeded with `seed`, in the calling thread (a
/// worker of a cluster runs its runs one by one, through this).
pub fn run_one(scenario: &Scenario, study: &Study, seed: u64, index: usize) -> Row {
    one_run(scenario, study, seed, index, &law_contacts_of(scenario))
}

/// The scenario's contacts with a law, in the order of its laws.
pub fn law_contacts_of(scenario: &Scenario) -> Vec<String> {
    scenario
        .spec
        .drc
        .law
        .iter()
        .map(|l| l.contact().to_string())
        .collect()
}

fn one_run(
    scenario: &Scenario,
    study: &Study,
    seed: u64,
    index: usize,
    law_contacts: &[String],
) -> Row {
    let seed_i = run_seed(seed, index);
    let values = match draws(scenario, study, seed, index) {
        Ok(v) => v,
        Err(e) => {
            return Row {
                run: index,
                seed: seed_i,
                values: vec![f64::NAN; study.vary.len()],
                outcome: Outcome::Error(e),
            }
        }
    };
    let sets: Vec<(&str, f64)> = study
        .vary
        .iter()
        .map(|v| v.field.as_str())
        .zip(values.iter().copied())
        .collect();
    Row {
        run: index,
        seed: seed_i,
        values,
        outcome: evaluate(scenario, &sets, law_contacts),
    }
}

/// The scenario with each `(field, value)` set, run once: its figures, or
/// the error that stopped it. `law_contacts` are the contacts whose laws
/// the force measure sums (the scenario's, in order).
pub fn evaluate(scenario: &Scenario, sets: &[(&str, f64)], law_contacts: &[String]) -> Outcome {
    let figures = (|| -> Result<Figures, String> {
        let mut s = scenario.clone();
        for (field, x) in sets {
            s.set_f64(field, *x).map_err(|e| e.to_string())?;
        }
        let mut cell = s.build().map_err(|e| e.to_string())?;
        let names = cell.contact_names().to_vec();
        let laws: Vec<usize> = law_contacts
            .iter()
            .filter_map(|c| names.iter().position(|n| n == c))
            .collect();
        let mut late = LateHalf::new(laws.clone());
        late.effort = cell.model().limits().effort.iter().copied().collect();
        let summary = cell
            .summary_observed(&mut late)
            .map_err(|e| e.to_string())?;
        let rate = |c: usize, f: f64| {
            cell.controller()
                .law(laws[c])
                .map_or(0.0, |law| law.rate(f))
        };
        let forces = late.means();
        let force_error = late.touched().then(|| {
            forces
                .iter()
                .enumerate()
                .map(|(c, f)| rate(c, *f))
                .sum::<f64>()
                - 1.0
        });
        let ripple = late.touched().then(|| late.ripple(&rate));
        Ok(Figures {
            force_error,
            forces,
            completion_time: summary.completion_time,
            planned_time: cell.path_start() + cell.path_duration(),
            peak_force: summary
                .contacts
                .values()
                .map(|c| c.max_normal_force)
                .fold(0.0, f64::max),
            peak_torque: summary.max_abs_torque.iter().copied().fold(0.0, f64::max),
            qp_fallbacks: summary.qp.map_or(0, |q| q.fallbacks),
            limit_hits: late.limit_hits,
            joint_stop_hits: summary.joint_stops.values().map(|j| j.hits).sum(),
            ripple,
        })
    })();
    match figures {
        Ok(f) => Outcome::Finished(f),
        Err(e) => Outcome::Error(e),
    }
}

/// The law contacts' forces at every tick where any of them touches.
struct LateHalf {
    contacts: Vec<usize>,
    samples: Vec<f64>,
    /// The joints' effort limits, and the ticks some torque reached one.
    effort: Vec<f64>,
    limit_hits: u64,
}

impl LateHalf {
    fn new(contacts: Vec<usize>) -> Self {
        Self {
            contacts,
            samples: Vec::new(),
            effort: Vec::new(),
            limit_hits: 0,
        }
    }

    fn touched(&self) -> bool {
        !self.samples.is_empty()
    }

    /// Each contact's mean over the last half of the ticks kept.
    fn means(&self) -> Vec<f64> {
        let n = self.contacts.len();
        let ticks = self.samples.len().checked_div(n).unwrap_or(0);
        let from = ticks / 2;
        (0..n)
            .map(|c| {
                let m = ticks - from;
                if m == 0 {
                    return 0.0;
                }
                (from..ticks).map(|k| self.samples[k * n + c]).sum::<f64>() / m as f64
            })
            .collect()
    }
}

impl LateHalf {
    /// RMS of the tick-to-tick change of `Σ cᵢ(Fᵢ)` over the last half.
    fn ripple(&self, rate: &dyn Fn(usize, f64) -> f64) -> f64 {
        let n = self.contacts.len();
        let ticks = self.samples.len().checked_div(n).unwrap_or(0);
        let sum = |k: usize| {
            (0..n)
                .map(|c| rate(c, self.samples[k * n + c]))
                .sum::<f64>()
        };
        let from = ticks / 2;
        if ticks < from + 2 {
            return 0.0;
        }
        let sq: f64 = (from + 1..ticks)
            .map(|k| (sum(k) - sum(k - 1)).powi(2))
            .sum();
        (sq / (ticks - from - 1) as f64).sqrt()
    }
}

impl Observer for LateHalf {
    fn observe(&mut self, s: &SimSample) {
        if s.tau
            .iter()
            .zip(&self.effort)
            .any(|(t, e)| e.is_finite() && t.abs() >= e * (1.0 - 1e-9))
        {
            self.limit_hits += 1;
        }
        let touching = self
            .contacts
            .iter()
            .any(|&k| s.contacts.get(k).is_some_and(|c| c.normal_force > 0.0));
        if touching {
            for &k in &self.contacts {
                self.samples
                    .push(s.contacts.get(k).map_or(0.0, |c| c.normal_force));
            }
        }
    }
}
