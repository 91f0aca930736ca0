//! [`HeightField`]: a workpiece's surface (a mesh or a primitive) as seen
//! along a projection direction, sampled once when the path is planned and
//! smoothed into a C² surface, so that paths projected onto a tessellated
//! part keep smooth derivatives and normals.
//!
//! # Convention
//!
//! A projection frame: origin `o`, unit axes `e_u`, `e_v` (perpendicular)
//! and `e_n = e_u × e_v`, which points from the part towards the tool.
//! The surface is `P(u, v) = o + u e_u + v e_v + s(u, v) e_n`: `s` is the
//! part's height along `e_n` under the point `(u, v)` of the projection
//! plane, the first hit of a ray cast along `−e_n`. The samples lie on a
//! grid of spacing `Δ`; `s` is the uniform cubic B-spline whose control
//! points are the samples. It is C² (its normal is C¹, so the tool's
//! angular velocity is continuous across the mesh's edges), and on a
//! smooth part it departs from the sampled heights by about `Δ² s″/6`
//! (4 µm on a 0.15 m cylinder at Δ = 2 mm), besides the mesh's own facet
//! error.

use super::PathError;
use nalgebra::Vector3;

/// The projection frame of a [`HeightField`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Origin of the projection plane, m (world).
    pub origin: Vector3<f64>,
    /// The plane's `u` axis, unit (world).
    pub u: Vector3<f64>,
    /// Its `v` axis, unit, perpendicular to `u`.
    pub v: Vector3<f64>,
}

impl Projection {
    /// A frame from any non-parallel `u` and `v` (`v` made perpendicular
    /// to `u`, both unit).
    pub fn new(origin: Vector3<f64>, u: Vector3<f64>, v: Vector3<f64>) -> Result<Self, PathError> {
        let bad = |name, reason: &str| PathError::Parameter {
            name,
            reason: reason.into(),
        };
        if !origin.iter().all(|x| x.is_finite()) {
            return Err(bad("origin", "must be finite"));
        }
        let u = u
            .try_normalize(1e-12)
            .filter(|a| a.iter().all(|x| x.is_finite()))
            .ok_or(bad("u", "must be a finite non-zero vector"))?;
        let v = (v - u * u.dot(&v))
            .try_normalize(1e-9)
            .filter(|b| b.iter().all(|x| x.is_finite()))
            .ok_or(bad("v", "must be finite and not along u"))?;
        Ok(Self { origin, u, v })
    }

    /// `e_n = e_u × e_v`, towards the tool.
    pub fn normal(&self) -> Vector3<f64> {
        self.u.cross(&self.v)
    }
}

/// The height and its first and second derivatives at `(u, v)`:
/// `[s, s_u, s_v, s_uu, s_uv, s_vv]`.
pub type Height = [f64; 6];

/// A part's surface as a smooth height field over a projection plane
/// ([module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightField {
    projection: Projection,
    /// The grid's first node `(u, v)`, m.
    start: [f64; 2],
    spacing: f64,
    /// Nodes along `u` and `v`.
    count: [usize; 2],
    /// The sampled heights, `u` fastest.
    heights: Vec<f64>,
}

/// The uniform cubic B-spline's four weights at `t ∈ [0, 1)` and their
/// first and second derivatives.
fn basis(t: f64) -> [[f64; 4]; 3] {
    let (t2, t3, r) = (t * t, t * t * t, 1.0 - t);
    [
        [
            r * r * r / 6.0,
            (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0,
        ],
        [
            -r * r / 2.0,
            (3.0 * t2 - 4.0 * t) / 2.0,
            (-3.0 * t2 + 2.0 * t + 1.0) / 2.0,
            t2 / 2.0,
        ],
        [r, 3.0 * t - 2.0, -3.0 * t + 1.0, t],
    ]
}

impl HeightField {
    /// Samples the part under the rectangle `u ∈ [u_range]`, `v ∈ [v_range]`
    /// of `projection` (with two nodes of margin on every side) every
    /// `spacing` m: `cast(from, direction)` is the distance along the unit
    /// `direction` from `from` to the part's first hit, if any. The rays
    /// start `reach` m above the plane along `e_n`.
    ///
    /// A ray that misses is an error naming the point: the path would leave
    /// the part.
    pub fn sample(
        projection: Projection,
        (u_range, v_range): ([f64; 2], [f64; 2]),
        (spacing, reach): (f64, f64),
        cast: impl Fn(&Vector3<f64>, &Vector3<f64>) -> Option<f64>,
    ) -> Result<Self, PathError> {
        if !(spacing.is_finite() && spacing > 0.0 && reach.is_finite() && reach > 0.0) {
            return Err(PathError::Parameter {
                name: "resolution",
                reason: format!("{spacing} m must be finite and positive"),
            });
        }
        for (name, r) in [("u range", u_range), ("v range", v_range)] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(PathError::Parameter {
                    name: "surface",
                    reason: format!("the {name} {r:?} must be finite and ordered"),
                });
            }
        }
        let margin = 2.0 * spacing;
        let start = [u_range[0] - margin, v_range[0] - margin];
        let nodes = |r: [f64; 2]| {
            (((r[1] - r[0] + 2.0 * margin) / spacing).ceil() as usize).saturating_add(1)
        };
        let count = [nodes(u_range), nodes(v_range)];
        if count[0].saturating_mul(count[1]) > 4_000_000 {
            return Err(PathError::Parameter {
                name: "resolution",
                reason: format!(
                    "{spacing} m gives {}×{} samples; use a coarser one",
                    count[0], count[1]
                ),
            });
        }
        let n = projection.normal();
        let mut heights = Vec::with_capacity(count[0] * count[1]);
        for j in 0..count[1] {
            for i in 0..count[0] {
                let (u, v) = (start[0] + i as f64 * spacing, start[1] + j as f64 * spacing);
                let from = projection.origin + projection.u * u + projection.v * v + n * reach;
                let hit = cast(&from, &-n).ok_or_else(|| PathError::Parameter {
                    name: "surface",
                    reason: format!(
                        "the projection misses the part at u = {u:.4} m, v = {v:.4} m (world {:.4?})",
                        from - n * reach
                    ),
                })?;
                heights.push(reach - hit);
            }
        }
        Ok(Self {
            projection,
            start,
            spacing,
            count,
            heights,
        })
    }

    /// The projection frame.
    pub fn projection(&self) -> &Projection {
        &self.projection
    }

    /// The grid spacing, m.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// The sampled height at node `(i, j)` (clamped to the grid).
    fn node(&self, i: isize, j: isize) -> f64 {
        let i = i.clamp(0, self.count[0] as isize - 1) as usize;
        let j = j.clamp(0, self.count[1] as isize - 1) as usize;
        self.heights[j * self.count[0] + i]
    }

    /// The smoothed height at `(u, v)` and its derivatives ([`Height`]).
    /// Beyond the grid the last cells' polynomials continue.
    pub fn height(&self, u: f64, v: f64) -> Height {
        let cell = |x: f64, start: f64, n: usize| {
            let g = (x - start) / self.spacing;
            let i = (g.floor() as isize).clamp(1, n as isize - 3);
            (i, g - i as f64)
        };
        let (i, tu) = cell(u, self.start[0], self.count[0]);
        let (j, tv) = cell(v, self.start[1], self.count[1]);
        let (bu, bv) = (basis(tu), basis(tv));
        let mut out = [0.0; 6];
        // (derivative order in u, in v) for s, s_u, s_v, s_uu, s_uv, s_vv.
        let orders = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];
        for (b, row) in (0..4).zip(j - 1..) {
            for (a, col) in (0..4).zip(i - 1..) {
                let c = self.node(col, row);
                for (k, (du, dv)) in orders.iter().enumerate() {
                    out[k] += c * bu[*du][a] * bv[*dv][b];
                }
            }
        }
        let h = self.spacing;
        for (k, (du, dv)) in orders.iter().enumerate() {
            out[k] /= h.powi((du + dv) as i32);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quadratic_is_reproduced_with_its_derivatives() {
        // Cubic B-splines reproduce quadratics up to the Δ²s″/6 shift:
        // s = a u² + b u v + c v² + d, sampled exactly.
        let p = Projection::new(Vector3::zeros(), Vector3::x(), Vector3::y()).unwrap();
        let (a, b, c, d) = (0.7, -0.3, 1.1, 0.05);
        let s = |u: f64, v: f64| a * u * u + b * u * v + c * v * v + d;
        let field = HeightField::sample(
            p,
            ([-0.1, 0.1], [-0.05, 0.08]),
            (0.004, 1.0),
            |from, dir| {
                assert!((dir + Vector3::z()).norm() < 1e-15);
                Some(from.z - s(from.x, from.y))
            },
        )
        .unwrap();
        let shift = 0.004f64.powi(2) / 6.0 * (2.0 * a + 2.0 * c);
        for (u, v) in [(0.0, 0.0), (0.031, -0.017), (-0.08, 0.07), (0.0957, 0.0)] {
            let [h, hu, hv, huu, huv, hvv] = field.height(u, v);
            assert!((h - s(u, v) - shift).abs() < 1e-12, "{h} vs {}", s(u, v));
            assert!((hu - (2.0 * a * u + b * v)).abs() < 1e-10);
            assert!((hv - (b * u + 2.0 * c * v)).abs() < 1e-10);
            assert!((huu - 2.0 * a).abs() < 1e-8 && (huv - b).abs() < 1e-8);
            assert!((hvv - 2.0 * c).abs() < 1e-8);
        }
        // A ray that misses names the point.
        let miss = HeightField::sample(p, ([0.0, 0.01], [0.0, 0.01]), (0.002, 1.0), |from, _| {
            (from.x < 0.005).then_some(0.5)
        })
        .unwrap_err();
        assert!(miss.to_string().contains("misses the part"), "{miss}");
        // Bad ranges and spacings are errors, not panics.
        let flat = |_: &Vector3<f64>, _: &Vector3<f64>| Some(1.0);
        for (u, v, d) in [
            ([0.0, f64::NAN], [0.0, 0.01], 0.002),
            ([0.01, 0.0], [0.0, 0.01], 0.002),
            ([0.0, 0.01], [0.0, 0.01], 0.0),
            ([0.0, 1e3], [0.0, 1e3], 0.001),
            ([0.0, 1e300], [0.0, 1e300], 0.001),
        ] {
            assert!(
                HeightField::sample(p, (u, v), (d, 1.0), flat).is_err(),
                "{u:?} {v:?} {d}"
            );
        }
    }
}
