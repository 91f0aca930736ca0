//! The `delayref` command line: argument definitions and the subcommands.
//!
//! Each subcommand lives in a file of its own and returns a [`CliError`];
//! `main` prints it and exits with status 2.

mod check;
mod dynamics;
mod montecarlo;
mod paper;
mod replay;
#[cfg(feature = "ros2")]
mod ros2;
mod run;
mod stability;
mod sweep;

use clap::{Parser, Subcommand};

pub use check::CheckArgs;
pub use dynamics::DynamicsArgs;
pub use montecarlo::{MergeArgs, MonteCarloArgs};
pub use paper::PaperArgs;
pub use replay::ReplayArgs;
#[cfg(feature = "ros2")]
pub use ros2::Ros2Args;
pub use run::RunArgs;
pub use stability::StabilityArgs;
pub use sweep::SweepArgs;

/// Top-level command line.
#[derive(Debug, Parser)]
#[command(
    name = "delayref",
    version,
    about = "Force-limited robot control by Delayed Reference Control (DRC)"
)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Kinematics and dynamics of a URDF at one state: τ, M, g, h, energies, link poses, Jacobians.
    Dynamics(DynamicsArgs),
    /// The paper's section-4 experiment (1-DOF DRC) through the generic simulator: figures 3–10, closed forms, stability.
    Paper(PaperArgs),
    /// Simulate a scenario file: CSV of all signals, PNG plots and summary.json (after the plan check).
    Run(RunArgs),
    /// Check a scenario's plan without simulating it: reach, joint ranges, speeds, accelerations, singularities, torques, collisions.
    Check(CheckArgs),
    /// Run a scenario many times with fields drawn from a study's distributions: success rate, histogram, sensitivity.
    Montecarlo(MonteCarloArgs),
    /// Join the output folders of a Monte-Carlo study's shards into one study.
    Merge(MergeArgs),
    /// Rebuild a run's 3D replay page (replay.html) from its output folder, or overlay two runs.
    Replay(ReplayArgs),
    /// Stability of a scenario's DRC loop: equilibrium, eigenvalues, α_max, dominant mode.
    Stability(StabilityArgs),
    /// Largest closed-loop real part over a grid of α and contact stiffness, in parallel.
    Sweep(SweepArgs),
    /// Run the scenario's DRC as a ROS 2 node over DDS (held until 'start'); the topics are listed below.
    #[cfg(feature = "ros2")]
    Ros2(ros2::Ros2Args),
    /// Print the scenario file's JSON Schema (for an editor: taplo, VS Code's Even Better TOML).
    Schema,
}

/// A failure of a subcommand, with a message for the user.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Loading the robot failed.
    #[error(transparent)]
    Model(#[from] delayref::model::ModelError),
    /// A dynamics call failed.
    #[error(transparent)]
    Dynamics(#[from] delayref::dynamics::DynamicsError),
    /// An argument is inconsistent with the robot.
    #[error("{0}")]
    Usage(String),
    /// A scenario could not be loaded, changed or built.
    #[error(transparent)]
    Scenario(#[from] delayref::scenario::ScenarioError),
    /// A scenario run failed.
    #[error(transparent)]
    Run(#[from] delayref::scenario::RunError),
    /// A cell could not be run or its outputs written.
    #[error(transparent)]
    Cell(#[from] delayref::cell::CellError),
    /// The paper experiment failed.
    #[error(transparent)]
    Paper(#[from] delayref::paper::PaperError),
    /// The stability analysis of a scenario failed.
    #[error("{}: {source}", scenario.display())]
    Analysis {
        /// The scenario file.
        scenario: std::path::PathBuf,
        /// Why.
        source: delayref::analysis::stability::StabilityError,
    },
    /// The sampled stability analysis of a scenario failed.
    #[error("{}: {source}", scenario.display())]
    Sampled {
        /// The scenario file.
        scenario: std::path::PathBuf,
        /// Why.
        source: delayref::analysis::sampled::SampledError,
    },
    /// A sweep failed.
    #[error(transparent)]
    Sweep(#[from] delayref::analysis::sweep::SweepError),
    /// A stability analysis failed.
    #[error(transparent)]
    Stability(#[from] delayref::analysis::stability::StabilityError),
    /// A study file is invalid.
    #[error(transparent)]
    Study(#[from] delayref::analysis::montecarlo::StudyError),
    /// A study's files could not be written, read or merged.
    #[error(transparent)]
    Report(#[from] delayref::analysis::montecarlo::report::ReportError),
    /// A replay page could not be written.
    #[error(transparent)]
    Replay(#[from] crate::replay::ReplayError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] delayref::plot::PlotError),
    /// Writing output failed.
    #[error("cannot write output: {0}")]
    Io(#[from] std::io::Error),
    /// The plan check found violations (the report is already printed).
    #[error("{}: the plan check found {violations} kind(s) of violation (run `delayref check` for the report; `run --no-check` runs it anyway)", scenario.display())]
    PlanCheck {
        /// The scenario file.
        scenario: std::path::PathBuf,
        /// Kinds of violation found.
        violations: usize,
    },
    /// The ROS 2 node could not start.
    #[cfg(feature = "ros2")]
    #[error(transparent)]
    Ros2(#[from] delayref_ros2::NodeError),
    /// The ROS 2 node's session log could not be written.
    #[cfg(feature = "ros2")]
    #[error(transparent)]
    Mcap(#[from] delayref::mcap::McapError),
    /// `delayref ros2 --duration` not finite and > 0.
    #[error("--duration {0}: must be finite and > 0 s")]
    Ros2Duration(f64),
    /// JSON serialisation failed.
    #[error("cannot serialise JSON: {0}")]
    Json(#[from] serde_json::Error),
}

impl CliError {
    /// The process's exit status for this error: 1 for a plan that fails
    /// its check, 2 for every other failure.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::PlanCheck { .. } => 1,
            _ => 2,
        }
    }
}

/// Runs a parsed command line, writing to `out`.
pub fn run(cli: Cli, out: &mut dyn std::io::Write) -> Result<(), CliError> {
    match cli.command {
        Command::Dynamics(args) => dynamics::run(&args, out),
        Command::Paper(args) => paper::run(&args, out),
        Command::Run(args) => run::run(&args, out),
        Command::Check(args) => check::run(&args, out),
        Command::Replay(args) => replay::run(&args, out),
        Command::Montecarlo(args) => montecarlo::run(&args, out),
        Command::Merge(args) => montecarlo::merge(&args, out),
        Command::Stability(args) => stability::run(&args, out),
        Command::Sweep(args) => sweep::run(&args, out),
        #[cfg(feature = "ros2")]
        Command::Ros2(args) => ros2::run(&args, out),
        Command::Schema => {
            serde_json::to_writer_pretty(&mut *out, &delayref::scenario::schema())?;
            writeln!(out)?;
            Ok(())
        }
    }
}

/// Applies `--unset PATH` removals, then `--set PATH=VALUE` overrides, in order.
pub(crate) fn apply_sets(
    scenario: &mut delayref::scenario::Scenario,
    unsets: &[String],
    sets: &[String],
) -> Result<(), CliError> {
    for path in unsets {
        scenario.unset(path.trim())?;
    }
    for s in sets {
        let (path, value) = s
            .split_once('=')
            .ok_or_else(|| CliError::Usage(format!("--set {s}: expected PATH=VALUE")))?;
        scenario.set(path.trim(), value.trim())?;
    }
    Ok(())
}

/// Parses `NAME=VALUE` (a joint lock).
pub(crate) fn parse_lock(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got '{s}'"))?;
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|e| format!("bad value in '{s}': {e}"))?;
    if !v.is_finite() {
        return Err(format!("value in '{s}' is not finite"));
    }
    Ok((name.trim().to_string(), v))
}

/// Rewrites negative numbers in exponent form (`-3.2e-5`) as plain decimals
/// (`-0.000032`), exactly, because clap only recognises negative numbers
/// without an exponent sign as values. Other arguments pass unchanged.
pub fn normalize_numeric_args<I: IntoIterator<Item = std::ffi::OsString>>(
    args: I,
) -> Vec<std::ffi::OsString> {
    args.into_iter()
        .map(|a| match a.to_str() {
            Some(s) if s.starts_with('-') && s.contains(['e', 'E']) => match s.parse::<f64>() {
                // `Display` for f64 is the shortest exact round-trip, never in exponent form.
                Ok(x) if x.is_finite() => format!("{x}").into(),
                _ => a,
            },
            _ => a,
        })
        .collect()
}
