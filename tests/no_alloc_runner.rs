//! The loop runner's ticks allocate nothing: against `SimulatedRobot` with
//! a wrist sensor and the DRC's whole safety layer (sensor chain with tare
//! and low-pass, watchdog, torque-rate limit), and against a
//! position-controlled arm (servo, position streaming).

mod common;

use common::counting::{allocations, Counting};
use delayref::robot_interface::{ReplayClock, SimulatedRobot};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn runner_ticks_allocate_nothing() {
    let mut sensed = common::edited("polish_ur5e", |s| {
        s + "\n[tool]\nshape = { type = \"sphere\", radius = 0.02 }\nmass = 0.5\ncom = [0.0, 0.0, 0.05]\n\n[sensor]\nbias = [0.1, 0.2, 3.0, 0.0, 0.0, 0.0]\nnoise_force = 0.3\nbandwidth = 200.0\nlatency = 0.001\nrate = 500.0\n\n[drc.sensor]\ntare_samples = 50\n\n[drc.watchdog]\nstale_after = 0.01\nforce_limit = 30.0\nsensor_range = 100.0\n"
    });
    sensed.set("drc.torque_rate_limit", "1000").unwrap();
    let mut streamed = common::bundled("polish_ur5e_servo");
    streamed.set("drc.watchdog.ik_residual", "0.05").unwrap();
    for (name, s) in [
        ("sensor and safety", sensed),
        ("servo and streaming", streamed),
    ] {
        let cell = s.build().unwrap();
        let ticks = 3000;
        let times: Vec<f64> = (0..ticks).map(|k| k as f64 * 2e-3).collect();
        let (mut robot, mut drc, mut runner) = common::robot_loop::parts(&cell, ticks);
        // A first run warms every buffer up (the contact list reaches its
        // capacity); the counted run is the second.
        let mut clock = ReplayClock::new(&times);
        runner
            .run(&mut robot, &mut drc, &mut clock, &mut |_| {})
            .unwrap();
        let mut robot = SimulatedRobot::from_cell(&cell).unwrap();
        drc.reset();
        let mut clock = ReplayClock::new(&times);
        let mut touched = false;
        let n = allocations(|| {
            runner
                .run(&mut robot, &mut drc, &mut clock, &mut |s| {
                    touched |= !s.state.contacts.is_empty();
                })
                .unwrap();
        });
        assert!(touched, "{name}: the run reaches the table");
        assert_eq!(runner.stats().control_errors, 0, "{name}");
        assert_eq!(n, 0, "{name}: {n} allocations in {ticks} runner ticks");
    }
}
