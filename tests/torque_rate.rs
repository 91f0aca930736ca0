//! A 1000 N·m/s torque-rate limit (Franka's abort threshold) on every
//! bundled torque-controlled scenario: no commanded step beyond it on any
//! tick, and the force and completion figures within 2 % of the unlimited
//! run. (`polish_ur5e_servo` streams joint positions: its servo sets the
//! torques, and the limit is refused there; its targets have velocity and
//! acceleration limits instead, tests/servo_stream.rs.)

use crate::common;

use common::passes::col;
use delayref::cell::Summary;
use delayref::sim::Recorder;

const LIMIT: f64 = 1000.0;

/// The largest |Δτ| / Δt over the record's ticks, N·m/s.
fn max_torque_rate(rec: &Recorder, nv: usize) -> f64 {
    let t = col(rec, "t");
    let mut worst = 0.0f64;
    for j in 0..nv {
        let tau = col(rec, &format!("tau{j}"));
        for k in 1..t.len() {
            worst = worst.max((tau[k] - tau[k - 1]).abs() / (t[k] - t[k - 1]));
        }
    }
    worst
}

fn within(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

fn assert_figures_close(name: &str, free: &Summary, limited: &Summary) {
    match (free.completion_time, limited.completion_time) {
        (Some(a), Some(b)) => assert!(within(a, b, 0.02, 0.0), "{name}: completion {a} vs {b}"),
        (None, None) => {}
        other => panic!("{name}: completion {other:?}"),
    }
    assert!(
        within(
            free.final_path_variable,
            limited.final_path_variable,
            0.02,
            1e-3
        ),
        "{name}: final l {} vs {}",
        free.final_path_variable,
        limited.final_path_variable
    );
    for (contact, a) in &free.contacts {
        let b = &limited.contacts[contact];
        if let (Some(fa), Some(fb)) = (a.steady_normal_force, b.steady_normal_force) {
            assert!(
                within(fa, fb, 0.02, 0.01),
                "{name}/{contact}: steady force {fa} vs {fb}"
            );
        }
        assert!(
            within(a.final_normal_force, b.final_normal_force, 0.02, 0.01),
            "{name}/{contact}: final force {} vs {}",
            a.final_normal_force,
            b.final_normal_force
        );
    }
}

#[test]
fn a_1000_nm_per_s_limit_holds_on_every_tick_and_changes_no_figure_beyond_2_percent() {
    let mut bound_somewhere = false;
    for name in [
        "paper_sdof",
        "polish_ur5e",
        "polish_cylinder_ur5e",
        "polish_dome_panda",
        "peg_insert_panda",
        "peg_tight_panda",
        "heavy_fast_panda",
    ] {
        let free = common::bundled(name);
        let mut limited = common::bundled(name);
        limited
            .set("drc.torque_rate_limit", &LIMIT.to_string())
            .unwrap();
        let nv = free.build().unwrap().model().nv();
        let (rec_free, sum_free) = common::run(&free);
        let (rec, sum) = common::run(&limited);
        let worst = max_torque_rate(&rec, nv);
        assert!(
            worst <= LIMIT * (1.0 + 1e-9),
            "{name}: a commanded step of {worst} N·m/s"
        );
        let hits = sum.safety.as_ref().unwrap().torque_rate_hits.unwrap();
        let unlimited = max_torque_rate(&rec_free, nv);
        assert_eq!(
            hits > 0,
            unlimited > LIMIT,
            "{name}: {hits} clamped ticks, {unlimited} N·m/s unlimited"
        );
        bound_somewhere |= hits > 0;
        assert_figures_close(name, &sum_free, &sum);
        eprintln!("{name}: unlimited {unlimited:.0} N·m/s, limited {worst:.0} N·m/s, {hits} clamped ticks");
    }
    assert!(bound_somewhere, "the limit binds in at least one scenario");
}

#[test]
fn the_limit_needs_a_positive_rate_and_a_torque_loop() {
    let mut s = common::bundled("polish_ur5e");
    s.set("drc.torque_rate_limit", "0").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("drc.torque_rate_limit: torque-rate limit 0 N·m/s at a 0.001 s period"),
        "{e}"
    );
    let mut s = common::bundled("polish_ur5e_servo");
    s.set("drc.torque_rate_limit", "1000").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains(
            "drc.torque_rate_limit: torque-rate limit: the inner loop streams joint positions"
        ),
        "{e}"
    );
}
