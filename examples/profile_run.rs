//! Runs a scenario several times from one built cell, as `Scenario.run()`
//! does in Python (a copy of the cell per run, the signals recorded), for
//! profilers (`perf record`, `valgrind --tool=callgrind`, whose instruction
//! counts repeat whatever else the machine does) and quick A/B checks: it
//! prints the minimum and median wall time of the runs and the summary's
//! `final_delay`, which a change meant to keep the numerics must keep to
//! the bit. The claims stay with the benchmarks (`benches/sim.rs`,
//! `python/bench.py`).
//!
//! Usage: cargo run --release --example profile_run -- SCENARIO [RUNS] [PATH=VALUE ...]
//! (each `PATH=VALUE` as `delayref run --set` takes it).
use delayref::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let Some(file) = args.get(1) else {
        return Err("usage: profile_run SCENARIO [RUNS] [PATH=VALUE ...]".into());
    };
    let mut scenario = Scenario::load(file)?;
    let runs: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(20);
    for set in args.iter().skip(3) {
        let (path, value) = set
            .split_once('=')
            .ok_or_else(|| format!("{set}: expected PATH=VALUE"))?;
        scenario.set(path, value)?;
    }
    let cell = scenario.build()?;
    let mut times = Vec::with_capacity(runs);
    let mut final_delay = f64::NAN;
    for _ in 0..runs.max(1) {
        let start = std::time::Instant::now();
        let out = cell.clone().run()?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        final_delay = out.summary.final_delay;
    }
    times.sort_by(f64::total_cmp);
    println!(
        "{} runs: min {:.2} ms, median {:.2} ms; final_delay {final_delay:e} s",
        times.len(),
        times[0],
        times[times.len() / 2]
    );
    Ok(())
}
