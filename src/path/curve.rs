//! Curves in space parameterised by arc length: lines, circular arcs, and
//! polylines whose corners are blended with circular arcs (C¹ geometry).

use nalgebra::Vector3;

use super::PathError;

/// One piece of a curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// From `start` to `end`.
    Line {
        /// Start, m.
        start: Vector3<f64>,
        /// End, m.
        end: Vector3<f64>,
    },
    /// `p(φ) = center + r (u cos φ + w sin φ)`, `φ ∈ [0, angle]`.
    Arc {
        /// Centre, m.
        center: Vector3<f64>,
        /// Radius, m.
        radius: f64,
        /// Unit vector from the centre to the start.
        u: Vector3<f64>,
        /// Unit tangent at the start (⊥ u).
        w: Vector3<f64>,
        /// Swept angle, rad.
        angle: f64,
    },
}

impl Segment {
    /// Arc length, m.
    pub fn length(&self) -> f64 {
        match self {
            Segment::Line { start, end } => (end - start).norm(),
            Segment::Arc { radius, angle, .. } => radius * angle,
        }
    }

    /// Position and its first two derivatives in arc length at `s` along the segment.
    pub fn eval(&self, s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        match self {
            Segment::Line { start, end } => {
                let d = end - start;
                let len = d.norm();
                let t = d / len;
                (start + t * s, t, Vector3::zeros())
            }
            Segment::Arc {
                center,
                radius,
                u,
                w,
                ..
            } => {
                let phi = s / radius;
                let (sn, cs) = phi.sin_cos();
                (
                    center + (u * cs + w * sn) * *radius,
                    -u * sn + w * cs,
                    -(u * cs + w * sn) / *radius,
                )
            }
        }
    }
}

/// A C¹ curve made of segments, parameterised by arc length `s ∈ [0, L]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    segments: Vec<Segment>,
    /// Arc length at the start of each segment.
    starts: Vec<f64>,
    length: f64,
}

/// The most passes a raster takes (a larger count is a unit mistake, and
/// its waypoints would not fit in memory).
const MAX_RASTER_PASSES: f64 = 1e5;

fn finite(name: &'static str, v: &Vector3<f64>) -> Result<(), PathError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(PathError::Parameter {
            name,
            reason: format!("{v:?} is not finite"),
        })
    }
}

impl Curve {
    fn from_segments(segments: Vec<Segment>) -> Result<Self, PathError> {
        let mut starts = Vec::with_capacity(segments.len());
        let mut acc = 0.0;
        for s in &segments {
            starts.push(acc);
            acc += s.length();
        }
        if !(acc.is_finite() && acc > 0.0) {
            return Err(PathError::Parameter {
                name: "curve",
                reason: format!("length {acc} must be finite and positive"),
            });
        }
        Ok(Self {
            segments,
            starts,
            length: acc,
        })
    }

    /// A straight line.
    pub fn line(start: Vector3<f64>, end: Vector3<f64>) -> Result<Self, PathError> {
        finite("start", &start)?;
        finite("end", &end)?;
        Self::from_segments(vec![Segment::Line { start, end }])
    }

    /// A circular arc about `center` in the plane ⊥ `axis`, starting at
    /// `start`, sweeping `angle` rad right-handed about `axis`.
    pub fn arc(
        center: Vector3<f64>,
        axis: Vector3<f64>,
        start: Vector3<f64>,
        angle: f64,
    ) -> Result<Self, PathError> {
        finite("center", &center)?;
        finite("axis", &axis)?;
        finite("start", &start)?;
        let n = axis.try_normalize(1e-12).ok_or(PathError::Parameter {
            name: "axis",
            reason: "must be non-zero".into(),
        })?;
        let r_vec = start - center;
        let r_vec = r_vec - n * n.dot(&r_vec);
        let radius = r_vec.norm();
        if radius < 1e-9 || !(angle.is_finite() && angle > 0.0) {
            return Err(PathError::Parameter {
                name: "arc",
                reason: format!("radius {radius} and angle {angle} must be positive"),
            });
        }
        let u = r_vec / radius;
        Self::from_segments(vec![Segment::Arc {
            center: center + n * n.dot(&(start - center)),
            radius,
            u,
            w: n.cross(&u),
            angle,
        }])
    }

    /// Straight lines through `waypoints`, each interior corner replaced by
    /// a circular arc of radius `blend_radius` tangent to both lines (the
    /// radius shrinks where a segment is too short for it). `blend_radius =
    /// 0` keeps sharp corners (the tangent then jumps).
    pub fn polyline(waypoints: &[Vector3<f64>], blend_radius: f64) -> Result<Self, PathError> {
        if waypoints.len() < 2 {
            return Err(PathError::Parameter {
                name: "waypoints",
                reason: "need at least two".into(),
            });
        }
        for w in waypoints {
            finite("waypoint", w)?;
        }
        if !(blend_radius.is_finite() && blend_radius >= 0.0) {
            return Err(PathError::Parameter {
                name: "blend_radius",
                reason: format!("{blend_radius} must be finite and non-negative"),
            });
        }
        for (i, w) in waypoints.windows(2).enumerate() {
            if (w[1] - w[0]).norm() < 1e-12 {
                return Err(PathError::Parameter {
                    name: "waypoints",
                    reason: format!("waypoints {i} and {} coincide", i + 1),
                });
            }
        }
        let mut segments = Vec::new();
        let mut cursor = waypoints[0];
        for i in 1..waypoints.len() {
            let p = waypoints[i];
            if i + 1 == waypoints.len() {
                segments.push(Segment::Line {
                    start: cursor,
                    end: p,
                });
                break;
            }
            let next = waypoints[i + 1];
            let d1 = (p - waypoints[i - 1]).normalize();
            let d2 = (next - p).normalize();
            let cos = d1.dot(&d2).clamp(-1.0, 1.0);
            let theta = cos.acos();
            if blend_radius == 0.0 || theta < 1e-9 {
                segments.push(Segment::Line {
                    start: cursor,
                    end: p,
                });
                cursor = p;
                continue;
            }
            if theta > std::f64::consts::PI - 1e-9 {
                return Err(PathError::Parameter {
                    name: "waypoints",
                    reason: format!("waypoint {i} reverses the direction; no arc can blend it"),
                });
            }
            let half = 0.5 * theta;
            let room = (p - cursor).norm().min(0.5 * (next - p).norm());
            let r = blend_radius.min(room / half.tan());
            let t = r * half.tan();
            let a = p - d1 * t;
            let b = p + d2 * t;
            let n = (d2 - d1 * cos).normalize();
            let center = a + n * r;
            if (a - cursor).norm() > 1e-12 {
                segments.push(Segment::Line {
                    start: cursor,
                    end: a,
                });
            }
            segments.push(Segment::Arc {
                center,
                radius: r,
                u: (a - center) / r,
                w: d1,
                angle: theta,
            });
            cursor = b;
        }
        Self::from_segments(segments)
    }

    /// A boustrophedon raster over the rectangle `origin + a u + b v`,
    /// `a ∈ [0, width]`, `b ∈ [0, height]`: passes along `u`, `spacing`
    /// apart along `v`, corners blended with radius ≤ spacing/2.
    pub fn raster(
        origin: Vector3<f64>,
        u: Vector3<f64>,
        v: Vector3<f64>,
        width: f64,
        height: f64,
        spacing: f64,
    ) -> Result<Self, PathError> {
        let (pts, step) = Self::raster_waypoints(origin, u, v, width, height, spacing)?;
        Self::polyline(&pts, 0.5 * step * (1.0 - 1e-9))
    }

    /// The corner points of [`Curve::raster`] and the actual pass spacing
    /// (the patch height divided into whole passes).
    pub fn raster_waypoints(
        origin: Vector3<f64>,
        u: Vector3<f64>,
        v: Vector3<f64>,
        width: f64,
        height: f64,
        spacing: f64,
    ) -> Result<(Vec<Vector3<f64>>, f64), PathError> {
        finite("origin", &origin)?;
        let axis = |name, a: Vector3<f64>| {
            a.try_normalize(1e-12)
                .filter(|a| a.iter().all(|x| x.is_finite()))
                .ok_or_else(|| PathError::Parameter {
                    name,
                    reason: format!("{a:?} must be finite and non-zero"),
                })
        };
        let (u, v) = (axis("u", u)?, axis("v", v)?);
        if u.dot(&v).abs() >= 1e-9 {
            return Err(PathError::Parameter {
                name: "v",
                reason: "must be perpendicular to u".into(),
            });
        }
        for (name, x) in [("width", width), ("height", height), ("spacing", spacing)] {
            if !(x.is_finite() && x > 0.0) {
                return Err(PathError::Parameter {
                    name,
                    reason: format!("{x} must be finite and positive"),
                });
            }
        }
        let passes = (height / spacing).round().max(1.0);
        if passes > MAX_RASTER_PASSES {
            return Err(PathError::Parameter {
                name: "spacing",
                reason: format!(
                    "{height} m / {spacing} m is {passes} passes; at most {MAX_RASTER_PASSES}"
                ),
            });
        }
        let rows = passes as usize + 1;
        let step = height / (rows - 1) as f64;
        let mut pts = Vec::with_capacity(2 * rows);
        for r in 0..rows {
            let b = origin + v * (step * r as f64);
            if r % 2 == 0 {
                pts.push(b);
                pts.push(b + u * width);
            } else {
                pts.push(b + u * width);
                pts.push(b);
            }
        }
        Ok((pts, step))
    }

    /// Approach then insert: from `start` to a point `standoff` m above the
    /// hole entry along `-axis`, then down the hole axis to `depth` m below
    /// the entry; the corner is blended with radius `blend_radius`.
    pub fn approach_insert(
        start: Vector3<f64>,
        entry: Vector3<f64>,
        axis: Vector3<f64>,
        standoff: f64,
        depth: f64,
        blend_radius: f64,
    ) -> Result<Self, PathError> {
        let a = axis.try_normalize(1e-12).ok_or(PathError::Parameter {
            name: "axis",
            reason: "must be non-zero".into(),
        })?;
        if !(standoff.is_finite() && standoff >= 0.0) {
            return Err(PathError::Parameter {
                name: "standoff",
                reason: format!("{standoff} m must be finite and non-negative"),
            });
        }
        if !(depth.is_finite() && depth > 0.0) {
            return Err(PathError::Parameter {
                name: "depth",
                reason: format!("{depth} m must be finite and positive"),
            });
        }
        let above = entry - a * standoff;
        let bottom = entry + a * depth;
        Self::polyline(&[start, above, bottom], blend_radius)
    }

    /// Arc length, m.
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The segments.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// `(p, dp/ds, d²p/ds²)` at arc length `s` (clamped to `[0, L]`).
    pub fn eval(&self, s: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let s = s.clamp(0.0, self.length);
        // Segments are few; a linear scan is fastest.
        let mut k = 0;
        while k + 1 < self.segments.len() && self.starts[k + 1] <= s {
            k += 1;
        }
        self.segments[k].eval(s - self.starts[k])
    }
}
