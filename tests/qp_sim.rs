//! The torque QP in closed loop: limits never exceeded with it (bundled
//! scenarios and random states), exceeded without it on the heavy scenario,
//! and torque-aware timing keeping the arm on its path.

use crate::common;

use common::Lcg;
use delayref::control::{ControlInput, Controller};
use delayref::scenario::Scenario;
use delayref::sim::Recorder;

fn worst_excess(rec: &Recorder, effort: &[f64]) -> f64 {
    (0..effort.len())
        .map(|j| {
            rec.column(&format!("tau{j}"))
                .unwrap()
                .iter()
                .map(|t| t.abs() - effort[j])
                .fold(f64::MIN, f64::max)
        })
        .fold(f64::MIN, f64::max)
}

fn effort_of(s: &Scenario) -> Vec<f64> {
    let cell = s.build().unwrap();
    cell.model().limits().effort.iter().copied().collect()
}

#[test]
fn heavy_scenario_exceeds_limits_without_the_qp_and_never_with_it() {
    let effort = effort_of(&common::bundled("heavy_fast_panda"));
    let (with, summary) = common::run(&common::bundled("heavy_fast_panda"));
    assert!(
        worst_excess(&with, &effort) <= 1e-9,
        "QP on: a commanded torque exceeds its limit by {}",
        worst_excess(&with, &effort)
    );
    let qp = summary.qp.expect("qp statistics in the summary");
    assert!(qp.solves > 2000);
    let off = common::edited("heavy_fast_panda", |s| {
        s.replace("enable = true\npath_timing = true", "enable = false")
    });
    let (without, _) = common::run(&off);
    assert!(
        worst_excess(&without, &effort) > 1.0,
        "without the QP the heavy scenario must exceed its limits ({})",
        worst_excess(&without, &effort)
    );
}

#[test]
fn torque_aware_timing_stays_on_the_path_and_completes() {
    let alone = common::edited("heavy_fast_panda", |s| {
        s.replace("path_timing = true", "path_timing = false")
    });
    let (_, qp_alone) = common::run(&alone);
    let (_, timed) = common::run(&common::bundled("heavy_fast_panda"));
    println!(
        "max path error: QP alone {:.4} m, with timing {:.4} m; completion {:?}",
        qp_alone.max_path_error, timed.max_path_error, timed.completion_time
    );
    assert!(
        timed.max_path_error * 5.0 <= qp_alone.max_path_error,
        "timing {} vs QP alone {}",
        timed.max_path_error,
        qp_alone.max_path_error
    );
    let done = timed.completion_time.expect("the path completes");
    assert!(
        done > 0.5,
        "the path was slowed ({done} s for a 0.5 s plan)"
    );
}

#[test]
fn bundled_contact_scenarios_with_the_qp_respect_their_limits() {
    for name in ["peg_insert_panda", "polish_ur5e"] {
        let p = common::edited(name, |s| {
            s.replace("[sim]", "[limits]\neffort = [20.0, 20.0, 20.0, 20.0, 5.0, 5.0, 5.0]\n\n[qp]\nenable = true\n\n[sim]").replace("effort = [20.0, 20.0, 20.0, 20.0, 5.0, 5.0, 5.0]", if name == "polish_ur5e" { "effort = [20.0, 20.0, 20.0, 5.0, 5.0, 5.0]" } else { "effort = [20.0, 20.0, 20.0, 20.0, 5.0, 5.0, 5.0]" })
        });
        let effort = effort_of(&p);
        let (rec, summary) = common::run(&p);
        assert!(
            worst_excess(&rec, &effort) <= 1e-9,
            "{name}: exceeds by {}",
            worst_excess(&rec, &effort)
        );
        assert!(summary.qp.is_some());
    }
}

#[test]
fn random_states_with_the_qp_respect_the_limits() {
    let mut cell = Scenario::load(common::scenario_path("heavy_fast_panda"))
        .unwrap()
        .build()
        .unwrap();
    let nv = cell.model().nv();
    let effort: Vec<f64> = cell.model().limits().effort.iter().copied().collect();
    let mut rng = Lcg(99);
    let q0 = cell.initial_q().to_vec();
    let mut state = vec![0.0; cell.controller().state_len()];
    cell.controller().initial_state(&q0, &mut state);
    let mut rate = vec![0.0; state.len()];
    let mut tau = nalgebra::DVector::zeros(nv);
    let mut binding = 0;
    for k in 0..300 {
        let q: Vec<f64> = q0.iter().map(|x| x + rng.uniform(-0.5, 0.5)).collect();
        let v: Vec<f64> = (0..nv).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let t = rng.uniform(0.0, 0.5);
        cell.controller_mut()
            .update(
                &ControlInput {
                    t,
                    q: &q,
                    v: &v,
                    contacts: &[],
                    wrench: None,
                    joint_torque: None,
                },
                &state,
                &mut tau,
                &mut rate,
            )
            .unwrap();
        for j in 0..nv {
            assert!(
                tau[j].abs() <= effort[j] + 1e-9,
                "state {k}: τ{j} = {} > {}",
                tau[j],
                effort[j]
            );
            if (tau[j].abs() - effort[j]).abs() < 1e-6 {
                binding += 1;
            }
        }
    }
    assert!(
        binding > 50,
        "the random states must make limits bind ({binding})"
    );
}

/// What a run of `polish_ur5e.toml` did with one joint's range narrowed.
struct Narrowed {
    /// The joint's largest angle, rad.
    top: f64,
    /// Its largest speed, rad/s.
    speed: f64,
    /// The joints whose plant stop was hit.
    stops: Vec<String>,
    /// The QP's fallbacks.
    fallbacks: u64,
}

/// `polish_ur5e.toml` for 8 s on a table of stiffness `k`, on a UR5e whose
/// joint `joint` (column `col`) may only turn within [−0.5, `upper`] rad,
/// the QP on, and its joint limits with margin `margin` if given.
fn narrowed(joint: &str, col: &str, upper: f64, k: f64, margin: Option<f64>) -> Narrowed {
    let root = common::root();
    let urdf = std::fs::read_to_string(root.join("robots/ur5e.urdf")).unwrap();
    let at = urdf.find(&format!("name=\"{joint}\"")).unwrap();
    let start = at + urdf[at..].find("<limit ").unwrap();
    let end = start + urdf[start..].find("/>").unwrap();
    let limit = &urdf[start..end];
    let narrowed = limit
        .replace("lower=\"-6.283185307179586\"", "lower=\"-0.5\"")
        .replace("upper=\"6.283185307179586\"", &format!("upper=\"{upper}\""));
    assert_ne!(limit, narrowed, "{joint}'s range in robots/ur5e.urdf");
    let dir = std::env::temp_dir().join(format!("delayref_qp_range_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("ur5e_{joint}_{upper}_{k}_{margin:?}.urdf"));
    std::fs::write(
        &path,
        format!("{}{narrowed}{}", &urdf[..start], &urdf[end..]),
    )
    .unwrap();
    let mut s = common::bundled("polish_ur5e");
    s.set("robot.urdf", &format!("{:?}", path.to_str().unwrap()))
        .unwrap();
    s.set("environment[0].stiffness", &k.to_string()).unwrap();
    s.set("qp.enable", "true").unwrap();
    if let Some(m) = margin {
        s.set("qp.joint_limits", "true").unwrap();
        s.set("qp.joint_limit_margin", &m.to_string()).unwrap();
    }
    s.set("sim.duration", "8").unwrap();
    let (rec, summary) = common::run(&s);
    let _ = std::fs::remove_file(&path);
    Narrowed {
        top: rec
            .column(col)
            .unwrap()
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max),
        speed: rec
            .column(&col.replace('q', "v"))
            .unwrap()
            .iter()
            .map(|x| x.abs())
            .fold(0.0, f64::max),
        stops: summary.joint_stops.keys().cloned().collect(),
        fallbacks: summary.qp.map_or(0, |q| q.fallbacks),
    }
}

#[test]
fn joint_limits_in_the_qp_keep_a_joint_inside_its_range_where_the_stop_would_hold_it() {
    // The raster turns the pan (and wrist 3) from 0 to 0.147 rad: past a
    // range that ends at 0.08 (0.1) rad. On the bundled 10⁴ N/m table and
    // on a 10⁶ N/m one, and with two margins.
    for (joint, col, upper, k, margin) in [
        ("shoulder_pan_joint", "q0", 0.08, 1e4, 0.02),
        ("shoulder_pan_joint", "q0", 0.08, 1e6, 0.02),
        ("wrist_3_joint", "q5", 0.1, 1e4, 0.05),
    ] {
        let cell = format!("{joint} to {upper} rad on {k:e} N/m, margin {margin}");
        let free = narrowed(joint, col, upper, k, None);
        assert_eq!(
            free.stops,
            [joint],
            "{cell}: without the QP's joint limits the plant's stop holds it"
        );
        assert!(free.top > upper - 1e-3, "{cell}: {}", free.top);
        // With them the joint stays within the range less the margin, up
        // to what the QP's prediction leaves out over a period (the
        // contact's Jᵀf, the joint's own friction), and within its speed
        // limit; no stop is reached, and the QP never falls back.
        let held = narrowed(joint, col, upper, k, Some(margin));
        assert!(held.stops.is_empty(), "{cell}: stops {:?}", held.stops);
        assert_eq!(held.fallbacks, 0, "{cell}");
        assert!(held.top <= upper - margin + 1e-3, "{cell}: {}", held.top);
        assert!(
            held.top > upper - margin - 0.01,
            "{cell}: up to the bound: {}",
            held.top
        );
        assert!(held.speed <= std::f64::consts::PI, "{cell}: {}", held.speed);
    }
}

#[test]
fn bad_joint_limit_settings_are_refused_with_their_place() {
    // The file has no `[qp]`: the error names the field and no line (the
    // line of a table that `--set` added would be no line of the file).
    for (sets, want) in [
        (
            vec![("qp.enable", "true"), ("qp.joint_limit_margin", "0.1")],
            ".toml: qp.joint_limit_margin: needs qp.joint_limits = true",
        ),
        (
            vec![
                ("qp.enable", "true"),
                ("qp.joint_limits", "true"),
                ("qp.joint_limit_margin", "-1"),
            ],
            ".toml: qp.joint_limit_margin: joint limit margin -1 must be finite and non-negative",
        ),
        (
            vec![
                ("qp.enable", "true"),
                ("qp.joint_limits", "true"),
                ("qp.joint_limit_acceleration", "nan"),
            ],
            ".toml: qp.joint_limit_acceleration: NaN must be finite",
        ),
        (
            vec![
                ("qp.enable", "true"),
                ("qp.joint_limits", "true"),
                ("qp.joint_limit_acceleration", "0"),
            ],
            ".toml: qp.joint_limit_acceleration: joint limit acceleration 0 must be finite and positive",
        ),
        (
            vec![
                ("qp.enable", "true"),
                ("qp.joint_limits", "true"),
                ("qp.joint_limit_margin", "7"),
            ],
            ".toml: qp.joint_limit_margin: joint limit margin 7 leaves nothing of shoulder_pan_joint's range",
        ),
        (
            vec![
                ("qp.enable", "true"),
                ("qp.joint_limits", "true"),
                ("sim.control_period", "\"continuous\""),
            ],
            "sim.control_period: joint limits: the bounds are per control period, which needs sampled control",
        ),
    ] {
        let e = common::refusal(common::bundled("polish_ur5e"), &sets);
        assert!(e.contains(want), "{sets:?}: {e}");
    }
}
