//! Monte-Carlo studies from Python, for running them on a cluster (Dask, a
//! batch queue): `study_runs` runs some of a study's runs in the calling
//! thread (one Rust thread per worker) and returns their rows as the lines
//! of `rows.csv`; `write_study` writes the folder `delayref montecarlo`
//! would have written from all the rows. Scenarios travel as text and
//! overrides (a `Scenario` pickles so), studies as text.

use std::path::{Path, PathBuf};

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;

use delayref::analysis::montecarlo::{self, report, MonteCarlo, Study};

use crate::scenario::PyScenario;

fn study_of(text: &str) -> PyResult<Study> {
    Study::parse(text, Path::new("<study>")).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Runs the study's runs `indices` (of a study seeded with `seed`) on
/// `scenario`, one after the other in this thread with the GIL released;
/// returns each run's line of `rows.csv`, in the order given.
#[pyfunction]
#[pyo3(signature = (scenario, study, seed, indices))]
pub(crate) fn study_runs(
    py: Python<'_>,
    scenario: &PyScenario,
    study: &str,
    seed: u64,
    indices: Vec<usize>,
) -> PyResult<Vec<String>> {
    let study = study_of(study)?;
    let s = scenario.inner().clone();
    let nc = montecarlo::law_contacts_of(&s).len();
    Ok(py.detach(move || {
        indices
            .iter()
            .map(|&i| report::row_line(&montecarlo::run_one(&s, &study, seed, i), nc))
            .collect()
    }))
}

/// Writes what `delayref montecarlo` writes (`rows.csv`, `study.json`,
/// `report.md`, `report.json`, `force_error.png`) into `out_dir` from the
/// rows' lines of every run of a study of `runs` runs seeded with `seed`
/// (any order); `name` is the scenario as the report names it (default its
/// path). Returns the files written.
#[pyfunction]
#[pyo3(signature = (out_dir, scenario, study, seed, runs, lines, name=None))]
#[allow(clippy::too_many_arguments)] // mirrors the Python signature
pub(crate) fn write_study(
    out_dir: PathBuf,
    scenario: &PyScenario,
    study: &str,
    seed: u64,
    runs: usize,
    lines: Vec<String>,
    name: Option<String>,
) -> PyResult<Vec<String>> {
    let st = study_of(study)?;
    let s = scenario.inner();
    let law_contacts = montecarlo::law_contacts_of(s);
    let text = lines.join("\n");
    let mut rows = report::parse_rows(
        &text,
        (st.vary.len(), law_contacts.len()),
        Path::new("<rows>"),
    )
    .map_err(|e| PyValueError::new_err(e.to_string()))?;
    rows.sort_by_key(|r| r.run);
    if rows.len() != runs || rows.iter().enumerate().any(|(i, r)| r.run != i) {
        return Err(PyValueError::new_err(format!(
            "the lines hold {} rows; a study of {runs} runs needs each of runs 0..{runs} once",
            rows.len()
        )));
    }
    let mc = MonteCarlo {
        scenario: name.unwrap_or_else(|| s.path.display().to_string()),
        overrides: montecarlo::overrides_of(s),
        fields: st.vary.iter().map(|v| v.field.clone()).collect(),
        law_contacts,
        success: st.success,
        seed,
        runs,
        rows,
    };
    let files = report::write(&mc, &out_dir)
        .map_err(|e| PyOSError::new_err(e.to_string()))?
        .files;
    Ok(files
        .iter()
        .map(|f| f.to_string_lossy().to_string())
        .collect())
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(study_runs, m)?)?;
    m.add_function(wrap_pyfunction!(write_study, m)?)?;
    Ok(())
}
