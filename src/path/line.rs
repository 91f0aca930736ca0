//! [`StraightLine`]: constant speed along a segment (the paper's `g(l)`).

use nalgebra::{Matrix3, Vector3};

use super::{Path, PathError, PathPoint};

/// A straight line at constant speed and constant orientation:
/// `p(l) = start + (end − start) · l / duration` (the paper's `g(l) = b·l`
/// when `start = 0`, with speed `b = |end − start| / duration`).
///
/// ```
/// use delayref::path::{Path, StraightLine};
/// use nalgebra::{Matrix3, Vector3};
/// // The paper's straight line: x = b·l with b = 0.1 m/s for 10 s.
/// let g = StraightLine::new(Vector3::zeros(), Vector3::new(1.0, 0.0, 0.0), 10.0, Matrix3::identity()).unwrap();
/// assert!((g.sample(3.0).position.x - 0.3).abs() < 1e-15);
/// assert_eq!(g.sample(3.0).velocity.x, 0.1);
/// assert_eq!(g.sample(12.0).velocity.x, 0.0); // holds the end
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct StraightLine {
    start: Vector3<f64>,
    end: Vector3<f64>,
    duration: f64,
    rotation: Matrix3<f64>,
}

impl StraightLine {
    /// A line from `start` to `end` (m) over `duration` s of path time, at
    /// constant orientation `rotation`.
    pub fn new(
        start: Vector3<f64>,
        end: Vector3<f64>,
        duration: f64,
        rotation: Matrix3<f64>,
    ) -> Result<Self, PathError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(PathError::Parameter {
                name: "duration",
                reason: format!("{duration} must be finite and positive"),
            });
        }
        if !start.iter().chain(end.iter()).all(|x| x.is_finite()) {
            return Err(PathError::Parameter {
                name: "start/end",
                reason: "must be finite".into(),
            });
        }
        Ok(Self {
            start,
            end,
            duration,
            rotation,
        })
    }

    /// Constant velocity `dp/dl` inside the path, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        (self.end - self.start) / self.duration
    }
}

impl Path for StraightLine {
    fn duration(&self) -> f64 {
        self.duration
    }

    fn sample(&self, l: f64) -> PathPoint {
        if l <= 0.0 {
            return PathPoint::at_rest(self.start, self.rotation);
        }
        if l >= self.duration {
            return PathPoint::at_rest(self.end, self.rotation);
        }
        let v = self.velocity();
        PathPoint {
            position: self.start + v * l,
            velocity: v,
            ..PathPoint::at_rest(self.start, self.rotation)
        }
    }
}
