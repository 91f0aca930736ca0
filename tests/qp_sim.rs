//! The torque QP in closed loop: limits never exceeded with it (bundled
//! scenarios and random states), exceeded without it on the heavy scenario,
//! and torque-aware timing keeping the arm on its path.

mod common;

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
