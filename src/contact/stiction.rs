//! Friction with stiction: an elasto-plastic bristle per contact point,
//! as in Dahl's and the LuGre models, here without their smoothing. A
//! bore's samples ([`super::bore`]) always use it; a point contact uses it
//! where its object sets `static_friction` ([`super::EnvObject`]).
//!
//! Each point's bristle has a stretch `z` (world, tangent to the contact)
//! and pulls back with `f_t = −k_t z − c_t v_t`. While `|f_t| ≤ μ_s F_n`
//! the point sticks: it holds a tangential load with no slip at all, which
//! is what lets a peg wedge and a tool stop on a surface where the arm
//! left it. Beyond it the point slides at `|f_t| = μ F_n` (`μ` the kinetic
//! coefficient) until the load falls back within `μ F_n`. What the stretch
//! is differs:
//!
//! * **A bore's samples** (`Bristles`): `z` integrates the slip velocity,
//!   advanced once per simulation step with the slip of the step's last
//!   evaluation ([`ContactModel::commit_step`](super::ContactModel::commit_step)),
//!   `k_t = k_e/N`, `c_t = d_e/N` (issue 17's model, unchanged).
//! * **A point contact** (`Anchor`): `z` is the tangential part of the
//!   contact point's offset from an anchor on the surface, set where the
//!   point first touched and dragged along (to the kinetic level) only
//!   where it slides, at the step's commit. The force is then a function
//!   of the configuration, as the normal spring is, so the implicit
//!   contact step (`sim::stiff`) integrates it consistently at any
//!   stiffness; an integrated stretch, advanced with the step's first slip,
//!   is explicit in position and rang at 10⁸ N/m. `k_t = k_e`, `c_t = d_e`:
//!   the tangent is as stiff as the normal, so that a stiff part is stiff
//!   in every direction. A ball that spins in place does not stretch it
//!   (the anchor follows the nearest point, not a material one).

use nalgebra::Vector3;

/// The coefficients of a point's friction: kinetic `μ`, static `μ_s ≥ μ`,
/// and the bristle's tangential stiffness and damping.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stiction {
    pub kinetic: f64,
    pub static_: f64,
    pub stiffness: f64,
    pub damping: f64,
}

impl Stiction {
    /// The limit of the tangential force at normal force `fn_`: static
    /// while the point sticks, kinetic while it slides.
    fn limit(&self, sliding: bool, fn_: f64) -> f64 {
        let mu = if sliding { self.kinetic } else { self.static_ };
        mu * fn_
    }

    /// The bristle's force `−k_t z − c_t v_t` at stretch `stretch` and
    /// slip `slip`, within the limit (kinetic beyond it), and whether the
    /// point sticks.
    fn force(
        &self,
        stretch: &Vector3<f64>,
        slip: &Vector3<f64>,
        sliding: bool,
        fn_: f64,
    ) -> (Vector3<f64>, bool) {
        let f = -stretch * self.stiffness - slip * self.damping;
        let size = f.norm();
        if size <= self.limit(sliding, fn_) {
            (f, true)
        } else {
            (f * (self.kinetic * fn_ / size), false)
        }
    }

    /// A step's end: the stretch kept where its spring holds within the
    /// limit (`None`), or cut to the kinetic level where the point slides.
    fn slid(&self, stretch: &Vector3<f64>, sliding: bool, fn_: f64) -> Option<Vector3<f64>> {
        let pull = (stretch * self.stiffness).norm();
        (pull > self.limit(sliding, fn_) && self.stiffness != 0.0)
            .then(|| stretch * (self.kinetic * fn_ / pull))
    }
}

/// One point's bristle.
#[derive(Clone, Copy, Debug, Default)]
struct Bristle {
    /// Committed stretch, m (world, tangent).
    stretch: Vector3<f64>,
    /// Sliding (the kinetic limit applies) at the last commit.
    sliding: bool,
    /// Touched in the last evaluation: its slip velocity, normal and
    /// normal force, for the commit.
    touch: Option<(Vector3<f64>, Vector3<f64>, f64)>,
}

/// The bristles of a fixed number of point slots, and the time of their
/// last commit.
#[derive(Clone, Debug)]
pub(crate) struct Bristles {
    bristles: Vec<Bristle>,
    /// Time of the last commit (`None` before the first: no stretch grows).
    committed: Option<f64>,
}

impl Bristles {
    /// `slots` bristles, all relaxed.
    pub fn new(slots: usize) -> Self {
        Self {
            bristles: vec![Bristle::default(); slots],
            committed: None,
        }
    }

    /// Every stretch back to zero (a new run).
    pub fn reset(&mut self) {
        self.bristles.fill(Bristle::default());
        self.committed = None;
    }

    /// Forgets which slots touched (before an evaluation).
    pub fn begin(&mut self) {
        for b in &mut self.bristles {
            b.touch = None;
        }
    }

    /// The friction force of slot `slot` at time `t`, slipping at `slip`
    /// (world, tangent to `normal`) under normal force `fn_`, and whether
    /// it sticks (its force the bristle's spring and damper, not the
    /// kinetic level).
    pub fn friction_stuck(
        &mut self,
        law: &Stiction,
        slot: usize,
        t: f64,
        slip: &Vector3<f64>,
        normal: &Vector3<f64>,
        fn_: f64,
    ) -> (Vector3<f64>, bool) {
        let elapsed = self.committed.map_or(0.0, |c| (t - c).max(0.0));
        let Some(b) = self.bristles.get_mut(slot) else {
            return (Vector3::zeros(), false);
        };
        b.touch = Some((*slip, *normal, fn_));
        let stretch = tangent(&b.stretch, normal) + slip * elapsed;
        law.force(&stretch, slip, b.sliding, fn_)
    }

    /// Advances every stretch to time `t` with the slip of the last
    /// evaluation: a point that sticks stretches with it, one that slides
    /// stays at the kinetic level, one that left contact relaxes to zero.
    pub fn commit(&mut self, law: &Stiction, t: f64) {
        let elapsed = self.committed.map_or(0.0, |c| (t - c).max(0.0));
        for b in &mut self.bristles {
            let Some((slip, normal, fn_)) = b.touch else {
                *b = Bristle::default();
                continue;
            };
            let stretch = tangent(&b.stretch, &normal) + slip * elapsed;
            let slid = law.slid(&stretch, b.sliding, fn_);
            b.sliding = slid.is_some();
            b.stretch = slid.unwrap_or(stretch);
        }
        self.committed = Some(t);
    }
}

/// `v` with its part along the unit `n` taken off.
#[inline]
fn tangent(v: &Vector3<f64>, n: &Vector3<f64>) -> Vector3<f64> {
    v - n * n.dot(v)
}

/// A point contact's last touch, for [`Anchor::commit`].
#[derive(Clone, Copy, Debug)]
struct Touch {
    /// The contact point (world).
    point: Vector3<f64>,
    /// The contact normal.
    normal: Vector3<f64>,
    /// The normal force, N.
    normal_force: f64,
    /// The surface's tangential velocity (world), m/s.
    surface: Vector3<f64>,
}

/// A point contact's stiction: the anchor its stretch is measured from.
/// The anchor moves with its surface where the surface slides
/// ([`ContactModel::set_surface_velocities`](super::ContactModel::set_surface_velocities)).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Anchor {
    /// The anchor (world) at the last commit, `None` out of touch.
    anchor: Option<Vector3<f64>>,
    /// Sliding (the kinetic limit applies) at the last commit.
    sliding: bool,
    /// Time of the last commit.
    committed: Option<f64>,
    /// Touched in the last evaluation: what the commit needs.
    touch: Option<Touch>,
    /// What [`visit_state`](Self::visit_state) exposes out of touch.
    scratch: Vector3<f64>,
}

impl Anchor {
    /// Relaxed (a new run).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Forgets the touch (before an evaluation).
    pub fn begin(&mut self) {
        self.touch = None;
    }

    /// The anchor at time `t` for a surface sliding at `surface`, or the
    /// point `p` itself out of touch.
    fn at(&self, t: f64, surface: &Vector3<f64>, p: &Vector3<f64>) -> Vector3<f64> {
        let elapsed = self.committed.map_or(0.0, |c| (t - c).max(0.0));
        self.anchor.map_or(*p, |a| a + surface * elapsed)
    }

    /// The friction force at time `t` at contact point `p` slipping at
    /// `slip` (world, tangent to `normal`) under normal force `fn_`, on a
    /// surface whose tangential velocity is `surface`; and whether the
    /// point sticks.
    pub fn friction_stuck(
        &mut self,
        law: &Stiction,
        (t, surface): (f64, &Vector3<f64>),
        p: &Vector3<f64>,
        slip: &Vector3<f64>,
        normal: &Vector3<f64>,
        fn_: f64,
    ) -> (Vector3<f64>, bool) {
        self.touch = Some(Touch {
            point: *p,
            normal: *normal,
            normal_force: fn_,
            surface: *surface,
        });
        let stretch = tangent(&(p - self.at(t, surface, p)), normal);
        law.force(&stretch, slip, self.sliding, fn_)
    }

    /// Ends a step at time `t`: a point that sticks keeps its anchor (moved
    /// with its surface), one that slides drags it to the kinetic level,
    /// one that left contact lets it go.
    pub fn commit(&mut self, law: &Stiction, t: f64) {
        let Some(Touch {
            point: p,
            normal,
            normal_force: fn_,
            surface,
        }) = self.touch
        else {
            self.anchor = None;
            self.sliding = false;
            self.committed = Some(t);
            return;
        };
        let a = self.at(t, &surface, &p);
        let slid = law.slid(&tangent(&(p - a), &normal), self.sliding, fn_);
        self.sliding = slid.is_some();
        self.anchor = Some(slid.map_or(a, |stretch| p - stretch));
        self.committed = Some(t);
    }

    /// Visits the anchor's x, y, z (a scratch vector out of touch, so that
    /// the state's length does not change).
    pub fn visit_state(&mut self, f: &mut dyn FnMut(&mut f64)) {
        let a = self.anchor.as_mut().unwrap_or(&mut self.scratch);
        for x in a.iter_mut() {
            f(x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> Stiction {
        Stiction {
            kinetic: 0.5,
            static_: 0.6,
            stiffness: 1e5,
            damping: 0.0,
        }
    }

    #[test]
    fn stiction_holds_below_the_static_limit_and_slides_above() {
        let law = Stiction {
            kinetic: 0.3,
            static_: 0.5,
            stiffness: 1e5,
            damping: 0.0,
        };
        let n = Vector3::z();
        let mut s = Bristles::new(1);
        s.begin();
        s.friction_stuck(&law, 0, 0.0, &Vector3::zeros(), &n, 10.0);
        s.commit(&law, 0.0);
        // Slipping at 1 mm/s for 30 ms stretches 30 µm: 3 N, within μ_s F_n = 5 N.
        let v = Vector3::new(1e-3, 0.0, 0.0);
        for k in 1..=30 {
            s.begin();
            s.friction_stuck(&law, 0, (k - 1) as f64 * 1e-3, &v, &n, 10.0);
            s.commit(&law, k as f64 * 1e-3);
        }
        s.begin();
        let f = s
            .friction_stuck(&law, 0, 0.03, &Vector3::zeros(), &n, 10.0)
            .0;
        assert!((f - Vector3::new(-3.0, 0.0, 0.0)).norm() < 1e-9, "{f}");
        // 30 ms more: 6 N wanted, above 5 N: it slides at μ F_n = 3 N.
        for k in 31..=60 {
            s.commit(&law, (k - 1) as f64 * 1e-3);
            s.begin();
            s.friction_stuck(&law, 0, (k - 1) as f64 * 1e-3, &v, &n, 10.0);
        }
        s.commit(&law, 0.06);
        s.begin();
        let f = s
            .friction_stuck(&law, 0, 0.06, &Vector3::zeros(), &n, 10.0)
            .0;
        assert!((f - Vector3::new(-3.0, 0.0, 0.0)).norm() < 1e-9, "{f}");
        // Out of contact it lets go.
        s.begin();
        s.commit(&law, 0.061);
        s.begin();
        let f = s
            .friction_stuck(&law, 0, 0.061, &Vector3::zeros(), &n, 10.0)
            .0;
        assert_eq!(f, Vector3::zeros());
    }

    #[test]
    fn an_anchored_point_holds_by_its_offset_and_drags_the_anchor_when_it_slides() {
        let n = Vector3::z();
        let law = law();
        let mut a = Anchor::default();
        let still = Vector3::zeros();
        let at_rest = (0.0, &still);
        a.friction_stuck(&law, at_rest, &Vector3::zeros(), &still, &n, 10.0);
        a.commit(&law, 0.0);
        // 40 µm along x (and 1 mm along the normal, which does not count):
        // 4 N back, within μ_s F_n = 6 N.
        let p = Vector3::new(40e-6, 0.0, 1e-3);
        let (f, stuck) = a.friction_stuck(&law, at_rest, &p, &still, &n, 10.0);
        assert!(stuck && (f.x + 4.0).abs() < 1e-9 && f.z == 0.0, "{f:?}");
        a.commit(&law, 0.0);
        // 70 µm: 7 N asked, over 6 N: slides at 5 N, and the anchor is
        // dragged to 50 µm behind the point.
        let p = Vector3::new(70e-6, 0.0, 0.0);
        let (f, stuck) = a.friction_stuck(&law, at_rest, &p, &still, &n, 10.0);
        assert!(!stuck && (f.norm() - 5.0).abs() < 1e-9, "{f:?}");
        a.commit(&law, 0.0);
        let mut s = Vec::new();
        a.visit_state(&mut |x| s.push(*x));
        assert!((s[0] - 20e-6).abs() < 1e-15, "{s:?}");
        // Left contact: no anchor.
        a.begin();
        a.commit(&law, 0.02);
        assert!(a.anchor.is_none());
        // A surface sliding at 1 mm/s along y carries the anchor: after
        // 10 ms a point held still is pulled 10 µm along y (1 N).
        let mut a = Anchor::default();
        let origin = Vector3::zeros();
        a.friction_stuck(&law, at_rest, &origin, &still, &n, 10.0);
        a.commit(&law, 0.0);
        let surface = Vector3::new(0.0, 1e-3, 0.0);
        let (f, stuck) = a.friction_stuck(&law, (0.01, &surface), &origin, &still, &n, 10.0);
        assert!(
            stuck && (f - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-9,
            "{f:?}"
        );
        a.commit(&law, 0.01);
        let mut s = Vec::new();
        a.visit_state(&mut |x| s.push(*x));
        assert!((s[1] - 10e-6).abs() < 1e-15, "{s:?}");
    }

    #[test]
    fn a_slot_out_of_range_gives_no_force() {
        let mut b = Bristles::new(1);
        let (f, stuck) = b.friction_stuck(&law(), 3, 0.0, &Vector3::x(), &Vector3::z(), 1.0);
        assert!(!stuck && f == Vector3::zeros());
    }
}
