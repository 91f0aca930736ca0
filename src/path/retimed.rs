//! [`Retimed`]: a path run slower over stretches of it, `g̃(l) = g(σ(l))`,
//! with `σ` a smooth, monotone retiming that caps the tool's speed there
//! (the approach to an expected contact, `drc::approach`).
//!
//! # The retiming
//!
//! `σ' = r(σ)` with `r = 1 − w(σ) (1 − min(1, v_cap / |g′(σ)|))`, where
//! the window `w` is 1 on each capped stretch and falls to 0 over `ramp`
//! s of the inner path on either side (a quintic smoothstep, C²). So
//! `|dg̃/dl| = |g′| r ≤ v_cap` on the stretch, the inner path's timing
//! everywhere else, shifted by the time the stretch has added.
//!
//! `l(σ) = ∫ dσ / r` is tabulated at construction on a grid of
//! [`RETIME_STEP`] s of the inner path over the windows (the only
//! allocation); a sample interpolates `σ(l)` between the grid's nodes by a
//! cubic Hermite with the exact slopes `r`, so `σ'` is continuous and
//! `σ''` bounded. Outside the table, `σ = l` before it and `l − Δ` after.
//!
//! Derivatives: `g̃′ = g′ σ'`, `g̃″ = g″ σ'² + g′ σ''` (and the same for the
//! orientation's ω). A surface path's split (`Path::split`) is retimed in
//! both of its times, from three calls of the inner split (its
//! derivatives are polynomial in the two rates).

use nalgebra::Vector3;

use super::{Path, PathError, PathPoint};

/// The grid step of the retiming table, s of the inner path.
pub const RETIME_STEP: f64 = 1e-3;

/// A stretch `[start, end]` of the inner path's time where the tool's
/// speed is at most `speed` (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeedCap {
    /// Start, s of the inner path.
    pub start: f64,
    /// End, s of the inner path.
    pub end: f64,
    /// The largest speed of the tool frame's origin, m/s.
    pub speed: f64,
}

/// A path slowed over [`SpeedCap`] stretches (module docs).
#[derive(Clone, Debug)]
pub struct Retimed {
    inner: Box<dyn Path>,
    caps: Vec<SpeedCap>,
    ramp: f64,
    /// Table: inner time σ_k, retimed time l_k, slope r_k = dσ/dl.
    sigma: Vec<f64>,
    time: Vec<f64>,
    slope: Vec<f64>,
    /// `l − σ` after the table.
    shift: f64,
}

/// Quintic smoothstep on [0, 1].
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

impl Retimed {
    /// `inner` slowed over `caps` (sorted, disjoint, inside the path,
    /// speeds finite and > 0), each ramped in and out over `ramp` s of the
    /// inner path (≥ 0).
    pub fn new(inner: Box<dyn Path>, caps: Vec<SpeedCap>, ramp: f64) -> Result<Self, PathError> {
        let bad = |reason: String| PathError::Parameter {
            name: "speed cap",
            reason,
        };
        if !(ramp.is_finite() && ramp >= 0.0) {
            return Err(bad(format!("ramp {ramp} s must be finite and ≥ 0")));
        }
        let mut last = f64::NEG_INFINITY;
        for c in &caps {
            if !(c.start.is_finite() && c.end.is_finite() && c.start <= c.end && c.start >= last) {
                return Err(bad(format!(
                    "[{}, {}] s must be finite, ordered and disjoint",
                    c.start, c.end
                )));
            }
            if !(c.speed.is_finite() && c.speed > 0.0) {
                return Err(bad(format!("{} m/s must be finite and > 0", c.speed)));
            }
            last = c.end;
        }
        let mut path = Self {
            inner,
            caps,
            ramp,
            sigma: Vec::new(),
            time: Vec::new(),
            slope: Vec::new(),
            shift: 0.0,
        };
        path.tabulate();
        Ok(path)
    }

    /// The stretches.
    pub fn caps(&self) -> &[SpeedCap] {
        &self.caps
    }

    /// The inner path's time at retimed time `l`, and its first and second
    /// derivatives in `l`.
    pub fn inner_time(&self, l: f64) -> (f64, f64, f64) {
        let (Some(&first), Some(&last)) = (self.time.first(), self.time.last()) else {
            return (l, 1.0, 0.0);
        };
        if l <= first {
            return (l, 1.0, 0.0);
        }
        if l >= last {
            return (l - self.shift, 1.0, 0.0);
        }
        let k = self
            .time
            .partition_point(|t| *t <= l)
            .clamp(1, self.time.len() - 1)
            - 1;
        let h = self.time[k + 1] - self.time[k];
        let u = (l - self.time[k]) / h;
        let (s0, s1) = (self.sigma[k], self.sigma[k + 1]);
        let (m0, m1) = (self.slope[k] * h, self.slope[k + 1] * h);
        // Cubic Hermite and its derivatives in u.
        let (u2, u3) = (u * u, u * u * u);
        let s = (2.0 * u3 - 3.0 * u2 + 1.0) * s0
            + (u3 - 2.0 * u2 + u) * m0
            + (-2.0 * u3 + 3.0 * u2) * s1
            + (u3 - u2) * m1;
        let ds = (6.0 * u2 - 6.0 * u) * s0
            + (3.0 * u2 - 4.0 * u + 1.0) * m0
            + (-6.0 * u2 + 6.0 * u) * s1
            + (3.0 * u2 - 2.0 * u) * m1;
        let dds = (12.0 * u - 6.0) * s0
            + (6.0 * u - 4.0) * m0
            + (-12.0 * u + 6.0) * s1
            + (6.0 * u - 2.0) * m1;
        (s, ds / h, dds / (h * h))
    }

    /// `r(σ)` (module docs).
    fn rate(&self, sigma: f64) -> f64 {
        let mut w: f64 = 0.0;
        let mut cap = f64::INFINITY;
        for c in &self.caps {
            let inside = if sigma < c.start {
                if self.ramp > 0.0 {
                    smoothstep(1.0 - (c.start - sigma) / self.ramp)
                } else {
                    0.0
                }
            } else if sigma > c.end {
                if self.ramp > 0.0 {
                    smoothstep(1.0 - (sigma - c.end) / self.ramp)
                } else {
                    0.0
                }
            } else {
                1.0
            };
            if inside > w {
                w = inside;
                cap = c.speed;
            }
        }
        if w == 0.0 {
            return 1.0;
        }
        let speed = self.inner.sample(sigma).velocity.norm();
        let band = if speed > cap { cap / speed } else { 1.0 };
        1.0 - w * (1.0 - band)
    }

    fn tabulate(&mut self) {
        let (Some(first), Some(last)) = (self.caps.first(), self.caps.last()) else {
            return;
        };
        let a = (first.start - self.ramp).max(0.0);
        let b = (last.end + self.ramp).min(self.inner.duration());
        if b <= a {
            return;
        }
        let n = ((b - a) / RETIME_STEP).ceil().max(1.0) as usize;
        let h = (b - a) / n as f64;
        let (mut l, mut r_prev) = (a, self.rate(a));
        for k in 0..=n {
            let s = a + k as f64 * h;
            let r = self.rate(s);
            if k > 0 {
                // dl = dσ / r, Simpson's rule on the step.
                let mid = self.rate(s - 0.5 * h);
                l += h / 6.0 * (1.0 / r_prev + 4.0 / mid + 1.0 / r);
            }
            self.sigma.push(s);
            self.time.push(l);
            self.slope.push(r);
            r_prev = r;
        }
        self.shift = l - b;
    }
}

/// `g′ σ'` and `g″ σ'² + g′ σ''` for one vector of derivatives.
fn chain(d1: Vector3<f64>, d2: Vector3<f64>, s1: f64, s2: f64) -> (Vector3<f64>, Vector3<f64>) {
    (d1 * s1, d2 * s1 * s1 + d1 * s2)
}

impl Path for Retimed {
    fn duration(&self) -> f64 {
        self.inner.duration() + self.shift
    }

    fn sample(&self, l: f64) -> PathPoint {
        let (s, s1, s2) = self.inner_time(l);
        let p = self.inner.sample(s);
        let (velocity, acceleration) = chain(p.velocity, p.acceleration, s1, s2);
        let (angular_velocity, angular_acceleration) =
            chain(p.angular_velocity, p.angular_acceleration, s1, s2);
        PathPoint {
            velocity,
            acceleration,
            angular_velocity,
            angular_acceleration,
            ..p
        }
    }

    fn split(&self, on_time: f64, delayed: f64, rate: f64) -> Option<PathPoint> {
        let (a, a1, a2) = self.inner_time(on_time);
        let (b, b1, b2) = self.inner_time(delayed);
        // The inner split at on-rate 1 and delayed-rate ρ has velocity
        // A + B ρ and acceleration A₂ + 2 C ρ + B₂ ρ² (ρ̇ = 0): three calls
        // give A, B, A₂, B₂, C. Retimed, the rates are σ'(on) and
        // σ'(delayed)·rate, and the σ'' terms add A σ''(on) + B σ''(delayed) rate².
        let p0 = self.inner.split(a, b, 0.0)?;
        let p1 = self.inner.split(a, b, 1.0)?;
        let pm = self.inner.split(a, b, -1.0)?;
        let (q, rho) = (a1, b1 * rate);
        let retime = |v0: Vector3<f64>,
                      v1: Vector3<f64>,
                      c0: Vector3<f64>,
                      c1: Vector3<f64>,
                      cm: Vector3<f64>| {
            let (va, vb) = (v0, v1 - v0);
            let c = (c1 - cm) / 4.0;
            let b2_term = (c1 + cm) / 2.0 - c0;
            let v = va * q + vb * rho;
            let acc = c0 * (q * q)
                + c * (2.0 * q * rho)
                + b2_term * (rho * rho)
                + va * a2
                + vb * (b2 * rate * rate);
            (v, acc)
        };
        let (velocity, acceleration) = retime(
            p0.velocity,
            p1.velocity,
            p0.acceleration,
            p1.acceleration,
            pm.acceleration,
        );
        let (angular_velocity, angular_acceleration) = retime(
            p0.angular_velocity,
            p1.angular_velocity,
            p0.angular_acceleration,
            p1.angular_acceleration,
            pm.angular_acceleration,
        );
        Some(PathPoint {
            velocity,
            acceleration,
            angular_velocity,
            angular_acceleration,
            ..p0
        })
    }
}
