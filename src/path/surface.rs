//! [`SurfacePath`]: a path planned in a surface's own coordinates — arc
//! length along it, `u` and `v`, and the height `h` along its normal — and
//! mapped onto it analytically, with the tool axis along the local normal.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use super::{HeightField, Path, PathError, PathPoint, TimedPath};

/// A smooth surface with coordinates `(u, v, h)`: `u`, `v` on it (m: arc
/// lengths on a cylinder or a sphere, the projection plane's coordinates
/// on a projected part), `h` the height above it along its outward normal
/// (m; negative: pressed in).
#[derive(Clone, Debug, PartialEq)]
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
    /// A sphere's outside (a dome): `u` and `v` arc lengths along two
    /// great circles through `up` (longitude `φ = u / radius` towards
    /// `axis × up`, latitude `ψ = v / radius` towards `axis`), so that near
    /// `up` they are the arc lengths of a flat raster.
    Sphere {
        /// The centre, m (world).
        centre: Vector3<f64>,
        /// The direction `v` runs towards, unit, perpendicular to `up`.
        axis: Vector3<f64>,
        /// Where `u = v = 0` faces (the dome's top), unit.
        up: Vector3<f64>,
        /// Radius, m.
        radius: f64,
    },
    /// A part (a mesh or a primitive) projected along a direction
    /// ([`HeightField`]): `u`, `v` are coordinates in the projection plane
    /// (not arc lengths: on a slope of angle β the speed over the part is
    /// the plan's over `cos β`), the normal is the smoothed height field's,
    /// and the derivatives are the field's, with the ones that need its
    /// third derivatives (the normal's second, the frame's rates) by
    /// central differences ([`PROJECTED_STEP`]).
    Projected(Arc<HeightField>),
}

/// Step of the central differences on a projected part, m of `u` or `v`.
pub const PROJECTED_STEP: f64 = 1e-5;

/// A surface's `(centre, a, b, radius)`.
type Checked = (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64);

/// `(centre, a, b, radius)` checked: a finite positive radius, a finite
/// centre, `a` unit and `b` unit and perpendicular to it.
fn checked(
    centre: Vector3<f64>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    radius: f64,
) -> Result<Checked, PathError> {
    let bad = |name, reason: &str| PathError::Parameter {
        name,
        reason: reason.into(),
    };
    if !(radius.is_finite() && radius > 0.0) {
        return Err(bad("radius", "must be finite and positive"));
    }
    let a = a
        .try_normalize(1e-12)
        .filter(|a| a.iter().all(|x| x.is_finite()))
        .ok_or(bad("axis", "must be a finite non-zero vector"))?;
    let b = (b - a * a.dot(&b))
        .try_normalize(1e-9)
        .filter(|b| b.iter().all(|x| x.is_finite()))
        .ok_or(bad("up", "must be finite and not along the axis"))?;
    if !centre.iter().all(|x| x.is_finite()) {
        return Err(bad("centre", "must be finite"));
    }
    Ok((centre, a, b, radius))
}

/// A point of the map and its derivatives in `(u, v, h)`.
struct Mapped {
    p: Vector3<f64>,
    normal: Vector3<f64>,
    /// Columns `∂F/∂u, ∂F/∂v, ∂F/∂h`.
    jacobian: Matrix3<f64>,
    f_uu: Vector3<f64>,
    f_uh: Vector3<f64>,
    /// `ω = u̇ · w_u + v̇ · w_v`.
    w_u: Vector3<f64>,
    w_v: Vector3<f64>,
    /// The remaining second derivatives, `F_uv`, `F_vv`, `F_vh` (zero on
    /// a cylinder).
    f_uv: Vector3<f64>,
    f_vv: Vector3<f64>,
    f_vh: Vector3<f64>,
    /// The tool frame's y axis (along the cylinder's axis; along the
    /// latitude direction on a sphere).
    y: Vector3<f64>,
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
        let (centre, axis, up, radius) = checked(centre, axis, up, radius)?;
        Ok(Surface::Cylinder {
            centre,
            axis,
            up,
            radius,
        })
    }

    /// A sphere, checked as [`cylinder`](Self::cylinder) (`axis` made unit
    /// and perpendicular to `up`).
    pub fn sphere(
        centre: Vector3<f64>,
        axis: Vector3<f64>,
        up: Vector3<f64>,
        radius: f64,
    ) -> Result<Self, PathError> {
        let (centre, up, axis, radius) = checked(centre, up, axis, radius)?;
        Ok(Surface::Sphere {
            centre,
            axis,
            up,
            radius,
        })
    }

    /// The surface coordinates `(u, v, h)` of a world point (on a projected
    /// part: by Newton's method on the map, from the point's projection).
    pub fn coordinates(&self, p: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            Surface::Projected(ref field) => projected_coordinates(self, field, p),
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
            Surface::Sphere {
                centre,
                axis,
                up,
                radius,
            } => {
                let d = p - centre;
                let side = axis.cross(&up);
                let r = d.norm();
                let psi = (d.dot(&axis) / r.max(f64::MIN_POSITIVE))
                    .clamp(-1.0, 1.0)
                    .asin();
                let phi = d.dot(&side).atan2(d.dot(&up));
                Vector3::new(radius * phi, radius * psi, r - radius)
            }
        }
    }

    /// The outward unit normal at surface coordinates `q`.
    pub fn normal(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.map(q).normal
    }

    fn map(&self, q: &Vector3<f64>) -> Mapped {
        match *self {
            Surface::Projected(ref field) => projected_map(field, q),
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
                    w_v: Vector3::zeros(),
                    f_uv: Vector3::zeros(),
                    f_vv: Vector3::zeros(),
                    f_vh: Vector3::zeros(),
                    y: axis,
                }
            }
            Surface::Sphere {
                centre,
                axis,
                up,
                radius: r,
            } => {
                let side = axis.cross(&up);
                let (phi, psi) = (q.x / r, q.y / r);
                let ((sf, cf), (sp, cp)) = (phi.sin_cos(), psi.sin_cos());
                let e_r = up * cf + side * sf;
                let e_phi = side * cf - up * sf;
                let n = e_r * cp + axis * sp;
                let n_phi = e_phi * cp;
                // The latitude direction, unit: ∂n/∂ψ.
                let e_psi = axis * cp - e_r * sp;
                let k = (r + q.z) / r;
                // The frame's axes: z = −n, y = e_ψ, x = y × z. Their rates
                // per unit φ and ψ give ω = ½ Σ eᵢ × ėᵢ per unit u and v.
                let (z, y) = (-n, e_psi);
                let x = y.cross(&z);
                let dz = [-n_phi, -e_psi];
                let dy = [-e_phi * sp, -n];
                let omega = |i: usize| {
                    let dx = dy[i].cross(&z) + y.cross(&dz[i]);
                    (x.cross(&dx) + y.cross(&dy[i]) + z.cross(&dz[i])) / (2.0 * r)
                };
                Mapped {
                    p: centre + n * (r + q.z),
                    normal: n,
                    jacobian: Matrix3::from_columns(&[n_phi * k, e_psi * k, n]),
                    f_uu: -e_r * (cp * k / r),
                    f_uh: n_phi / r,
                    w_u: omega(0),
                    w_v: omega(1),
                    f_uv: -e_phi * (sp * k / r),
                    f_vv: -n * (k / r),
                    f_vh: e_psi / r,
                    y,
                }
            }
        }
    }

    /// The tool frame at `q`: its z axis into the surface (`−n`), its y axis
    /// along the cylinder's axis (along the latitude direction on a sphere).
    fn rotation(m: &Mapped) -> Matrix3<f64> {
        let z = -m.normal;
        Matrix3::from_columns(&[m.y.cross(&z), m.y, z])
    }

    /// The path point for coordinates `q` with rates `qd`, `qdd` (in time).
    ///
    /// The angular acceleration is analytic on a cylinder (`ω̇ = ü w_u`);
    /// on a sphere, where `w_u` and `w_v` turn with the point, it is the
    /// central difference of `ω` along the motion (step 1e-6 s).
    fn point(&self, q: &Vector3<f64>, qd: &Vector3<f64>, qdd: &Vector3<f64>) -> PathPoint {
        let m = self.map(q);
        let omega = |m: &Mapped, qd: &Vector3<f64>| m.w_u * qd.x + m.w_v * qd.y;
        let angular_acceleration = match self {
            Surface::Cylinder { .. } => m.w_u * qdd.x,
            Surface::Sphere { .. } | Surface::Projected(_) => {
                let h = 1e-6;
                let ahead = self.map(&(q + qd * h));
                let behind = self.map(&(q - qd * h));
                (omega(&ahead, &(qd + qdd * h)) - omega(&behind, &(qd - qdd * h))) / (2.0 * h)
            }
        };
        PathPoint {
            position: m.p,
            rotation: Self::rotation(&m),
            velocity: m.jacobian * qd,
            angular_velocity: omega(&m, qd),
            acceleration: m.jacobian * qdd
                + m.f_uu * (qd.x * qd.x)
                + m.f_uv * (2.0 * qd.x * qd.y)
                + m.f_vv * (qd.y * qd.y)
                + m.f_uh * (2.0 * qd.x * qd.z)
                + m.f_vh * (2.0 * qd.y * qd.z),
            angular_acceleration,
        }
    }
}

/// The point and normal of a projected part at `(u, v)`, with the
/// normal's first derivatives and the tangent along `v`: `P`, `P_u`, `P_v`,
/// `N`, `N_u`, `N_v`, and the height's `s_uu`, `s_uv`, `s_vv`.
struct Projected {
    p: Vector3<f64>,
    p_u: Vector3<f64>,
    p_v: Vector3<f64>,
    n: Vector3<f64>,
    n_u: Vector3<f64>,
    n_v: Vector3<f64>,
    s2: [f64; 3],
}

fn projected(field: &HeightField, u: f64, v: f64) -> Projected {
    let pr = field.projection();
    let e_n = pr.normal();
    let [s, s_u, s_v, s_uu, s_uv, s_vv] = field.height(u, v);
    let m = e_n - pr.u * s_u - pr.v * s_v;
    let len = m.norm();
    let n = m / len;
    let along = |dm: Vector3<f64>| (dm - n * n.dot(&dm)) / len;
    Projected {
        p: pr.origin + pr.u * u + pr.v * v + e_n * s,
        p_u: pr.u + e_n * s_u,
        p_v: pr.v + e_n * s_v,
        n,
        n_u: along(-pr.u * s_uu - pr.v * s_uv),
        n_v: along(-pr.u * s_uv - pr.v * s_vv),
        s2: [s_uu, s_uv, s_vv],
    }
}

/// The tool frame's y axis on a projected part: the tangent along `v`.
fn projected_y(p: &Projected) -> Vector3<f64> {
    (p.p_v - p.n * p.n.dot(&p.p_v)).normalize()
}

/// The map of a projected part at `q = (u, v, h)`: `F = P + h N`.
fn projected_map(field: &HeightField, q: &Vector3<f64>) -> Mapped {
    let (u, v, h) = (q.x, q.y, q.z);
    let d = PROJECTED_STEP;
    let at = projected(field, u, v);
    let e_n = field.projection().normal();
    let [s_uu, s_uv, s_vv] = at.s2;
    let (pu, mu) = (projected(field, u + d, v), projected(field, u - d, v));
    let (pv, mv) = (projected(field, u, v + d), projected(field, u, v - d));
    let n_uu = (pu.n_u - mu.n_u) / (2.0 * d);
    let n_uv = (pv.n_u - mv.n_u) / (2.0 * d);
    let n_vv = (pv.n_v - mv.n_v) / (2.0 * d);
    // The frame (z = −N, y the tangent along v) and its rates per unit u, v.
    let y = projected_y(&at);
    let frame = |y: Vector3<f64>, n: Vector3<f64>| {
        let z = -n;
        [y.cross(&z), y, z]
    };
    let e = frame(y, at.n);
    let omega = |plus: &Projected, minus: &Projected| {
        let (a, b) = (
            frame(projected_y(plus), plus.n),
            frame(projected_y(minus), minus.n),
        );
        (0..3).fold(Vector3::zeros(), |w, i| {
            w + e[i].cross(&((a[i] - b[i]) / (2.0 * d))) / 2.0
        })
    };
    Mapped {
        p: at.p + at.n * h,
        normal: at.n,
        jacobian: Matrix3::from_columns(&[at.p_u + at.n_u * h, at.p_v + at.n_v * h, at.n]),
        f_uu: e_n * s_uu + n_uu * h,
        f_uh: at.n_u,
        w_u: omega(&pu, &mu),
        w_v: omega(&pv, &mv),
        f_uv: e_n * s_uv + n_uv * h,
        f_vv: e_n * s_vv + n_vv * h,
        f_vh: at.n_v,
        y,
    }
}

/// Newton's method on `F(q) = p` from `p`'s projection onto the plane.
fn projected_coordinates(surface: &Surface, field: &HeightField, p: &Vector3<f64>) -> Vector3<f64> {
    let pr = field.projection();
    let d = p - pr.origin;
    let (u, v) = (d.dot(&pr.u), d.dot(&pr.v));
    let mut q = Vector3::new(u, v, d.dot(&pr.normal()) - field.height(u, v)[0]);
    for _ in 0..8 {
        let m = surface.map(&q);
        match m.jacobian.try_inverse() {
            Some(inv) => q -= inv * (m.p - p),
            None => break,
        }
    }
    q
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
///
/// The tool's frame is the surface frame (z along the inward normal, y
/// along `v`), or that frame turned by a fixed rotation
/// ([`with_tilt`](Self::with_tilt)): a tool held at a lead or side angle
/// to the normal. A rotation fixed in the tool frame changes neither the
/// angular velocity nor its derivative.
#[derive(Clone, Debug)]
pub struct SurfacePath {
    surface: Surface,
    plan: Box<dyn Path>,
    /// `surface_from_tool`.
    tilt: Matrix3<f64>,
    /// The tool's orientation is the plan's own (world), not the
    /// surface frame's.
    plan_orientation: bool,
}

impl SurfacePath {
    /// `plan` in the coordinates of `surface`, the tool along the normal.
    pub fn new(surface: Surface, plan: TimedPath) -> Self {
        Self::of_plan(surface, Box::new(plan))
    }

    /// Any path whose positions are `(u, v, h)` coordinates of `surface`,
    /// the tool along the normal.
    pub fn of_plan(surface: Surface, plan: Box<dyn Path>) -> Self {
        Self {
            surface,
            plan,
            tilt: Matrix3::identity(),
            plan_orientation: false,
        }
    }

    /// The tool's orientation taken from the plan's own rotation (world
    /// `world_from_tool`, with its angular velocity and rate) instead of
    /// the surface frame: a pose list's orientations, kept as the file
    /// gives them. The tilt is then unused.
    pub fn with_plan_orientation(mut self) -> Self {
        self.plan_orientation = true;
        self
    }

    /// The tool turned from the surface frame by `tilt` (`surface_from_tool`,
    /// a rotation in the surface frame's own axes: `world_from_tool =
    /// world_from_surface · tilt`). A tilt about y by β leans the tool's
    /// axis β from the normal towards the passes' direction (`u`).
    pub fn with_tilt(mut self, tilt: Matrix3<f64>) -> Self {
        self.tilt = tilt;
        self
    }

    /// The fixed tilt, `surface_from_tool`.
    pub fn tilt(&self) -> &Matrix3<f64> {
        &self.tilt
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
        let mut p = self
            .surface
            .point(&c.position, &c.velocity, &c.acceleration);
        self.orient(&mut p, &c);
        p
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
        let mut p = self.surface.point(&q, &qd, &qdd);
        // The orientation follows the on-time plan.
        self.orient(&mut p, &a);
        Some(p)
    }
}

impl SurfacePath {
    /// The tool's orientation at a point mapped from the plan's point
    /// `plan`: the surface frame turned by the tilt, or the plan's own.
    fn orient(&self, p: &mut PathPoint, plan: &PathPoint) {
        if self.plan_orientation {
            p.rotation = plan.rotation;
            p.angular_velocity = plan.angular_velocity;
            p.angular_acceleration = plan.angular_acceleration;
        } else {
            p.rotation *= self.tilt;
        }
    }
}
