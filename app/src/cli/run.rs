//! `delayref run SCENARIO.toml`: check the plan (unless `--no-check`), then
//! simulate the cell and write its signals, plots,
//! summary and resolved scenario (and with `--replay` its 3D replay, with
//! `--mcap` its MCAP file).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::CliError;
use delayref::cell::Progress;
use delayref::scenario::Scenario;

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
    /// Remove a field or table by its dotted path before the `--set`s, so
    /// that its default applies, e.g. `drc.approach` (repeatable).
    #[arg(long, value_name = "PATH")]
    pub unset: Vec<String>,
    /// Also write the 3D replay page, `replay.html` (`delayref replay`).
    #[arg(long)]
    pub replay: bool,
    /// Also write the run as `run.mcap`, ROS 2 messages for Foxglove and
    /// `ros2 bag` (the same as `--set output.mcap=true`).
    #[arg(long)]
    pub mcap: bool,
    /// Run without the plan check (`delayref check`), which otherwise runs
    /// first and refuses a plan with a violation.
    #[arg(long)]
    pub no_check: bool,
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
    super::apply_sets(&mut scenario, &args.unset, &args.set)?;
    if args.mcap {
        scenario.set("output.mcap", "true")?;
    }
    if !args.no_check {
        let report = scenario.check()?;
        if !report.passed() {
            eprint!("{}: {report}", args.scenario.display());
            return Err(CliError::PlanCheck {
                scenario: args.scenario.clone(),
                violations: report.violations.len(),
            });
        }
    }
    let mut progress = Progress::new(scenario.sim_settings().duration);
    let run = scenario.run_observed(Some(&dir), &mut progress)?;
    let (summary, mut files) = (run.summary, run.files);
    if args.replay {
        let page = dir.join(super::replay::PAGE);
        let info = crate::replay::write(&[&dir], &page, &crate::replay::ReplayOptions::default())?;
        for w in &info.warnings {
            eprintln!("replay: {w}");
        }
        files.push(info.path);
    }
    if let Some(w) = run.stability_warning {
        eprintln!("{w}");
    }
    for m in &summary.unresolved_meshes {
        eprintln!("warning: {m}");
    }
    writeln!(out, "{}", serde_json::to_string_pretty(&summary)?)?;
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}
