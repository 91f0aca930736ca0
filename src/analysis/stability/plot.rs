//! The stability report's plots: the deciding real part against α
//! (`stability_real_part.png`) and the root locus (`root_locus.png`).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::StabilityReport;
use crate::plot::{font_available, line_plot, PlotError, Series};

/// Writes both plots of `report` into `dir` (which must exist) and returns
/// their paths.
pub fn write_plots(report: &StabilityReport, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let r = report;
    let real = dir.join("stability_real_part.png");
    let (al, re): (Vec<f64>, Vec<f64>) = r.curve.iter().map(|(a, b)| (a.log10(), *b)).unzip();
    let zero = vec![0.0; al.len()];
    line_plot(
        &real,
        "largest real part of the closed-loop eigenvalues",
        "log10 α [1/(N·s)]",
        "max Re λ [1/s]",
        &[
            Series {
                label: "max Re λ",
                x: &al,
                y: &re,
            },
            Series {
                label: "0",
                x: &al,
                y: &zero,
            },
        ],
    )?;
    let locus = dir.join("root_locus.png");
    root_locus(&locus, &r.locus)?;
    Ok(vec![real, locus])
}

/// The eigenvalues over α, coloured by log α, zoomed on the slow part.
fn root_locus(path: &Path, locus: &[(f64, Vec<(f64, f64)>)]) -> Result<(), PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let text = font_available();
    // Zoom on the slow, deciding part of the spectrum.
    let pts: Vec<(f64, f64, f64)> = locus
        .iter()
        .flat_map(|(a, ev)| {
            ev.iter()
                .filter(|(re, im)| re.hypot(*im) > 1e-6 && re.abs() < 50.0)
                .map(move |(re, im)| (*a, *re, *im))
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (-1.0f64, 0.5f64, -1.0f64, 1.0f64);
    for (_, re, im) in &pts {
        x0 = x0.min(*re);
        x1 = x1.max(*re);
        y0 = y0.min(*im);
        y1 = y1.max(*im);
    }
    let root = BitMapBackend::new(path, (800, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut b = ChartBuilder::on(&root);
    b.margin(15);
    if text {
        b.caption(
            "root locus over α (colour: log α, blue → red)",
            ("sans-serif", 20),
        )
        .x_label_area_size(40)
        .y_label_area_size(60);
    }
    let mut chart = b.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| err(&e))?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("Re λ [1/s]").y_desc("Im λ [1/s]");
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(|e| err(&e))?;
    let (amin, amax) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    chart
        .draw_series(pts.iter().map(|(a, re, im)| {
            let s = if amax > amin {
                (a.ln() - amin.ln()) / (amax.ln() - amin.ln())
            } else {
                0.5
            };
            let c = RGBColor((255.0 * s) as u8, 40, (255.0 * (1.0 - s)) as u8);
            Circle::new((*re, *im), 3, c.filled())
        }))
        .map_err(|e| err(&e))?;
    chart
        .draw_series(LineSeries::new(vec![(0.0, y0), (0.0, y1)], BLACK))
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
