//! Reducing a run to the numbers users look at first: [`SummaryObserver`]
//! computes them while it runs, from every tick, whatever the record rate.
//! With the directional delay the path "completes" when its on-time
//! (tangential) part does, at `t₀ + l_f`; with the scalar delay when the
//! delayed path variable reaches `l_f`.
//!
//! Memory: the observer keeps, per contact, the history of the normal
//! force while in touch (8 bytes a tick), because the steady force is the
//! mean over the last 10 % of the ticks in contact, which is not known
//! until the run ends. Everything else is a running maximum or a last value.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use serde::Serialize;

use crate::sim::{Observer, SimSample};

/// One contact over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactSummary {
    /// Largest normal force, N.
    pub max_normal_force: f64,
    /// Mean normal force over the last 10 % of the samples in contact, N
    /// (null when the contact never touched).
    pub steady_normal_force: Option<f64>,
    /// Total time in contact, s.
    pub time_in_contact: f64,
    /// Normal force at the end of the run, N.
    pub final_normal_force: f64,
    /// A flat tool's seat (a pad, a peg; absent for a ball).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pad: Option<PadSummary>,
}

/// How a flat tool (a shape with an axis: a disc, cylinder or box) sat on
/// the surface, over the ticks it pushed: its tilt (angle between its axis
/// and the contact normal) and the distance of the pressure centre from its
/// axis, which shows on which side it bears.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PadSummary {
    /// Most manifold points in touch at once.
    pub max_points: usize,
    /// Largest tilt, degrees.
    pub max_tilt_deg: f64,
    /// Mean tilt, degrees.
    pub mean_tilt_deg: f64,
    /// Largest pressure-centre offset from the axis, m.
    pub max_centre_offset: f64,
    /// Mean pressure-centre offset, m.
    pub mean_centre_offset: f64,
}

impl PadSummary {
    /// Adds one tick of contact `c` (one that pushes and has an axis).
    fn add(&mut self, c: &crate::contact::ContactState, ticks: usize) {
        let (Some(tilt), Some(offset)) = (c.tilt(), c.centre_offset()) else {
            return;
        };
        let tilt = tilt.to_degrees();
        let n = ticks as f64;
        self.max_points = self.max_points.max(c.points);
        self.max_tilt_deg = self.max_tilt_deg.max(tilt);
        self.max_centre_offset = self.max_centre_offset.max(offset);
        // Running means over the `ticks` samples so far (this one included).
        self.mean_tilt_deg += (tilt - self.mean_tilt_deg) / n;
        self.mean_centre_offset += (offset - self.mean_centre_offset) / n;
    }
}

/// What `delayref run` writes to `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// First time the path variable reached `l_f`, s (null: not within the run).
    pub completion_time: Option<f64>,
    /// Path variable `l` at the end, s.
    pub final_path_variable: f64,
    /// Delay `T` at the end, s.
    pub final_delay: f64,
    /// Per expected contact (the unexpected ones are
    /// [`unexpected_contacts`](Self::unexpected_contacts)).
    pub contacts: BTreeMap<String, ContactSummary>,
    /// Largest |commanded torque| per joint, joint order, N·m or N.
    pub max_abs_torque: Vec<f64>,
    /// Largest distance from the tool to the path's geometry, m.
    pub max_path_error: f64,
    /// Largest distance from the tool to the reference `x_d`, m.
    pub max_tracking_error: f64,
    /// Torque-QP statistics, when the QP is on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qp: Option<crate::qp::QpStats>,
    /// The joints that reached a stop of the plant (absent when none did):
    /// a controller that drives a joint into its range's end.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub joint_stops: BTreeMap<String, JointStopSummary>,
    /// The safety layer (absent without a sensor, watchdog, torque-rate
    /// limit, search or streaming loop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safety: Option<SafetySummary>,
    /// The hole search (absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchSummary>,
    /// What the contacts asked of the integrator (absent when the summary
    /// was not taken from a simulator run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub numerics: Option<NumericsSummary>,
    /// The slowed approach (`[drc.approach]`; absent without one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub approach: Option<crate::drc::approach::ApproachPlan>,
    /// The robot's meshes its URDF's load did not find (absent when it
    /// found every one): those links' contacts and drawing go without them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unresolved_meshes: Vec<UnresolvedMesh>,
    /// The contacts set aside because their link was under a plane at the
    /// start (`<link>/<object>`; absent when none was): on the plane's
    /// other side, not in it.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub under_planes: Vec<String>,
    /// The unexpected contacts that pushed (absent when none did): on
    /// links that carry no delay law, with `robot.contact_links = "all"`.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub unexpected_contacts: BTreeMap<String, UnexpectedContact>,
}

/// `summary.json`'s record of an unexpected contact: one on a link that
/// carries no delay law (a forearm on a fixture).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UnexpectedContact {
    /// When it first pushed, s.
    pub first_time: f64,
    /// Its largest normal force, N.
    pub peak_force: f64,
}

/// `summary.json`'s record of a mesh that was not found
/// ([`crate::model::LoadWarning::MissingMesh`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnresolvedMesh {
    /// The link.
    pub link: String,
    /// `"collision"` or `"visual"`.
    pub role: String,
    /// The file name as the URDF writes it.
    pub filename: String,
    /// Each place searched, as `"mechanism: path"`.
    pub searched: Vec<String>,
}

impl std::fmt::Display for UnresolvedMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "link '{}': {} mesh '{}' not found (searched {})",
            self.link,
            self.role,
            self.filename,
            if self.searched.is_empty() {
                // The model's own words for an empty search.
                crate::model::package::Searched(&[]).to_string()
            } else {
                self.searched.join("; ")
            }
        )
    }
}

impl UnresolvedMesh {
    /// The model's unresolved meshes.
    pub fn of(model: &crate::model::Model) -> Vec<Self> {
        model
            .unresolved_meshes()
            .filter_map(|w| match w {
                crate::model::LoadWarning::MissingMesh {
                    link,
                    role,
                    filename,
                    searched,
                } => Some(Self {
                    link: link.clone(),
                    role: role.to_string(),
                    filename: filename.clone(),
                    searched: searched
                        .iter()
                        .map(|p| {
                            crate::model::package::Searched(std::slice::from_ref(p)).to_string()
                        })
                        .collect(),
                }),
                _ => None,
            })
            .collect()
    }
}

/// `summary.json`'s `numerics`: the integrator, the substeps it took, and
/// per contact that touched the largest `ω dt`, `(b/m) dt` and
/// `(c_f/m) dt` met, with when ([`crate::sim::Numerics`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NumericsSummary {
    /// The settings it ran at.
    #[serde(flatten)]
    pub settings: crate::sim::NumericsSettings,
    /// The run's figures.
    #[serde(flatten)]
    pub run: crate::sim::Numerics,
    /// Per contact that touched, by name.
    pub contacts: BTreeMap<String, crate::sim::ContactNumerics>,
}

impl NumericsSummary {
    /// The simulator's numerics with its settings and its contacts named.
    pub fn new(sim: &crate::sim::Simulator) -> Self {
        let numerics = sim.numerics();
        let names = sim.contacts().names();
        Self {
            settings: sim.settings().into(),
            run: numerics.clone(),
            contacts: names
                .iter()
                .zip(&numerics.contacts)
                .filter(|(_, c)| c.touched)
                .map(|(n, c)| (n.to_string(), *c))
                .collect(),
        }
    }
}

/// Where the hole search ([`crate::drc::SpiralSearch`]) took the reference.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct SearchSummary {
    /// The search's offset of the reference at the end (world), m: where
    /// it found the hole, relative to the planned axis.
    pub final_offset: [f64; 3],
    /// Its length, m.
    pub final_radius: f64,
    /// The largest offset over the run, m.
    pub max_radius: f64,
}

/// What the safety layer did over the run: every limit hit counted.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SafetySummary {
    /// The watchdog's hold, if it tripped.
    pub hold: Option<HoldSummary>,
    /// Control ticks in which each watchdog condition held.
    pub triggers: crate::drc::TriggerCounts,
    /// Ticks whose torque command the torque-rate limit clamped (absent
    /// without the limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_rate_hits: Option<u64>,
    /// A streaming loop's shaping counts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stream: Option<crate::control::StreamLimitHits>,
    /// Why the path stalled, when it did without a hold: a force the laws
    /// saw while nothing touched (a biased sensor, an uncompensated tool)
    /// made `Σ c(F) ≥ 1`. With the directional delay the tangential part
    /// still completes on time, in the air.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stall: Option<String>,
    /// Largest force the laws saw while nothing touched, N.
    pub free_air_force_max: f64,
    /// Whether the sensor's tare had its readings by the end.
    pub tare_done: bool,
}

/// The watchdog's first trip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoldSummary {
    /// s.
    pub t: f64,
    /// In words.
    pub reason: String,
    /// The trigger and its values.
    pub trigger: crate::drc::HoldReason,
}

/// One joint's stops over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointStopSummary {
    /// Arrivals at a stop.
    pub hits: u64,
    /// The first, s.
    pub first: f64,
}

fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// What [`SummaryObserver`] needs to know about the cell besides the record.
#[derive(Clone, Copy, Debug)]
pub struct SummaryContext<'a> {
    /// Contact names, index order.
    pub contact_names: &'a [String],
    /// Number of joints.
    pub nv: usize,
    /// `l_f`, s.
    pub path_duration: f64,
    /// Path start time `t₀`, s.
    pub path_start: f64,
    /// Directional delay: the path completes on time (the surface part).
    pub directional: bool,
    /// The path geometry as a dense polyline.
    pub path_samples: &'a [Vector3<f64>],
    /// The DRC has a hole search.
    pub search: bool,
    /// The contacts on links that carry no delay law, by index.
    pub unexpected: &'a [usize],
}

/// Computes the [`Summary`] while a run goes, from every tick.
#[derive(Clone, Debug)]
pub struct SummaryObserver {
    path_duration: f64,
    path_start: f64,
    directional: bool,
    path_error: PathError,
    times: (Option<f64>, Option<f64>),
    completion: Option<f64>,
    last: (f64, f64),
    max_force: Vec<f64>,
    /// Per contact: when it first pushed, s.
    first_touch: Vec<Option<f64>>,
    /// The contacts on links with no delay law.
    unexpected: Vec<usize>,
    touching: Vec<Vec<f64>>,
    final_force: Vec<f64>,
    /// Per contact: the flat tool's seat, and the ticks it was seen.
    pads: Vec<(PadSummary, usize)>,
    max_abs_torque: Vec<f64>,
    max_tracking_error: f64,
    /// Largest law force with no contact touching, and the first time the
    /// path stalled (`l̇ ≤ 0`, not held) with no contact touching.
    free_air: (f64, Option<(f64, f64)>),
    /// The search's offset at the last tick and its largest length.
    search: (Vector3<f64>, f64),
}

impl SummaryObserver {
    /// An observer for a cell described by `ctx`.
    pub fn new(ctx: &SummaryContext) -> Self {
        let n = ctx.contact_names.len();
        Self {
            path_duration: ctx.path_duration,
            path_start: ctx.path_start,
            directional: ctx.directional,
            path_error: PathError::new(ctx.path_samples),
            times: (None, None),
            completion: None,
            last: (f64::NAN, f64::NAN),
            max_force: vec![0.0; n],
            first_touch: vec![None; n],
            unexpected: ctx.unexpected.to_vec(),
            touching: vec![Vec::new(); n],
            pads: vec![(PadSummary::default(), 0); n],
            final_force: vec![0.0; n],
            max_abs_torque: vec![0.0; ctx.nv],
            max_tracking_error: 0.0,
            free_air: (0.0, None),
            search: (Vector3::zeros(), 0.0),
        }
    }

    /// The run's safety section from the controller's report.
    pub fn safety(
        &self,
        report: &crate::drc::SafetyReport,
        torque_rate_limited: bool,
    ) -> SafetySummary {
        let stall = match self.free_air.1 {
            Some((t, f)) => Some(format!(
                "the path stalled at t = {t:.3} s with nothing in contact: the laws saw {f:.2} N there and up to {:.2} N (Σ c(F) ≥ 1); tare the sensor and compensate the tool's weight",
                self.free_air.0
            )),
            _ => None,
        };
        SafetySummary {
            hold: report.watchdog.trip.map(|(t, reason)| HoldSummary {
                t,
                reason: reason.to_string(),
                trigger: reason,
            }),
            triggers: report.watchdog.counts,
            torque_rate_hits: torque_rate_limited.then_some(report.torque_rate_hits),
            stream: report.stream,
            stall,
            free_air_force_max: self.free_air.0,
            tare_done: report.tare_done,
        }
    }

    /// The summary of what was observed (`ctx` gives the contact names).
    pub fn finish(self, ctx: &SummaryContext) -> Summary {
        let dt = match self.times {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let mut contacts = BTreeMap::new();
        for (k, name) in ctx.contact_names.iter().enumerate() {
            if self.unexpected.contains(&k) {
                continue;
            }
            let touching = &self.touching[k];
            contacts.insert(
                name.clone(),
                ContactSummary {
                    max_normal_force: self.max_force[k],
                    steady_normal_force: steady(touching),
                    time_in_contact: touching.len() as f64 * dt,
                    final_normal_force: self.final_force[k],
                    pad: (self.pads[k].1 > 0).then(|| self.pads[k].0.clone()),
                },
            );
        }
        Summary {
            completion_time: self.completion,
            final_path_variable: self.last.0,
            final_delay: self.last.1,
            contacts,
            max_abs_torque: self.max_abs_torque,
            max_path_error: self.path_error.max,
            max_tracking_error: self.max_tracking_error,
            qp: None,
            joint_stops: BTreeMap::new(),
            safety: None,
            search: ctx.search.then(|| SearchSummary {
                final_offset: self.search.0.into(),
                final_radius: self.search.0.norm(),
                max_radius: self.search.1,
            }),
            numerics: None,
            approach: None,
            unresolved_meshes: Vec::new(),
            under_planes: Vec::new(),
            unexpected_contacts: self
                .unexpected
                .iter()
                .filter_map(|&k| {
                    let first_time = self.first_touch.get(k).copied().flatten()?;
                    let contact = UnexpectedContact {
                        first_time,
                        peak_force: self.max_force[k],
                    };
                    Some((ctx.contact_names[k].clone(), contact))
                })
                .collect(),
        }
    }
}

/// Mean over the last 10 % (at least one) of the in-contact forces.
fn steady(touching: &[f64]) -> Option<f64> {
    let tail = touching.len() / 10;
    (!touching.is_empty()).then(|| {
        let part = &touching[touching.len() - tail.max(1)..];
        part.iter().sum::<f64>() / part.len() as f64
    })
}

/// The largest distance from the tool to the sampled path over a run,
/// measured incrementally with the same result as scanning every segment
/// at every tick.
///
/// The distance at a tick is at most its distance to the segments around
/// the one that was nearest at the last scan ([`WINDOW`] either side).
/// Where that bound is within the running maximum, the tick cannot raise
/// it and no more is measured. Otherwise the path is scanned from that
/// bound down, block by block ([`BLOCK`] segments, each with a bounding
/// sphere): a block whose sphere is farther than the nearest segment found
/// so far cannot hold a nearer one and is passed over. The maximum is the
/// same number, bit for bit: a skipped tick's distance is at most the
/// maximum already met, and a passed-over segment is farther than the one
/// kept. (Scanning all 2000 segments of a polishing path at every tick was
/// 77 % of a Monte-Carlo study's time.)
#[derive(Clone, Debug)]
struct PathError {
    samples: Vec<Vector3<f64>>,
    /// Per block of [`BLOCK`] segments: the centre and radius of a sphere
    /// holding its samples.
    blocks: Vec<(Vector3<f64>, f64)>,
    /// The nearest segment at the last scan.
    nearest: usize,
    /// The largest distance so far, m (0 before any).
    max: f64,
}

/// Segments on each side of the last nearest one, scanned first: when they
/// hold a segment no farther than the maximum so far, the tick changes
/// nothing, and otherwise every block is scanned. So the maximum does not
/// depend on this width, only the time does: at a polishing speed the
/// nearest segment moves about one every few ticks.
const WINDOW: usize = 3;
/// Segments per bounding sphere.
const BLOCK: usize = 32;
/// What a sphere's bound gives away to rounding, m: a block is passed over
/// only when it is farther than the nearest segment by more.
const BOUND_MARGIN: f64 = 1e-9;

impl PathError {
    fn new(samples: &[Vector3<f64>]) -> Self {
        let segments = samples.len().saturating_sub(1);
        let blocks = (0..segments.div_ceil(BLOCK))
            .map(|b| {
                let points = &samples[b * BLOCK..=((b + 1) * BLOCK).min(segments)];
                let (lo, hi) = points.iter().fold(
                    (points[0], points[0]),
                    |(lo, hi): (Vector3<f64>, Vector3<f64>), p| (lo.inf(p), hi.sup(p)),
                );
                let centre = (lo + hi) * 0.5;
                let radius = points
                    .iter()
                    .map(|p| (p - centre).norm())
                    .fold(0.0, f64::max);
                (centre, radius)
            })
            .collect();
        Self {
            samples: samples.to_vec(),
            blocks,
            nearest: 0,
            max: 0.0,
        }
    }

    /// Of segments `range` and `best` (a distance and its segment), the
    /// nearer to `p`.
    fn nearest_in(
        &self,
        p: &Vector3<f64>,
        range: std::ops::Range<usize>,
        best: (f64, usize),
    ) -> (f64, usize) {
        range
            .map(|i| {
                (
                    point_segment_distance(p, &self.samples[i], &self.samples[i + 1]),
                    i,
                )
            })
            .fold(best, |best, (d, i)| if d < best.0 { (d, i) } else { best })
    }

    /// Takes the tool at `p` into the maximum.
    fn observe(&mut self, p: &Vector3<f64>) {
        let segments = self.samples.len().saturating_sub(1);
        if segments == 0 {
            return;
        }
        let lo = self.nearest.saturating_sub(WINDOW);
        let hi = (self.nearest + WINDOW + 1).min(segments);
        let mut best = self.nearest_in(p, lo..hi, (f64::INFINITY, self.nearest));
        if best.0 <= self.max {
            return;
        }
        for (b, (centre, radius)) in self.blocks.iter().enumerate() {
            if (p - centre).norm() - radius - BOUND_MARGIN > best.0 {
                continue;
            }
            best = self.nearest_in(p, b * BLOCK..((b + 1) * BLOCK).min(segments), best);
        }
        if best.0.is_finite() {
            self.nearest = best.1;
            self.max = self.max.max(best.0);
        }
    }
}

impl Observer for SummaryObserver {
    fn observe(&mut self, s: &SimSample) {
        match self.times {
            (None, _) => self.times.0 = Some(s.t),
            (Some(_), None) => self.times.1 = Some(s.t),
            _ => {}
        }
        let g = &s.signals;
        if self.completion.is_none() {
            let done = if self.directional {
                s.t - g.held_time - self.path_start >= self.path_duration
            } else {
                g.path_variable >= self.path_duration
            };
            if done {
                self.completion = Some(s.t);
            }
        }
        self.last = (g.path_variable, g.delay);
        self.search = (g.search_offset, self.search.1.max(g.search_offset.norm()));
        for (k, c) in s.contacts.iter().take(self.max_force.len()).enumerate() {
            let f = c.normal_force;
            self.max_force[k] = self.max_force[k].max(f);
            if f > 0.0 {
                self.touching[k].push(f);
                self.first_touch[k].get_or_insert(s.t);
                if c.tilt().is_some() {
                    let (pad, ticks) = &mut self.pads[k];
                    *ticks += 1;
                    pad.add(c, *ticks);
                }
            }
            self.final_force[k] = f;
        }
        if s.contacts.iter().all(|c| c.normal_force <= 0.0) {
            self.free_air.0 = self.free_air.0.max(g.law_force);
            let stalled = g.delay_rate >= 1.0 && !g.path_held && g.law_force > 0.0;
            if stalled && self.free_air.1.is_none() {
                self.free_air.1 = Some((s.t, g.law_force));
            }
        }
        for (m, t) in self.max_abs_torque.iter_mut().zip(s.tau) {
            *m = m.max(t.abs());
        }
        let p = g.tool_position;
        self.path_error.observe(&p);
        self.max_tracking_error = self
            .max_tracking_error
            .max((p - g.reference_position).norm());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The maximum over `points` of the distance to every segment, as the
    /// summary measured it before [`PathError`].
    fn brute_force(samples: &[Vector3<f64>], points: &[Vector3<f64>]) -> f64 {
        points
            .iter()
            .map(|p| {
                samples
                    .windows(2)
                    .map(|w| point_segment_distance(p, &w[0], &w[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_incremental_path_error_is_the_full_scans_bit_for_bit() {
        // A raster's polyline (three passes, 1 mm samples) and tools that
        // follow it with a wobble, wander off it and jump along it.
        let mut samples = Vec::new();
        for pass in 0..3 {
            for i in 0..=120 {
                let x = if pass % 2 == 0 { i } else { 120 - i } as f64 * 1e-3;
                samples.push(Vector3::new(x, pass as f64 * 0.025, 0.4));
            }
        }
        let mut state = 12345u64;
        let mut noise = || {
            // A 64-bit LCG (Knuth's MMIX constants), in [−1, 1).
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        for (wobble, jump) in [(1e-4, 0), (5e-3, 0), (2e-2, 37)] {
            let points: Vec<Vector3<f64>> = (0..2000)
                .map(|t| {
                    let k = (t * 363 / 2000 + jump * (t % 3)) % samples.len();
                    samples[k] + Vector3::new(noise(), noise(), noise()) * wobble
                })
                .collect();
            let mut e = PathError::new(&samples);
            for p in &points {
                e.observe(p);
            }
            assert_eq!(e.max, brute_force(&samples, &points), "wobble {wobble}");
            assert!(e.max > 0.5 * wobble, "{} against {wobble}", e.max);
        }
        // No segment: nothing measured; a NaN position is skipped.
        let mut e = PathError::new(&samples[..1]);
        e.observe(&Vector3::zeros());
        assert_eq!(e.max, 0.0);
        let mut e = PathError::new(&samples);
        e.observe(&Vector3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(e.max, 0.0);
    }
}
