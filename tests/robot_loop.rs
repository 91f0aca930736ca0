//! The fixed-rate loop runner against `SimulatedRobot`: replaying a run's
//! timestamps gives the same signals bit for bit (for a real-clock run and
//! for a hand-made jittered clock), the runner refuses a robot and a
//! controller that do not fit, and a robot's protective stop ends the loop
//! with the tick named. The deadline statistics themselves come from
//! `examples/realtime_loop.rs`, not from a timed test.

use crate::common;

use delayref::cell::Cell;
use delayref::control::{CommandKind, Controller};
use delayref::robot_interface::{
    Clock, LoopRunner, LoopSettings, RealClock, ReplayClock, RobotError, RobotInterface,
    RobotState, RunnerError,
};

/// Runs `ticks` ticks of `cell`'s DRC against its simulated robot on
/// `clock`: every tick's (q, v, command, T) bits, and the timestamps.
fn run(cell: &Cell, ticks: usize, clock: &mut dyn Clock) -> (Vec<u64>, Vec<f64>) {
    let (mut robot, mut drc, mut runner) = common::robot_loop::parts(cell, ticks);
    let mut bits = Vec::new();
    runner
        .run(&mut robot, &mut drc, clock, &mut |s| {
            let all = s.state.q.iter().chain(&s.state.v).chain(s.command);
            bits.extend(all.map(|x| x.to_bits()));
            bits.push(s.signals.delay.to_bits());
        })
        .unwrap();
    (bits, runner.timestamps().to_vec())
}

#[test]
fn a_real_time_run_replayed_from_its_timestamps_is_identical() {
    // The first 0.3 s of the torque-controlled polish and of the
    // position-streamed one, in real time.
    for name in ["polish_ur5e", "polish_ur5e_servo"] {
        let cell = common::bundled(name).build().unwrap();
        let (live, times) = run(&cell, 300, &mut RealClock::new(1e-3));
        assert_eq!(times.len(), 300);
        assert!(times.windows(2).all(|w| w[1] > w[0]), "timestamps increase");
        let (replayed, again) = run(&cell, 300, &mut ReplayClock::new(&times));
        assert_eq!(again, times, "{name}: the replay sees the same times");
        assert!(
            live == replayed,
            "{name}: the replay differs from the live run"
        );
    }
}

#[test]
fn a_jittered_clock_drives_the_simulated_robot_through_contact_deterministically() {
    // Deterministic "jitter": periods of 0.7–1.3 ms around 1 ms, for 3 s
    // of the polish, through its first contact at 2.4 s.
    let cell = common::bundled("polish_ur5e").build().unwrap();
    let mut times = Vec::new();
    let mut t = 0.0;
    for k in 0..3000u64 {
        times.push(t);
        t += 1e-3 * (1.0 + 0.4 * ((k * 7919 % 13) as f64 / 12.0 - 0.5) * 1.5);
    }
    let (a, _) = run(&cell, times.len(), &mut ReplayClock::new(&times));
    let (b, _) = run(&cell, times.len(), &mut ReplayClock::new(&times));
    assert!(a == b, "two replays of the same times are identical");
    // And the run is the controller's, not a constant: T grows in contact.
    let last_delay = f64::from_bits(*a.last().unwrap());
    assert!(
        last_delay > 0.0,
        "the delay grew in contact: T = {last_delay}"
    );
}

/// A robot that stops itself after `stop_after` reads.
struct Stopping {
    reads: usize,
    stop_after: usize,
    kind: CommandKind,
}

impl RobotInterface for Stopping {
    fn dof(&self) -> usize {
        6
    }
    fn command_kind(&self) -> CommandKind {
        self.kind
    }
    fn read(&mut self, _t: f64, state: &mut RobotState) -> Result<(), RobotError> {
        self.reads += 1;
        if self.reads > self.stop_after {
            return Err(RobotError::ProtectiveStop("joint 3 torque limit".into()));
        }
        use std::f64::consts::FRAC_PI_2 as H;
        state.q.copy_from_slice(&[0.0, -H, H, -H, -H, 0.0]);
        state.v.fill(0.0);
        Ok(())
    }
    fn write(&mut self, command: &[f64]) -> Result<(), RobotError> {
        assert!(command.iter().all(|x| x.is_finite()));
        Ok(())
    }
}

#[test]
fn a_protective_stop_ends_the_loop_at_its_tick_and_a_mismatch_is_refused() {
    let cell = common::bundled("polish_ur5e").build().unwrap();
    let mut drc = cell.controller().clone();
    let mut runner = LoopRunner::new(LoopSettings::default(), 6, 1, drc.state_len()).unwrap();
    let times: Vec<f64> = (0..100).map(|k| k as f64 * 1e-3).collect();
    let mut run_until_error = |stop_after, kind| {
        let mut robot = Stopping {
            reads: 0,
            stop_after,
            kind,
        };
        let clock = &mut ReplayClock::new(&times);
        runner
            .run(&mut robot, &mut drc, clock, &mut |_| {})
            .unwrap_err()
    };
    let e = run_until_error(42, CommandKind::Torque);
    assert!(
        matches!(
            &e,
            RunnerError::Robot {
                tick: 42,
                source: RobotError::ProtectiveStop(_),
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("tick 42") && e.to_string().contains("protective stop"));
    // A position-controlled robot with a torque controller.
    let e = run_until_error(10, CommandKind::JointPosition);
    assert!(
        matches!(e, RunnerError::Setup(_)) && e.to_string().contains("JointPosition"),
        "{e}"
    );
    assert!(LoopRunner::new(
        LoopSettings {
            period: 0.0,
            ..LoopSettings::default()
        },
        6,
        1,
        1
    )
    .is_err());
}
