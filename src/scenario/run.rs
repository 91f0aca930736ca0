//! Running a scenario end to end: build the cell, run it, write its files,
//! and check the final contact equilibrium's stability. What `delayref run`
//! does, as library code.

use std::path::{Path, PathBuf};

use super::{Scenario, ScenarioError, Summary};
use crate::cell::CellError;
use crate::sim::{Observer, Recorder};

/// The resolved scenario's file name in a run's output folder.
pub const RESOLVED_FILE: &str = "scenario.toml";

/// A finished scenario run.
#[derive(Debug)]
pub struct ScenarioRun {
    /// Every signal.
    pub recorder: Recorder,
    /// The figures of merit (`summary.json`).
    pub summary: Summary,
    /// The files written (none without an output folder).
    pub files: Vec<PathBuf>,
    /// A warning when the run ends at a contact equilibrium whose linearised
    /// loop is unstable (the configured α is above α_max there).
    pub stability_warning: Option<String>,
}

/// Why a scenario run failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scenario could not be built.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The run diverged, a controller failed, or writing failed.
    #[error("{path}: {source}")]
    Cell {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: CellError,
    },
}

impl Scenario {
    /// Builds and runs the scenario, writing its files into `out` when
    /// given ([`RunOutput::write`](crate::cell::RunOutput::write), and the
    /// resolved scenario, [`RESOLVED_FILE`]).
    pub fn run(&self, out: Option<&Path>) -> Result<ScenarioRun, RunError> {
        self.run_observed(out, &mut ())
    }

    /// [`run`](Self::run) with `observer` called after every control tick
    /// (a progress bar, `cell::Progress` with the `progress` feature).
    pub fn run_observed(
        &self,
        out: Option<&Path>,
        observer: &mut dyn Observer,
    ) -> Result<ScenarioRun, RunError> {
        let at = |source| RunError::Cell {
            path: self.path.clone(),
            source,
        };
        let mut cell = self.build()?;
        let output = cell.run_observed(observer).map_err(at)?;
        let files = match out {
            Some(dir) => {
                let mut files = output.write(dir, cell.output()).map_err(at)?;
                files.push(self.write_resolved(dir)?);
                files
            }
            None => Vec::new(),
        };
        let stability_warning =
            crate::analysis::stability::final_equilibrium_real_part(cell)
                .filter(|re| *re > 0.0)
                .map(|re| {
                    format!(
                        "warning: the configured α is above α_max at the final contact equilibrium (largest Re λ = {re:.4} 1/s); run `delayref stability` for the bound"
                    )
                });
        Ok(ScenarioRun {
            recorder: output.recorder,
            summary: output.summary,
            files,
            stability_warning,
        })
    }

    /// Writes [`resolved_toml`](Self::resolved_toml) as `dir/scenario.toml`.
    pub fn write_resolved(&self, dir: &Path) -> Result<PathBuf, ScenarioError> {
        let file = dir.join(RESOLVED_FILE);
        std::fs::write(&file, self.resolved_toml()).map_err(|source| ScenarioError::Write {
            path: file.clone(),
            source,
        })?;
        Ok(file)
    }

    /// Loads the file at `path` and [`run`](Self::run)s it.
    pub fn run_file(path: impl AsRef<Path>, out: Option<&Path>) -> Result<ScenarioRun, RunError> {
        Self::load(path)?.run(out)
    }
}
