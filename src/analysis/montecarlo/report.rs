//! A study's files: `rows.csv` (one row per run), `study.json` (what was
//! run), and from the rows alone `report.md`, `report.json` and the
//! histogram `force_error.png`. [`merge`] joins shards' folders.

use std::path::{Path, PathBuf};

#[cfg(feature = "plot")]
use plotters::prelude::*;

use super::{Figures, MonteCarlo, Outcome, Row, Success};

/// The rows' file.
pub const ROWS: &str = "rows.csv";
/// What was run.
pub const META: &str = "study.json";

/// Why a study's files could not be written, read or merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file is not what a study writes.
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Shards that are not of one study, or that do not cover it.
    #[error("{0}")]
    Merge(String),
    /// The histogram could not be drawn.
    #[error("{0}")]
    Plot(String),
}

/// The success rate and its 95 % Wilson score interval.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Rate {
    /// Successes.
    pub successes: usize,
    /// Runs.
    pub runs: usize,
    /// `successes / runs`.
    pub rate: f64,
    /// Lower end of the interval.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

/// The Wilson score interval for `k` successes in `n` trials at 95 %
/// (`z` = 1.959964).
pub fn wilson(k: usize, n: usize) -> Rate {
    if n == 0 {
        return Rate {
            successes: 0,
            runs: 0,
            rate: 0.0,
            low: 0.0,
            high: 1.0,
        };
    }
    let z = 1.959_963_984_540_054;
    let (k, nf) = (k as f64, n as f64);
    let p = k / nf;
    let denom = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    Rate {
        successes: k as usize,
        runs: n,
        rate: p,
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    }
}

/// One varied field's influence: Spearman's rank correlation of its draws
/// with `|force error|` over the finished runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sensitivity {
    /// The field.
    pub field: String,
    /// ρ, in [−1, 1] (0 when undefined).
    pub spearman: f64,
}

fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// Spearman's ρ of two samples (Pearson's correlation of their ranks).
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (rx, ry) = (ranks(x), ranks(y));
    let n = rx.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx == 0.0 || syy == 0.0 {
        0.0
    } else {
        sxy / (sxx * syy).sqrt()
    }
}

/// The report: the rate, the sensitivities (largest |ρ| first) and the
/// failed runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// The success rate.
    pub rate: Rate,
    /// The varied fields by influence.
    pub sensitivity: Vec<Sensitivity>,
    /// The failed runs: index, seed and why.
    pub failures: Vec<(usize, u64, String)>,
}

/// The report of `mc`.
pub fn report(mc: &MonteCarlo) -> Report {
    let judged: Vec<Result<(), String>> = mc.rows.iter().map(|r| r.judge(&mc.success)).collect();
    let ok = judged.iter().filter(|j| j.is_ok()).count();
    let finished: Vec<(&Row, f64)> = mc
        .rows
        .iter()
        .filter_map(|r| match &r.outcome {
            Outcome::Finished(Figures {
                force_error: Some(e),
                ..
            }) => Some((r, e.abs())),
            _ => None,
        })
        .collect();
    let errors: Vec<f64> = finished.iter().map(|(_, e)| *e).collect();
    let mut sensitivity: Vec<Sensitivity> = mc
        .fields
        .iter()
        .enumerate()
        .map(|(j, field)| {
            let x: Vec<f64> = finished.iter().map(|(r, _)| r.values[j]).collect();
            Sensitivity {
                field: field.clone(),
                spearman: spearman(&x, &errors),
            }
        })
        .collect();
    sensitivity.sort_by(|a, b| b.spearman.abs().total_cmp(&a.spearman.abs()));
    let failures = mc
        .rows
        .iter()
        .zip(&judged)
        .filter_map(|(r, j)| j.as_ref().err().map(|why| (r.run, r.seed, why.clone())))
        .collect();
    Report {
        rate: wilson(ok, mc.rows.len()),
        sensitivity,
        failures,
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

/// One row as a line of `rows.csv` (no line end), for a study with
/// `law_contacts` contacts with a law.
pub fn row_line(r: &Row, law_contacts: usize) -> String {
    let mut cells = vec![r.run.to_string(), r.seed.to_string()];
    cells.extend(r.values.iter().map(|v| v.to_string()));
    match &r.outcome {
        Outcome::Finished(f) => {
            cells.push("finished".into());
            cells.push(opt(f.force_error));
            cells.extend(f.forces.iter().map(|x| x.to_string()));
            cells.extend([
                opt(f.completion_time),
                f.planned_time.to_string(),
                f.peak_force.to_string(),
                f.peak_torque.to_string(),
                f.qp_fallbacks.to_string(),
                f.limit_hits.to_string(),
                f.joint_stop_hits.to_string(),
                opt(f.ripple),
                String::new(),
            ]);
        }
        Outcome::Error(e) => {
            cells.push("error".into());
            cells.extend(std::iter::repeat_n(String::new(), 1 + law_contacts + 8));
            cells.push(format!("\"{}\"", e.replace('"', "'").replace('\n', " ")));
        }
    }
    cells.join(",")
}

/// What [`write()`] wrote: the files, and the report they hold.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The files, in the order written.
    pub files: Vec<PathBuf>,
    /// The report, from the rows as read back.
    pub report: Report,
}

/// Writes `rows.csv` and `study.json` for `mc`, then the report from the
/// rows as read back (so that a merge of shards writes the same files).
pub fn write(mc: &MonteCarlo, dir: &Path) -> Result<Written, ReportError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let rows = dir.join(ROWS);
    let mut header = vec!["run".to_string(), "seed".to_string()];
    header.extend(mc.fields.iter().cloned());
    header.extend(["status", "force_error"].map(String::from));
    header.extend(mc.law_contacts.iter().map(|c| format!("F_{c}")));
    header.extend(
        [
            "completion_time",
            "planned_time",
            "peak_force",
            "peak_torque",
            "qp_fallbacks",
            "limit_hits",
            "joint_stop_hits",
            "ripple",
            "error",
        ]
        .map(String::from),
    );
    let mut text = header.join(",") + "\n";
    for r in &mc.rows {
        text += &(row_line(r, mc.law_contacts.len()) + "\n");
    }
    std::fs::write(&rows, text).map_err(io(&rows))?;
    let meta = dir.join(META);
    let json = serde_json::json!({
        "scenario": mc.scenario,
        "overrides": mc.overrides,
        "fields": mc.fields,
        "law_contacts": mc.law_contacts,
        "force_tolerance": mc.success.force_tolerance,
        "completion_factor": mc.success.completion_factor,
        "seed": mc.seed,
        "runs": mc.runs,
    });
    std::fs::write(
        &meta,
        serde_json::to_string_pretty(&json).unwrap_or_default() + "\n",
    )
    .map_err(io(&meta))?;
    let back = read(dir)?;
    let report = report(&back);
    let mut files = vec![rows, meta];
    files.extend(write_report(&back, &report, dir)?);
    Ok(Written { files, report })
}

/// Reads a study's folder back (`rows.csv`, `study.json`).
pub fn read(dir: &Path) -> Result<MonteCarlo, ReportError> {
    let meta_path = dir.join(META);
    let text = std::fs::read_to_string(&meta_path).map_err(io(&meta_path))?;
    let bad = |path: &Path, reason: String| ReportError::Format {
        path: path.to_path_buf(),
        reason,
    };
    let meta: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(&meta_path, e.to_string()))?;
    let strings = |k: &str| -> Result<Vec<String>, ReportError> {
        meta[k]
            .as_array()
            .ok_or_else(|| bad(&meta_path, format!("no '{k}'")))?
            .iter()
            .map(|v| {
                v.as_str()
                    .map(String::from)
                    .ok_or_else(|| bad(&meta_path, format!("'{k}' holds a non-string")))
            })
            .collect()
    };
    let (fields, law_contacts) = (strings("fields")?, strings("law_contacts")?);
    // A folder written before overrides were recorded has none.
    let overrides = if meta.get("overrides").is_some() {
        strings("overrides")?
    } else {
        Vec::new()
    };
    let number = |k: &str| {
        meta[k]
            .as_f64()
            .ok_or_else(|| bad(&meta_path, format!("no '{k}'")))
    };
    let mc_meta = (
        meta["scenario"].as_str().unwrap_or_default().to_string(),
        Success {
            force_tolerance: number("force_tolerance")?,
            completion_factor: number("completion_factor")?,
        },
        meta["seed"]
            .as_u64()
            .ok_or_else(|| bad(&meta_path, "no 'seed'".into()))?,
        meta["runs"]
            .as_u64()
            .ok_or_else(|| bad(&meta_path, "no 'runs'".into()))? as usize,
    );
    let rows_path = dir.join(ROWS);
    let text = std::fs::read_to_string(&rows_path).map_err(io(&rows_path))?;
    let body = text.split_once('\n').map_or("", |(_, rest)| rest);
    let rows = parse_rows(body, (fields.len(), law_contacts.len()), &rows_path)?;
    Ok(MonteCarlo {
        scenario: mc_meta.0,
        overrides,
        fields,
        law_contacts,
        success: mc_meta.1,
        seed: mc_meta.2,
        runs: mc_meta.3,
        rows,
    })
}

/// Joins shards' folders into one study (rows in run order), checking
/// that they are of one study and cover each of its runs once.
pub fn merge(dirs: &[&Path]) -> Result<MonteCarlo, ReportError> {
    let parts = dirs
        .iter()
        .map(|d| read(d))
        .collect::<Result<Vec<_>, _>>()?;
    let first = parts
        .first()
        .ok_or_else(|| ReportError::Merge("no folder to merge".into()))?;
    for (p, d) in parts.iter().zip(dirs).skip(1) {
        let same = p.scenario == first.scenario
            && p.overrides == first.overrides
            && p.fields == first.fields
            && p.law_contacts == first.law_contacts
            && p.success == first.success
            && p.seed == first.seed
            && p.runs == first.runs;
        if !same {
            return Err(ReportError::Merge(format!(
                "{} is not a shard of the study in {} (scenario, overrides, fields, tolerances, seed or run count differ)",
                d.display(),
                dirs[0].display()
            )));
        }
    }
    let mut rows: Vec<Row> = parts.iter().flat_map(|p| p.rows.iter().cloned()).collect();
    rows.sort_by_key(|r| r.run);
    for (i, r) in rows.iter().enumerate() {
        if r.run != i {
            return Err(ReportError::Merge(format!(
                "the shards do not cover run {i} exactly once (found run {} there)",
                r.run
            )));
        }
    }
    if rows.len() != first.runs {
        return Err(ReportError::Merge(format!(
            "the shards hold {} of the study's {} runs",
            rows.len(),
            first.runs
        )));
    }
    Ok(MonteCarlo {
        rows,
        ..first.clone()
    })
}

/// `report.md`, `report.json` and `force_error.png` of `mc` into `dir`.
fn write_report(mc: &MonteCarlo, r: &Report, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let json_path = dir.join("report.json");
    std::fs::write(
        &json_path,
        serde_json::to_string_pretty(&r).unwrap_or_default() + "\n",
    )
    .map_err(io(&json_path))?;
    let mut md = format!(
        "# Monte-Carlo study of {}\n\n{} runs, seed {}. Success: force error within ±{} %, completion within {}× the planned time.\n\n",
        mc.scenario,
        mc.rows.len(),
        mc.seed,
        100.0 * mc.success.force_tolerance,
        mc.success.completion_factor
    );
    if !mc.overrides.is_empty() {
        md += &format!("The scenario with `{}`.\n\n", mc.overrides.join(" "));
    }
    md += &format!(
        "**Success rate {:.1} %** ({} of {}), 95 % Wilson interval [{:.1} %, {:.1} %].\n\n",
        100.0 * r.rate.rate,
        r.rate.successes,
        r.rate.runs,
        100.0 * r.rate.low,
        100.0 * r.rate.high
    );
    md += "## Sensitivity (Spearman's ρ of each draw with |force error|)\n\n| field | ρ |\n| --- | --- |\n";
    for s in &r.sensitivity {
        md += &format!("| `{}` | {:+.3} |\n", s.field, s.spearman);
    }
    md += "\n## Failures\n\n";
    if r.failures.is_empty() {
        md += "None.\n";
    }
    for (run, seed, why) in &r.failures {
        let row = &mc.rows[mc.rows.iter().position(|x| x.run == *run).unwrap_or(0)];
        let sets: Vec<String> = mc
            .overrides
            .iter()
            .cloned()
            .chain(
                mc.fields
                    .iter()
                    .zip(&row.values)
                    .map(|(f, v)| format!("--set {f}={v}")),
            )
            .collect();
        md += &format!(
            "* run {run} (seed {seed}): {why}. Reproduce: `delayref run {} {}`\n",
            mc.scenario,
            sets.join(" ")
        );
    }
    let md_path = dir.join("report.md");
    std::fs::write(&md_path, md).map_err(io(&md_path))?;
    // The histogram is a plot: without the `plot` feature the study's
    // files are the report's two, and the list returned says so.
    #[cfg(feature = "plot")]
    let files = {
        let png = dir.join("force_error.png");
        histogram(mc, &png)?;
        vec![json_path, md_path, png]
    };
    #[cfg(not(feature = "plot"))]
    let files = vec![json_path, md_path];
    Ok(files)
}

/// The histogram of the finished runs' force errors, %.
#[cfg(feature = "plot")]
fn histogram(mc: &MonteCarlo, path: &Path) -> Result<(), ReportError> {
    let err = |e: &dyn std::fmt::Display| ReportError::Plot(format!("{}: {e}", path.display()));
    let errors: Vec<f64> = mc
        .rows
        .iter()
        .filter_map(|r| match &r.outcome {
            Outcome::Finished(Figures {
                force_error: Some(e),
                ..
            }) => Some(100.0 * e),
            _ => None,
        })
        .collect();
    let tol = 100.0 * mc.success.force_tolerance;
    // The bins span the errors (the tolerance is drawn where it falls
    // inside, and named in the caption).
    let lo = errors.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = errors.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        let pad = 0.1 * (hi - lo);
        (lo - pad, hi + pad)
    } else if lo.is_finite() {
        (lo - 0.1, lo + 0.1)
    } else {
        (-tol, tol)
    };
    let bins = 40usize;
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for e in &errors {
        let b = (((e - lo) / width) as usize).min(bins - 1);
        counts[b] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1);
    let text = crate::plot::font_available();
    let root = BitMapBackend::new(path, (800, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut b = ChartBuilder::on(&root);
    b.margin(15);
    if text {
        b.caption(
            format!("force error Σ c(F̄) − 1, % (tolerance ±{tol} %)"),
            ("sans-serif", 20),
        )
        .x_label_area_size(35)
        .y_label_area_size(45);
    }
    let mut chart = b
        .build_cartesian_2d(lo..hi, 0u32..top + 1)
        .map_err(|e| err(&e))?;
    if text {
        chart
            .configure_mesh()
            .x_desc("%")
            .y_desc("runs")
            .draw()
            .map_err(|e| err(&e))?;
    }
    chart
        .draw_series(counts.iter().enumerate().map(|(i, c)| {
            let x0 = lo + i as f64 * width;
            Rectangle::new([(x0, 0), (x0 + width, *c)], BLUE.mix(0.6).filled())
        }))
        .map_err(|e| err(&e))?;
    for x in [-tol, tol].into_iter().filter(|x| *x > lo && *x < hi) {
        chart
            .draw_series(LineSeries::new([(x, 0), (x, top + 1)], RED.stroke_width(2)))
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))
}

/// Rows from lines of `rows.csv` without its header ([`row_line`]'s
/// format), for a study of `nf` varied fields and `nc` law contacts;
/// `origin` names the source in errors.
pub fn parse_rows(
    text: &str,
    (nf, nc): (usize, usize),
    origin: &Path,
) -> Result<Vec<Row>, ReportError> {
    let bad = |reason: String| ReportError::Format {
        path: origin.to_path_buf(),
        reason,
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(e.to_string()))?;
        let at = |what: String| bad(format!("row {}: {what}", line + 2));
        let cell = |i: usize| record.get(i).unwrap_or_default();
        let num = |i: usize| {
            cell(i)
                .parse::<f64>()
                .map_err(|_| at(format!("column {}: '{}' is not a number", i + 1, cell(i))))
        };
        let maybe = |i: usize| {
            if cell(i).is_empty() {
                Ok(None)
            } else {
                num(i).map(Some)
            }
        };
        let run = cell(0)
            .parse::<usize>()
            .map_err(|_| at("run is not an index".into()))?;
        let seed = cell(1)
            .parse::<u64>()
            .map_err(|_| at("seed is not an integer".into()))?;
        let values = (0..nf).map(|j| num(2 + j)).collect::<Result<Vec<_>, _>>()?;
        let s = 2 + nf;
        let outcome = match cell(s) {
            "finished" => Outcome::Finished(Figures {
                force_error: maybe(s + 1)?,
                forces: (0..nc)
                    .map(|c| num(s + 2 + c))
                    .collect::<Result<Vec<_>, _>>()?,
                completion_time: maybe(s + 2 + nc)?,
                planned_time: num(s + 3 + nc)?,
                peak_force: num(s + 4 + nc)?,
                peak_torque: num(s + 5 + nc)?,
                qp_fallbacks: num(s + 6 + nc)? as u64,
                limit_hits: num(s + 7 + nc)? as u64,
                joint_stop_hits: num(s + 8 + nc)? as u64,
                ripple: maybe(s + 9 + nc)?,
            }),
            "error" => Outcome::Error(cell(s + 10 + nc).to_string()),
            other => return Err(at(format!("status '{other}'"))),
        };
        rows.push(Row {
            run,
            seed,
            values,
            outcome,
        });
    }
    Ok(rows)
}
