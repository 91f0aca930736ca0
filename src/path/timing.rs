//! Timing laws `s(l)`: how far along a curve (arc length `s`, m) the path is
//! at path time `l` (s). Outside `[0, duration]` they hold the ends.

use super::PathError;

/// A timing law `s(l)` with `ds/dl` and `d²s/dl²`.
pub trait TimingLaw: Send + Sync + std::fmt::Debug + dyn_clone::DynClone {
    /// Total path time, s.
    fn duration(&self) -> f64;
    /// Curve length it covers, m.
    fn length(&self) -> f64;
    /// `(s, ṡ, s̈)` at path time `l`.
    fn eval(&self, l: f64) -> (f64, f64, f64);
}

/// The held ends shared by every law: `(0, 0, 0)` before the start,
/// `(L, 0, 0)` after the end, `None` inside.
#[inline]
fn held_end(l: f64, duration: f64, length: f64) -> Option<(f64, f64, f64)> {
    if l <= 0.0 {
        Some((0.0, 0.0, 0.0))
    } else if l >= duration {
        Some((length, 0.0, 0.0))
    } else {
        None
    }
}

fn positive(name: &'static str, v: f64) -> Result<(), PathError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PathError::Parameter {
            name,
            reason: format!("{v} must be finite and positive"),
        })
    }
}

dyn_clone::clone_trait_object!(TimingLaw);

/// Constant speed `s = L l / T` (velocity jumps at the ends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantSpeed {
    length: f64,
    duration: f64,
}

impl ConstantSpeed {
    /// Covers `length` m in `duration` s.
    pub fn new(length: f64, duration: f64) -> Result<Self, PathError> {
        positive("length", length)?;
        positive("duration", duration)?;
        Ok(Self { length, duration })
    }
}

impl TimingLaw for ConstantSpeed {
    fn duration(&self) -> f64 {
        self.duration
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn eval(&self, l: f64) -> (f64, f64, f64) {
        if let Some(end) = held_end(l, self.duration, self.length) {
            end
        } else {
            (
                self.length * l / self.duration,
                self.length / self.duration,
                0.0,
            )
        }
    }
}

/// Trapezoidal velocity: accelerate at `a_max` to `v_max`, cruise,
/// decelerate; a triangle when the curve is too short to reach `v_max`.
/// `|ṡ| ≤ v_max` and `|s̈| ≤ a_max` everywhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trapezoidal {
    length: f64,
    v_peak: f64,
    a_max: f64,
    t_acc: f64,
    duration: f64,
}

impl Trapezoidal {
    /// Covers `length` m with speed limit `v_max` (m/s) and acceleration limit `a_max` (m/s²).
    pub fn new(length: f64, v_max: f64, a_max: f64) -> Result<Self, PathError> {
        positive("length", length)?;
        positive("v_max", v_max)?;
        positive("a_max", a_max)?;
        let v_peak = v_max.min((length * a_max).sqrt());
        let t_acc = v_peak / a_max;
        let cruise = (length - v_peak * t_acc) / v_peak;
        Ok(Self {
            length,
            v_peak,
            a_max,
            t_acc,
            duration: 2.0 * t_acc + cruise.max(0.0),
        })
    }

    /// The peak speed reached, m/s.
    pub fn peak_speed(&self) -> f64 {
        self.v_peak
    }
}

impl TimingLaw for Trapezoidal {
    fn duration(&self) -> f64 {
        self.duration
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn eval(&self, l: f64) -> (f64, f64, f64) {
        let (a, v, ta, d) = (self.a_max, self.v_peak, self.t_acc, self.duration);
        if let Some(end) = held_end(l, d, self.length) {
            end
        } else if l < ta {
            (0.5 * a * l * l, a * l, a)
        } else if l <= d - ta {
            (0.5 * a * ta * ta + v * (l - ta), v, 0.0)
        } else {
            let r = d - l;
            (self.length - 0.5 * a * r * r, a * r, -a)
        }
    }
}

/// Minimum-jerk timing `s = L (10τ³ − 15τ⁴ + 6τ⁵)`, `τ = l/T`: zero speed
/// and acceleration at both ends; peak speed `1.875 L/T`, peak acceleration
/// `5.7735 L/T²`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinimumJerk {
    length: f64,
    duration: f64,
}

impl MinimumJerk {
    /// Covers `length` m in `duration` s.
    pub fn new(length: f64, duration: f64) -> Result<Self, PathError> {
        positive("length", length)?;
        positive("duration", duration)?;
        Ok(Self { length, duration })
    }

    /// The shortest minimum-jerk profile within `v_max` and `a_max`.
    pub fn with_limits(length: f64, v_max: f64, a_max: f64) -> Result<Self, PathError> {
        positive("v_max", v_max)?;
        positive("a_max", a_max)?;
        let a_peak = 10.0 / 3.0_f64.sqrt(); // 5.7735
        let duration = (1.875 * length / v_max).max((a_peak * length / a_max).sqrt());
        Self::new(length, duration)
    }
}

impl TimingLaw for MinimumJerk {
    fn duration(&self) -> f64 {
        self.duration
    }
    fn length(&self) -> f64 {
        self.length
    }
    fn eval(&self, l: f64) -> (f64, f64, f64) {
        if let Some(end) = held_end(l, self.duration, self.length) {
            return end;
        }
        let (t, big_l) = (self.duration, self.length);
        let x = l / t;
        let (x2, x3) = (x * x, x * x * x);
        let s = big_l * (10.0 * x3 - 15.0 * x3 * x + 6.0 * x3 * x2);
        let ds = big_l / t * (30.0 * x2 - 60.0 * x3 + 30.0 * x2 * x2);
        let dds = big_l / (t * t) * (60.0 * x - 180.0 * x2 + 120.0 * x3);
        (s, ds, dds)
    }
}
