//! Issue 21's polishing grid (`docs/stiff_contacts.md`, "The approach"):
//! the bundled `polish_ur5e.toml` with only the table's stiffness (b at
//! ζ = 0.1 for a 3 kg tool), friction and height and the law's α changed,
//! with `[drc.approach]` at its defaults, run over 20 s in delayref's
//! simulator at the default 1 ms step, and held to the bars.
//! Writes `docs/stiff_contacts/polish_grid.md` and `polish_grid.json`,
//! worst cells first; about a minute and a half on 2 cores. Run with
//! `cargo run --release --example polish_grid`; with `-- --without` the
//! same grid without `[drc.approach]` (`polish_grid_without.md|json`).

mod bars;

use std::path::PathBuf;

use rayon::prelude::*;

use bars::{CellFigures, GridCell};

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let approach = !std::env::args().any(|a| a == "--without");
    let name = if approach {
        "polish_grid"
    } else {
        "polish_grid_without"
    };
    let mut rows: Vec<(GridCell, CellFigures)> = bars::grid()
        .into_par_iter()
        .map(|c| {
            let figures = bars::run(&root, &c, approach).unwrap_or_else(|e| panic!("{c:?}: {e}"));
            (c, figures)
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
        bars::markdown(&rows, approach),
    )
    .unwrap();
    let pass = rows.iter().filter(|(_, f)| f.misses().is_empty()).count();
    println!("{pass}/{} cells meet every bar", rows.len());
}
