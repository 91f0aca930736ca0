//! [`SurfacePath`]: a path planned in a surface's own coordinates — arc
//! length along it, `u` and `v`, and the height `h` along its normal — and
//! mapped onto it analytically, with the tool axis along the local normal.

use nalgebra::{Matrix3, Vector3};

use super::{Path, PathError, PathPoint, TimedPath};

/// A smooth surface with analytic coordinates `(u, v, h)`: `u`, `v` arc
/// lengths on it (m), `h` the height above it along its outward normal
/// (m; negative: pressed in).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// A cylinder's outside: `u` around it (the angle `θ = u / radius`
    /// from `up`, towards `axis × up`), `v` along `axis`.
    Cylinder {
        /// A point on the axis, m (world).
        centre: Vector3<f64>,
        /// The axis, unit (world).
        axis: Vector3<f64>,
        /// Where `u = 0` faces, unit, perpendicular to the axis.
        up: Vector3<f64>,
        /// Radius, m.
        radius: f64,
    },
}

/// A point of the map and its derivatives in `(u, v, h)`.
struct Mapped {
    p: Vector3<f64>,
    normal: Vector3<f64>,
    /// Columns `∂F/∂u, ∂F/∂v, ∂F/∂h`.
    jacobian: Matrix3<f64>,
    f_uu: Vector3<f64>,
    f_uh: Vector3<f64>,
    /// `ω = u̇ · w_u` (the frame turns with `u` only).
    w_u: Vector3<f64>,
}

impl Surface {
    /// A cylinder, checked: a finite positive radius, a non-zero axis and an
    /// `up` not along it (made perpendicular and unit).
    pub fn cylinder(
        centre: Vector3<f64>,
        axis: Vector3<f64>,
        up: Vector3<f64>,
        radius: f64,
    ) -> Result<Self, PathError> {
        let bad = |name, reason: &str| PathError::Parameter {
            name,
            reason: reason.into(),
        };
        if !(radius.is_finite() && radius > 0.0) {
            return Err(bad("radius", "must be finite and positive"));
        }
        let axis = axis
            .try_normalize(1e-12)
            .filter(|a| a.iter().all(|x| x.is_finite()))
            .ok_or(bad("axis", "must be a finite non-zero vector"))?;
        let up = (up - axis * axis.dot(&up))
            .try_normalize(1e-9)
            .ok_or(bad("up", "must not be along the axis"))?;
        if !centre.iter().all(|x| x.is_finite()) {
            return Err(bad("centre", "must be finite"));
        }
        Ok(Surface::Cylinder {
            centre,
            axis,
            up,
            radius,
        })
    }

    /// The surface coordinates `(u, v, h)` of a world point.
    pub fn coordinates(&self, p: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            Surface::Cylinder {
                centre,
                axis,
                up,
                radius,
            } => {
                let d = p - centre;
                let v = d.dot(&axis);
                let radial = d - axis * v;
                let side = axis.cross(&up);
                let theta = radial.dot(&side).atan2(radial.dot(&up));
                Vector3::new(radius * theta, v, radial.norm() - radius)
            }
        }
    }

    /// The outward unit normal at surface coordinates `q`.
    pub fn normal(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.map(q).normal
    }

    fn map(&self, q: &Vector3<f64>) -> Mapped {
        match *self {
            Surface::Cylinder {
                centre,
                axis,
                up,
                radius: r,
            } => {
                let side = axis.cross(&up);
                let theta = q.x / r;
                let (s, c) = theta.sin_cos();
                let n = up * c + side * s;
                let n_theta = side * c - up * s;
                let k = (r + q.z) / r;
                Mapped {
                    p: centre + axis * q.y + n * (r + q.z),
                    normal: n,
                    jacobian: Matrix3::from_columns(&[n_theta * k, axis, n]),
                    f_uu: -n * (k / r),
                    f_uh: n_theta / r,
                    w_u: axis / r,
                }
            }
        }
    }

    /// The tool frame at `q`: its z axis into the surface (`−n`), its y axis
    /// along the cylinder's axis.
    fn rotation(&self, m: &Mapped) -> Matrix3<f64> {
        let Surface::Cylinder { axis, .. } = *self;
        let z = -m.normal;
        Matrix3::from_columns(&[axis.cross(&z), axis, z])
    }

    /// The path point for coordinates `q` with rates `qd`, `qdd` (in time).
    fn point(&self, q: &Vector3<f64>, qd: &Vector3<f64>, qdd: &Vector3<f64>) -> PathPoint {
        let m = self.map(q);
        PathPoint {
            position: m.p,
            rotation: self.rotation(&m),
            velocity: m.jacobian * qd,
            angular_velocity: m.w_u * qd.x,
            acceleration: m.jacobian * qdd + m.f_uu * (qd.x * qd.x) + m.f_uh * (2.0 * qd.x * qd.z),
            angular_acceleration: m.w_u * qdd.x,
        }
    }
}

/// A path planned in a surface's coordinates `(u, v, h)` (a [`TimedPath`]
/// whose "positions" are those coordinates, its own orientation unused) and
/// mapped onto the surface: `g(l) = F(q(l))`, with the analytic
/// derivatives `ġ = J q̇`, `g̈ = J q̈ + F_uu u̇² + 2 F_uh u̇ ḣ` and the tool
/// axis along the local inward normal. It is planned before the run: no
/// ray casting in the control tick.
///
/// It also gives the split reference of the DRC's surface-normal delay
/// ([`Path::split`]): `u` and `v` on time, `h` delayed.
#[derive(Clone, Debug)]
pub struct SurfacePath {
    surface: Surface,
    plan: TimedPath,
}

impl SurfacePath {
    /// `plan` in the coordinates of `surface`.
    pub fn new(surface: Surface, plan: TimedPath) -> Self {
        Self { surface, plan }
    }

    /// The surface.
    pub fn surface(&self) -> &Surface {
        &self.surface
    }
}

impl Path for SurfacePath {
    fn duration(&self) -> f64 {
        self.plan.duration()
    }

    fn sample(&self, l: f64) -> PathPoint {
        let c = self.plan.sample(l);
        self.surface
            .point(&c.position, &c.velocity, &c.acceleration)
    }

    fn split(&self, on_time: f64, delayed: f64, rate: f64) -> Option<PathPoint> {
        let a = self.plan.sample(on_time);
        let b = self.plan.sample(delayed);
        let q = Vector3::new(a.position.x, a.position.y, b.position.z);
        let qd = Vector3::new(a.velocity.x, a.velocity.y, b.velocity.z * rate);
        let qdd = Vector3::new(
            a.acceleration.x,
            a.acceleration.y,
            b.acceleration.z * rate * rate,
        );
        Some(self.surface.point(&q, &qd, &qdd))
    }
}
