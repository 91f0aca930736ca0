//! `delayref sweep`: the largest closed-loop real part over a grid of α and
//! contact stiffness (or one of them), on all cores, with a heat map.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget};

use super::CliError;
use delayref::analysis::sweep::{self, SweepOutcome};
use delayref::scenario::Scenario;

/// Arguments of `delayref sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// α range and points (log-spaced) of the first law: A B N.
    #[arg(long, num_args = 3, value_names = ["A", "B", "N"], allow_negative_numbers = true)]
    pub alpha: Vec<f64>,
    /// Sweep any field instead: `PATH=V1,V2,…` (one or two, for a grid;
    /// e.g. `plant.torque_latency=0,0.002,0.005`).
    #[arg(long, value_name = "PATH=V1,V2,…", allow_hyphen_values = true)]
    pub field: Vec<String>,
    /// How a `--field` point is judged: by a run (the default) or by the
    /// stability analysis at its final contact equilibrium.
    #[arg(long, default_value_t = sweep::Measure::Runs)]
    pub measure: sweep::Measure,
    /// With `--measure runs`: the force error still counted as stable.
    #[arg(long, default_value_t = 0.05)]
    pub force_tolerance: f64,
    /// With `--field`: only the K-th of N disjoint parts of the grid
    /// (points i with i mod N = K − 1); `delayref merge` joins them.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Stiffness range and points (log-spaced) of an environment object: K1 K2 N.
    #[arg(long, num_args = 3, value_names = ["K1", "K2", "N"])]
    pub stiffness: Option<Vec<f64>>,
    /// The environment object whose stiffness is swept (default: the first).
    #[arg(long)]
    pub object: Option<String>,
    /// Output folder for `sweep.csv` and `sweep.png`.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// Override a field by its dotted path (repeatable), as for `run`.
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Remove a field or table by its dotted path before the `--set`s, so
    /// that its default applies, e.g. `drc.approach` (repeatable).
    #[arg(long, value_name = "PATH")]
    pub unset: Vec<String>,
}

fn grid(v: &[f64], what: &str) -> Result<Vec<f64>, CliError> {
    let (a, b, n) = (v[0], v[1], v[2]);
    (n >= 1.0 && n.fract() == 0.0 && n <= 1e6)
        .then(|| sweep::log_grid(a, b, n as usize))
        .flatten()
        .ok_or_else(|| {
            CliError::Usage(format!(
                "--{what} {a} {b} {n}: need 0 < A ≤ B and a whole N ≥ 1"
            ))
        })
}

/// A progress bar of `total` points on a terminal's stderr (hidden
/// elsewhere).
fn progress(total: usize) -> ProgressBar {
    ProgressBar::with_draw_target(
        Some(total as u64),
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    )
}

/// A field sweep's table, and the file saying how many points the whole
/// grid has (for `delayref merge`).
pub(super) const FIELDS_CSV: &str = "fields.csv";
pub(super) const FIELDS_META: &str = "fields.json";

pub(super) fn run(args: &SweepArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.unset, &args.set)?;
    if !args.field.is_empty() {
        return fields(args, &scenario, out);
    }
    if args.alpha.is_empty() {
        return Err(CliError::Usage(
            "give --alpha A B N (with --stiffness), or --field PATH=V1,V2,…".into(),
        ));
    }
    let base = scenario.build()?.with_continuous_control();
    let alphas = grid(&args.alpha, "alpha")?;
    let objects: Vec<String> = base
        .simulator()
        .contacts()
        .objects()
        .iter()
        .map(|o| o.name.clone())
        .collect();
    let object = match &args.object {
        Some(n) if objects.contains(n) => n.clone(),
        Some(n) => {
            return Err(CliError::Usage(format!(
                "--object: no environment object '{n}' (have: {})",
                objects.join(", ")
            )))
        }
        None => objects.first().cloned().unwrap_or_default(),
    };
    let stiffnesses = match &args.stiffness {
        Some(_) if objects.is_empty() => {
            return Err(CliError::Usage(
                "--stiffness: the scenario has no environment object".into(),
            ))
        }
        Some(v) => Some(grid(v, "stiffness")?),
        None => None,
    };
    let total = stiffnesses.as_ref().map_or(1, Vec::len) * alphas.len();
    let bar = progress(total);
    let done = AtomicUsize::new(0);
    let tick = || bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    let axis = (object.as_str(), stiffnesses.as_deref());
    let result = sweep::sweep(&base, &alphas, axis, &tick)?;
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)?;
    let csv_path = args.out.join("sweep.csv");
    result.write_csv(&csv_path)?;
    let png = args.out.join("sweep.png");
    sweep::heat_map(&result, &png)?;
    writeln!(
        out,
        "{} points: {} stable, {} unstable, {} not_regulating, {} no_equilibrium, {} unresolved; wrote {} and {}",
        result.count(|_| true),
        result.count(|o| matches!(o, SweepOutcome::Equilibrium(r) if *r < 0.0)),
        result.count(|o| matches!(o, SweepOutcome::Equilibrium(r) if *r >= 0.0)),
        result.count(|o| *o == SweepOutcome::NotRegulating),
        result.count(|o| *o == SweepOutcome::NotSettled),
        result.count(|o| *o == SweepOutcome::Unresolved),
        csv_path.display(),
        png.display()
    )?;
    writeln!(out, "criteria: stable = largest non-neutral Re λ < 0 at the equilibrium; not_regulating = the settled state has Σc(F) < 1, so the path, not α, sets the force; {}", sweep::SETTLE_CRITERION)?;
    Ok(())
}

fn fields(args: &SweepArgs, scenario: &Scenario, out: &mut dyn Write) -> Result<(), CliError> {
    if args.shard.is_some() && args.field.is_empty() {
        return Err(CliError::Usage("--shard needs --field".into()));
    }
    if args.field.len() > 2 || !args.alpha.is_empty() || args.stiffness.is_some() {
        return Err(CliError::Usage(
            "--field: one or two of them, without --alpha or --stiffness".into(),
        ));
    }
    if !(args.force_tolerance.is_finite() && args.force_tolerance > 0.0) {
        return Err(CliError::Usage(format!(
            "--force-tolerance {}: must be > 0",
            args.force_tolerance
        )));
    }
    let axes = args
        .field
        .iter()
        .map(|f| sweep::Axis::parse(f))
        .collect::<Result<Vec<_>, _>>()
        .map_err(CliError::Usage)?;
    let total: usize = axes.iter().map(|a| a.values.len()).product();
    let bar = progress(total);
    let shard = match &args.shard {
        None => delayref::analysis::montecarlo::Shard::ALL,
        Some(s) => delayref::analysis::montecarlo::Shard::parse(s).map_err(CliError::Usage)?,
    };
    let result = sweep::sweep_fields(
        scenario,
        &axes,
        (args.measure, args.force_tolerance, shard),
        &|| bar.inc(1),
    );
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)?;
    let csv_path = args.out.join(FIELDS_CSV);
    std::fs::write(&csv_path, result.csv())?;
    std::fs::write(
        args.out.join(FIELDS_META),
        format!("{{\"points\": {total}}}\n"),
    )?;
    let stable = result
        .points
        .iter()
        .filter(|(_, _, r)| r.stable() == Some(true))
        .count();
    writeln!(
        out,
        "{} points, {stable} stable; wrote {}",
        result.points.len(),
        csv_path.display()
    )?;
    for (before, after, now_stable) in result.boundaries() {
        writeln!(
            out,
            "boundary on {}: {} between {before} and {after}",
            axes[0].field,
            if now_stable {
                "stable again"
            } else {
                "loses stability"
            }
        )?;
    }
    let criterion = match args.measure {
        sweep::Measure::Runs => format!(
            "stable = the run ends without error, its force ripple (RMS of the tick-to-tick change of Σ c(F) over the last half of the contact) ≤ {} and |Σ c(F̄) − 1| ≤ {}",
            sweep::fields::RIPPLE_LIMIT,
            args.force_tolerance
        ),
        sweep::Measure::Stability => "stable = largest deciding Re λ < 0 of the loop linearised at the run's final contact equilibrium (continuous control, ideal actuator)".into(),
    };
    writeln!(out, "criterion: {criterion}")?;
    Ok(())
}
