//! The sweep's heat map (`sweep.png`): max Re λ over (α, k_e) on a
//! diverging scale, with swatches for the points without an equilibrium.

use std::path::Path;

use plotters::prelude::*;

use super::{Sweep, SweepOutcome};
use crate::plot::{font_available, PlotError};

/// Blue (stable) to white (0) to red (unstable), for `v / scale` in [−1, 1].
fn diverging(x: f64) -> RGBColor {
    let x = x.clamp(-1.0, 1.0);
    if x < 0.0 {
        RGBColor(255 - (200.0 * -x) as u8, 255 - (120.0 * -x) as u8, 255)
    } else {
        RGBColor(255, 255 - (200.0 * x) as u8, 255 - (200.0 * x) as u8)
    }
}

fn outcome_colour(o: &SweepOutcome, scale: f64) -> RGBColor {
    match o {
        SweepOutcome::Equilibrium(v) => diverging(v / scale),
        SweepOutcome::NotRegulating => RGBColor(250, 225, 120),
        SweepOutcome::NotSettled => RGBColor(150, 150, 150),
        SweepOutcome::Unresolved => RGBColor(60, 60, 60),
    }
}

/// The heat map, with a colour bar for max Re λ and swatches for the
/// points without an equilibrium.
pub fn heat_map(sweep: &Sweep, path: &Path) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let (alphas, ks) = (&sweep.alphas, &sweep.stiffnesses);
    let results: Vec<(usize, usize, SweepOutcome)> = sweep.points().collect();
    let text = font_available();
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
            SweepOutcome::Equilibrium(v) => Some(v.abs()),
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
        (SweepOutcome::NotRegulating, "not regulating"),
        (SweepOutcome::NotSettled, "no equilibrium"),
        (SweepOutcome::Unresolved, "unresolved"),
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
