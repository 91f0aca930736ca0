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
use crate::analysis::stability::{self, StabilityError};
use crate::cell::Cell;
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
    /// Override a field by its dotted path (repeatable), as for `run`.
    #[arg(long, value_name = "PATH=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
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

/// What one grid point found.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Outcome {
    /// A DRC equilibrium and the largest deciding real part there, 1/s.
    Equilibrium(f64),
    /// The run settles with `Σ c(F) < 1`: the force is set by the path
    /// (its press depth or its end), not by the law, so there is no DRC
    /// equilibrium to analyse.
    NotRegulating,
    /// No equilibrium, confirmed by the settling run not settling.
    NotSettled,
    /// No equilibrium found, although the run settles (the analysis failed).
    Unresolved,
}

impl Outcome {
    fn label(&self) -> String {
        match self {
            Outcome::Equilibrium(re) => (*re < 0.0).to_string(),
            Outcome::NotRegulating => "not_regulating".into(),
            Outcome::NotSettled => "no_equilibrium".into(),
            Outcome::Unresolved => "unresolved".into(),
        }
    }
}

/// The settling criterion, as printed with the results.
pub(crate) const SETTLE_CRITERION: &str = "no_equilibrium = Newton finds no equilibrium and the settling run (continuous control) does not settle: over the last 20 % of its duration the first law's contact leaves the surface, or its normal force moves by more than 2 % of the law's equilibrium force, or the run diverges";

/// One grid point: α scaled by `scale` on `cell`, by Newton from `guess`
/// when there is one, else (or when Newton fails) from a settling run,
/// which also judges a point without an equilibrium.
fn point(
    cell: &Cell,
    scale: f64,
    guess: Option<&stability::Equilibrium>,
) -> (Outcome, Option<stability::Equilibrium>) {
    if let Some(g) = guess {
        if let Ok((re, _, eq)) = stability::continue_from(cell, scale, g) {
            return (Outcome::Equilibrium(re), Some(eq));
        }
    }
    let mut scaled = cell.clone();
    if scaled.scale_alphas(scale).is_err() {
        return (Outcome::Unresolved, None);
    }
    let (r, verdict) = stability::settle_judged(&scaled, None);
    let r = r.and_then(|(mut c, eq)| {
        let (_, ev) = stability::linearize_at(&mut c, &eq)?;
        Ok((stability::deciding_real_part(&ev), eq))
    });
    match r {
        Ok((re, eq)) => (Outcome::Equilibrium(re), Some(eq)),
        Err(StabilityError::NotRegulating { .. }) => (Outcome::NotRegulating, None),
        Err(_) if verdict.settled => (Outcome::Unresolved, None),
        Err(_) => (Outcome::NotSettled, None),
    }
}

/// A row's points, going both ways along α from the anchor column `j0`,
/// whose outcome is given, each continuing from its neighbour's equilibrium.
fn row(
    cell: &Cell,
    alphas: &[f64],
    alpha0: f64,
    j0: usize,
    anchor: (Outcome, Option<stability::Equilibrium>),
    tick: &(dyn Fn() + Sync),
) -> Vec<Outcome> {
    let mut out = vec![Outcome::Unresolved; alphas.len()];
    out[j0] = anchor.0;
    let mut walk = |range: &mut dyn Iterator<Item = usize>| {
        let mut guess = anchor.1.clone();
        let mut previous = anchor.0;
        for j in range {
            // Past a point that does not regulate, the next one along is
            // settled directly: Newton from the last equilibrium, two or
            // more steps back, would only spend its iterations first.
            let from = (previous != Outcome::NotRegulating)
                .then_some(())
                .and(guess.as_ref());
            let (o, eq) = point(cell, alphas[j] / alpha0, from);
            if eq.is_some() {
                guess = eq;
            }
            previous = o;
            out[j] = o;
            tick();
        }
    };
    walk(&mut (j0 + 1..alphas.len()));
    walk(&mut (0..j0).rev());
    out
}

pub(super) fn run(args: &SweepArgs, out: &mut dyn Write) -> Result<(), CliError> {
    let mut scenario = Scenario::load(&args.scenario)?;
    super::apply_sets(&mut scenario, &args.set)?;
    let base = scenario.build()?.with_continuous_control();
    let alpha0 = stability::first_alpha(&base)?;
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
        Some(v) => {
            if objects.is_empty() {
                return Err(CliError::Usage(
                    "--stiffness: the scenario has no environment object".into(),
                ));
            }
            grid(v, "stiffness")?
        }
        None => vec![base
            .simulator()
            .contacts()
            .objects()
            .iter()
            .find(|o| o.name == object)
            .map(|o| o.stiffness)
            .unwrap_or(f64::NAN)],
    };
    let row_cells: Vec<Cell> = stiffnesses
        .iter()
        .map(|k| {
            let mut c = base.clone();
            if args.stiffness.is_some() {
                c.set_stiffness(&object, *k)?;
            }
            Ok(c)
        })
        .collect::<Result<_, CliError>>()?;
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
    let tick = || bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    // The anchor column is the grid α nearest the configured one (where the
    // cell is known to work). Down it, in order of stiffness, each
    // equilibrium continues from the previous one: one settling run in all
    // while Newton keeps up.
    let j0 = (0..alphas.len())
        .min_by(|a, b| {
            let d = |j: &usize| (alphas[*j] / alpha0).ln().abs();
            d(a).total_cmp(&d(b))
        })
        .unwrap_or(0);
    let mut anchors = Vec::with_capacity(row_cells.len());
    let mut guess: Option<stability::Equilibrium> = None;
    for cell in &row_cells {
        let (o, eq) = point(cell, alphas[j0] / alpha0, guess.as_ref());
        if eq.is_some() {
            guess = eq.clone();
        }
        anchors.push((o, eq));
        tick();
    }
    // Then each row in parallel along α both ways from its anchor (Newton
    // stays on the contact branch even where the loop is unstable and a
    // simulation would lose contact).
    let rows: Vec<Vec<Outcome>> = row_cells
        .into_par_iter()
        .zip(anchors.into_par_iter())
        .map(|(cell, anchor)| row(&cell, &alphas, alpha0, j0, anchor, &tick))
        .collect();
    bar.finish_and_clear();
    let results: Vec<(usize, usize, Outcome)> = rows
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.iter().enumerate().map(move |(j, o)| (i, j, *o)))
        .collect();
    std::fs::create_dir_all(&args.out)?;
    let csv_path = args.out.join("sweep.csv");
    let csv_err = |e: csv::Error| CliError::Usage(format!("{}: {e}", csv_path.display()));
    let mut w = csv::Writer::from_path(&csv_path).map_err(csv_err)?;
    w.write_record(["alpha", "stiffness", "max_real_part", "stable"])
        .map_err(csv_err)?;
    for (i, j, o) in &results {
        let re = match o {
            Outcome::Equilibrium(r) => format!("{r:.9e}"),
            _ => String::new(),
        };
        w.write_record([
            format!("{}", alphas[*j]),
            format!("{}", stiffnesses[*i]),
            re,
            o.label(),
        ])
        .map_err(csv_err)?;
    }
    w.flush()?;
    let png = args.out.join("sweep.png");
    heat_map(&png, &alphas, &stiffnesses, &results).map_err(CliError::Usage)?;
    let count = |f: &dyn Fn(&Outcome) -> bool| results.iter().filter(|r| f(&r.2)).count();
    writeln!(
        out,
        "{} points: {} stable, {} unstable, {} not_regulating, {} no_equilibrium, {} unresolved; wrote {} and {}",
        results.len(),
        count(&|o| matches!(o, Outcome::Equilibrium(r) if *r < 0.0)),
        count(&|o| matches!(o, Outcome::Equilibrium(r) if *r >= 0.0)),
        count(&|o| *o == Outcome::NotRegulating),
        count(&|o| *o == Outcome::NotSettled),
        count(&|o| *o == Outcome::Unresolved),
        csv_path.display(),
        png.display()
    )?;
    writeln!(out, "criteria: stable = largest non-neutral Re λ < 0 at the equilibrium; not_regulating = the settled state has Σc(F) < 1, so the path, not α, sets the force; {SETTLE_CRITERION}")?;
    Ok(())
}

/// Blue (stable) to white (0) to red (unstable), for `v / scale` in [−1, 1].
fn diverging(x: f64) -> RGBColor {
    let x = x.clamp(-1.0, 1.0);
    if x < 0.0 {
        RGBColor(255 - (200.0 * -x) as u8, 255 - (120.0 * -x) as u8, 255)
    } else {
        RGBColor(255, 255 - (200.0 * x) as u8, 255 - (200.0 * x) as u8)
    }
}

fn outcome_colour(o: &Outcome, scale: f64) -> RGBColor {
    match o {
        Outcome::Equilibrium(v) => diverging(v / scale),
        Outcome::NotRegulating => RGBColor(250, 225, 120),
        Outcome::NotSettled => RGBColor(150, 150, 150),
        Outcome::Unresolved => RGBColor(60, 60, 60),
    }
}

/// The heat map, with a colour bar for max Re λ and swatches for the
/// points without an equilibrium.
fn heat_map(
    path: &std::path::Path,
    alphas: &[f64],
    ks: &[f64],
    results: &[(usize, usize, Outcome)],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("cannot draw {}: {e}", path.display());
    let text = crate::plot::font_available();
    let root = BitMapBackend::new(path, (960, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (main, side) = root.split_horizontally(790);
    let mut b = ChartBuilder::on(&main);
    b.margin(15);
    if text {
        b.caption("max Re λ over (α, k_e)", ("sans-serif", 20))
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
        .filter_map(|r| match r.2 {
            Outcome::Equilibrium(v) => Some(v.abs()),
            _ => None,
        })
        .fold(1e-12f64, f64::max);
    chart
        .draw_series(results.iter().map(|(i, j, o)| {
            Rectangle::new(
                [(*j as f64, *i as f64), (*j as f64 + 1.0, *i as f64 + 1.0)],
                outcome_colour(o, scale).filled(),
            )
        }))
        .map_err(|e| err(&e))?;
    colour_bar(&side, scale, text).map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The colour bar (max Re λ from −scale to +scale, 1/s) and the swatches.
fn colour_bar(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    scale: f64,
    text: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let (top, bottom) = area.split_vertically(400);
    let mut b = ChartBuilder::on(&top);
    b.margin_top(45).margin_bottom(10).margin_right(10);
    if text {
        b.y_label_area_size(70);
    }
    let mut bar = b.build_cartesian_2d(0.0..1.0, -scale..scale)?;
    let mut mesh = bar.configure_mesh();
    mesh.disable_mesh().x_labels(0);
    if text {
        mesh.y_desc("max Re λ [1/s]")
            .y_label_formatter(&|v: &f64| format!("{v:.2e}"));
    } else {
        mesh.y_labels(0);
    }
    mesh.draw()?;
    let n = 100;
    bar.draw_series((0..n).map(|k| {
        let lo = -scale + 2.0 * scale * k as f64 / n as f64;
        let hi = lo + 2.0 * scale / n as f64;
        Rectangle::new(
            [(0.0, lo), (1.0, hi)],
            diverging((lo + hi) / (2.0 * scale)).filled(),
        )
    }))?;
    let swatches = [
        (Outcome::NotRegulating, "not regulating"),
        (Outcome::NotSettled, "no equilibrium"),
        (Outcome::Unresolved, "unresolved"),
    ];
    for (k, (o, label)) in swatches.iter().enumerate() {
        let y = 20 + 40 * k as i32;
        bottom.draw(&Rectangle::new(
            [(10, y), (30, y + 20)],
            outcome_colour(o, 1.0).filled(),
        ))?;
        if text {
            bottom.draw(&Text::new(*label, (36, y + 3), ("sans-serif", 14)))?;
        }
    }
    Ok(())
}
