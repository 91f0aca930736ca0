//! `delayref replay RUN_DIR [RUN_DIR_B]`: the 3D replay page of a run
//! folder that `delayref run` wrote, rebuilt from it alone (no simulation);
//! with a second folder, the two runs overlaid.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::CliError;
use crate::replay::{self, ReplayOptions};

/// The page's file name in a run folder.
pub(super) const PAGE: &str = "replay.html";

/// Arguments of `delayref replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The run folder (with `scenario.toml` and `signals.csv`).
    pub run: PathBuf,
    /// A second run of the same robot, drawn over the first (for example
    /// the MuJoCo co-simulation's folder).
    pub other: Option<PathBuf>,
    /// The page to write (default: `replay.html` in the first run folder).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Most frames per simulated second.
    #[arg(long, default_value_t = ReplayOptions::default().max_fps)]
    pub fps: f64,
}

pub(super) fn run(args: &ReplayArgs, out: &mut dyn Write) -> Result<(), CliError> {
    if !(args.fps.is_finite() && args.fps > 0.0) {
        return Err(CliError::Usage(format!("--fps {}: must be > 0", args.fps)));
    }
    let page = args.out.clone().unwrap_or_else(|| args.run.join(PAGE));
    let mut dirs = vec![args.run.as_path()];
    dirs.extend(args.other.as_deref());
    let options = ReplayOptions {
        max_fps: args.fps,
        ..ReplayOptions::default()
    };
    let info = replay::write(&dirs, &page, &options)?;
    for w in &info.warnings {
        eprintln!("replay: {w}");
    }
    writeln!(
        out,
        "wrote {} ({} frames, {:.2} MB)",
        info.path.display(),
        info.frames,
        info.bytes as f64 / 1e6
    )?;
    Ok(())
}
