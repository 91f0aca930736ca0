//! Joint position and velocity limits as bounds on the next control
//! period's acceleration, after Del Prete (IEEE RA-L 3(1), 2018, "Joint
//! position and velocity bounds in discrete-time acceleration/torque
//! control of robot manipulators").
//!
//! The acceleration `q̈` is held over the period `Δt`, so the next state is
//! `q⁺ = q + Δt q̇ + ½ Δt² q̈` and `q̇⁺ = q̇ + Δt q̈`. An upper bound on `q̈`
//! is the least of:
//!
//! * the range: `q⁺ ≤ q_max`, `q̈ ≤ 2 (q_max − q − Δt q̇)/Δt²`;
//! * the speed: `q̇⁺ ≤ v_max`, `q̈ ≤ (v_max − q̇)/Δt`;
//! * viability: from `q⁺` the joint can still stop before `q_max` at the
//!   deceleration `a`, `q̇⁺² ≤ 2 a (q_max − q⁺)`, whose larger root is
//!   `q̈ ≤ −q̇/Δt − a/2 + √(a²Δt² − 4 a q̇ Δt + 8 a (q_max − q)) / (2 Δt)`
//!   (`−a` when the root is not real: the state is past viability, and
//!   the joint brakes).
//!
//! `a` is not a cap on `|q̈|` itself: far from its limits a joint's
//! acceleration is bounded only by its speed (capping it made a stiff
//! contact's wrist corrections infeasible, and the QP fell back;
//! [`QpSettings::joint_acceleration_limit`](super::QpSettings::joint_acceleration_limit)
//! is the cap, where one is wanted).
//!
//! The lower bound is the same for `−q` against `−q_min`. `q_max` and
//! `q_min` are the range less the margin. Where the state is such that the
//! two cross (a joint started outside its range, or faster than its
//! limit), both become their midpoint, so that the QP stays feasible.

/// The bounds `(q̈_min, q̈_max)` of one joint at position `q` and speed `v`
/// (module docs): `range` is `(q_min, q_max)` with the margin already
/// taken off (infinite for an unbounded joint), `speed` the velocity limit
/// (infinite for none), `a` the deceleration, `dt` the control period.
pub fn viable_acceleration_bounds(
    q: f64,
    v: f64,
    range: (f64, f64),
    speed: f64,
    a: f64,
    dt: f64,
) -> (f64, f64) {
    let hi = upper(q, v, range.1, speed, a, dt);
    let lo = -upper(-q, -v, -range.0, speed, a, dt);
    if lo <= hi {
        (lo, hi)
    } else {
        let m = 0.5 * (lo + hi);
        (m, m)
    }
}

/// The upper bound against `q_max` (module docs).
fn upper(q: f64, v: f64, q_max: f64, speed: f64, a: f64, dt: f64) -> f64 {
    let mut ub = f64::INFINITY;
    if speed.is_finite() {
        ub = ub.min((speed - v) / dt);
    }
    if q_max.is_finite() {
        ub = ub.min(2.0 * (q_max - q - dt * v) / (dt * dt));
        let disc = a * a * dt * dt - 4.0 * a * v * dt + 8.0 * a * (q_max - q);
        let viable = if disc >= 0.0 {
            -v / dt - 0.5 * a + disc.sqrt() / (2.0 * dt)
        } else {
            -a
        };
        ub = ub.min(viable);
    }
    ub
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn far_from_the_limits_the_bound_is_the_speed() {
        // 2 rad from either end at 0.1 rad/s, 3 rad/s at most: the speed
        // bounds (3 ∓ 0.1)/Δt are tighter than the range's and viability's.
        let (lo, hi) = viable_acceleration_bounds(0.0, 0.1, (-2.0, 2.0), 3.0, 10.0, 1e-3);
        assert!(
            (hi - 2900.0).abs() < 1e-9 && (lo + 3100.0).abs() < 1e-9,
            "{lo}, {hi}"
        );
        // Unbounded joints without a speed limit: no bound.
        let inf = f64::INFINITY;
        let (lo, hi) = viable_acceleration_bounds(5.0, 1.0, (-inf, inf), inf, 4.0, 1e-3);
        assert_eq!((lo, hi), (-inf, inf));
    }

    #[test]
    fn a_joint_pushed_at_its_bound_stops_inside_its_range_within_its_speed() {
        // A unit double integrator commanded to its upper bound every
        // period (the hardest push the QP can give), from rest and from
        // full speed toward the limit: it never leaves the range and never
        // exceeds the speed.
        for (dt, v0) in [(1e-3, 0.0), (1e-3, 2.0), (4e-3, 2.0), (1e-2, 1.0)] {
            let (range, speed, a) = ((-1.0, 1.0), 2.0, 10.0);
            let (mut q, mut v): (f64, f64) = (0.0, v0);
            let (mut q_top, mut v_top) = (q, v.abs());
            for _ in 0..(5.0 / dt) as usize {
                let (_, hi) = viable_acceleration_bounds(q, v, range, speed, a, dt);
                q += dt * v + 0.5 * dt * dt * hi;
                v += dt * hi;
                q_top = q_top.max(q);
                v_top = v_top.max(v.abs());
            }
            assert!(
                q_top <= range.1 + 1e-12,
                "dt {dt}, v0 {v0}: q reached {q_top}"
            );
            assert!(
                v_top <= speed + 1e-12,
                "dt {dt}, v0 {v0}: |q̇| reached {v_top}"
            );
            // It settles at the limit, to within one period's push.
            assert!(
                range.1 - q <= a * dt * dt && v.abs() <= a * dt,
                "dt {dt}: ends at {q}, {v}"
            );
        }
    }

    #[test]
    fn the_lower_bound_mirrors_the_upper() {
        let (lo, hi) = viable_acceleration_bounds(0.9, 1.5, (-1.0, 1.0), 2.0, 10.0, 1e-3);
        let (lo_m, hi_m) = viable_acceleration_bounds(-0.9, -1.5, (-1.0, 1.0), 2.0, 10.0, 1e-3);
        assert_eq!((lo, hi), (-hi_m, -lo_m));
        // Fast toward the upper end, near it: the bound brakes.
        assert!(hi < 0.0, "{hi}");
    }

    #[test]
    fn a_state_outside_its_range_still_gives_a_feasible_pair() {
        let (lo, hi) = viable_acceleration_bounds(1.2, 3.0, (-1.0, 1.0), 2.0, 10.0, 1e-3);
        assert!(lo <= hi && lo.is_finite() && hi.is_finite(), "{lo}, {hi}");
    }
}
