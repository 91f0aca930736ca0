//! The frozen-time map of one control period ([`TickMap`]), its
//! finite-difference Jacobian and its fixed point.

use nalgebra::{DMatrix, DVector};

use super::SampledError;
use crate::cell::Cell;

/// A fixed point `w` of the map and its Jacobian `∂Φ/∂w` there.
pub type FixedPoint = (Vec<f64>, DMatrix<f64>);

/// Newton iterations of [`TickMap::fixed_point`] (each of its attempts).
pub const NEWTON_ITERATIONS: usize = 20;

/// The map `w_k → w_{k+1}` of `ticks` control periods of a cell held in
/// the state just before a control tick at `t*` (module docs of
/// [`super`]): the state is the simulator's tick state
/// ([`Simulator::visit_tick_state`](crate::sim::Simulator::visit_tick_state))
/// with the delay `T` replaced by the path variable `l = t* − t₀ − T`,
/// and every evaluation starts from the same cell at `t*`, so the path's
/// own clock stays at `t*` while `l` moves.
pub struct TickMap {
    base: Cell,
    scratch: Cell,
    /// Index of `l` in `w`.
    path_index: usize,
    /// The stiction anchors' indices in `w` (after `x`): held in Newton's
    /// step, as a stuck point's anchor is under the map.
    anchors: std::ops::Range<usize>,
    start_time: f64,
    t: f64,
    ticks: usize,
    period: f64,
    len: usize,
    /// Map evaluations so far, and the most allowed.
    evaluations: u64,
    budget: u64,
    buffer: Vec<f64>,
    /// Normal forces in touch at the last evaluation's first tick, by contact.
    forces: Vec<(usize, f64)>,
    /// The least penetration in touch there, m.
    depth: f64,
    /// The last fixed point found had `l` held.
    held: bool,
}

impl TickMap {
    /// The map of `ticks` periods from `base` (a cell between
    /// [`advance_to_tick`](crate::sim::Simulator::advance_to_tick) and its
    /// tick), allowing `budget` evaluations in all.
    pub fn new(mut base: Cell, ticks: usize, budget: u64) -> Result<Self, SampledError> {
        let nv = base.model().nv();
        let delay = base.controller().delay_state();
        let mut buffer = Vec::new();
        let (sim, c) = base.parts_mut();
        sim.read_tick_state(c, &mut buffer);
        let nx = sim.state_len_for(c);
        let anchors = nx..nx + sim.contacts().stiction_state_len();
        Ok(Self {
            anchors,
            t: base.simulator().time(),
            period: base.simulator().control_period(),
            path_index: 2 * nv + delay.index,
            start_time: delay.start_time,
            len: buffer.len(),
            scratch: base.clone(),
            base,
            ticks: ticks.max(1),
            evaluations: 0,
            budget,
            buffer,
            forces: Vec::new(),
            depth: f64::INFINITY,
            held: false,
        })
    }

    /// Length of `w`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false (the state holds at least `q`, `q̇` and `l`).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Index of `l` in `w`.
    pub fn path_index(&self) -> usize {
        self.path_index
    }

    /// Control periods per evaluation.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The time one evaluation spans, s.
    pub fn span(&self) -> f64 {
        self.ticks as f64 * self.period
    }

    /// The frozen time `t*`, s.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The cell the map starts from.
    pub fn base(&self) -> &Cell {
        &self.base
    }

    /// The cell the map starts from, to change (a law, the plant); call
    /// [`refresh`](Self::refresh) after changing what the state holds.
    pub fn base_mut(&mut self) -> &mut Cell {
        &mut self.base
    }

    /// Re-reads the state's length after the base changed (a longer delay line).
    pub fn refresh(&mut self) {
        let (sim, c) = self.base.parts_mut();
        sim.read_tick_state(c, &mut self.buffer);
        self.len = self.buffer.len();
        self.scratch = self.base.clone();
    }

    /// Moves the base one evaluation on from `w` for real (the frozen time
    /// advances by [`span`](Self::span)), and returns its new state: what
    /// a freshly built delay line needs to hold the command it carries.
    pub fn advance_base(&mut self, w: &[f64]) -> Result<Vec<f64>, SampledError> {
        let mut out = Vec::with_capacity(self.len);
        self.apply(w, &mut out)?;
        std::mem::swap(&mut self.base, &mut self.scratch);
        self.t += self.span();
        Ok(out)
    }

    /// Whether [`fixed_point`](Self::fixed_point) tries `l` held first
    /// (the last fixed point it found had it held).
    pub fn prefers_held(&self) -> bool {
        self.held
    }

    /// Tries the full fixed point first again.
    pub fn forget_held(&mut self) {
        self.held = false;
    }

    /// Map evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// The base's own state `w` (with `l`).
    pub fn state(&mut self) -> Vec<f64> {
        let (sim, c) = self.base.parts_mut();
        let mut w = Vec::with_capacity(self.len);
        sim.read_tick_state(c, &mut w);
        w[self.path_index] = self.t - self.start_time - w[self.path_index];
        w
    }

    /// Normal forces in touch at the first tick of the last evaluation,
    /// `(contact, N)`.
    pub fn forces(&self) -> &[(usize, f64)] {
        &self.forces
    }

    /// `Φ(w)` into `out`.
    pub fn apply(&mut self, w: &[f64], out: &mut Vec<f64>) -> Result<(), SampledError> {
        if self.evaluations >= self.budget {
            return Err(SampledError::Budget {
                evaluations: self.evaluations,
            });
        }
        self.evaluations += 1;
        self.scratch.clone_from(&self.base);
        self.buffer.clear();
        self.buffer.extend_from_slice(w);
        self.buffer[self.path_index] = self.t - self.start_time - w[self.path_index];
        let (sim, c) = self.scratch.parts_mut();
        sim.write_tick_state(c, &self.buffer);
        for k in 0..self.ticks {
            sim.run_tick(c)?;
            if k == 0 {
                self.forces.clear();
                self.depth = f64::INFINITY;
                for (i, s) in sim.contacts().states().iter().enumerate() {
                    if s.active && s.normal_force > 0.0 {
                        self.depth = self.depth.min(s.depth);
                        if c.law(i).is_some() {
                            self.forces.push((i, s.normal_force));
                        }
                    }
                }
            }
            sim.advance_to_tick(c)?;
        }
        sim.read_tick_state(c, out);
        let t_end = self.t + self.span();
        out[self.path_index] = t_end - self.start_time - out[self.path_index];
        if out.iter().any(|x| !x.is_finite()) {
            return Err(SampledError::Sim(crate::sim::SimError::Diverged {
                t: t_end,
            }));
        }
        Ok(())
    }

    /// Central-difference Jacobian `∂Φ/∂w` at `w`. The steps keep every
    /// contact in touch and in its linear range: with `d` the least
    /// penetration in touch at `w`, `h = min(1e-7, d/100)` for a joint
    /// position (about 1 m of lever), `min(1e-6, d/(100 T))` for a joint
    /// velocity over the span `T`, and `1e-7 · max(1, |w_j|)` for the rest.
    /// The map is linear in a contact's spring, so the error is rounding:
    /// about 1e-9 relative on a soft contact, 1e-6 on a 10⁹ N/m one.
    pub fn jacobian(&mut self, w: &[f64]) -> Result<DMatrix<f64>, SampledError> {
        let n = w.len();
        let nv = self.base.model().nv();
        let mut fx = Vec::with_capacity(n);
        self.apply(w, &mut fx)?;
        let d = self.depth;
        let span = self.span();
        let mut a = DMatrix::zeros(n, n);
        let mut x = w.to_vec();
        let (mut fp, mut fm) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for j in 0..n {
            let h = if j < nv {
                (1e-7f64).min(d / 100.0)
            } else if j < 2 * nv {
                (1e-6f64).min(d / (100.0 * span))
            } else {
                1e-7 * w[j].abs().max(1.0)
            }
            .max(1e-13);
            x[j] = w[j] + h;
            self.apply(&x, &mut fp)?;
            x[j] = w[j] - h;
            self.apply(&x, &mut fm)?;
            x[j] = w[j];
            for i in 0..n {
                a[(i, j)] = (fp[i] - fm[i]) / (2.0 * h);
            }
        }
        Ok(a)
    }

    /// The fixed point `Φ(w) = w` near `guess` by Newton's method (the
    /// Jacobian by [`jacobian`](Self::jacobian), a damped least-squares step
    /// where `∂Φ/∂w − I` is singular, halving the step while the residual
    /// grows), and the Jacobian there. Where that fails, the same with `l`
    /// held and its own equation dropped: past the path's end, or where the
    /// force is set by the path and not by α, `l` drifts at `1 − Σc` while
    /// nothing else moves, and its multiplier is 1 (neutral). `None` when
    /// neither reaches `|Φ(w) − w|_j ≤ 1e-9 · max(1, |w_j|)` (over the
    /// equations kept) within [`NEWTON_ITERATIONS`], or the point found has no
    /// contact with a law in touch.
    pub fn fixed_point(&mut self, guess: &[f64]) -> Result<Option<FixedPoint>, SampledError> {
        // The delay lines and filters of a guess from the run hold the
        // run's recent commands; at the fixed point they hold its one
        // command. Filled first (the rest of the state kept), Newton does
        // not have to move them against a stiff contact's rows.
        let primed = self.prime(guess)?;
        let guess = primed.as_slice();
        if self.held {
            // The last fixed point had `l` held (the path sets the force):
            // a nearby cell's will too.
            if let Some(r) = self.newton(guess, true)? {
                return Ok(Some(r));
            }
        }
        if let Some(r) = self.newton(guess, false)? {
            self.held = false;
            return Ok(Some(r));
        }
        // From a guess a stiff contact's transient dominates (q̇ set to
        // zero under a 10⁷ N/m spring): let the frozen loop run 20 periods,
        // which damps it, and start again from the least residual met.
        let relaxed = self.relax(guess, 20)?;
        if let Some(r) = self.newton(&relaxed, false)? {
            return Ok(Some(r));
        }
        // With `l` held: whether that is a fixed point of the DRC is the
        // caller's to judge (`Σ c` and `l`'s column).
        let r = self.newton(&relaxed, true)?;
        self.held = r.is_some();
        Ok(r)
    }

    /// `guess` with its states beyond `(q, q̇, z, θ, θ̇)` (the delay lines, the
    /// sensor's and the controller's filters) replaced by what the map
    /// makes of them with the rest held, as many times as the lines are
    /// long (at most 64).
    fn prime(&mut self, guess: &[f64]) -> Result<Vec<f64>, SampledError> {
        let sim = self.base.simulator();
        let nx = sim.state_len();
        let mut w = guess.to_vec();
        if w.len() <= nx {
            return Ok(w);
        }
        let nv = sim.q().len().max(1);
        let times = ((w.len() - nx) / nv + 1).min(64);
        let mut out = Vec::with_capacity(w.len());
        for _ in 0..times {
            match self.apply(&w, &mut out) {
                Ok(()) => w[nx..].copy_from_slice(&out[nx..]),
                Err(e @ SampledError::Budget { .. }) => return Err(e),
                Err(_) => return Ok(guess.to_vec()),
            }
        }
        Ok(w)
    }

    /// Up to `periods` evaluations from `guess`; the iterate with the least
    /// scaled residual.
    fn relax(&mut self, guess: &[f64], periods: usize) -> Result<Vec<f64>, SampledError> {
        let unit: Vec<f64> = guess.iter().map(|g| g.abs().max(1.0)).collect();
        let mut w = guess.to_vec();
        let mut out = Vec::with_capacity(w.len());
        let mut best = (f64::INFINITY, w.clone());
        for _ in 0..periods {
            match self.apply(&w, &mut out) {
                Ok(()) => {}
                Err(e @ SampledError::Budget { .. }) => return Err(e),
                Err(_) => break,
            }
            let r = out
                .iter()
                .zip(&w)
                .zip(&unit)
                .fold(0.0f64, |m, ((a, b), u)| m.max((a - b).abs() / u));
            if r < best.0 {
                best = (r, w.clone());
            }
            std::mem::swap(&mut w, &mut out);
        }
        Ok(best.1)
    }

    fn newton(
        &mut self,
        guess: &[f64],
        hold_path: bool,
    ) -> Result<Option<FixedPoint>, SampledError> {
        let n = guess.len();
        let li = self.path_index;
        // A stuck point's anchor is a fixed point for any value (the
        // stuck positions form a family): held at the guess's, the tool's
        // position alone balances its stretch, and `∂Φ/∂w − I` is not
        // singular along the family.
        let vars: Vec<usize> = (0..n)
            .filter(|&k| !(self.anchors.contains(&k) || hold_path && k == li))
            .collect();
        let mut w = guess.to_vec();
        let mut fw = Vec::with_capacity(n);
        // Residuals are scaled by the guess's magnitudes (not the
        // iterate's, which a diverging `l` would inflate).
        let unit: Vec<f64> = guess.iter().map(|g| g.abs().max(1.0)).collect();
        let scaled = |fw: &[f64], w: &[f64]| {
            vars.iter()
                .fold(0.0f64, |m, &k| m.max((fw[k] - w[k]).abs() / unit[k]))
        };
        for _ in 0..NEWTON_ITERATIONS {
            self.apply(&w, &mut fw)?;
            let norm = scaled(&fw, &w);
            let touching = self.forces.len();
            let j = self.jacobian(&w)?;
            if norm <= 1e-9 {
                if self.forces.is_empty() {
                    return Ok(None);
                }
                return Ok(Some((w, j)));
            }
            let m = DMatrix::from_fn(vars.len(), vars.len(), |a, b| {
                j[(vars[a], vars[b])] - if a == b { 1.0 } else { 0.0 }
            });
            let rhs = DVector::from_iterator(vars.len(), vars.iter().map(|&k| w[k] - fw[k]));
            let Some(dx) = crate::analysis::linearize::newton_step(&m, &rhs) else {
                return Ok(None);
            };
            // A step is taken when it lowers the residual, either as it is
            // or with each equation divided by its row of `∂Φ/∂w − I`
            // (an estimate of the state's error, which a stiff contact's
            // row does not swamp).
            let rows: Vec<f64> = (0..vars.len())
                .map(|a| 1.0 / m.row(a).iter().fold(1e-12f64, |x, v| x.max(v.abs())))
                .collect();
            let merit = |fw: &[f64], w: &[f64]| {
                vars.iter()
                    .zip(&rows)
                    .fold(0.0f64, |x, (&k, r)| x.max((fw[k] - w[k]).abs() * r))
            };
            let before = merit(&fw, &w);
            let mut step = 1.0;
            let mut next = w.clone();
            loop {
                for (a, &k) in vars.iter().enumerate() {
                    next[k] = w[k] + step * dx[a];
                }
                // A step that takes the law's contacts out of touch is a
                // step off the model the Jacobian is of: never taken.
                let ok = match self.apply(&next, &mut fw) {
                    Ok(()) => {
                        let r = scaled(&fw, &next);
                        self.forces.len() >= touching
                            && (r < norm || (merit(&fw, &next) < before && r < 10.0 * norm))
                    }
                    Err(e @ SampledError::Budget { .. }) => return Err(e),
                    Err(_) => false,
                };
                if ok || step < 1.0 / 1024.0 {
                    break;
                }
                step *= 0.5;
            }
            w = next;
        }
        Ok(None)
    }
}
