//! The fixed-rate loop runner against the simulated robot, in real time:
//! `cargo run --release --example realtime_loop [-- SCENARIO [SECONDS]]`.
//!
//! Runs the scenario's DRC for 5 s (default) at its control rate against
//! `SimulatedRobot` with the real clock, prints the deadline statistics,
//! then replays the run's recorded timestamps offline through a fresh
//! simulated robot and controller and checks that every tick's state and
//! command are the same, bit for bit. On a robot, a driver implementing
//! `RobotInterface` takes `SimulatedRobot`'s place; this example has not
//! been run on hardware.

use delayref::robot_interface::{LoopRunner, LoopSettings, RealClock, ReplayClock, SimulatedRobot};
use delayref::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let file = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| format!("{}/scenarios/polish_ur5e.toml", env!("CARGO_MANIFEST_DIR")));
    let seconds: f64 = args.get(2).map_or(Ok(5.0), |s| s.parse())?;
    let cell = Scenario::load(&file)?.build()?;
    let period = match cell.simulator().settings().control {
        delayref::sim::ControlRate::Period(p) => p,
        delayref::sim::ControlRate::Continuous => return Err("needs a control period".into()),
    };
    let settings = LoopSettings {
        period,
        ticks: (seconds / period).round() as usize,
        ..LoopSettings::default()
    };
    // Each tick's joint state and command, recorded after the run's buffers
    // are allocated (the runner itself allocates nothing per tick).
    let run = |clock: &mut dyn delayref::robot_interface::Clock, times: &mut Vec<f64>| {
        let mut robot = SimulatedRobot::from_cell(&cell)?;
        let mut controller = cell.controller().clone();
        controller.reset();
        use delayref::control::Controller;
        let mut runner = LoopRunner::new(
            settings,
            robot.simulator().model().nv(),
            robot.contact_count(),
            controller.state_len(),
        )?;
        let mut trace: Vec<f64> = Vec::with_capacity(settings.ticks * 20);
        let stats = runner
            .run(&mut robot, &mut controller, clock, &mut |s| {
                trace.extend_from_slice(&s.state.q);
                trace.extend_from_slice(&s.state.v);
                trace.extend_from_slice(s.command);
                trace.push(s.signals.delay);
            })?
            .clone();
        times.clear();
        times.extend_from_slice(runner.timestamps());
        Ok::<_, Box<dyn std::error::Error>>((stats, trace))
    };
    // Two ways to wait: spinning through the whole period (a core held,
    // what a real-time loop on a non-real-time kernel does), and sleeping
    // until 200 µs before the deadline (the scheduler decides when it wakes).
    let mut first: Option<(Vec<f64>, Vec<f64>)> = None;
    for (name, spin) in [("spinning", period), ("sleep, then spin 200 µs", 200e-6)] {
        let mut times = Vec::new();
        let (stats, trace) = run(&mut RealClock::new(spin), &mut times)?;
        report(&file, name, period, &stats);
        first.get_or_insert((times, trace));
    }
    // The first run's timestamps replayed offline.
    let (recorded, live) = first.ok_or("no run")?;
    let (_, replayed) = run(&mut ReplayClock::new(&recorded), &mut Vec::new())?;
    let same = live.len() == replayed.len()
        && live
            .iter()
            .zip(&replayed)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    println!(
        "replay of the recorded timestamps offline: {} ({} values)",
        if same {
            "identical, bit for bit"
        } else {
            "DIFFERENT"
        },
        live.len()
    );
    if !same {
        return Err("the replay differs from the live run".into());
    }
    Ok(())
}

fn report(file: &str, name: &str, period: f64, stats: &delayref::robot_interface::DeadlineStats) {
    println!(
        "{file}, {name}: {} ticks at {:.0} Hz in real time against SimulatedRobot",
        stats.ticks,
        1.0 / period
    );
    println!(
        "  missed deadlines {}, longest tick {:.1} µs, latest wake-up {:.1} µs, largest period jitter {:.1} µs, control errors {}",
        stats.missed,
        stats.longest_tick * 1e6,
        stats.max_lateness * 1e6,
        stats.max_jitter * 1e6,
        stats.control_errors
    );
    let n: u64 = stats.jitter_histogram.iter().sum();
    let mut cumulative = 0;
    let mut line = String::from("  period jitter |Δt − period|, cumulative:");
    let w = stats.bin_width * 1e6;
    for (i, c) in stats.jitter_histogram.iter().enumerate() {
        cumulative += c;
        if *c > 0 {
            let bound = if i + 1 == stats.jitter_histogram.len() {
                "beyond".to_string()
            } else {
                format!("< {:.0} µs", (i + 1) as f64 * w)
            };
            line += &format!(
                " {bound} {:.2} %;",
                100.0 * cumulative as f64 / n.max(1) as f64
            );
        }
        if cumulative == n {
            break;
        }
    }
    println!("{line}");
}
