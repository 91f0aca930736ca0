//! `delayref stability`: the sampled loop's multipliers, α_max and
//! latency margin at an operating point (default), or the continuous-time
//! analysis (`--continuous`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::CliError;
use crate::analysis::stability::{self, StabilityOptions};
use crate::scenario::Scenario;

mod sampled;

/// Arguments of `delayref stability`.
#[derive(Debug, Args)]
pub struct StabilityArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// α range searched for the bound, 1/(N·s) (default α/100 to 100 α).
    #[arg(long, num_args = 2, value_names = ["A", "B"])]
    pub alpha_range: Option<Vec<f64>>,
    /// Take the equilibrium from the state at this time, s (default: the
    /// end of the run, or the last state with a contact in touch).
    #[arg(long, value_name = "T")]
    pub at: Option<f64>,
    /// Override a field by its dotted path (repeatable), as for `run`.
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Output folder: the continuous analysis's plots, or the sampled
    /// analysis's report as `stability.json`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// The continuous-time analysis (the controller evaluated
    /// continuously) instead of the sampled loop's.
    #[arg(long)]
    pub continuous: bool,
    /// Check the sampled prediction: the dominant mode's decay in the map,
    /// and runs at 0.9× and 1.1× α_max.
    #[arg(long, conflicts_with = "continuous")]
    pub verify: bool,
}

pub(super) fn run(args: &StabilityArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.set)?;
    let cell = scenario.build()?;
    if let Some(at) = args.at {
        if !(at.is_finite() && at >= 0.0) {
            return Err(CliError::Usage(format!("--at {at}: need a time ≥ 0 s")));
        }
    }
    let range = match &args.alpha_range {
        Some(v) if v.len() == 2 && v[0] > 0.0 && v[1] > v[0] && v.iter().all(|x| x.is_finite()) => {
            Some((v[0], v[1]))
        }
        Some(v) => {
            return Err(CliError::Usage(format!(
                "--alpha-range {v:?}: need 0 < A < B"
            )))
        }
        None => None,
    };
    if !args.continuous {
        return sampled::run(args, &cell, range, out);
    }
    let opts = StabilityOptions {
        alpha_range: range,
        at: args.at,
        ..StabilityOptions::default()
    };
    let r = stability::analyze(&cell, &opts).map_err(|source| CliError::Analysis {
        scenario: args.scenario.clone(),
        source,
    })?;
    let result = stability::ReportJson::from(&r);
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)?;
        stability::write_plots(&r, dir)?;
    }
    if args.json {
        serde_json::to_writer_pretty(&mut *out, &result)?;
        writeln!(out)?;
        return Ok(());
    }
    writeln!(
        out,
        "continuous-time analysis (the controller evaluated continuously)"
    )?;
    writeln!(
        out,
        "equilibrium at t = {:.3} s, l = {:.4} s, forces {:?}",
        r.equilibrium.t, r.equilibrium.path_variable, r.equilibrium.forces
    )?;
    writeln!(
        out,
        "eigenvalues (largest real part first): {:?}",
        &r.eigenvalues[..r.eigenvalues.len().min(6)]
    )?;
    match r.alpha_max {
        Some(a) => writeln!(out, "α_max = {a:.6} 1/(N·s): smallest regulable force {:.4} N; configured α = {} (margin ×{:.3})", 1.0 / a, r.alpha, a / r.alpha)?,
        None => writeln!(
            out,
            "no α bound in the searched range [{:.6}, {:.6}] 1/(N·s): the linearised loop is stable at every α scanned there (configured α = {})",
            r.searched_range.0, r.searched_range.1, r.alpha
        )?,
    }
    for g in &r.rigid_contact_gains {
        writeln!(
            out,
            "rigid-contact loop of '{}': tick-to-tick multiplier {:.3} sliding, {:.3} sticking (direct gain without the rate filter {:.3} / {:.3}){}",
            g.contact,
            g.sliding,
            g.sticking,
            g.sliding_unfiltered,
            g.sticking_unfiltered,
            if g.sliding.max(g.sticking) >= 1.0 {
                format!(" — above 1: against a contact that answers within a tick (a stiff surface; MuJoCo's) the force chatters; a rate filter (drc.rate_filter, 20 Hz recommended) below {:.1} Hz removes the direct loop", g.rate_filter_bound_hz.unwrap_or(f64::NAN))
            } else {
                " (below 1: no tick-to-tick chatter against a stiff surface)".to_string()
            }
        )?;
    }
    let m = &r.dominant_mode;
    writeln!(out, "dominant mode: λ = {:.4} ± {:.4}i ({:.3} Hz, ζ = {:.3}), mostly joint '{}', tool motion {:?}", m.eigenvalue[0], m.eigenvalue[1], m.frequency_hz, m.damping_ratio, m.joint, m.task_direction)?;
    Ok(())
}
