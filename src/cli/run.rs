//! `delayref run SCENARIO.toml`: simulate a cell, write its signals, plots
//! and summary.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::CliError;
use crate::plot::{line_plot, Series};
use crate::scenario::{summarize, Scenario, Summary, SummaryContext};
use crate::sim::{Observer, Recorder, SimSample};

/// Arguments of `delayref run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// Output folder (default: `out/<scenario name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Shows a progress bar once a run has taken a second, on a terminal only.
struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    enabled: bool,
    duration: f64,
}

impl Progress {
    fn new(duration: f64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} simulating [{bar:40}] {percent}% ({elapsed} elapsed, {eta} left)",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            start: Instant::now(),
            shown: false,
            enabled: std::io::stderr().is_terminal(),
            duration,
        }
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &SimSample) {
        if !self.enabled {
            return;
        }
        if !self.shown && self.start.elapsed().as_secs_f64() > 1.0 {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        if self.shown {
            self.bar
                .set_position((1000.0 * s.t / self.duration.max(1e-9)) as u64);
        }
    }
    fn finish(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// Sends every sample to two observers.
pub(crate) struct Both<'a>(pub &'a mut dyn Observer, pub &'a mut dyn Observer);

impl Observer for Both<'_> {
    fn observe(&mut self, s: &SimSample) {
        self.0.observe(s);
        self.1.observe(s);
    }
    fn finish(&mut self) {
        self.0.finish();
        self.1.finish();
    }
}

/// Writes the standard plots of a run; returns the files written.
pub(crate) fn write_plots(
    rec: &Recorder,
    contact_names: &[String],
    nv: usize,
    out: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    let col = |n: &str| rec.column(n).unwrap_or_default();
    let t = col("t");
    let mut files = Vec::new();
    let plot =
        |name: &str, title: &str, ylabel: &str, series: &[Series]| -> Result<PathBuf, CliError> {
            let p = out.join(name);
            line_plot(&p, title, "t [s]", ylabel, series)
                .map_err(|e| CliError::Usage(e.to_string()))?;
            Ok(p)
        };
    let axes: Vec<(String, Vec<f64>)> = ["xd_x", "x_x", "xd_y", "x_y", "xd_z", "x_z"]
        .iter()
        .map(|n| (n.to_string(), col(n)))
        .collect();
    let series: Vec<Series> = axes
        .iter()
        .map(|(n, y)| Series { label: n, x: &t, y })
        .collect();
    files.push(plot(
        "ee_position.png",
        "end-effector position: desired (xd) and actual (x)",
        "[m]",
        &series,
    )?);
    let (l, d) = (col("l"), col("T"));
    files.push(plot(
        "path_variable.png",
        "path variable l = t − t₀ − T and delay T",
        "[s]",
        &[
            Series {
                label: "l",
                x: &t,
                y: &l,
            },
            Series {
                label: "T",
                x: &t,
                y: &d,
            },
        ],
    )?);
    let forces: Vec<(String, Vec<f64>)> = contact_names
        .iter()
        .map(|n| (n.clone(), col(&format!("F_{n}"))))
        .collect();
    let series: Vec<Series> = forces
        .iter()
        .map(|(n, y)| Series { label: n, x: &t, y })
        .collect();
    files.push(plot(
        "contact_forces.png",
        "normal contact force per contact",
        "F [N]",
        &series,
    )?);
    let taus: Vec<(String, Vec<f64>)> = (0..nv)
        .map(|j| (format!("τ{j}"), col(&format!("tau{j}"))))
        .collect();
    let series: Vec<Series> = taus
        .iter()
        .map(|(n, y)| Series { label: n, x: &t, y })
        .collect();
    files.push(plot(
        "joint_torques.png",
        "commanded joint torques",
        "[N·m | N]",
        &series,
    )?);
    Ok(files)
}

/// A warning when the run ends at an equilibrium whose linearised loop is
/// unstable, i.e. the configured α exceeds α_max there.
fn stability_warning(cell: crate::scenario::Cell) -> Option<String> {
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
pub type RunOutput = (Recorder, Summary, Vec<PathBuf>, Option<String>);

/// Runs a scenario, returning the record and the summary (shared with the tests).
pub fn run_scenario(
    path: &Path,
    out: Option<&Path>,
) -> Result<(Recorder, Summary, Vec<PathBuf>), CliError> {
    let (rec, summary, files, _) = run_scenario_checked(path, out)?;
    Ok((rec, summary, files))
}

/// [`run_scenario`] plus the stability warning, if any.
pub fn run_scenario_checked(path: &Path, out: Option<&Path>) -> Result<RunOutput, CliError> {
    let scenario = Scenario::load(path).map_err(|e| CliError::Usage(e.to_string()))?;
    let mut cell = scenario
        .build()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let nv = cell.model.nv();
    let refs: Vec<&str> = cell.contact_names.iter().map(String::as_str).collect();
    let mut rec = Recorder::new(nv, &refs);
    let mut progress = Progress::new(cell.simulator.settings().duration);
    cell.simulator
        .run(&mut cell.controller, &mut Both(&mut rec, &mut progress))
        .map_err(|e| CliError::Usage(format!("{}: {e}", path.display())))?;
    let mut summary = summarize(
        &rec,
        &SummaryContext {
            contact_names: &cell.contact_names,
            nv,
            path_duration: cell.path_duration,
            path_start: cell.path_start,
            directional: matches!(
                cell.controller.mode(),
                crate::drc::DelayMode::Directional { .. }
            ),
            path_samples: &cell.path_samples,
        },
    );
    summary.qp = cell.controller.qp_stats();
    let mut files = Vec::new();
    if let Some(out) = out {
        std::fs::create_dir_all(out)?;
        if scenario.spec.output.csv {
            let csv = out.join("signals.csv");
            rec.write_csv(&csv)?;
            files.push(csv);
        }
        if scenario.spec.output.plots {
            files.extend(write_plots(&rec, &cell.contact_names, nv, out)?);
        }
        let json = out.join("summary.json");
        std::fs::write(&json, serde_json::to_string_pretty(&summary)? + "\n")?;
        files.push(json);
    }
    let warning = stability_warning(cell);
    Ok((rec, summary, files, warning))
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
    let (_, summary, files, warning) = run_scenario_checked(&args.scenario, Some(&dir))?;
    if let Some(w) = warning {
        eprintln!("{w}");
    }
    writeln!(out, "{}", serde_json::to_string_pretty(&summary)?)?;
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}
