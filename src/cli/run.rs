//! `delayref run SCENARIO.toml`: simulate a cell, write its signals, plots
//! and summary.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;

use super::CliError;
use crate::cell::Progress;
use crate::scenario::{Scenario, Summary};
use crate::sim::Recorder;

/// Arguments of `delayref run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Output folder (default: `out/<scenario name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a field by its dotted path, e.g. `drc.law[0].alpha=0.2` or
    /// `environment[0].stiffness=3e4` (repeatable; applied in order).
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
}

/// A warning when the run ends at an equilibrium whose linearised loop is
/// unstable, i.e. the configured α exceeds α_max there.
fn stability_warning(cell: crate::cell::Cell) -> Option<String> {
    use crate::analysis::stability;
    let (mut cell, eq) = stability::equilibrium_after_run(cell, false).ok()?;
    let (_, ev) = stability::linearize_at(&mut cell, &eq).ok()?;
    let re = stability::deciding_real_part(&ev);
    (re > 0.0).then(|| {
        format!(
            "warning: the configured α is above α_max at the final contact equilibrium (largest Re λ = {re:.4} 1/s); run `delayref stability` for the bound"
        )
    })
}

/// What [`run_scenario_checked`] returns: record, summary, files written, stability warning.
pub type CheckedRun = (Recorder, Summary, Vec<PathBuf>, Option<String>);

/// Runs a scenario, returning the record and the summary (shared with the tests).
pub fn run_scenario(
    path: &Path,
    out: Option<&Path>,
) -> Result<(Recorder, Summary, Vec<PathBuf>), CliError> {
    let (rec, summary, files, _) = run_scenario_checked(path, out)?;
    Ok((rec, summary, files))
}

/// [`run_scenario`] plus the stability warning, if any.
pub fn run_scenario_checked(path: &Path, out: Option<&Path>) -> Result<CheckedRun, CliError> {
    let scenario = Scenario::load(path)?;
    run_loaded(&scenario, out)
}

/// Runs a loaded scenario (overrides applied) through its [`Cell`](crate::cell::Cell).
pub fn run_loaded(scenario: &Scenario, out: Option<&Path>) -> Result<CheckedRun, CliError> {
    let mut cell = scenario.build()?;
    let mut progress = Progress::new(cell.simulator().settings().duration);
    let output = cell
        .run_observed(&mut progress)
        .map_err(|e| CliError::Usage(format!("{}: {e}", scenario.path.display())))?;
    let files = match out {
        Some(dir) => output.write(dir, cell.output())?,
        None => Vec::new(),
    };
    let warning = stability_warning(cell);
    Ok((output.recorder, output.summary, files, warning))
}

pub(super) fn run(args: &RunArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let dir = args.out.clone().unwrap_or_else(|| {
        let stem = args
            .scenario
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "run".into());
        PathBuf::from("out").join(stem)
    });
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.set)?;
    let (_, summary, files, warning) = run_loaded(&scenario, Some(&dir))?;
    if let Some(w) = warning {
        eprintln!("{w}");
    }
    writeln!(out, "{}", serde_json::to_string_pretty(&summary)?)?;
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}
