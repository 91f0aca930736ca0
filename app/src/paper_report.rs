//! One case of the experiment as `delayref paper` reports it: closed
//! forms, linearisation, simulation, and the paper's figures 3–10.

use std::path::Path;

use serde::Serialize;

use delayref::paper::{PaperError, PaperParams, PaperRun};
use delayref::plot::{line_plot, Series};

/// A simulated case's figures of merit (see [`PaperRun`]).
#[derive(Clone, Debug, Serialize)]
pub struct SimReport {
    /// Mean contact force over the last 10 % of the contact, N.
    pub steady_force: f64,
    /// Delay at the removal of the surface, s.
    #[serde(rename = "T_at_removal")]
    pub t_at_removal: f64,
    /// `α k_e ∫ x dt` over the contact, s (the paper's `T_ev`).
    #[serde(rename = "T_ev_formula")]
    pub t_ev_formula: f64,
    /// First time with `l ≥ l_f`, s.
    pub completion_time: Option<f64>,
    /// Largest contact force, N.
    pub max_force: f64,
    /// Largest |control force|, N.
    pub max_control_force: f64,
}

/// One case of the experiment: the closed forms (paper eqs. 7–13 and
/// Appendix A), the numerical linearisation and the simulation, with the
/// files written. Field names are the keys of `delayref paper --json`.
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct CaseReport {
    /// α, 1/(N·s).
    pub alpha: f64,
    /// Equilibrium force `1/α`, N (eq. 7).
    pub F_eq: f64,
    /// Equilibrium position, m.
    pub x_eq: f64,
    /// Equilibrium reference, m.
    pub xd_eq: f64,
    /// Equilibrium path variable, s.
    pub l_eq: f64,
    /// α_max (Appendix A), None when every α is stable.
    pub alpha_max: Option<f64>,
    /// What eq. 13b as printed (with `k_D` missing) would give.
    pub alpha_max_as_printed_eq13b: Option<f64>,
    /// The characteristic polynomial of the linearised loop, scaled by `m`.
    pub char_poly: Vec<f64>,
    /// Its roots `[re, im]`.
    pub eigenvalues: Vec<[f64; 2]>,
    /// Every root in the left half-plane.
    pub stable: bool,
    /// The simulation.
    pub sim: SimReport,
    /// Files written.
    pub files: Vec<String>,
}

/// Runs and linearises one case, writes its CSV and figures `figs` (the
/// paper's numbering: 3–6 for the stable case, 7–10 for the unstable one)
/// into `out`, and reports it.
pub fn case(p: &PaperParams, out: &Path, figs: [u32; 4]) -> Result<CaseReport, PaperError> {
    let run = delayref::paper::run(p)?;
    let lin = delayref::paper::linearize(p)?;
    let s = p.sdof();
    let files = write_figures(p, &run, out, figs)?;
    Ok(CaseReport {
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
        sim: SimReport {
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

// About 90 lines, mostly the table of the four figures (name, title,
// label, series): data, not logic.
fn write_figures(
    p: &PaperParams,
    run: &PaperRun,
    out: &Path,
    figs: [u32; 4],
) -> Result<Vec<String>, PaperError> {
    let rec = &run.recorder;
    let col = |n: &str| rec.column(n).unwrap_or_default();
    let t = col("t");
    let tag = format!("alpha_{}", p.alpha);
    let csv = out.join(format!("paper_{tag}.csv"));
    rec.write_csv(&csv).map_err(|e| PaperError::Write {
        path: csv.clone(),
        reason: e.to_string(),
    })?;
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
        .map_err(|e| PaperError::Write {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        files.push(path.display().to_string());
    }
    Ok(files)
}
