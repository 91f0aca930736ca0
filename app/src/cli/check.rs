//! `delayref check SCENARIO.toml`: the plan check, without a simulation
//! ([`delayref::plan_check`]): a text report or `--json`, a plot of the
//! margins with `--plot`, and exit status 1 on any violation.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::CliError;
use delayref::scenario::Scenario;

/// Arguments of `delayref check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Override a field by its dotted path (repeatable; as `run`'s).
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Remove a field or table by its dotted path (repeatable; as `run`'s).
    #[arg(long, value_name = "PATH")]
    pub unset: Vec<String>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Draw the margins along l into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

pub(super) fn run(args: &CheckArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.unset, &args.set)?;
    let report = scenario.check()?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        write!(out, "{}: {report}", args.scenario.display())?;
    }
    if let Some(p) = &args.plot {
        report.write_plot(p)?;
        if !args.json {
            writeln!(out, "wrote {}", p.display())?;
        }
    }
    if report.passed() {
        Ok(())
    } else {
        Err(CliError::PlanCheck {
            scenario: args.scenario.clone(),
            violations: report.violations.len(),
        })
    }
}
