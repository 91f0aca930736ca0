//! `delayref stability`: the sampled loop's multipliers, α_max and
//! latency margin at an operating point (default), or the continuous-time
//! analysis (`--continuous`).

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::CliError;
use delayref::analysis::stability::{self, StabilityOptions};
use delayref::scenario::Scenario;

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
    /// Remove a field or table by its dotted path before the `--set`s, so
    /// that its default applies, e.g. `drc.approach` (repeatable).
    #[arg(long, value_name = "PATH")]
    pub unset: Vec<String>,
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
    /// The largest latency the latency margin's search adds, control
    /// periods (default `SampledOptions::latency_cap`'s; at least 1 is
    /// tried): the actuators' latency, or a position-streaming arm's
    /// servo's.
    #[arg(long, value_name = "N", conflicts_with = "continuous")]
    pub latency_cap: Option<usize>,
}

pub(super) fn run(args: &StabilityArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.unset, &args.set)?;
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
    if !args.json {
        approach_lines(&cell, out)?;
    }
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
    continuous_lines(&r, out)
}

/// The continuous-time report as text.
fn continuous_lines(r: &stability::StabilityReport, out: &mut dyn Write) -> Result<(), CliError> {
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

/// What `[drc.approach]` and `drc.rate_filter = "auto"` chose, and why.
fn approach_lines(cell: &delayref::cell::Cell, out: &mut dyn Write) -> Result<(), CliError> {
    let Some(a) = cell.approach() else {
        return Ok(());
    };
    let st = &a.settings;
    writeln!(
        out,
        "approach: the band l ∈ [{:.3}, {:.3}] s (± {} mm of the planned surface) at most {:.2} mm/s: an impact of {} × {:.2} N at the stiffness bound {:.3e} N/m with the effective mass {:.3} kg along the normal",
        a.cap.start,
        a.cap.end,
        st.surface_uncertainty * 1e3,
        a.cap.speed * 1e3,
        st.impact,
        a.budget,
        st.stiffness_bound,
        a.effective_mass
    )?;
    let bound_gain = a.regulation(st.stiffness_bound);
    match a.servo_stiffness {
        _ if !st.regulate => writeln!(
            out,
            "after the touch: the delay law's own force loop (regulate = false), as the paper's: its α_max is the analysis's below"
        )?,
        Some(k) => writeln!(
            out,
            "after the touch: a force loop of rate {:.2} s⁻¹ (force_loop_rate) on every surface: the reference moves into the surface at most rate · (1/K + 1/k) per N of force error, {:.3} mm/s per N on the stiffest (K = {:.0} N/m the inner loop's stiffness along the normal, k the surface's, estimated from the force's rise over the tool's travel)",
            st.force_loop_rate,
            bound_gain * 1e3,
            k
        )?,
        None => writeln!(
            out,
            "after the touch: the inner loop's stiffness is not known, so the servo counts as infinitely stiff: the reference moves into the surface at most {:.2} s⁻¹ / k per N of force error ({:.4} mm/s per N on the stiffest), a force loop of at most {:.2} s⁻¹",
            st.force_loop_rate,
            bound_gain * 1e3,
            st.force_loop_rate
        )?,
    }
    if let (true, Some(fc), Some(rate)) = (
        cell.rate_filter_auto(),
        a.auto_rate_filter(),
        a.force_loop_rate(),
    ) {
        writeln!(
            out,
            "rate filter \"auto\": {fc:.2} Hz = {} × {rate:.2} s⁻¹ / 2π, a few times the force loop's rate: it adds at most 18° of lag where that loop crosses over, and cuts the contact's modes (50 Hz and up on stiff parts) by 10× or more",
            delayref::drc::approach::AUTO_RATE_FILTER_FACTOR
        )?;
    }
    Ok(())
}
