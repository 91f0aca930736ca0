//! Position-streaming DRC on a position-controlled arm: the bundled
//! `polish_ur5e_servo.toml` (a servoJ-like servo, `[plant.servo]`, and
//! `inner.type = "position_stream"`), the same at a CB3's rate and latency,
//! the servo's stiffness against a closed form, the streamed targets'
//! shaping, and the combinations that are refused.

use crate::common;

use common::passes::passes;
use delayref::scenario::Scenario;

fn servo(sets: &[(&str, &str)]) -> Scenario {
    let mut s = common::bundled("polish_ur5e_servo");
    for (p, v) in sets {
        s.set(p, v).unwrap();
    }
    s
}

/// Every pass (after 0.3 s) holds the force within `force_tol` of 1/α and
/// the tangential speed and progress within 5 % of the plan.
fn assert_polishes(s: &Scenario, force_tol: f64, what: &str) {
    let (rec, summary) = common::run(s);
    let passes = passes(&rec, "F_table", 0.05, 0.3);
    assert_eq!(
        passes.len(),
        3,
        "{what}: three passes in contact: {passes:?}"
    );
    for p in &passes {
        for f in [p.force.0, p.force.1] {
            assert!(
                (f - 10.0).abs() <= 10.0 * force_tol,
                "{what}: the force on the pass {:.2}–{:.2} s stays within {force_tol} of 10 N: {p:?}",
                p.start,
                p.end
            );
        }
        assert!(
            p.worst_speed <= 0.05,
            "{what}: tangential speed within 5 %: {p:?}"
        );
        assert!(
            (p.progress - 1.0).abs() <= 0.05,
            "{what}: arc length per second within 5 % of the plan: {p:?}"
        );
    }
    let steady = summary.contacts["table"].steady_normal_force.unwrap();
    assert!(
        (steady - 10.0).abs() <= 10.0 * force_tol,
        "{what}: steady force {steady}"
    );
    assert!(summary.completion_time.is_some(), "{what}: completes");
    let stream = summary.safety.unwrap().stream.unwrap();
    assert_eq!(stream.joint_limit, 0, "{what}: no target at a joint limit");
}

#[test]
fn the_servo_polish_settles_within_3_percent_and_keeps_its_progress() {
    assert_polishes(&servo(&[]), 0.03, "e-Series, 500 Hz, 2 ms");
}

#[test]
fn a_cb3_at_125_hz_with_8_ms_latency_holds_within_5_percent() {
    let cb3 = servo(&[
        ("plant.servo.rate", "125"),
        ("plant.servo.latency", "0.008"),
        ("sim.control_period", "0.008"),
    ]);
    assert_polishes(&cb3, 0.05, "CB3, 125 Hz, 8 ms");
}

#[test]
fn far_beyond_the_latency_margin_the_first_contact_overshoots() {
    // docs/real_arms.md: the force settles within 5 % up to 140 ms and not
    // at 145 ms (e-Series, by a sweep); what latency costs first, the first
    // contact's overshoot, grows past 25 N at 200 ms (11 N without latency).
    // That is the scenario before issue 31's approach, which slows the
    // first touch (docs/elastic_joints.md has the sweep with it).
    let mut s = servo(&[("plant.servo.latency", "0.2")]);
    s.unset("drc.approach").unwrap();
    let (_, summary) = common::run(&s);
    let peak = summary.contacts["table"].max_normal_force;
    assert!(
        peak > 25.0,
        "200 ms latency: the first contact overshoots to {peak} N"
    );
}

#[test]
fn the_streamed_targets_are_continuous_and_shaped() {
    // A tight acceleration limit: the shaping binds, is counted, and no
    // target's rate changes faster than the limit, exceeds the URDF's
    // velocity limit, or leaves the joint range.
    let a_max = 2.0;
    let period = 0.002;
    let mut cell = servo(&[("inner.acceleration_limit", "2.0")])
        .build()
        .unwrap();
    let model = cell.model().clone();
    let nv = model.nv();
    let lim = model.limits().clone();
    let (sim, drc) = cell.parts_mut();
    sim.start(drc).unwrap();
    // The inner loop's state (q_t, q̇_t) ends the controller's state.
    let inner = |z: &[f64]| z[z.len() - 2 * nv..].to_vec();
    let mut last = inner(sim.controller_state());
    let mut worst_change = 0.0f64;
    for _ in 0..3000 {
        sim.step(drc).unwrap();
        let now = inner(sim.controller_state());
        for j in 0..nv {
            let (q, rate) = (now[j], now[nv + j]);
            worst_change = worst_change.max((rate - last[nv + j]).abs());
            assert!(
                rate.abs() <= lim.velocity[j] * (1.0 + 1e-12),
                "joint {j} rate {rate}"
            );
            assert!(
                q >= lim.position_lower[j] && q <= lim.position_upper[j],
                "joint {j} at {q}"
            );
            // Continuous: a target moves by its (new) rate times the period.
            assert!((q - last[j] - period * rate).abs() < 1e-12);
        }
        last = now;
    }
    assert!(
        worst_change <= a_max * period * (1.0 + 1e-9),
        "largest rate change {worst_change} rad/s per tick, limit {}",
        a_max * period
    );
    let hits = drc.safety().stream.unwrap();
    assert!(
        hits.acceleration > 0,
        "the limit binds during the approach: {hits:?}"
    );
    assert!(
        worst_change > 0.99 * a_max * period,
        "and the shaping holds it at the limit: {worst_change}"
    );
}

#[test]
fn the_servo_is_a_joint_stiffness_of_gain_times_inertia() {
    // The paper's 1-DOF rig (a 19 kg cart on a prismatic joint) as a
    // position-controlled arm, held at a target past a stiff wall: at rest
    // the servo's force is gain · m · (q_t − q) (its PD on a computed
    // torque with the arm's own model, which does not see the contact), and
    // it balances the wall's measured force, whatever the lookahead.
    let s = common::edited("paper_sdof", |s| {
        s.replace("active = [3.0, 6.0]", "active = [0.0, 100.0]")
            .replace("stiffness = 10.0", "stiffness = 10000.0\ndamping = 200.0")
            .replace(
                "type = \"task_pd\"\nkp = 4000.0\nkd = 370.0",
                "type = \"position_stream\"",
            )
            + "\n[plant.servo]\nrate = 1000.0\ngain = 400.0\nlookahead_time = 0.02\n"
    });
    let mut cell = s.build().unwrap();
    let model = cell.model().clone();
    let m = {
        let mut data = delayref::Data::new(&model);
        delayref::dynamics::crba(&model, &mut data, &[0.0]).unwrap()[(0, 0)]
    };
    let sim = cell.simulator_mut();
    sim.start_plant().unwrap();
    let target = 0.05;
    for _ in 0..6000 {
        sim.step_plant(&[target]).unwrap();
    }
    let q = sim.q()[0];
    let force = sim.contacts().states()[0].normal_force;
    let servo = 400.0 * m * (target - q);
    assert!(
        force > 50.0,
        "the cart presses the wall: {force} N at q = {q}"
    );
    assert!(sim.v()[0].abs() < 1e-9, "at rest: v = {}", sim.v()[0]);
    assert!(
        (servo - force).abs() < 1e-6 * force,
        "servo force g·m·(q_t − q) = {servo} N against the wall's {force} N (m = {m} kg)"
    );
}

#[test]
fn a_streaming_loop_needs_a_servo_and_a_servo_needs_a_streaming_loop() {
    let no_servo = common::edited("polish_ur5e_servo", |s| {
        let i = s.find("\n[plant.servo]").unwrap();
        let j = s.find("\n[sim]").unwrap();
        format!("{}{}", &s[..i], &s[j..])
    });
    let e = no_servo.run(None).unwrap_err().to_string();
    assert!(
        e.contains("plant.servo") && e.contains("streams joint positions"),
        "{e}"
    );
    let mut torque = common::bundled("polish_ur5e_servo");
    torque.set("inner.type", "osc").unwrap();
    let e = torque.run(None).unwrap_err().to_string();
    assert!(
        e.contains("plant.servo") && e.contains("commands torques"),
        "{e}"
    );
    let mut limited = common::bundled("polish_ur5e_servo");
    limited.set("drc.torque_rate_limit", "1000").unwrap();
    let e = limited.build().unwrap_err().to_string();
    assert!(
        e.contains(
            "drc.torque_rate_limit: torque-rate limit: the inner loop streams joint positions"
        ),
        "{e}"
    );
    let mut limits = common::bundled("polish_ur5e_servo");
    limits.set("qp.enable", "true").unwrap();
    let e = limits.build().unwrap_err().to_string();
    assert!(
        e.contains("qp.enable: torque limits: the inner loop streams joint positions"),
        "{e}"
    );
    let mut bad = common::bundled("polish_ur5e_servo");
    bad.set("plant.servo.rate", "300").unwrap();
    let e = bad.build().unwrap_err().to_string();
    assert!(
        e.contains("plant.servo.rate") && e.contains("whole number"),
        "{e}"
    );
}
