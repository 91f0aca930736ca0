//! A chamfered round bore, analytic, for tight peg-in-hole tasks
//! ([`EnvShape::Bore`](super::EnvShape::Bore)), and the friction with
//! stiction its contacts use.
//!
//! # Why analytic
//!
//! Parry has no bore primitive. A ring of convex segments or a one-sided
//! mesh would both need a peg cylinder against many pieces through parry's
//! manifolds, whose cylinder caps are squares (so a peg's rim would touch a
//! wall at its square's corners, off by up to `r(1 − cos 45°)`, 1.8 mm on a
//! 6 mm peg, six times a 0.3 mm clearance). The bore is axisymmetric, so
//! the penetration of any point is a distance in its `(ρ, z)` half-plane to
//! a four-segment profile, exact to rounding. The facet error of this
//! choice is therefore zero; what is sampled is the peg, not the bore.
//!
//! # Geometry (bore frame)
//!
//! The origin is the centre of the mouth on the top face, `z` points out
//! of the bore (insertion goes along `−z`). With `R` the bore radius, `c`
//! the chamfer (45°, `c` wide and `c` deep), `D` the depth and `ρ_o` the
//! block's outer radius, the material is `{z ≤ 0, ρ ≤ ρ_o}` minus the hole
//! `{z > −D, ρ < R_w(z)}`, `R_w = R + c + z` on the chamfer (`−c < z ≤ 0`)
//! and `R` below it. Its boundary in the half-plane is four segments: the
//! top face, the chamfer, the wall and the bottom, which name the
//! contacts ([`BoreSurface`]). The block's outer side and underside are not
//! modelled (a peg stays inside `ρ_o`).
//!
//! # The peg's contacts
//!
//! The peg is a cylinder (radius `r`, half length `h`, axis `a`). A convex
//! peg meets the bore's material either with a point of its rims on one of
//! the four surfaces, or with its side or end face on one of the bore's two
//! convex edges (the mouth, `ρ = R + c` at `z = 0`, and the chamfer's lower
//! edge, `ρ = R` at `z = −c`): the two contacts of a wedged peg. Both are
//! sampled with [`BORE_SAMPLES`] points per circle, fixed on their body: the
//! peg's two rims and the bore's two edges. This holds while the peg is
//! tilted less than the chamfer's 45° from the bore's axis (beyond that its
//! side could touch the chamfer away from an edge).
//!
//! Every penetrating sample is a spring of `1/N` of the object's stiffness
//! and damping (`N` = [`BORE_SAMPLES`]): a rim pressed evenly all round (an
//! end face on the bottom) feels `k_e d`, and a touch along part of a circle
//! feels the discretised line stiffness `(k_e/2π) ∫ d(θ) dθ`, which the
//! sampling converges to as `N` grows. A sample's surface names its contact:
//! rim points by the profile segment they are nearest; mouth points on the
//! peg's end face belong to the top, on its side to the chamfer (to the
//! wall when the mouth is sharp); lower-edge points to the wall.
//!
//! # Friction with stiction
//!
//! Each sample carries a bristle ([`super::stiction`]) with `k_t = k_e/N`,
//! `c_t = d_e/N`: while the tangential load stays within `μ_s F_n` the
//! sample sticks, which is what lets a peg wedge.

use nalgebra::Vector3;

use super::convert::ManifoldPoint;
use super::stiction::Bristles;

/// Samples per circle: each rim of the peg and each convex edge of the bore.
/// At 64 the largest gap between samples is 5.6°; on a 6 mm peg touching a
/// wall 0.3 mm away the depth between two samples falls short of the
/// deepest by at most `e (1 − cos 2.8°)` = 0.36 µm, 0.1 % of the clearance.
pub const BORE_SAMPLES: usize = 64;

/// What is wrong with a bore's dimensions ([`Bore::check`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BoreFault {
    /// A dimension that must be finite and positive.
    #[error("bore {name} = {value} must be finite and positive")]
    NotPositive {
        /// Which (`radius`, `depth`, `outer_radius`).
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A chamfer that is negative or not finite.
    #[error("bore chamfer = {0} must be finite and non-negative")]
    Chamfer(f64),
    /// An outer radius within the bore and its chamfer.
    #[error("bore outer_radius = {outer_radius} must exceed radius + chamfer = {inner}")]
    Outer {
        /// The outer radius, m.
        outer_radius: f64,
        /// The radius plus the chamfer, m.
        inner: f64,
    },
}

/// A chamfered round bore in a cylindrical block (bore frame: origin at the
/// mouth's centre, `z` out of the bore).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bore {
    /// Bore radius `R`, m.
    pub radius: f64,
    /// Depth `D` from the top face to the bottom, m.
    pub depth: f64,
    /// Chamfer width and depth `c` (45°), m; 0 for a sharp mouth.
    pub chamfer: f64,
    /// The block's outer radius `ρ_o`, m (more than `R + c`).
    pub outer_radius: f64,
}

/// The four surfaces of a bore, each a contact of its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoreSurface {
    /// The top face around the mouth (`z = 0`, `ρ ≥ R + c`).
    Top,
    /// The 45° chamfer, and the mouth's edge against the peg's side.
    Chamfer,
    /// The wall (`ρ = R`), and the chamfer's lower edge.
    Wall,
    /// The bottom (`z = −D`).
    Bottom,
}

impl BoreSurface {
    /// The four, in the order of a bore's contacts.
    pub const ALL: [BoreSurface; 4] = [Self::Top, Self::Chamfer, Self::Wall, Self::Bottom];

    /// The suffix of its contact's name: `<object>_<suffix>`.
    pub fn suffix(self) -> &'static str {
        match self {
            Self::Top => "top",
            Self::Chamfer => "chamfer",
            Self::Wall => "wall",
            Self::Bottom => "bottom",
        }
    }
}

impl Bore {
    /// Why the bore's dimensions are invalid, if they are.
    pub fn check(&self) -> Result<(), BoreFault> {
        for (name, value) in [("radius", self.radius), ("depth", self.depth)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(BoreFault::NotPositive { name, value });
            }
        }
        // The chamfer before the outer radius, whose default it sets.
        if !(self.chamfer.is_finite() && self.chamfer >= 0.0) {
            return Err(BoreFault::Chamfer(self.chamfer));
        }
        if !(self.outer_radius.is_finite() && self.outer_radius > 0.0) {
            return Err(BoreFault::NotPositive {
                name: "outer_radius",
                value: self.outer_radius,
            });
        }
        if self.outer_radius <= self.radius + self.chamfer {
            return Err(BoreFault::Outer {
                outer_radius: self.outer_radius,
                inner: self.radius + self.chamfer,
            });
        }
        Ok(())
    }

    /// The four profile segments in the `(ρ, z)` half-plane, with their
    /// surfaces and outward normals (into the air).
    fn profile(&self) -> [Segment; 4] {
        let (r, c, d, o) = (self.radius, self.chamfer, self.depth, self.outer_radius);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        [
            ([r + c, 0.0], [o, 0.0], [0.0, 1.0], BoreSurface::Top),
            ([r, -c], [r + c, 0.0], [-s, s], BoreSurface::Chamfer),
            ([r, -d], [r, -c], [-1.0, 0.0], BoreSurface::Wall),
            ([0.0, -d], [r, -d], [0.0, 1.0], BoreSurface::Bottom),
        ]
    }

    /// The penetration of point `p` (bore frame) into the material: its
    /// depth, the unit normal pushing it out (bore frame) and the surface
    /// it is nearest; `None` in the air.
    pub fn penetration(&self, p: &Vector3<f64>) -> Option<(f64, Vector3<f64>, BoreSurface)> {
        if p.z > 0.0 {
            return None;
        }
        let rho = p.x.hypot(p.y);
        if rho > self.outer_radius {
            return None;
        }
        let wall = if p.z > -self.chamfer {
            self.radius + self.chamfer + p.z
        } else {
            self.radius
        };
        if p.z > -self.depth && rho < wall {
            return None;
        }
        let mut best = (f64::INFINITY, [0.0, 0.0], BoreSurface::Top);
        for (a, b, normal, surface) in self.profile() {
            let (ex, ez) = (b[0] - a[0], b[1] - a[1]);
            let len2 = ex * ex + ez * ez;
            let u = if len2 > 0.0 {
                (((rho - a[0]) * ex + (p.z - a[1]) * ez) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (qx, qz) = (a[0] + u * ex, a[1] + u * ez);
            let (dx, dz) = (qx - rho, qz - p.z);
            let dist = dx.hypot(dz);
            if dist < best.0 {
                let n = if dist > 1e-12 && (u == 0.0 || u == 1.0) {
                    [dx / dist, dz / dist]
                } else {
                    normal
                };
                best = (dist, n, surface);
            }
        }
        let radial = if rho > 1e-12 {
            Vector3::new(p.x / rho, p.y / rho, 0.0)
        } else {
            Vector3::x()
        };
        let (depth, [nr, nz], surface) = best;
        Some((depth, radial * nr + Vector3::z() * nz, surface))
    }
}

/// A profile segment in the `(ρ, z)` half-plane: its ends, its outward
/// unit normal and its surface.
type Segment = ([f64; 2], [f64; 2], [f64; 2], BoreSurface);

/// The peg, in the bore's frame: centre, unit axis, two unit vectors across
/// it fixed on the peg (the rims' `θ = 0` and `θ = 90°`), radius and half
/// length.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Peg {
    pub centre: Vector3<f64>,
    pub axis: Vector3<f64>,
    pub across: [Vector3<f64>; 2],
    pub radius: f64,
    pub half_length: f64,
}

/// One penetrating sample, in the bore's frame: its slot (which circle and
/// which angle, for its stiction), surface, and point on the robot.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BoreSample {
    pub slot: usize,
    pub surface: BoreSurface,
    pub point: ManifoldPoint,
}

/// Samples of one circle set: the peg's two rims, then the bore's two edges.
const SLOTS: usize = 4 * BORE_SAMPLES;

/// The unit circle at sample `k`.
#[inline]
fn angle(k: usize) -> (f64, f64) {
    (std::f64::consts::TAU * k as f64 / BORE_SAMPLES as f64).sin_cos()
}

impl Bore {
    /// Every penetrating sample of `peg` into `out` (cleared first; its
    /// capacity is reused).
    pub(crate) fn samples(&self, peg: &Peg, out: &mut Vec<BoreSample>) {
        out.clear();
        // Nothing can touch while the peg's bounding sphere is clear of
        // the block.
        let reach = peg.radius.hypot(peg.half_length);
        if peg.centre.z - reach > 0.0 || peg.centre.xy().norm() - reach > self.outer_radius {
            return;
        }
        for (end, sign) in [(0, -1.0), (1, 1.0)] {
            let base = peg.centre + peg.axis * (sign * peg.half_length);
            for k in 0..BORE_SAMPLES {
                let (s, c) = angle(k);
                let p = base + (peg.across[0] * c + peg.across[1] * s) * peg.radius;
                if let Some((depth, normal, surface)) = self.penetration(&p) {
                    out.push(BoreSample {
                        slot: end * BORE_SAMPLES + k,
                        surface,
                        point: ManifoldPoint {
                            point: p,
                            normal,
                            depth,
                        },
                    });
                }
            }
        }
        let edges = [
            (self.radius + self.chamfer, 0.0, true),
            (self.radius, -self.chamfer, false),
        ];
        for (e, (rho, z, mouth)) in edges.into_iter().enumerate() {
            if e == 1 && self.chamfer == 0.0 {
                break; // one edge only
            }
            for k in 0..BORE_SAMPLES {
                let (s, c) = angle(k);
                let p = Vector3::new(rho * c, rho * s, z);
                if let Some((depth, normal, on_face)) = peg.penetration(&p) {
                    // A sharp mouth (no chamfer) against the peg's side is the wall.
                    let surface = match (mouth, on_face) {
                        (true, true) => BoreSurface::Top,
                        (true, false) if self.chamfer > 0.0 => BoreSurface::Chamfer,
                        _ => BoreSurface::Wall,
                    };
                    out.push(BoreSample {
                        slot: (2 + e) * BORE_SAMPLES + k,
                        surface,
                        point: ManifoldPoint {
                            point: p,
                            normal,
                            depth,
                        },
                    });
                }
            }
        }
    }
}

impl Peg {
    /// How deep point `p` lies inside the peg, the unit normal of the force
    /// that pushes the peg off it, and whether it is nearer an end face
    /// than the side; `None` outside.
    fn penetration(&self, p: &Vector3<f64>) -> Option<(f64, Vector3<f64>, bool)> {
        let w = p - self.centre;
        let s = w.dot(&self.axis);
        let radial = w - self.axis * s;
        let rho = radial.norm();
        let (side, face) = (self.radius - rho, self.half_length - s.abs());
        if side <= 0.0 || face <= 0.0 {
            return None;
        }
        if side <= face && rho > 1e-12 {
            Some((side, -radial / rho, false))
        } else {
            Some((face, -self.axis * s.signum(), true))
        }
    }
}

/// A bore pair's samples' buffer and their bristles ([`super::stiction`]).
#[derive(Clone, Debug)]
pub(crate) struct BoreState {
    pub samples: Vec<BoreSample>,
    /// One bristle per sample slot.
    pub bristles: Bristles,
}

impl Default for BoreState {
    fn default() -> Self {
        Self {
            samples: Vec::with_capacity(SLOTS),
            bristles: Bristles::new(SLOTS),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bore() -> Bore {
        Bore {
            radius: 6.3e-3,
            depth: 25e-3,
            chamfer: 2e-3,
            outer_radius: 30e-3,
        }
    }

    #[test]
    fn penetration_of_each_surface() {
        let b = bore();
        // Top face, 0.1 mm down, 10 mm out.
        let (d, n, s) = b.penetration(&Vector3::new(0.0, 10e-3, -1e-4)).unwrap();
        assert_eq!(s, BoreSurface::Top);
        assert!((d - 1e-4).abs() < 1e-15 && (n - Vector3::z()).norm() < 1e-12);
        // Wall at z = −10 mm, 0.05 mm into it along x.
        let (d, n, s) = b.penetration(&Vector3::new(6.35e-3, 0.0, -10e-3)).unwrap();
        assert_eq!(s, BoreSurface::Wall);
        assert!((d - 5e-5).abs() < 1e-12 && (n + Vector3::x()).norm() < 1e-12);
        // Chamfer: the point (R + c/2 + δ√2, z = −c/2) is δ inside the cone.
        let delta = 3e-5;
        let p = Vector3::new(6.3e-3 + 1e-3 + delta * 2f64.sqrt(), 0.0, -1e-3);
        let (d, n, s) = b.penetration(&p).unwrap();
        assert_eq!(s, BoreSurface::Chamfer);
        assert!((d - delta).abs() < 1e-12, "{d}");
        let s2 = std::f64::consts::FRAC_1_SQRT_2;
        assert!((n - Vector3::new(-s2, 0.0, s2)).norm() < 1e-12);
        // Bottom, 0.2 mm under it on the axis.
        let (d, n, s) = b.penetration(&Vector3::new(0.0, 0.0, -25.2e-3)).unwrap();
        assert_eq!(s, BoreSurface::Bottom);
        assert!((d - 2e-4).abs() < 1e-12 && (n - Vector3::z()).norm() < 1e-12);
        // Air: in the bore, above the block, outside the block.
        assert!(b.penetration(&Vector3::new(6.0e-3, 0.0, -10e-3)).is_none());
        assert!(b.penetration(&Vector3::new(7.0e-3, 0.0, -0.5e-3)).is_none());
        assert!(b.penetration(&Vector3::new(10e-3, 0.0, 1e-4)).is_none());
        assert!(b.penetration(&Vector3::new(31e-3, 0.0, -1e-4)).is_none());
    }
}
