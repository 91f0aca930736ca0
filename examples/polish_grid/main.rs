//! Issue 21's polishing grid (`docs/stiff_contacts.md`, "The approach"):
//! the bundled `polish_ur5e.toml` with only the table's stiffness (b at
//! ζ = 0.1 for a 3 kg tool), friction and height and the law's α changed,
//! as committed (with its `[drc.approach]` and `rate_filter = "auto"`),
//! run over its 16 s in delayref's simulator at the default 1 ms step, and
//! held to the bars.
//! Writes `docs/stiff_contacts/polish_grid.md` and `polish_grid.json`,
//! worst cells first; about a minute and a half on 2 cores. Run with
//! `cargo run --release --example polish_grid`; with `-- --without` the
//! same grid with the scenario as it was before issue 21 (no
//! `[drc.approach]`, the 20 Hz rate filter: `polish_grid_without.md|json`);
//! with `-- --stability` the sampled-loop analysis of every cell, and of
//! cells changed on purpose (`polish_grid_stability.md|json`, about two
//! minutes); with `-- --stiction` the grid as committed on a table whose
//! friction sticks (`static_friction` = μ, `contact::stiction`:
//! `polish_grid_stiction.md|json`), the question MuJoCo's misses on stiff
//! frictional tables raise; with `-- --elastic` issue 31's grid on
//! `polish_ur5e_elastic.toml` (elastic joints), each cell with the
//! sampled-loop analysis's verdict (`polish_grid_elastic.md|json`); with
//! `-- --elastic-bare` the same on bare drives, without their joint-torque
//! loops (`polish_grid_elastic_bare.md|json`); with
//! `-- --servo` the position-streaming cells of issue 31 and a latency
//! sweep (`polish_grid_servo.md|json`); with `-- --servo-elastic` the
//! position-streaming cells on the elastic joints, with and without the
//! drives' torque loops (`polish_grid_servo_elastic.md|json`).

mod bars;

use std::path::PathBuf;

use rayon::prelude::*;

use bars::{CellFigures, GridCell};

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if std::env::args().any(|a| a == "--stability") {
        return stability(&root);
    }
    if std::env::args().any(|a| a == "--elastic") {
        return elastic(&root, false);
    }
    if std::env::args().any(|a| a == "--elastic-bare") {
        return elastic(&root, true);
    }
    if std::env::args().any(|a| a == "--servo") {
        return servo(&root);
    }
    if std::env::args().any(|a| a == "--servo-elastic") {
        return servo_elastic(&root);
    }
    let approach = !std::env::args().any(|a| a == "--without");
    let stiction = std::env::args().any(|a| a == "--stiction");
    let name = match (approach, stiction) {
        (_, true) => "polish_grid_stiction",
        (true, false) => "polish_grid",
        (false, false) => "polish_grid_without",
    };
    let mut rows: Vec<(GridCell, CellFigures)> = bars::grid()
        .into_par_iter()
        .map(|c| {
            let figures = if stiction {
                bars::run_sticking(&root, &c)
            } else {
                bars::run(&root, &c, approach)
            };
            (c, figures.unwrap_or_else(|e| panic!("{c:?}: {e}")))
        })
        .collect();
    rows.sort_by(|a, b| b.1.worst().total_cmp(&a.1.worst()));
    let out = root.join("docs/stiff_contacts");
    std::fs::create_dir_all(&out).unwrap();
    let json: Vec<_> = rows
        .iter()
        .map(|(c, f)| serde_json::json!({ "cell": c, "figures": f, "misses": f.misses() }))
        .collect();
    std::fs::write(
        out.join(format!("{name}.json")),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    std::fs::write(
        out.join(format!("{name}.md")),
        bars::markdown(&rows, approach, stiction),
    )
    .unwrap();
    let pass = rows.iter().filter(|(_, f)| f.misses().is_empty()).count();
    println!("{pass}/{} cells meet every bar", rows.len());
    if approach && !stiction {
        other_cells(&root, &out);
    }
}

/// The curved parts at 10⁶ N/m (`other_cells.md|json`).
fn other_cells(root: &std::path::Path, out: &std::path::Path) {
    let rows: Vec<(bars::OtherCell, CellFigures)> = bars::other_cells()
        .into_par_iter()
        .map(|c| {
            let f = bars::run_other(root, &c).unwrap_or_else(|e| panic!("{c:?}: {e}"));
            (c, f)
        })
        .collect();
    let json: Vec<_> = rows
        .iter()
        .map(|(c, f)| serde_json::json!({ "cell": c, "figures": f, "misses": f.misses() }))
        .collect();
    let pegs: Vec<bars::PegFigures> = [2e4, 1e5, 1e6, 3e6]
        .into_par_iter()
        .map(|k| bars::run_peg(root, k).unwrap_or_else(|e| panic!("peg at {k}: {e}")))
        .collect();
    let json = serde_json::json!({ "cells": json, "pegs": pegs });
    std::fs::write(
        out.join("other_cells.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    std::fs::write(
        out.join("other_cells.md"),
        bars::other_markdown(&rows, &pegs),
    )
    .unwrap();
    let pass = rows.iter().filter(|(_, f)| f.misses().is_empty()).count();
    println!("other cells: {pass}/{} meet every bar", rows.len());
    for p in &pegs {
        println!("peg at {:.0e}: {p:?}", p.k);
    }
}

/// `delayref stability` (the sampled loop) on every cell, and on the cells
/// of [`bars::PURPOSE`] with their runs' figures.
fn stability(root: &std::path::Path) {
    let cells: Vec<(GridCell, bars::Predicted)> = bars::grid()
        .into_par_iter()
        .map(|c| {
            let p = bars::predict(&bars::scenario(root, &c, true))
                .unwrap_or_else(|e| panic!("{c:?}: {e}"));
            (c, p)
        })
        .collect();
    let purpose: Vec<(&str, bars::Predicted, CellFigures)> = (0..bars::PURPOSE.len())
        .into_par_iter()
        .map(|i| {
            let s = bars::purpose_scenario(root, i);
            let p = bars::predict(&s).unwrap_or_else(|e| panic!("{i}: {e}"));
            let alpha = s
                .get("drc.law[0].alpha")
                .and_then(|v| v.as_float())
                .unwrap();
            let f = bars::measure(s, "table", alpha).unwrap_or_else(|e| panic!("{i}: {e}"));
            (bars::PURPOSE[i].0, p, f)
        })
        .collect();
    let json = serde_json::json!({
        "cells": cells.iter().map(|(c, p)| serde_json::json!({"cell": c, "predicted": p})).collect::<Vec<_>>(),
        "purpose": purpose.iter().map(|(n, p, f)| serde_json::json!({"change": n, "predicted": p, "figures": f, "misses": f.misses()})).collect::<Vec<_>>(),
    });
    let out = root.join("docs/stiff_contacts");
    std::fs::write(
        out.join("polish_grid_stability.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    let stable = cells.iter().filter(|(_, p)| p.stable).count();
    let mut rows = cells.clone();
    rows.sort_by(|a, b| {
        let m = |p: &bars::Predicted| p.margin.unwrap_or(f64::INFINITY);
        m(&a.1).total_cmp(&m(&b.1))
    });
    let mut md = format!(
        "# `delayref stability` on the polishing grid (issue 21)\n\n\
         Written by `cargo run --release --example polish_grid -- --stability`: the sampled-loop \
         analysis (`delayref stability`'s default) of every cell of `polish_grid.md`, and of cells \
         changed on purpose. **{stable}/{n} cells are predicted stable**, smallest margins first \
         (margin: α_max over α, with the approach's plan fixed).\n\n\
         ## Changed on purpose (10⁶ N/m, μ = 0.6, 1/α = 5 N)\n\n\
         | change | predicted | margin | the run: out of contact | later peak | chatter | misses |\n\
         | --- | --- | --- | --- | --- | --- | --- |\n",
        n = cells.len()
    );
    for (name, p, f) in &purpose {
        md += &format!(
            "| {name} | {} | {} | {:.2} % | {:.2} | {:.4} | {} |\n",
            if p.stable { "stable" } else { "unstable" },
            p.margin.map_or("none".into(), |m| format!("{m:.3}")),
            f.out_of_contact * 100.0,
            f.late_peak,
            f.chatter,
            f.misses().join(", ")
        );
    }
    md += "\n## Every cell\n\n| k (N/m) | μ | 1/α (N) | table (mm) | predicted | margin | largest abs(z) |\n| --- | --- | --- | --- | --- | --- | --- |\n";
    for (c, p) in &rows {
        md += &format!(
            "| {:.0e} | {} | {} | {:+.0} | {} | {} | {} |\n",
            c.k,
            c.mu,
            c.force,
            c.shift * 1e3,
            if p.stable { "stable" } else { "unstable" },
            p.margin.map_or("none".into(), |m| format!("{m:.3}")),
            p.radius.map_or("–".into(), |r| format!("{r:.6}"))
        );
    }
    std::fs::write(out.join("polish_grid_stability.md"), md).unwrap();
    println!("{stable}/{} cells predicted stable", cells.len());
}

/// Issue 31's grid on the UR5e with elastic joints, each cell run and
/// analysed (`polish_grid_elastic.md|json`; with `bare` drives,
/// `polish_grid_elastic_bare.md|json`).
fn elastic(root: &std::path::Path, bare: bool) {
    let mut rows: Vec<_> = bars::elastic_grid()
        .into_par_iter()
        .map(|c| {
            let f = bars::run_elastic(root, &c, bare).unwrap_or_else(|e| panic!("{c:?}: {e}"));
            let p = bars::predict(&bars::elastic_scenario(root, &c, bare));
            (c, f, p)
        })
        .collect();
    rows.sort_by(|a, b| b.1.worst().total_cmp(&a.1.worst()));
    let out = root.join("docs/stiff_contacts");
    let name = if bare {
        "polish_grid_elastic_bare"
    } else {
        "polish_grid_elastic"
    };
    let json: Vec<_> = rows
        .iter()
        .map(|(c, f, p)| {
            serde_json::json!({
                "cell": c,
                "figures": f,
                "misses": f.misses(),
                "predicted": p.as_ref().ok(),
                "analysis_error": p.as_ref().err(),
            })
        })
        .collect();
    std::fs::write(
        out.join(format!("{name}.json")),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    let pass = rows
        .iter()
        .filter(|(_, f, _)| f.misses().is_empty())
        .count();
    let (flag, drives) = if bare {
        (
            "--elastic-bare",
            "on **bare drives**: each joint's `torque_gain` and `torque_damping` set to 0, so the \
             motor gets the commanded torque as it is, and `drc.approach.force_loop_rate` at 4.5 \
             s⁻¹, half the default, which bare drives need",
        )
    } else {
        (
            "--elastic",
            "as committed: each drive closes its loop on the joint's torque, and the force loop \
             runs at the approach's default rate",
        )
    };
    let mut md = format!(
        "# The polishing grid on elastic joints (issue 31)\n\n\
         Written by `cargo run --release --example polish_grid -- {flag}`: \
         `polish_ur5e_elastic.toml` (the UR5e with the catalogue joint springs and motor \
         inertias of `robots/README.md`, which the controller does not know) {drives}; with the \
         table's stiffness, damping (ζ = 0.1 for 3 kg), friction and the law's α changed, the \
         table where planned, its 16 s at its 50 µs step and 1 kHz control. Forces are over 1/α; \
         the bars are `polish_grid.md`'s. The last columns are the sampled-loop analysis of the \
         same cell (`delayref stability`). **{pass}/{n} cells meet every bar.**\n\n\
         | k (N/m) | μ | 1/α (N) | passes | last half | out | touch peak | later peak | chatter | completion | misses | predicted | radius |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        n = rows.len()
    );
    for (c, f, p) in &rows {
        let (verdict, radius) = verdict(p);
        md += &format!(
            "| {:.0e} | {} | {} | {} | {verdict} | {radius} |\n",
            c.k,
            c.mu,
            c.force,
            f.columns()
        );
    }
    std::fs::write(out.join(format!("{name}.md")), md).unwrap();
    println!("{pass}/{} cells meet every bar", rows.len());
}

/// Issue 31's position-streaming cells, and the 500 Hz servo's latency
/// swept on the stiffest table until a bar fails (`polish_grid_servo.md|json`).
fn servo(root: &std::path::Path) {
    let rows: Vec<_> = bars::servo_grid()
        .into_par_iter()
        .map(|c| {
            let f = bars::run_servo(root, &c).unwrap_or_else(|e| panic!("{c:?}: {e}"));
            (c, f)
        })
        .collect();
    let sweep: Vec<_> = [
        0.002, 0.008, 0.016, 0.032, 0.064, 0.096, 0.128, 0.192, 0.256, 0.384,
    ]
    .into_par_iter()
    .map(|latency| {
        let c = bars::ServoCell {
            k: 1e6,
            rate: 500.0,
            latency,
        };
        let p = bars::predict(&bars::servo_scenario(root, &c));
        (c, bars::run_servo(root, &c), p)
    })
    .collect();
    let out = root.join("docs/stiff_contacts");
    let json = serde_json::json!({
        "cells": rows.iter().map(|(c, f)| serde_json::json!({"cell": c, "figures": f, "misses": f.misses()})).collect::<Vec<_>>(),
        "sweep": sweep.iter().map(|(c, f, p)| match f {
            Ok(f) => serde_json::json!({"cell": c, "figures": f, "misses": f.misses(), "predicted": p.as_ref().ok(), "analysis_error": p.as_ref().err()}),
            Err(e) => serde_json::json!({"cell": c, "error": e}),
        }).collect::<Vec<_>>(),
    });
    std::fs::write(
        out.join("polish_grid_servo.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    let pass = rows.iter().filter(|(_, f)| f.misses().is_empty()).count();
    let mut md = format!(
        "# Position-streaming cells on stiff tables (issue 31)\n\n\
         Written by `cargo run --release --example polish_grid -- --servo`: `polish_ur5e_servo.toml` \
         as committed (issue 21's `[drc.approach]`) with the table's stiffness and \
         damping (ζ = 0.1 for 3 kg) and the servo's rate and latency changed; μ = 0.3, 1/α = 10 N, \
         its 12 s. The bars are `polish_grid.md`'s. **{pass}/{n} cells meet every bar.**\n\n\
         | k (N/m) | servo | passes | last half | out | touch peak | later peak | chatter | completion | misses |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        n = rows.len()
    );
    for (c, f) in &rows {
        md += &format!(
            "| {:.0e} | {} Hz, {} ms | {} |\n",
            c.k,
            c.rate,
            c.latency * 1e3,
            f.columns()
        );
    }
    md += "\n## The 500 Hz servo's latency on 10⁶ N/m\n\n\
           The last columns are the sampled-loop analysis of the same cell.\n\n\
           | latency (ms) | passes | last half | out | touch peak | later peak | chatter | completion | misses | predicted | radius |\n\
           | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (c, f, p) in &sweep {
        let (verdict, radius) = verdict(p);
        match f {
            Ok(f) => {
                md += &format!(
                    "| {} | {} | {verdict} | {radius} |\n",
                    c.latency * 1e3,
                    f.columns()
                )
            }
            Err(e) => md += &format!("| {} | {e} |\n", c.latency * 1e3),
        }
    }
    std::fs::write(out.join("polish_grid_servo.md"), md).unwrap();
    println!("{pass}/{} cells meet every bar", rows.len());
}

/// The analysis's verdict and spectral radius as table cells.
/// The position-streaming cells on elastic joints, the drives with and
/// without their torque loops, the stiffest table's cells analysed
/// (`polish_grid_servo_elastic.md|json`).
fn servo_elastic(root: &std::path::Path) {
    let cells: Vec<(bars::ServoCell, bool)> = bars::servo_grid()
        .into_iter()
        .flat_map(|c| [(c, false), (c, true)])
        .collect();
    let rows: Vec<_> = cells
        .into_par_iter()
        .map(|(c, bare)| {
            let f =
                bars::run_servo_elastic(root, &c, bare).unwrap_or_else(|e| panic!("{c:?}: {e}"));
            let p = (c.k == 1e6 && c.rate == 500.0)
                .then(|| bars::predict(&bars::servo_elastic_scenario(root, &c, bare)));
            (c, bare, f, p)
        })
        .collect();
    let out = root.join("docs/stiff_contacts");
    let json: Vec<_> = rows
        .iter()
        .map(|(c, bare, f, p)| {
            serde_json::json!({
                "cell": c,
                "bare": bare,
                "figures": f,
                "misses": f.misses(),
                "predicted": p.as_ref().and_then(|p| p.as_ref().ok()),
                "analysis_error": p.as_ref().and_then(|p| p.as_ref().err()),
            })
        })
        .collect();
    std::fs::write(
        out.join("polish_grid_servo_elastic.json"),
        serde_json::to_string_pretty(&json).unwrap(),
    )
    .unwrap();
    let pass = |b: bool| {
        rows.iter()
            .filter(|(_, bare, f, _)| *bare == b && f.misses().is_empty())
            .count()
    };
    let mut md = format!(
        "# Position-streaming cells on elastic joints (issue 31)\n\n\
         Written by `cargo run --release --example polish_grid -- --servo-elastic`: the cells of \
         `polish_grid_servo.md` (`polish_ur5e_servo.toml` as committed, the table's stiffness and \
         damping and the servo's rate and latency changed; μ = 0.3, 1/α = 10 N, its 12 s) on the \
         UR5e with `polish_ur5e_elastic.toml`'s joint springs and its 50 µs step: the drives with \
         their joint-torque loops, and bare. The servo's torque is the motors'. The bars are \
         `polish_grid.md`'s; the 500 Hz cells on 10⁶ N/m get the sampled-loop analysis. \
         **With the drives' loops {} of 6 cells meet every bar; with bare drives {} of 6.**\n\n\
         | k (N/m) | servo | drives | passes | last half | out | touch peak | later peak | chatter | completion | misses | predicted | radius |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        pass(false),
        pass(true)
    );
    for (c, bare, f, p) in &rows {
        let (verdict, radius) = p.as_ref().map_or((String::new(), String::new()), verdict);
        md += &format!(
            "| {:.0e} | {} Hz, {} ms | {} | {} | {verdict} | {radius} |\n",
            c.k,
            c.rate,
            c.latency * 1e3,
            if *bare { "bare" } else { "torque loops" },
            f.columns()
        );
    }
    std::fs::write(out.join("polish_grid_servo_elastic.md"), md).unwrap();
    println!("loops {}/6, bare {}/6", pass(false), pass(true));
}

fn verdict(p: &Result<bars::Predicted, String>) -> (String, String) {
    match p {
        Ok(p) => (
            if p.stable { "stable" } else { "unstable" }.to_string(),
            p.radius.map_or("–".into(), |r| format!("{r:.4}")),
        ),
        Err(e) => (format!("no verdict: {e}"), "–".into()),
    }
}
