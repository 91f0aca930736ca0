//! The sampled-loop stability analysis (`analysis::sampled`): exact where
//! an exact answer exists, and in agreement with the simulator on cells
//! of the polishing task (issue 20).

use crate::common;

use delayref::analysis::sampled::{self, SampledOptions, TickMap};
use delayref::cell::Cell;
use delayref::paper::{self, PaperParams};
use delayref::scenario::Scenario;
use delayref::sim::{ControlRate, Integrator};
use nalgebra::{Matrix2, Matrix3, Vector2};
use proptest::prelude::*;

/// The paper's rig sampled at `period` with RK4 at `period / 40`, the
/// surface always there, as a cell stopped just before its second tick.
fn paper_cell(p: &PaperParams) -> Cell {
    let mut cell = paper::build(p).unwrap();
    let (sim, c) = cell.parts_mut();
    sim.start(c).unwrap();
    sim.advance_to_tick(c).unwrap();
    cell
}

/// `e^{A t}` of `A = [[0, 1], [−k/m, −c/m]]` in closed form (underdamped
/// or overdamped), and `Γ = A⁻¹ (e^{A t} − I) B` with `B = [0, 1/m]`.
fn zoh(m: f64, c: f64, k: f64, t: f64) -> (Matrix2<f64>, Vector2<f64>) {
    let a = Matrix2::new(0.0, 1.0, -k / m, -c / m);
    let s = -c / (2.0 * m);
    let d2 = s * s - k / m;
    let i = Matrix2::identity();
    let shifted = a - i * s;
    let e = if d2 < 0.0 {
        let w = (-d2).sqrt();
        (i * (w * t).cos() + shifted * ((w * t).sin() / w)) * (s * t).exp()
    } else {
        let w = d2.sqrt();
        (i * (w * t).cosh() + shifted * ((w * t).sinh() / w)) * (s * t).exp()
    };
    let b = Vector2::new(0.0, 1.0 / m);
    let gamma = a.try_inverse().unwrap() * (e - i) * b;
    (e, gamma)
}

#[test]
fn paper_rig_map_is_the_exact_zero_order_hold_discretisation() {
    for (ke, period, alpha) in [(10.0, 0.01, 1.0), (2.0e4, 0.002, 0.05), (5.0e5, 0.001, 0.2)] {
        let p = PaperParams {
            ke,
            alpha,
            contact_start: 0.0,
            contact_end: f64::INFINITY,
            control: ControlRate::Period(period),
            dt: period / 40.0,
            integrator: Integrator::Rk4,
            path_duration: 1e3,
            duration: 1.0,
            ..PaperParams::default()
        };
        let s = p.sdof();
        let cell = paper_cell(&p);
        let mut map = TickMap::new(cell, 1, 1_000_000).unwrap();
        assert_eq!(map.len(), 3, "the rig's state is (x, ẋ, l)");
        let guess = [
            s.equilibrium_position(alpha),
            0.0,
            s.equilibrium_path_variable(alpha),
        ];
        let (w, a) = map.fixed_point(&guess).unwrap().expect("a fixed point");
        // x = 1/(α k_e) at the fixed point, as eq. 7.
        assert!(
            (w[0] - 1.0 / (alpha * ke)).abs() < 1e-9 * (1.0 + w[0]),
            "{w:?}"
        );
        let (e, gamma) = zoh(p.m, p.c, ke, period);
        let b = p.speed;
        // u_k = k_p (b l − x) + k_D (b (1 − α k_e x) − ẋ); l⁺ = l + T (1 − α k_e x).
        let du = [-p.kp - p.kd * b * alpha * ke, -p.kd, p.kp * b];
        let mut exact = Matrix3::zeros();
        for r in 0..2 {
            for col in 0..2 {
                exact[(r, col)] = e[(r, col)];
            }
            for (col, d) in du.iter().enumerate() {
                exact[(r, col)] += gamma[r] * d;
            }
        }
        exact[(2, 0)] = -period * alpha * ke;
        exact[(2, 2)] = 1.0;
        for r in 0..3 {
            for col in 0..3 {
                let scale = exact[(r, col)].abs().max(1.0);
                assert!(
                    (a[(r, col)] - exact[(r, col)]).abs() <= 1e-6 * scale,
                    "k_e = {ke}: map[{r},{col}] = {} against the exact ZOH {}",
                    a[(r, col)],
                    exact[(r, col)]
                );
            }
        }
    }
}

/// Issue 20's table at stiffness `k`, critically damped for the tool's
/// 2.4 kg, with `sets` (its friction, the run's duration) added.
fn rigid_limit_cell(k: f64, sets: &[(&'static str, &str)]) -> Cell {
    let mut all = vec![
        ("environment[0].stiffness", format!("{k:e}")),
        (
            "environment[0].damping",
            format!("{}", 2.0 * (k * 2.4f64).sqrt()),
        ),
    ];
    all.extend(sets.iter().map(|(p, v)| (*p, v.to_string())));
    polish(&all).build().unwrap()
}

/// The distance from `z` (`[re, im]`, or its conjugate) to the nearest of
/// `p`'s multipliers, relative to `|z|`.
fn nearest_multiplier(p: &sampled::PointReport, z: [f64; 2]) -> f64 {
    p.multipliers
        .iter()
        .map(|m| (m.z[0] - z[0]).hypot(m.z[1].abs() - z[1].abs()))
        .fold(f64::INFINITY, f64::min)
        / z[0].hypot(z[1])
}

#[test]
fn the_rigid_limit_is_the_rigid_contact_gain() {
    // A frictionless flat table, critically damped for the tool's 2.4 kg,
    // stiffer and stiffer: the contact answers ever more within a tick,
    // and the map's force-loop multiplier tends to the rigid-contact
    // recursion's (issue 14's RigidContactGain, sliding).
    let mut errors = Vec::new();
    for k in [1e6, 1e7, 1e8] {
        let cell = rigid_limit_cell(
            k,
            &[("environment[0].friction", "0"), ("sim.duration", "4.0")],
        );
        let r = common::analyze_quick(&cell);
        let p = r.decided();
        assert!(p.operating_point.is_some(), "k = {k}: a fixed point");
        errors.push((k, nearest_multiplier(p, p.rigid_contact_gains[0].sliding_z)));
    }
    assert!(
        errors[0].1 > errors[1].1 && errors[1].1 > errors[2].1,
        "{errors:?}"
    );
    assert!(errors[2].1 < 0.01, "{errors:?}");
}

#[test]
fn the_sticking_rigid_limit_is_the_rigid_contact_gain() {
    // The same table with stiction (`static_friction`: an anchor and a
    // tangential spring as stiff as the normal), μ = 0.6, at the end at
    // rest, where the tool sticks: the map's force-loop multiplier against
    // the rigid-contact recursion's, sticking. The recursion holds the
    // arm's other motions still over a tick; the OSC's damping acts on
    // them, so this cell's OSC damps at kd = 20 s⁻¹ (kd · period = 0.02).
    // With the scenario's kd = 80 the map approaches the recursion more
    // slowly (43 %, 12 %, 4.3 % at 10⁷, 10⁸, 10⁹ N/m; docs/validation.md,
    // "The sticking limit").
    let mut errors = Vec::new();
    for k in [1e6, 1e7, 1e8] {
        let cell = rigid_limit_cell(
            k,
            &[
                ("environment[0].friction", "0.6"),
                ("environment[0].static_friction", "0.6"),
                ("inner.kd", "20"),
                ("sim.duration", "14.0"),
            ],
        );
        let r = common::analyze_quick(&cell);
        let p = common::at_rest(&r);
        let g = &p.rigid_contact_gains[0];
        errors.push((
            k,
            nearest_multiplier(p, g.sticking_z),
            nearest_multiplier(p, g.sliding_z),
        ));
    }
    assert!(
        errors[0].1 > errors[1].1 && errors[1].1 > errors[2].1,
        "{errors:?}"
    );
    // Within 1 % at 10⁸ N/m, where the sliding gain (5 % from the
    // sticking one here) is not what the map shows.
    assert!(
        errors[2].1 < 0.01 && errors[2].2 > 4.0 * errors[2].1,
        "{errors:?}"
    );
}

#[test]
fn polish_ur5e_is_stable_with_a_latency_margin() {
    let cell = common::bundled("polish_ur5e").build().unwrap();
    let r = sampled::analyze(&cell, &SampledOptions::default()).unwrap();
    assert!(r.run_settles && r.stable, "{r:?}");
    let m = r.latency_margin.expect("a margin");
    assert!(m.periods.is_some_and(|d| (2..=40).contains(&d)), "{m:?}");
    let a = r.alpha_max.expect("a bound");
    assert!(a > r.alpha, "{a}");
    // The points are the two pass directions and the end at rest.
    assert_eq!(r.points.len(), 3);
}

#[test]
fn verify_measures_the_dominant_modes_decay_and_runs_either_side_of_the_bound() {
    // Issue 20's 3·10⁴ N/m cell with 6 ms latency at α just under its bound.
    let cell = issue_cell(3e4, 0.3, 0.08, 0.006);
    let opts = SampledOptions::default();
    let r = sampled::analyze(&cell, &opts).unwrap();
    let v = sampled::verify(&cell, &r, &opts).unwrap();
    let d = v.decay.expect("a decay check");
    assert!(d.predicted < 0.0, "{d:?}");
    // Within 5 %: over the 2000 periods the check runs, the mode decays
    // by only e^{−0.34}, and its neighbours (|z| within 1e-3 of it) are
    // not all gone.
    assert!(
        (d.measured - d.predicted).abs() <= 0.05 * d.predicted.abs(),
        "{d:?}"
    );
    assert_eq!(v.runs.len(), 2);
    assert!(v.runs[0].factor < 1.0 && v.runs[0].settles, "{:?}", v.runs);
}

/// A polishing cell with `sets` applied (`path = value`).
fn polish(sets: &[(&str, String)]) -> Scenario {
    // Issue 20's cells are the scenario as it was then.
    let mut s = common::before_issue_21("polish_ur5e");
    for (k, v) in sets {
        s.set(k, v).unwrap();
    }
    s
}

/// Issue 20's cell: the table's k (damping 0.5 √k), μ, α and the added
/// torque latency, at a 0.1 ms step with 1 ms control.
fn issue_cell(k: f64, mu: f64, alpha: f64, latency: f64) -> Cell {
    polish(&cell_sets(k, mu, alpha, latency)).build().unwrap()
}

/// `docs/stability/grid.md`'s cell: [`issue_cell`] with issue 21's
/// approach bounding the first impact but not regulating the force loop
/// (`regulate = false`), over 16 s (`examples/stability_grid`).
fn grid_cell(k: f64, mu: f64, alpha: f64, latency: f64) -> Cell {
    let mut s = common::bundled("polish_ur5e");
    s.set("drc.approach.regulate", "false").unwrap();
    s.set("drc.rate_filter", "20").unwrap();
    s.set("sim.duration", "16").unwrap();
    for (k, v) in cell_sets(k, mu, alpha, latency) {
        s.set(k, &v).unwrap();
    }
    s.build().unwrap()
}

fn cell_sets(k: f64, mu: f64, alpha: f64, latency: f64) -> [(&'static str, String); 7] {
    [
        ("sim.dt", "0.0001".into()),
        ("sim.control_period", "0.001".into()),
        ("environment[0].stiffness", format!("{k:e}")),
        ("environment[0].damping", format!("{}", 0.5 * k.sqrt())),
        ("environment[0].friction", mu.to_string()),
        ("drc.law[0].alpha", alpha.to_string()),
        ("plant.torque_latency", latency.to_string()),
    ]
}

/// Issue 20's five cells (each chatters in simulation while the
/// continuous analysis called it stable), as the issue ran them, and ten
/// of `docs/stability/grid.md`'s cells (issue 21's approach bounding the
/// first impact), at most 0.7× or at least 1.4× their bound, across the
/// stiffness, friction and latency: `(k, μ, latency, α)`. Among the ten:
/// two stiff cells that hopped without the approach (10⁶ and 10⁷ N/m,
/// μ = 0), and a 10⁷ N/m, μ = 0.6, 6 ms one whose +x pass Newton did not
/// find from the run's state (the frozen loop relaxes to it).
const CELLS: [(f64, f64, f64, f64); 15] = [
    (1e5, 0.6, 0.0, 0.2),
    (3e4, 0.3, 0.006, 0.1),
    (1e4, 0.3, 0.012, 0.1),
    (1e6, 0.6, 0.0, 0.2),
    (3e6, 0.6, 0.0, 0.2),
    (1e3, 0.6, 0.012, 0.2),
    (1e4, 0.3, 0.012, 0.07),
    (1e4, 0.6, 0.0, 0.2),
    (1e5, 0.3, 0.0, 0.1758),
    (1e5, 0.0, 0.006, 0.0585),
    (1e6, 0.0, 0.0, 0.1327),
    (1e6, 0.6, 0.0, 0.076),
    (1e7, 0.0, 0.0, 0.2),
    (1e7, 0.6, 0.0, 0.1731),
    (1e7, 0.6, 0.006, 0.05),
];

#[test]
fn the_sampled_verdict_agrees_with_the_simulation_on_fifteen_cells() {
    use rayon::prelude::*;
    let results: Vec<_> = CELLS
        .par_iter()
        .enumerate()
        .map(|(i, &(k, mu, latency, alpha))| {
            let cell = if i < 5 {
                issue_cell(k, mu, alpha, latency)
            } else {
                grid_cell(k, mu, alpha, latency)
            };
            let r = sampled::analyze(&cell, &SampledOptions::default()).unwrap();
            // The simulation's verdict, by issue 20's criterion, from a run
            // of its own (not the analysis's).
            let (settles, stats) = sampled::simulate_verdict(&cell).unwrap();
            ((k, mu, latency, alpha), r, settles, stats)
        })
        .collect();
    for (i, (spec, r, settles, stats)) in results.iter().enumerate() {
        assert_eq!(
            r.stable, *settles,
            "{spec:?}: predicted stable = {}, simulated {stats:?}",
            r.stable
        );
        if i < 5 {
            // Issue 20's table: every cell chatters, and the analysis says
            // so where the continuous one did not.
            assert!(!settles && !r.stable, "{spec:?}");
        }
        if matches!(i, 10 | 12 | 14) {
            // The hoppers settle with the impact bounded, and every point
            // of the 10⁷ N/m, μ = 0.6, 6 ms cell has its fixed point.
            assert!(*settles, "{spec:?}: {stats:?}");
            assert!(
                r.points.iter().all(|p| p.operating_point.is_some()),
                "{spec:?}"
            );
        }
        if let Some(a) = r.alpha_max {
            assert!(a > 0.0 && a.is_finite());
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..Default::default() })]

    /// Fields of the polishing cell fuzzed: each value is refused naming
    /// its field, or the sampled analysis (on a 3 s run, within a budget of
    /// map evaluations) returns a report or a typed error; nothing panics
    /// and nothing runs unbounded.
    #[test]
    fn fuzzed_cells_are_refused_or_analysed_within_the_budget(
        field in proptest::sample::select(vec![
            "environment[0].stiffness",
            "environment[0].damping",
            "environment[0].friction",
            "drc.law[0].alpha",
            "drc.rate_filter",
            "plant.torque_latency",
            "plant.torque_bandwidth",
            "inner.kp",
            "inner.kd",
            "sim.control_period",
        ]),
        value in proptest::prop_oneof![
            (-1e7f64..1e7).prop_map(|x| x.to_string()),
            (0.0f64..0.05).prop_map(|x| x.to_string()),
            proptest::strategy::Just("nan".to_string()),
            proptest::strategy::Just("1e300".to_string()),
            proptest::strategy::Just("0".to_string()),
        ],
    ) {
        let mut s = common::bundled("polish_ur5e");
        s.set("sim.duration", "3.0").unwrap();
        let short = field.rsplit('.').next().unwrap().split('[').next().unwrap();
        let refused = match s.set(field, &value) {
            Err(e) => Some(e.to_string()),
            Ok(()) => s.build().err().map(|e| e.to_string()),
        };
        if let Some(e) = refused {
            // Named as a field, or in words where another field's check
            // meets it ("control period").
            proptest::prop_assert!(
                e.contains(short) || e.contains(&short.replace('_', " ")),
                "{field} = {value}: {e}"
            );
        } else {
            let cell = s.build().unwrap();
            let opts = SampledOptions { budget: 20_000, latency_cap: 8, ..Default::default() };
            let t0 = std::time::Instant::now();
            match sampled::analyze(&cell, &opts) {
                Ok(r) => proptest::prop_assert!(r.evaluations <= 20_000),
                Err(e) => proptest::prop_assert!(!e.to_string().is_empty()),
            }
            proptest::prop_assert!(t0.elapsed().as_secs_f64() < 60.0, "{field} = {value}");
        }
    }
}

/// tests/data/schur_stall_map.json: a one-period map of the sensorless
/// polishing cell (45 states, 7 exact zero multipliers) on which
/// nalgebra's Schur iteration never meets machine epsilon. The
/// analysis's eigenvalues still come out, and they are LAPACK's (numpy's
/// `eigvals`, committed with the matrix) to 1e-10.
#[test]
fn eigenvalues_where_nalgebras_schur_stalls_are_lapacks() {
    let j = common::load_json(&common::root().join("tests/data/schur_stall_map.json"));
    let a = common::mat_of(&j["matrix"]);
    let n = a.nrows();
    assert_eq!(n, 45);
    let limit = delayref::analysis::linearize::SCHUR_ITERATIONS_PER_STATE * n;
    assert!(
        nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, limit).is_none(),
        "the stored case no longer stalls nalgebra: it tests nothing"
    );
    let ours = delayref::analysis::linearize::eigenvalues(&a);
    assert_eq!(ours.len(), n);
    let mut lapack: Vec<(f64, f64)> = j["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| (z[0].as_f64().unwrap(), z[1].as_f64().unwrap()))
        .collect();
    // Each of LAPACK's matched to the nearest of ours, used once.
    let mut left = ours.clone();
    lapack.sort_by(|x, y| y.0.hypot(y.1).total_cmp(&x.0.hypot(x.1)));
    for (re, im) in lapack {
        let (k, gap) = left
            .iter()
            .enumerate()
            .map(|(k, z)| (k, (z.0 - re).hypot(z.1 - im)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap();
        assert!(gap < 1e-10, "({re}, {im}): nearest of ours {gap:e} away");
        left.swap_remove(k);
    }
}
