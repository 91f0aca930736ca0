//! The reference stage: the path `g`, sampled at the delayed path variable
//! `l` (and, in the directional modes, at the plan's own clock), as the
//! inner loop's [`TaskReference`], by the [`DelayMode`].

use nalgebra::Vector3;

use crate::control::TaskReference;
use crate::path::{Path, PathPoint};

/// Which part of the path the delay acts on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum DelayMode {
    /// The paper's DRC: the whole reference follows the delayed `l = t − t₀ − T`.
    /// Contact stalls the path; this is what assembly needs.
    #[default]
    Scalar,
    /// Directional delay (for polishing, beyond the paper): with `n` the
    /// unit surface normal (world), the reference is
    /// `x_d = (I − n nᵀ) g(t − t₀) + n nᵀ g(t − t₀ − T)`:
    /// progress along the surface stays on time and only the motion along
    /// `n` is delayed, so the normal force settles at the law's equilibrium
    /// while the tool keeps its planned tangential speed. The orientation
    /// follows the on-time path.
    Directional {
        /// Unit surface normal, world frame.
        normal: Vector3<f64>,
    },
    /// The directional delay along the local normal of a path planned on a
    /// surface ([`SurfacePath`](crate::path::SurfacePath)): the reference's
    /// place on the surface (its coordinates `u`, `v`) and its orientation,
    /// the tool axis along the normal there, follow the on-time path
    /// `t − t₀`, and only its height `h` along the normal is delayed,
    /// `x_d = F(u(t − t₀), v(t − t₀), h(l))` ([`Path::split`]). On a flat
    /// surface it is [`DelayMode::Directional`]; on a curved one the delayed
    /// direction turns with the surface, where a fixed normal would push
    /// along the wrong direction.
    SurfaceNormal,
}

/// The path and the delay mode (the path's start time is the delay
/// stage's, [`super::path_variable`]).
#[derive(Clone, Debug)]
pub(super) struct Reference {
    pub(super) path: Box<dyn Path>,
    pub(super) mode: DelayMode,
}

impl Reference {
    /// The reference at the plan's own clock `on_time = t − H − t₀` (the
    /// hold's time taken off) from the path's point `g` at the delayed path
    /// variable `l` and, when already sampled, its point at `on_time`
    /// (`on_time_point`), with the path rate `ldot`: `x_d = g(l)`,
    /// `ẋ_d = g′(l) l̇`, `ẍ_d = g″(l) l̇²`, or its directional form.
    #[inline]
    pub(super) fn at(
        &self,
        on_time: f64,
        (l, g): (f64, &PathPoint),
        on_time_point: Option<PathPoint>,
        ldot: f64,
    ) -> TaskReference {
        match self.mode {
            DelayMode::Scalar => TaskReference {
                position: g.position,
                rotation: g.rotation,
                velocity: g.velocity * ldot,
                angular_velocity: g.angular_velocity * ldot,
                acceleration: g.acceleration * (ldot * ldot),
                angular_acceleration: g.angular_acceleration * (ldot * ldot),
            },
            DelayMode::Directional { normal } => {
                let on = on_time_point.unwrap_or_else(|| self.path.sample(on_time));
                directional(&on, g, ldot, &normal)
            }
            DelayMode::SurfaceNormal => {
                let split = self.path.split(on_time, l, ldot).unwrap_or(*g);
                TaskReference {
                    position: split.position,
                    rotation: split.rotation,
                    velocity: split.velocity,
                    angular_velocity: split.angular_velocity,
                    acceleration: split.acceleration,
                    angular_acceleration: split.angular_acceleration,
                }
            }
        }
    }

    /// Whether the path is done at `l` and the plan's own clock `on_time`:
    /// the delayed path's end in the scalar mode, the plan's own in the
    /// directional ones.
    pub(super) fn done(&self, l: f64, on_time: f64) -> bool {
        match self.mode {
            DelayMode::Scalar => l >= self.path.duration(),
            _ => on_time >= self.path.duration(),
        }
    }
}

/// The directional reference: the on-time sample `on` along the surface,
/// the delayed sample `g` along the unit normal `n`; the orientation
/// follows the on-time path.
#[inline]
fn directional(on: &PathPoint, g: &PathPoint, ldot: f64, n: &Vector3<f64>) -> TaskReference {
    let along = |on_time: Vector3<f64>, delayed: Vector3<f64>| {
        on_time - n * n.dot(&on_time) + n * n.dot(&delayed)
    };
    TaskReference {
        position: along(on.position, g.position),
        rotation: on.rotation,
        velocity: along(on.velocity, g.velocity * ldot),
        angular_velocity: on.angular_velocity,
        acceleration: along(on.acceleration, g.acceleration * (ldot * ldot)),
        angular_acceleration: on.angular_acceleration,
    }
}

/// The reference held still: where it is, at zero velocity and acceleration.
pub(super) fn held(r: &mut TaskReference) {
    r.velocity = Vector3::zeros();
    r.angular_velocity = Vector3::zeros();
    r.acceleration = Vector3::zeros();
    r.angular_acceleration = Vector3::zeros();
}
