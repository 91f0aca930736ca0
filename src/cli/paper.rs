//! `delayref paper`: the paper's section 4 through the generic simulator,
//! with its figures 3–10 as PNG and CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use serde::Serialize;

use super::CliError;
use crate::paper::{self, PaperParams, PaperRun};
use crate::plot::{line_plot, Series};

/// Arguments of `delayref paper`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct PaperArgs {
    /// Delay gain α of the stable case (figures 3–6), 1/(N·s).
    #[arg(long, default_value_t = 1.0)]
    pub alpha: f64,
    /// Delay gain of the paper's "unstable" case (figures 7–10).
    #[arg(long, default_value_t = 100.0)]
    pub alpha_unstable: f64,
    /// Mass, kg.
    #[arg(long, default_value_t = 19.0)]
    pub m: f64,
    /// Internal damping, N·s/m.
    #[arg(long, default_value_t = 20.0)]
    pub c: f64,
    /// Surface stiffness, N/m.
    #[arg(long, default_value_t = 10.0)]
    pub ke: f64,
    /// PD proportional gain, N/m.
    #[arg(long, default_value_t = 4000.0)]
    pub kp: f64,
    /// PD derivative gain, N·s/m.
    #[arg(long, default_value_t = 370.0)]
    pub kd: f64,
    /// Path speed b, m/s (not given in the paper).
    #[arg(long, default_value_t = 0.1)]
    pub speed: f64,
    /// Output folder for CSV and PNG files.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct SimOut {
    steady_force: f64,
    #[serde(rename = "T_at_removal")]
    t_at_removal: f64,
    #[serde(rename = "T_ev_formula")]
    t_ev_formula: f64,
    completion_time: Option<f64>,
    max_force: f64,
    max_control_force: f64,
}

#[derive(Serialize)]
#[allow(non_snake_case)]
struct CaseOut {
    alpha: f64,
    F_eq: f64,
    x_eq: f64,
    xd_eq: f64,
    l_eq: f64,
    alpha_max: Option<f64>,
    alpha_max_as_printed_eq13b: Option<f64>,
    char_poly: Vec<f64>,
    eigenvalues: Vec<[f64; 2]>,
    stable: bool,
    sim: SimOut,
    files: Vec<String>,
}

#[derive(Serialize)]
struct Out {
    #[serde(flatten)]
    main: CaseOut,
    unstable_case: CaseOut,
}

fn case(p: &PaperParams, out: &Path, figs: [u32; 4]) -> Result<CaseOut, CliError> {
    let run = paper::run(p).map_err(|e| CliError::Usage(e.to_string()))?;
    let lin = paper::linearize(p).map_err(|e| CliError::Usage(e.to_string()))?;
    let s = p.sdof();
    let files = write_figures(p, &run, out, figs)?;
    Ok(CaseOut {
        alpha: p.alpha,
        F_eq: s.equilibrium_force(p.alpha),
        x_eq: s.equilibrium_position(p.alpha),
        xd_eq: s.equilibrium_reference(p.alpha),
        l_eq: s.equilibrium_path_variable(p.alpha),
        alpha_max: s.alpha_max(),
        alpha_max_as_printed_eq13b: s.alpha_max_as_printed_in_eq13b(),
        char_poly: lin.characteristic_polynomial.clone(),
        eigenvalues: lin.eigenvalues.iter().map(|(a, b)| [*a, *b]).collect(),
        stable: lin.eigenvalues.iter().all(|e| e.0 < 0.0),
        sim: SimOut {
            steady_force: run.steady_force,
            t_at_removal: run.delay_at_removal,
            t_ev_formula: run.delay_formula,
            completion_time: run.completion_time,
            max_force: run.max_force,
            max_control_force: run.max_control,
        },
        files,
    })
}

fn write_figures(
    p: &PaperParams,
    run: &PaperRun,
    out: &Path,
    figs: [u32; 4],
) -> Result<Vec<String>, CliError> {
    let rec = &run.recorder;
    let col = |n: &str| rec.column(n).unwrap_or_default();
    let t = col("t");
    let tag = format!("alpha_{}", p.alpha);
    let csv = out.join(format!("paper_{tag}.csv"));
    rec.write_csv(&csv)?;
    let mut files = vec![csv.display().to_string()];
    let l = col("l");
    let delay = col("T");
    let (x, xd, f, u) = (col("q0"), col("xd_x"), col("F_surface"), col("tau0"));
    let plots: [(&str, &str, &str, Vec<Series>); 4] = [
        (
            "position",
            "desired and actual position",
            "x [m]",
            vec![
                Series {
                    label: "x_d = g(t − T)",
                    x: &t,
                    y: &xd,
                },
                Series {
                    label: "x",
                    x: &t,
                    y: &x,
                },
            ],
        ),
        (
            "delay",
            "path variable t − T and delay T",
            "[s]",
            vec![
                Series {
                    label: "l = t − T",
                    x: &t,
                    y: &l,
                },
                Series {
                    label: "T",
                    x: &t,
                    y: &delay,
                },
            ],
        ),
        (
            "contact_force",
            "contact force",
            "F_e [N]",
            vec![Series {
                label: "F_e",
                x: &t,
                y: &f,
            }],
        ),
        (
            "control_force",
            "control force",
            "u [N]",
            vec![Series {
                label: "u",
                x: &t,
                y: &u,
            }],
        ),
    ];
    for (fig, (name, title, ylabel, series)) in figs.iter().zip(plots.iter()) {
        let path = out.join(format!("fig{fig}_{name}_{tag}.png"));
        line_plot(
            &path,
            &format!("Fig. {fig}: {title}, α = {}", p.alpha),
            "t [s]",
            ylabel,
            series,
        )
        .map_err(|e| CliError::Usage(e.to_string()))?;
        files.push(path.display().to_string());
    }
    Ok(files)
}

pub(super) fn run(args: &PaperArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let base = PaperParams {
        m: args.m,
        c: args.c,
        ke: args.ke,
        kp: args.kp,
        kd: args.kd,
        speed: args.speed,
        ..PaperParams::default()
    };
    let stable = PaperParams {
        alpha: args.alpha,
        ..base
    };
    let unstable = PaperParams {
        alpha: args.alpha_unstable,
        ..base
    };
    stable
        .validate()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    unstable
        .validate()
        .map_err(|e| CliError::Usage(e.to_string()))?;
    std::fs::create_dir_all(&args.out)?;
    let result = Out {
        main: case(&stable, &args.out, [3, 4, 5, 6])?,
        unstable_case: case(&unstable, &args.out, [7, 8, 9, 10])?,
    };
    if args.json {
        serde_json::to_writer_pretty(&mut *out, &result)?;
        writeln!(out)?;
        return Ok(());
    }
    if !crate::plot::font_available() {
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
