//! `delayref sweep`: the largest closed-loop real part over a grid of α and
//! contact stiffness (or one of them), on all cores, with a heat map.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget};
use plotters::prelude::*;
use rayon::prelude::*;

use super::CliError;
use crate::analysis::stability;
use crate::scenario::Scenario;

/// Arguments of `delayref sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The scenario file.
    pub scenario: PathBuf,
    /// α range and points (log-spaced) of the first law: A B N.
    #[arg(long, num_args = 3, value_names = ["A", "B", "N"], allow_negative_numbers = true)]
    pub alpha: Vec<f64>,
    /// Stiffness range and points (log-spaced) of an environment object: K1 K2 N.
    #[arg(long, num_args = 3, value_names = ["K1", "K2", "N"])]
    pub stiffness: Option<Vec<f64>>,
    /// The environment object whose stiffness is swept (default: the first).
    #[arg(long)]
    pub object: Option<String>,
    /// Output folder for `sweep.csv` and `sweep.png`.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
}

fn grid(v: &[f64], what: &str) -> Result<Vec<f64>, CliError> {
    let (a, b, n) = (v[0], v[1], v[2]);
    if !(a > 0.0 && b >= a && n >= 1.0 && n.fract() == 0.0 && b.is_finite()) {
        return Err(CliError::Usage(format!(
            "--{what} {a} {b} {n}: need 0 < A ≤ B and a whole N ≥ 1"
        )));
    }
    let n = n as usize;
    Ok((0..n)
        .map(|k| {
            if n == 1 {
                a
            } else {
                a * (b / a).powf(k as f64 / (n - 1) as f64)
            }
        })
        .collect())
}

pub(super) fn run(args: &SweepArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let base = stability::continuous(
        &Scenario::load(&args.scenario).map_err(|e| CliError::Usage(e.to_string()))?,
    );
    let alpha0 = base
        .spec
        .drc
        .get_ref()
        .law
        .first()
        .map(stability::law_alpha)
        .filter(|a| *a > 0.0)
        .ok_or_else(|| CliError::Usage("the scenario has no delay law with α > 0".into()))?;
    let alphas = grid(&args.alpha, "alpha")?;
    let object = match &args.object {
        Some(n) => base
            .spec
            .environment
            .iter()
            .position(|o| &o.get_ref().name == n)
            .ok_or_else(|| CliError::Usage(format!("--object: no environment object '{n}'")))?,
        None => 0,
    };
    let stiffnesses = match &args.stiffness {
        Some(v) => {
            if base.spec.environment.is_empty() {
                return Err(CliError::Usage(
                    "--stiffness: the scenario has no [[environment]] object".into(),
                ));
            }
            grid(v, "stiffness")?
        }
        None => vec![base
            .spec
            .environment
            .get(object)
            .map(|o| o.get_ref().stiffness)
            .unwrap_or(f64::NAN)],
    };
    let total = stiffnesses.len() * alphas.len();
    let bar = ProgressBar::with_draw_target(
        Some(total as u64),
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    let done = AtomicUsize::new(0);
    // Rows of constant stiffness in parallel; along a row, α rises and each
    // equilibrium continues from the previous one (Newton stays on the
    // contact branch even where the loop is unstable and a simulation
    // would lose contact).
    let rows: Vec<Vec<(usize, usize, Option<f64>)>> = (0..stiffnesses.len())
        .into_par_iter()
        .map(|i| {
            let mut row_base = base.clone();
            if args.stiffness.is_some() {
                row_base.spec.environment[object].get_mut().stiffness = stiffnesses[i];
            }
            let mut guess: Option<stability::Equilibrium> = None;
            let mut row = Vec::with_capacity(alphas.len());
            for (j, a) in alphas.iter().enumerate() {
                let scale = a / alpha0;
                let r = match &guess {
                    Some(g) => stability::evaluate(&row_base, scale, g).ok(),
                    None => stability::settle(&stability::scaled(&row_base, scale), true)
                        .and_then(|(mut cell, eq)| {
                            let (_, ev) = stability::linearize_at(&mut cell, &eq)?;
                            Ok((stability::deciding_real_part(&ev), ev, eq))
                        })
                        .ok(),
                };
                if let Some((_, _, eq)) = &r {
                    guess = Some(eq.clone());
                }
                row.push((i, j, r.map(|x| x.0)));
                bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
            }
            row
        })
        .collect();
    let results: Vec<(usize, usize, Option<f64>)> = rows.into_iter().flatten().collect();
    bar.finish_and_clear();
    std::fs::create_dir_all(&args.out)?;
    let csv_path = args.out.join("sweep.csv");
    let mut w = csv::Writer::from_path(&csv_path).map_err(|e| CliError::Usage(e.to_string()))?;
    w.write_record(["alpha", "stiffness", "max_real_part", "stable"])
        .map_err(|e| CliError::Usage(e.to_string()))?;
    for (i, j, re) in &results {
        let (re_s, st) = match re {
            Some(r) => (format!("{r:.9e}"), (*r < 0.0).to_string()),
            None => ("".into(), "no_equilibrium".into()),
        };
        w.write_record([
            format!("{}", alphas[*j]),
            format!("{}", stiffnesses[*i]),
            re_s,
            st,
        ])
        .map_err(|e| CliError::Usage(e.to_string()))?;
    }
    w.flush()?;
    let png = args.out.join("sweep.png");
    heat_map(&png, &alphas, &stiffnesses, &results).map_err(CliError::Usage)?;
    writeln!(
        out,
        "{} points: wrote {} and {}",
        results.len(),
        csv_path.display(),
        png.display()
    )?;
    Ok(())
}

fn heat_map(
    path: &std::path::Path,
    alphas: &[f64],
    ks: &[f64],
    results: &[(usize, usize, Option<f64>)],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let text = crate::plot::font_available();
    let root = BitMapBackend::new(path, (800, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut b = ChartBuilder::on(&root);
    b.margin(15);
    if text {
        b.caption(
            "max Re λ over (α, k_e): blue stable, red unstable, grey no equilibrium",
            ("sans-serif", 18),
        )
        .x_label_area_size(40)
        .y_label_area_size(60);
    }
    let (na, nk) = (alphas.len(), ks.len());
    let mut chart = b
        .build_cartesian_2d(0.0..na as f64, 0.0..nk as f64)
        .map_err(|e| err(&e))?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh();
    if text {
        let fa = |x: &f64| {
            alphas
                .get(*x as usize)
                .map(|a| format!("{a:.3}"))
                .unwrap_or_default()
        };
        let fk = |y: &f64| {
            ks.get(*y as usize)
                .map(|k| format!("{k:.0}"))
                .unwrap_or_default()
        };
        mesh.x_desc("α [1/(N·s)]")
            .y_desc("k_e [N/m]")
            .x_label_formatter(&fa)
            .y_label_formatter(&fk)
            .draw()
            .map_err(|e| err(&e))?;
    } else {
        mesh.x_labels(0).y_labels(0).draw().map_err(|e| err(&e))?;
    }
    let scale = results
        .iter()
        .filter_map(|r| r.2)
        .fold(1e-12f64, |m, v| m.max(v.abs()));
    chart
        .draw_series(results.iter().map(|(i, j, re)| {
            let c = match re {
                None => RGBColor(160, 160, 160),
                Some(v) if *v < 0.0 => RGBColor(
                    255 - (200.0 * (-v / scale).min(1.0)) as u8,
                    255 - (120.0 * (-v / scale).min(1.0)) as u8,
                    255,
                ),
                Some(v) => RGBColor(
                    255,
                    255 - (200.0 * (v / scale).min(1.0)) as u8,
                    255 - (200.0 * (v / scale).min(1.0)) as u8,
                ),
            };
            Rectangle::new(
                [(*j as f64, *i as f64), (*j as f64 + 1.0, *i as f64 + 1.0)],
                c.filled(),
            )
        }))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
