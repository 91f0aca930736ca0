//! The sampled-loop analysis against delayref's simulation on a grid of
//! the bundled polishing cell (issue 20): `docs/stability/grid.md` and
//! `grid.json`.
//!
//! Every cell is `scenarios/polish_ur5e.toml` with only the table's
//! stiffness `k` (damping `0.5 √k` N·s/m), its friction `μ`, the law's α
//! and the plant's torque latency changed, simulated at a 0.1 ms step
//! with 1 ms control, a 20 Hz rate filter, and issue 21's
//! `[drc.approach]` bounding the first impact but not regulating the
//! force loop (`regulate = false`: after the touch the loop is the law's
//! own, whose α_max the analysis predicts), over 16 s. Issue 20's five
//! table cells are as the issue ran them: without the approach, over 12 s.
//! `--without-approach` runs every cell so (the grid before issue 21,
//! where the first impact on 10⁶–10⁷ N/m starts a hopping cycle beside a
//! stable fixed point): `docs/stability/grid_without_approach.md`. A run is unstable when its chatter exceeds 0.02 or
//! it is out of contact more than 1 % of the time from 0.5 s after the
//! first touch (`analysis::trace`). The analysis is the default of
//! `delayref stability` on the same cell.
//!
//! The cells: `k ∈ {10³ … 10⁷}`, `μ ∈ {0, 0.3, 0.6}`, added latency
//! `∈ {0, 6, 12} ms` (45 bases); for each, two values of α placed about
//! the α_max the analysis predicts for it at α = 0.1, within 1/20–1/5
//! N⁻¹s⁻¹ (5–20 N): one at 0.7–0.9× and one at 1.1–1.4× of it, each as
//! far from it as the range allows, or two in the one band the range
//! reaches, or the range's ends where it reaches neither (`alphas`);
//! never within 10 % of the bound, where a 12 s run cannot show the
//! verdict. And the five cells of issue 20's table. The onset is bisected in
//! simulation on every base whose predicted α_max is in 0.06–0.17, and
//! five are shown.
//!
//! `cargo run --release --example stability_grid [-- --without-approach]`
//! (about 6 minutes on 2 cores each).

use std::fmt::Write as _;
use std::path::Path;

use delayref::analysis::sampled::{self, SampledOptions, SampledReport};
use delayref::cell::Cell;
use delayref::scenario::Scenario;
use rayon::prelude::*;
use serde::Serialize;

#[derive(Clone, Copy, Debug, Serialize)]
struct Spec {
    k: f64,
    mu: f64,
    latency: f64,
    alpha: f64,
    /// Issue 20's table cell, if one.
    table: bool,
    /// Whether `[drc.approach]` (unregulated) bounds the first impact.
    approach: bool,
}

#[derive(Clone, Debug, Serialize)]
struct Row {
    spec: Spec,
    predicted_stable: bool,
    alpha_max: Option<f64>,
    radius: Option<f64>,
    limit_cycle: bool,
    /// The run ends in a cycle although the fixed points are stable.
    coexisting: bool,
    settles: bool,
    chatter: f64,
    out_of_contact: f64,
    agree: bool,
    seconds: f64,
}

fn cell(s: &Spec) -> Cell {
    let mut sc = Scenario::load(Path::new("scenarios/polish_ur5e.toml")).unwrap();
    if s.approach {
        sc.set("drc.approach.regulate", "false").unwrap();
    } else {
        // The scenario as it was for issue 20 (before issue 21's approach).
        sc.unset("drc.approach").unwrap();
    }
    for (k, v) in [
        ("drc.rate_filter", "20".to_string()),
        (
            "sim.duration",
            if s.approach { "16" } else { "12" }.to_string(),
        ),
        ("sim.dt", "0.0001".to_string()),
        ("sim.control_period", "0.001".into()),
        ("environment[0].stiffness", format!("{:e}", s.k)),
        ("environment[0].damping", format!("{}", 0.5 * s.k.sqrt())),
        ("environment[0].friction", format!("{}", s.mu)),
        ("drc.law[0].alpha", format!("{}", s.alpha)),
        ("plant.torque_latency", format!("{}", s.latency)),
    ] {
        sc.set(k, &v).unwrap();
    }
    sc.build().unwrap()
}

fn analyze(s: &Spec) -> Result<SampledReport, sampled::SampledError> {
    sampled::analyze(&cell(s), &SampledOptions::default())
}

fn row(s: Spec) -> Row {
    let t0 = std::time::Instant::now();
    let r = analyze(&s);
    let seconds = t0.elapsed().as_secs_f64();
    match r {
        Ok(r) => {
            let stats = r.run;
            Row {
                spec: s,
                predicted_stable: r.stable,
                alpha_max: r.alpha_max,
                radius: r.decided().spectral_radius,
                limit_cycle: r.points.iter().any(|p| p.operating_point.is_none()),
                coexisting: r.limit_cycle.is_some() && r.stable,
                settles: r.run_settles,
                chatter: stats.map_or(f64::NAN, |x| x.chatter),
                out_of_contact: stats.map_or(f64::NAN, |x| x.out_of_contact),
                agree: r.stable == r.run_settles,
                seconds,
            }
        }
        Err(e) => {
            eprintln!("{s:?}: {e}");
            let (settles, stats) = sampled::simulate_verdict(&cell(&s)).unwrap_or((false, None));
            Row {
                spec: s,
                predicted_stable: false,
                alpha_max: None,
                radius: None,
                limit_cycle: false,
                coexisting: false,
                settles,
                chatter: stats.map_or(f64::NAN, |x| x.chatter),
                out_of_contact: stats.map_or(f64::NAN, |x| x.out_of_contact),
                agree: !settles,
                seconds,
            }
        }
    }
}

/// The simulated onset: the α between a settling and an unsettled run,
/// by bisection (geometric) to 2 %.
fn onset(s: Spec, predicted: f64) -> (f64, f64) {
    let settles =
        |a: f64| sampled::simulate_verdict(&cell(&Spec { alpha: a, ..s })).is_ok_and(|v| v.0);
    let (mut lo, mut hi) = (predicted / 2.0, predicted * 2.0);
    if !settles(lo) || settles(hi) {
        return (f64::NAN, predicted);
    }
    while hi / lo > 1.02 {
        let mid = (lo * hi).sqrt();
        if settles(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    ((lo * hi).sqrt(), predicted)
}

/// The two α of a base whose predicted bound is `am`, within 5–20 N
/// (0.05–0.2): one below the bound at 0.7–0.9× and one above at
/// 1.1–1.4× (each as far from the bound as the range allows), or two on
/// the one side the range reaches; where it reaches neither band, the
/// range's ends. Never within 10 % of the bound, where a 12 s run cannot
/// show the verdict.
fn alphas(am: f64) -> [f64; 2] {
    let (lo, hi) = (0.05, 0.2);
    // The band's part inside the range, if any: [f_min, f_max] × am.
    let band = |f0: f64, f1: f64| {
        let (a0, a1) = ((f0 * am).max(lo), (f1 * am).min(hi));
        (a0 <= a1).then_some((a0, a1))
    };
    match (band(0.7, 0.9), band(1.1, 1.4)) {
        (Some((b0, _)), Some((_, a1))) => [b0, a1],
        (Some((b0, b1)), None) => [b0, b1],
        (None, Some((a0, a1))) => [a0, a1],
        (None, None) => [lo, hi],
    }
}

fn main() {
    let approach = !std::env::args().any(|a| a == "--without-approach");
    let table = [
        (1e5, 0.6, 0.0, 0.2),
        (3e4, 0.3, 0.006, 0.1),
        (1e4, 0.3, 0.012, 0.1),
        (1e6, 0.6, 0.0, 0.2),
        (3e6, 0.6, 0.0, 0.2),
    ];
    let mut bases = Vec::new();
    for k in [1e3, 1e4, 1e5, 1e6, 1e7] {
        for mu in [0.0, 0.3, 0.6] {
            for latency in [0.0, 0.006, 0.012] {
                bases.push(Spec {
                    k,
                    mu,
                    latency,
                    alpha: 0.1,
                    table: false,
                    approach,
                });
            }
        }
    }
    eprintln!("{} bases: predicting α_max at α = 0.1", bases.len());
    let predicted: Vec<Option<f64>> = bases
        .par_iter()
        .map(|s| analyze(s).ok().and_then(|r| r.alpha_max))
        .collect();
    let mut specs: Vec<Spec> = table
        .iter()
        .map(|&(k, mu, latency, alpha)| Spec {
            k,
            mu,
            latency,
            alpha,
            table: true,
            approach: false,
        })
        .collect();
    for (b, a) in bases.iter().zip(&predicted) {
        for alpha in alphas(a.unwrap_or(0.4)) {
            specs.push(Spec { alpha, ..*b });
        }
    }
    eprintln!("{} cells", specs.len());
    let rows: Vec<Row> = specs.par_iter().map(|s| row(*s)).collect();
    // The onset on five cells whose α_max lies in range: every such base
    // is bisected (those whose bracket, settling at half and not at twice
    // the prediction, holds), and five are kept, one per stiffness first.
    let candidates: Vec<(Spec, f64)> = bases
        .iter()
        .zip(&predicted)
        .filter(|(_, a)| a.is_some_and(|a| (0.06..0.17).contains(&a)))
        .map(|(b, a)| (*b, a.unwrap()))
        .collect();
    let found: Vec<(Spec, f64, f64)> = candidates
        .par_iter()
        .map(|(b, a)| {
            let (sim, pred) = onset(*b, *a);
            (*b, sim, pred)
        })
        .filter(|(_, sim, _)| sim.is_finite())
        .collect();
    let mut onsets: Vec<(Spec, f64, f64)> = Vec::new();
    for k in [1e3, 1e4, 1e5, 1e6, 1e7] {
        if let Some(o) = found.iter().find(|o| o.0.k == k) {
            onsets.push(*o);
        }
    }
    for o in &found {
        if onsets.len() >= 5 {
            break;
        }
        let same =
            |x: &(Spec, f64, f64)| x.0.k == o.0.k && x.0.mu == o.0.mu && x.0.latency == o.0.latency;
        if !onsets.iter().any(same) {
            onsets.push(*o);
        }
    }
    eprintln!(
        "{} of {} candidates bracketed",
        found.len(),
        candidates.len()
    );
    write(&rows, &onsets, approach);
}

fn write(rows: &[Row], onsets: &[(Spec, f64, f64)], approach: bool) {
    let n = rows.len();
    let agree = rows.iter().filter(|r| r.agree).count();
    let count = |p: bool, s: bool| {
        rows.iter()
            .filter(|r| r.predicted_stable == p && r.settles == s)
            .count()
    };
    let near = rows
        .iter()
        .filter(|r| {
            r.alpha_max
                .is_some_and(|a| (0.7..=1.4).contains(&(r.spec.alpha / a)))
        })
        .count();
    let mut md = String::new();
    let _ = writeln!(md, "# The sampled-loop analysis against simulation\n");
    let (flag, setup) = if approach {
        ("", "The cells carry `[drc.approach]` with `regulate = false`: the approach bounds the first impact, and after the touch the force loop is the law's own, whose α_max the analysis predicts. Issue 20's five table cells run as the issue ran them, without it (`grid_without_approach.md`: every cell so).")
    } else {
        (" -- --without-approach", "Every cell runs without `[drc.approach]`, as `polish_ur5e.toml` was before issue 21 (`grid.md`: the grid with the approach bounding the first impact).")
    };
    let _ = writeln!(md, "Generated by `cargo run --release --example stability_grid{flag}` (module docs there for the cells and the criterion). {setup}\n");
    let _ = writeln!(md, "**Agreement: {agree} of {n} cells ({:.1} %).** Cells within 0.7–1.4× of their predicted α_max: {near} ({:.0} %). Simulated: {} settle, {} do not.\n", 100.0 * agree as f64 / n as f64, 100.0 * near as f64 / n as f64, count(true, true) + count(false, true), count(true, false) + count(false, false));
    let bounce = rows.iter().filter(|r| !r.agree && r.coexisting).count();
    let _ = writeln!(md, "Of the {} disagreements, {bounce} are cells whose fixed points are stable but whose run ends in a cycle the linearisation cannot see (the report's `limit_cycle` with `stable`: the first impact bouncing on under the force loop); the rest are listed with their figures below.\n", n - agree);
    let _ = writeln!(md, "| | simulation settles | simulation does not |\n| --- | --- | --- |\n| predicted stable | {} | {} |\n| predicted unstable | {} | {} |\n", count(true, true), count(true, false), count(false, true), count(false, false));
    let _ = writeln!(md, "## Onset by bisection in simulation\n\nEvery base whose predicted α_max lies in 0.06–0.17 is bisected in simulation to 2 % where its bracket holds (it settles at half the prediction and not at twice); five are shown, one per stiffness first.\n\n| k (N/m) | μ | latency (ms) | predicted α_max | simulated onset | ratio |\n| --- | --- | --- | --- | --- | --- |");
    for (s, sim, pred) in onsets {
        let _ = writeln!(
            md,
            "| {:.0e} | {} | {:.0} | {:.4} | {:.4} | {:.3} |",
            s.k,
            s.mu,
            s.latency * 1e3,
            pred,
            sim,
            sim / pred
        );
    }
    let _ = writeln!(md, "\n## Cells\n\n| k (N/m) | μ | latency (ms) | α | 1/α (N) | α_max | α/α_max | predicted | simulated | chatter | off (%) | agree |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in rows {
        let s = &r.spec;
        let _ = writeln!(
            md,
            "| {:.0e}{} | {} | {:.0} | {:.4} | {:.1} | {} | {} | {} | {} | {:.4} | {:.2} | {} |",
            s.k,
            if s.table { " (table)" } else { "" },
            s.mu,
            s.latency * 1e3,
            s.alpha,
            1.0 / s.alpha,
            r.alpha_max.map_or("—".into(), |a| format!("{a:.4}")),
            r.alpha_max
                .map_or("—".into(), |a| format!("{:.2}", s.alpha / a)),
            if r.predicted_stable && r.coexisting {
                "stable (run: cycle)"
            } else if r.predicted_stable {
                "stable"
            } else if r.limit_cycle {
                "no fixed point"
            } else {
                "unstable"
            },
            if r.settles { "settles" } else { "does not" },
            r.chatter,
            100.0 * r.out_of_contact,
            if r.agree { "yes" } else { "**no**" }
        );
    }
    let stem = if approach {
        "docs/stability/grid"
    } else {
        "docs/stability/grid_without_approach"
    };
    std::fs::write(format!("{stem}.md"), md).unwrap();
    let json = serde_json::json!({ "rows": rows, "onsets": onsets.iter().map(|(s, sim, pred)| serde_json::json!({"spec": s, "simulated": sim, "predicted": pred})).collect::<Vec<_>>() });
    std::fs::write(
        format!("{stem}.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    eprintln!("agreement {agree}/{n}");
}
