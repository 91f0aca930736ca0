//! The run the analysis starts from: the cell simulated as configured,
//! its force trace judged ([`TraceStats`]), the tick the operating point
//! is taken at, and the cycle a run ends in when it has no fixed point.

use nalgebra::Vector3;
use serde::Serialize;

use super::SampledError;
use crate::analysis::trace::{TraceStats, OUT_OF_CONTACT_FROM};
use crate::cell::Cell;
use crate::control::Controller;

/// Tangential reference speed above which an operating point slides, m/s.
pub const SLIDING_SPEED: f64 = 1e-3;

/// Where the map is linearised.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum OperatingKind {
    /// Mid-pass: the path's clock frozen at a tick of steady sliding, the
    /// surface moving under the tool at minus the pass's velocity so that
    /// friction slides as it does in the pass.
    Sliding {
        /// The pass's tangential velocity (world), m/s.
        velocity: [f64; 3],
    },
    /// At rest: the last tick in touch (a press, the paper's rig).
    AtRest,
}

/// One control tick of the run, as the choice of the operating point needs it.
#[derive(Clone, Copy, Debug)]
struct Tick {
    t: f64,
    force: f64,
    /// The reference velocity's part along the surface, m/s.
    tangential: Vector3<f64>,
}

/// The run: its ticks and the cells kept along it (between
/// `advance_to_tick` and the tick).
pub(super) struct Run {
    ticks: Vec<Tick>,
    snapshots: Vec<(usize, Cell)>,
    /// The force trace's figures (None: never in touch).
    pub stats: Option<TraceStats>,
    /// The run failed at its end (diverged, refused): the error.
    pub failure: Option<crate::sim::SimError>,
    /// The cell had noise, which the run and the map leave out
    /// ([`Simulator::silence_noise`](crate::sim::Simulator::silence_noise)).
    pub noise_removed: bool,
}

impl Run {
    /// Simulates `cell` from its initial state, keeping about 64 cells along the way.
    pub(super) fn simulate(cell: &Cell, alpha: f64) -> Result<Self, SampledError> {
        let mut cell = cell.clone();
        let noise_removed = cell.simulator_mut().silence_noise();
        cell.reset()?;
        let judged = judged_contact(&cell);
        let n = cell.simulator().control_ticks() as usize;
        let every = (n / 64).max(1);
        let mut ticks = Vec::with_capacity(n + 1);
        let mut snapshots = Vec::new();
        let mut failure = None;
        let mut normal = Vector3::zeros();
        {
            let (sim, c) = cell.parts_mut();
            sim.start(c)?;
        }
        ticks.push(record(&cell, judged, &mut normal));
        for i in 1..=n {
            let r = {
                let (sim, c) = cell.parts_mut();
                sim.advance_to_tick(c)
            };
            if let Err(e) = r {
                failure = Some(e);
                break;
            }
            if i % every == 0 {
                snapshots.push((i, cell.clone()));
            }
            let r = {
                let (sim, c) = cell.parts_mut();
                sim.run_tick(c)
            };
            if let Err(e) = r {
                failure = Some(e);
                break;
            }
            ticks.push(record(&cell, judged, &mut normal));
        }
        let t: Vec<f64> = ticks.iter().map(|k| k.t).collect();
        let f: Vec<f64> = ticks.iter().map(|k| k.force).collect();
        Ok(Self {
            stats: TraceStats::new(&t, &f, alpha),
            ticks,
            snapshots,
            failure,
            noise_removed,
        })
    }

    /// The ticks the operating points are taken at, and their kinds: the
    /// tick nearest `at` if given; else, over the contact from
    /// [`OUT_OF_CONTACT_FROM`] after the first touch to the last tick in
    /// touch, one tick of steady sliding per direction the reference
    /// slides in (a raster's passes there and back: friction's moment
    /// through the arm differs with the direction), nearest the middle of
    /// that direction's ticks, and the last tick in touch when the
    /// reference is at rest there. Steady: the tangential speed above
    /// [`SLIDING_SPEED`] and within 5 % of the median of the ticks that
    /// slide, its direction within 1° 20 ticks either side.
    pub(super) fn points(
        &self,
        at: Option<f64>,
    ) -> Result<Vec<(usize, OperatingKind)>, SampledError> {
        let end = self.ticks.last().map_or(0.0, |k| k.t);
        let stats = self.stats.ok_or(SampledError::NoContact { t: end })?;
        let last = self
            .ticks
            .iter()
            .rposition(|k| k.force > 0.0)
            .ok_or(SampledError::NoContact { t: end })?;
        let kind = |i: usize| {
            let v = self.ticks[i].tangential;
            if v.norm() > SLIDING_SPEED {
                OperatingKind::Sliding {
                    velocity: [v.x, v.y, v.z],
                }
            } else {
                OperatingKind::AtRest
            }
        };
        if let Some(at) = at {
            if at > end + 1e-12 {
                return Err(SampledError::TimeNotReached { at, end });
            }
            let i = self
                .ticks
                .iter()
                .position(|k| k.t >= at - 1e-12)
                .unwrap_or(last);
            return Ok(vec![(i, kind(i))]);
        }
        let from_t = stats.first_touch_time + OUT_OF_CONTACT_FROM;
        let from = self
            .ticks
            .iter()
            .position(|k| k.t >= from_t)
            .unwrap_or(last)
            .min(last);
        let mut out: Vec<(usize, OperatingKind)> = self
            .steady(from, last)
            .into_iter()
            .map(|i| (i, kind(i)))
            .collect();
        if out.is_empty() || matches!(kind(last), OperatingKind::AtRest) {
            out.push((last, kind(last)));
        }
        Ok(out)
    }

    /// Ticks of steady sliding in `from..=last`, one per direction,
    /// nearest the middle of that direction's steady ticks.
    fn steady(&self, from: usize, last: usize) -> Vec<usize> {
        let mut speeds: Vec<f64> = self.ticks[from..=last]
            .iter()
            .map(|k| k.tangential.norm())
            .filter(|s| *s > SLIDING_SPEED)
            .collect();
        if speeds.is_empty() {
            return Vec::new();
        }
        speeds.sort_by(f64::total_cmp);
        let median = speeds[speeds.len() / 2];
        let w = 20;
        let steady = |i: usize| {
            let v = self.ticks[i].tangential;
            if (v.norm() - median).abs() > 0.05 * median || i < from + w || i + w > last {
                return false;
            }
            [i - w, i + w].iter().all(|&j| {
                let u = self.ticks[j].tangential;
                u.norm() > 0.0 && u.angle(&v) < 1f64.to_radians()
            })
        };
        // Group the steady ticks by direction (within 10°).
        let mut groups: Vec<(Vector3<f64>, Vec<usize>)> = Vec::new();
        for i in (from..=last).filter(|&i| steady(i)) {
            let v = self.ticks[i].tangential;
            match groups
                .iter_mut()
                .find(|(d, _)| d.angle(&v) < 10f64.to_radians())
            {
                Some((_, g)) => g.push(i),
                None => groups.push((v, vec![i])),
            }
        }
        groups.iter().map(|(_, g)| g[g.len() / 2]).collect()
    }

    /// The cell at tick `i`, between `advance_to_tick` and the tick.
    pub(super) fn cell_at(&self, i: usize) -> Result<Cell, SampledError> {
        let (from, cell) = self
            .snapshots
            .iter()
            .rev()
            .find(|(k, _)| *k <= i)
            .ok_or(SampledError::NoContact { t: 0.0 })?;
        let mut cell = cell.clone();
        for _ in *from..i {
            let (sim, c) = cell.parts_mut();
            sim.run_tick(c)?;
            sim.advance_to_tick(c)?;
        }
        Ok(cell)
    }

    /// The cycle over the last half of the contact ([`LimitCycle`]).
    pub(super) fn limit_cycle(&self) -> Option<LimitCycle> {
        let stats = self.stats?;
        let i0 = stats.first_touch;
        let half = i0 + (self.ticks.len() - i0) / 2;
        let tail = &self.ticks[half..];
        if tail.len() < 4 {
            return None;
        }
        let (lo, hi) = tail
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |m, k| {
                (m.0.min(k.force), m.1.max(k.force))
            });
        let mean = tail.iter().map(|k| k.force).sum::<f64>() / tail.len() as f64;
        let crossings = tail
            .windows(2)
            .filter(|w| (w[0].force - mean) * (w[1].force - mean) < 0.0)
            .count();
        let span = tail[tail.len() - 1].t - tail[0].t;
        Some(LimitCycle {
            amplitude: 0.5 * (hi - lo),
            frequency_hz: if span > 0.0 {
                crossings as f64 / (2.0 * span)
            } else {
                0.0
            },
            mean_force: mean,
            min_force: lo,
            max_force: hi,
            chatter: stats.chatter,
            out_of_contact: stats.out_of_contact,
        })
    }
}

/// Where no fixed point exists: the run's force over the last half of the
/// contact.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LimitCycle {
    /// Half the force's range, N.
    pub amplitude: f64,
    /// Crossings of its mean / 2 per second, Hz.
    pub frequency_hz: f64,
    /// Its mean, N.
    pub mean_force: f64,
    /// Its least, N (0: the tool leaves the surface).
    pub min_force: f64,
    /// Its largest, N.
    pub max_force: f64,
    /// α · RMS of its tick-to-tick change ([`TraceStats::chatter`]).
    pub chatter: f64,
    /// Fraction of the contact out of touch ([`TraceStats::out_of_contact`]).
    pub out_of_contact: f64,
}

/// The contact of the first law.
fn judged_contact(cell: &Cell) -> Option<usize> {
    let first = cell.laws().first()?;
    cell.contact_names().iter().position(|c| *c == first.0)
}

/// The tick's record; `normal` is the contact's last normal in touch,
/// kept for the ticks out of touch.
fn record(cell: &Cell, judged: Option<usize>, normal: &mut Vector3<f64>) -> Tick {
    let sim = cell.simulator();
    let state = judged.and_then(|k| sim.contacts().states().get(k));
    let force = state.map_or(0.0, |s| if s.active { s.normal_force } else { 0.0 });
    if let Some(s) = state.filter(|s| s.active && s.normal_force > 0.0) {
        *normal = s.normal;
    }
    let v = cell.controller().signals().reference_velocity;
    let n = *normal;
    Tick {
        t: sim.time(),
        force,
        tangential: v - n * n.dot(&v),
    }
}
