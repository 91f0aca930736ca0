//! `delayref paper`: the paper's section 4 through the generic simulator,
//! with its figures 3–10 as PNG and CSV.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::CliError;
use crate::paper_report::{self as report, CaseReport};
use delayref::paper::{self, PaperParams};

/// Arguments of `delayref paper`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct PaperArgs {
    /// Delay gain α of the stable case (figures 3–6), 1/(N·s) [default: the bundled scenario's].
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Delay gain of the paper's "unstable" case (figures 7–10) [default: 100, the paper's].
    #[arg(long)]
    pub alpha_unstable: Option<f64>,
    /// Mass, kg [default: the bundled URDF's].
    #[arg(long)]
    pub m: Option<f64>,
    /// Internal damping, N·s/m [default: the bundled URDF's].
    #[arg(long)]
    pub c: Option<f64>,
    /// Surface stiffness, N/m [default: the bundled scenario's].
    #[arg(long)]
    pub ke: Option<f64>,
    /// PD proportional gain, N/m [default: the bundled scenario's].
    #[arg(long)]
    pub kp: Option<f64>,
    /// PD derivative gain, N·s/m [default: the bundled scenario's].
    #[arg(long)]
    pub kd: Option<f64>,
    /// Path speed b, m/s (not given in the paper) [default: the bundled scenario's].
    #[arg(long)]
    pub speed: Option<f64>,
    /// Output folder for CSV and PNG files.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Out {
    #[serde(flatten)]
    main: CaseReport,
    unstable_case: CaseReport,
}

pub(super) fn run(args: &PaperArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let d = PaperParams::from_bundled_scenario()?;
    let base = PaperParams {
        m: args.m.unwrap_or(d.m),
        c: args.c.unwrap_or(d.c),
        ke: args.ke.unwrap_or(d.ke),
        kp: args.kp.unwrap_or(d.kp),
        kd: args.kd.unwrap_or(d.kd),
        speed: args.speed.unwrap_or(d.speed),
        ..d
    };
    let stable = PaperParams {
        alpha: args.alpha.unwrap_or(d.alpha),
        ..base
    };
    let unstable = PaperParams {
        alpha: args.alpha_unstable.unwrap_or(paper::UNSTABLE_ALPHA),
        ..base
    };
    stable.validate().map_err(paper::PaperError::from)?;
    unstable.validate().map_err(paper::PaperError::from)?;
    std::fs::create_dir_all(&args.out)?;
    let result = Out {
        main: report::case(&stable, &args.out, [3, 4, 5, 6])?,
        unstable_case: report::case(&unstable, &args.out, [7, 8, 9, 10])?,
    };
    if args.json {
        serde_json::to_writer_pretty(&mut *out, &result)?;
        writeln!(out)?;
        return Ok(());
    }
    if !delayref::plot::font_available() {
        writeln!(
            out,
            "note: no TrueType font found; plots have no text (set DELAYREF_FONT)"
        )?;
    }
    for c in [&result.main, &result.unstable_case] {
        writeln!(out, "α = {} 1/(N·s)", c.alpha)?;
        writeln!(
            out,
            "  closed forms: F_eq = {:.6} N, x_eq = {:.6} m, x_d,eq = {:.6} m, l_eq = {:.6} s",
            c.F_eq, c.x_eq, c.xd_eq, c.l_eq
        )?;
        match c.alpha_max {
            Some(a) => writeln!(out, "  α_max (Appendix A) = {a:.6}")?,
            None => writeln!(
                out,
                "  α_max: none — k_D(c + k_D) ≥ k_p m, stable for every α > 0 (Appendix A)"
            )?,
        }
        if let Some(a) = c.alpha_max_as_printed_eq13b {
            writeln!(
                out,
                "  (eq. 13b as printed, k_D missing, would give {a:.4})"
            )?;
        }
        writeln!(
            out,
            "  eq. 13 polynomial (numerical linearisation): {:?}",
            c.char_poly
        )?;
        writeln!(
            out,
            "  eigenvalues: {:?} → {}",
            c.eigenvalues,
            if c.stable { "stable" } else { "unstable" }
        )?;
        writeln!(out, "  simulated: force at end of contact {:.6} N (max {:.3} N), T at removal {:.6} s, α k_e ∫x dt = {:.6} s, path done at {:?} s, max |u| = {:.1} N",
            c.sim.steady_force, c.sim.max_force, c.sim.t_at_removal, c.sim.t_ev_formula, c.sim.completion_time, c.sim.max_control_force)?;
        writeln!(out, "  files: {}", c.files.join(", "))?;
    }
    Ok(())
}
