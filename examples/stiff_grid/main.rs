//! The stiff-contact grid of issue 19 (`docs/stiff_contacts.md`): every
//! cell of [`cells::grid`] over the whole 12 s polishing run at the default
//! 1 ms step, against the explicit scheme at 10 µs, and the cells whose
//! 10 µs reference is not converged against one at 1 µs. Writes
//! `docs/stiff_contacts/grid.md` and `grid.json`; about 3 minutes on 2
//! cores. Run with `cargo run --release --example stiff_grid`.

mod cells;

use std::path::PathBuf;

use delayref::analysis::trace::{Bars, TraceComparison};
use rayon::prelude::*;

use cells::{GridCell, Trace};

/// One row of the report.
#[derive(serde::Serialize)]
struct Row {
    k: f64,
    zeta: f64,
    mu: f64,
    damping: f64,
    comparison: TraceComparison,
    misses: Vec<delayref::analysis::trace::Miss>,
    numerics: Option<delayref::cell::NumericsSummary>,
    /// The same against a 1 µs reference, where the 10 µs one is not
    /// converged.
    fine: Option<TraceComparison>,
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let m = cells::effective_mass(&root);
    let duration = 12.0;
    println!("effective mass along the normal at the first touch: {m:.4} kg");
    let runs: Vec<(GridCell, Trace, Trace)> = cells::grid()
        .into_par_iter()
        .map(|c| {
            let run = cells::run(&root, c, m, duration, None);
            let reference = cells::run(&root, c, m, duration, Some(1e-5));
            (c, run, reference)
        })
        .collect();
    let bars = Bars::default();
    let rows: Vec<Row> = runs
        .par_iter()
        .map(|(c, run, reference)| {
            let comparison = cells::compare(run, reference);
            let misses = comparison.misses(&bars);
            // A reference that does not settle is checked for convergence
            // against one at 2 µs; where the two differ by more than the
            // bars, the run is compared with a 1 µs reference as well.
            let fine = (!comparison.reference.settles()).then(|| {
                let finer = cells::run(&root, *c, m, duration, Some(2e-6));
                let converged = cells::compare(&finer, reference).misses(&bars).is_empty();
                (!converged).then(|| {
                    let finest = cells::run(&root, *c, m, duration, Some(1e-6));
                    cells::compare(run, &finest)
                })
            });
            Row {
                k: c.k,
                zeta: c.zeta,
                mu: c.mu,
                damping: 2.0 * c.zeta * (c.k * m).sqrt(),
                comparison,
                misses,
                numerics: run.summary.numerics.clone(),
                fine: fine.flatten(),
            }
        })
        .collect();
    let dir = root.join("docs/stiff_contacts");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("grid.json"),
        serde_json::to_string_pretty(&rows).unwrap(),
    )
    .unwrap();
    let text = report(&rows, m, &bars);
    std::fs::write(dir.join("grid.md"), &text).unwrap();
    print!("{text}");
}

fn report(rows: &[Row], m: f64, bars: &Bars) -> String {
    let mut s = format!(
        "# The stiff-contact grid (issue 19)\n\n\
         Written by `cargo run --release --example stiff_grid`. The bundled \
         `polish_ur5e.toml` (1/α = 10 N, 12 s) with the table's stiffness `k`, damping \
         `b = 2ζ√(k m)` (m = {m:.4} kg, the effective mass along the normal at the first \
         touch) and friction μ changed; the run at the default 1 ms step against the \
         explicit scheme at 10 µs (control at 1 kHz in both). Bars (`analysis::trace::Bars`): \
         where the reference settles, RMS ≤ {:.0} % of 1/α from 20 ms after the later \
         persistent touch, peak within {}×, mean within {:.0} %; where it does not, \
         mean, chatter and time out of contact within {:.0} %. `fine`: against a 1 µs \
         reference, for the cells whose 10 µs reference differs from a 2 µs one.\n\n\
         | k (N/m) | ζ | μ | ref settles | RMS | peak ratio | mean Δ | chatter run / ref | out of contact run / ref | substeps (most, mean) | ω dt | misses | fine: chatter / out |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
        bars.rms * 100.0,
        bars.peak_ratio,
        bars.mean * 100.0,
        bars.unsettled * 100.0
    );
    for r in rows {
        let c = &r.comparison;
        let (most, mean, omega) = r.numerics.as_ref().map_or((1, 1.0, 0.0), |n| {
            (
                n.run.most_substeps,
                n.run.substeps as f64 / n.run.steps.max(1) as f64,
                n.contacts.get("table").map_or(0.0, |t| t.omega_dt.value),
            )
        });
        let fine = r.fine.map_or("–".to_string(), |f| {
            format!(
                "{:.3} / {:.3} ({:.3} / {:.3})",
                f.run.chatter,
                f.reference.chatter,
                f.run.out_of_contact,
                f.reference.out_of_contact
            )
        });
        s += &format!(
            "| {:.0e} | {} | {} | {} | {:.4} | {:.3} | {:+.4} % | {:.4} / {:.4} | {:.4} / {:.4} | {most}, {mean:.2} | {omega:.3} | {:?} | {fine} |\n",
            r.k,
            r.zeta,
            r.mu,
            if c.reference.settles() { "yes" } else { "no" },
            c.rms,
            c.run.peak / c.reference.peak,
            100.0 * (c.run.mean / c.reference.mean - 1.0),
            c.run.chatter,
            c.reference.chatter,
            c.run.out_of_contact,
            c.reference.out_of_contact,
            r.misses,
        );
    }
    s
}
