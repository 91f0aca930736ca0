//! [`TimedPath`]: a geometric curve with a timing law and an orientation
//! blend.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::{Curve, Path, PathError, PathPoint, TimingLaw};

/// A curve run by a timing law, with the orientation interpolated on SO(3)
/// (geodesic, slerp-equivalent) from `start_rotation` to `end_rotation` in
/// proportion to the arc length covered: `R(s) = R₀ Exp((s/L) log(R₀ᵀ R₁))`.
///
/// `l` is nominal time: without delay the path takes `timing.duration()` s.
///
/// ```
/// use delayref::path::{Curve, MinimumJerk, Path, TimedPath};
/// use nalgebra::{Matrix3, Vector3};
/// let line = Curve::line(Vector3::zeros(), Vector3::new(0.3, 0.0, 0.0)).unwrap();
/// let timing = MinimumJerk::new(line.length(), 2.0).unwrap();
/// let path = TimedPath::new(line, Box::new(timing), Matrix3::identity(), Matrix3::identity()).unwrap();
/// assert!((path.sample(1.0).position.x - 0.15).abs() < 1e-12); // half way at half time
/// ```
#[derive(Clone, Debug)]
pub struct TimedPath {
    curve: Curve,
    timing: Box<dyn TimingLaw>,
    start_rotation: Matrix3<f64>,
    /// World-frame rotation vector swept over the whole curve.
    sweep_world: Vector3<f64>,
    /// Body-frame rotation vector `log(R₀ᵀ R₁)`.
    sweep_body: Vector3<f64>,
}

impl TimedPath {
    /// Builds the path; the timing law must cover the curve's length.
    pub fn new(
        curve: Curve,
        timing: Box<dyn TimingLaw>,
        start_rotation: Matrix3<f64>,
        end_rotation: Matrix3<f64>,
    ) -> Result<Self, PathError> {
        if (timing.length() - curve.length()).abs() > 1e-9 * curve.length().max(1.0) {
            return Err(PathError::Parameter {
                name: "timing",
                reason: format!(
                    "covers {} m but the curve is {} m long",
                    timing.length(),
                    curve.length()
                ),
            });
        }
        for (name, r) in [
            ("start_rotation", &start_rotation),
            ("end_rotation", &end_rotation),
        ] {
            let err = (r.transpose() * r - Matrix3::identity()).abs().max();
            if err.is_nan() || err >= 1e-6 || r.determinant() < 0.0 {
                return Err(PathError::Parameter {
                    name,
                    reason: "must be a proper rotation matrix".into(),
                });
            }
        }
        let rel = Rotation3::from_matrix_unchecked(start_rotation.transpose() * end_rotation);
        let sweep_body = rel.scaled_axis();
        Ok(Self {
            curve,
            timing,
            start_rotation,
            sweep_world: start_rotation * sweep_body,
            sweep_body,
        })
    }

    /// The geometry.
    pub fn curve(&self) -> &Curve {
        &self.curve
    }

    /// The timing law.
    pub fn timing(&self) -> &dyn TimingLaw {
        self.timing.as_ref()
    }
}

impl Path for TimedPath {
    fn duration(&self) -> f64 {
        self.timing.duration()
    }

    fn sample(&self, l: f64) -> PathPoint {
        let (s, sd, sdd) = self.timing.eval(l);
        let (p, dp, ddp) = self.curve.eval(s);
        let len = self.curve.length();
        let sigma = s / len;
        let rotation = self.start_rotation * Rotation3::new(self.sweep_body * sigma).matrix();
        let w = self.sweep_world / len;
        PathPoint {
            position: p,
            rotation,
            velocity: dp * sd,
            angular_velocity: w * sd,
            acceleration: ddp * (sd * sd) + dp * sdd,
            angular_acceleration: w * sdd,
        }
    }
}
