//! `delayref montecarlo SCENARIO --study STUDY --runs N --seed S` and
//! `delayref merge DIR…`: a Monte-Carlo study of a scenario, in one piece
//! or in shards (`--shard K/N`) merged afterwards.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget};

use super::CliError;
use delayref::analysis::montecarlo::{self, report, Shard, Study};
use delayref::scenario::Scenario;

/// Arguments of `delayref montecarlo`.
#[derive(Debug, Args)]
pub struct MonteCarloArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// The study file (`[[vary]]` and `[success]`, scenarios/README.md).
    #[arg(long)]
    pub study: PathBuf,
    /// Number of runs of the whole study.
    #[arg(long)]
    pub runs: usize,
    /// The study's seed: run i draws from (seed, i) alone.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Only the K-th of N disjoint parts (runs i with i mod N = K − 1),
    /// for a job array; `delayref merge` joins the parts.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Output folder (default: `out/<scenario name>_montecarlo`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a field of the scenario first (repeatable).
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Remove a field or table by its dotted path before the `--set`s, so
    /// that its default applies, e.g. `drc.approach` (repeatable).
    #[arg(long, value_name = "PATH")]
    pub unset: Vec<String>,
}

/// Arguments of `delayref merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Output folder of the merged study.
    #[arg(long)]
    pub out: PathBuf,
}

pub(super) fn run(args: &MonteCarloArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let shard = match &args.shard {
        None => Shard::ALL,
        Some(s) => Shard::parse(s).map_err(CliError::Usage)?,
    };
    if args.runs == 0 {
        return Err(CliError::Usage("--runs must be at least 1".into()));
    }
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.unset, &args.set)?;
    let study = Study::load(&args.study)?;
    let dir = args.out.clone().unwrap_or_else(|| {
        let stem = args
            .scenario
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        PathBuf::from("out").join(format!("{stem}_montecarlo"))
    });
    let todo = (0..args.runs).filter(|i| shard.contains(*i)).count() as u64;
    let bar = ProgressBar::with_draw_target(Some(todo), ProgressDrawTarget::stderr());
    let start = std::time::Instant::now();
    let mc = montecarlo::run(&scenario, &study, (args.runs, args.seed, shard), &|| {
        bar.inc(1)
    });
    bar.finish_and_clear();
    let report::Written { files, report: r } = report::write(&mc, &dir)?;
    writeln!(
        out,
        "{} runs in {:.1} s: success {:.1} % ({} of {}), 95 % Wilson interval [{:.1} %, {:.1} %]",
        mc.rows.len(),
        start.elapsed().as_secs_f64(),
        100.0 * r.rate.rate,
        r.rate.successes,
        r.rate.runs,
        100.0 * r.rate.low,
        100.0 * r.rate.high
    )?;
    for f in files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}

pub(super) fn merge(args: &MergeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if args.shards[0].join(super::sweep::FIELDS_CSV).is_file() {
        return merge_sweep(args, out);
    }
    let dirs: Vec<&std::path::Path> = args.shards.iter().map(PathBuf::as_path).collect();
    let mc = report::merge(&dirs)?;
    for f in report::write(&mc, &args.out)?.files {
        writeln!(out, "wrote {}", f.display())?;
    }
    Ok(())
}

/// `delayref merge` of `delayref sweep --field … --shard K/N` folders.
fn merge_sweep(args: &MergeArgs, out: &mut dyn Write) -> Result<(), CliError> {
    use super::sweep::{FIELDS_CSV, FIELDS_META};
    let meta = std::fs::read_to_string(args.shards[0].join(FIELDS_META))?;
    let points = serde_json::from_str::<serde_json::Value>(&meta)?["points"]
        .as_u64()
        .ok_or_else(|| {
            CliError::Usage(format!(
                "{}: no 'points'",
                args.shards[0].join(FIELDS_META).display()
            ))
        })? as usize;
    let parts = args
        .shards
        .iter()
        .map(|d| std::fs::read_to_string(d.join(FIELDS_CSV)))
        .collect::<Result<Vec<_>, _>>()?;
    let (text, boundaries) =
        delayref::analysis::sweep::fields::merge_csv(&parts, points).map_err(CliError::Usage)?;
    std::fs::create_dir_all(&args.out)?;
    let csv = args.out.join(FIELDS_CSV);
    std::fs::write(&csv, text)?;
    std::fs::write(args.out.join(FIELDS_META), meta)?;
    writeln!(out, "wrote {}", csv.display())?;
    for (before, after, stable) in boundaries {
        writeln!(
            out,
            "boundary: {} between {before} and {after}",
            if stable {
                "stable again"
            } else {
                "loses stability"
            }
        )?;
    }
    Ok(())
}
