//! What a run leaves: the record, the summary, and the files `delayref run`
//! writes from them (`signals.csv`, `summary.json`, the PNG plots).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{CellError, Summary};
use crate::plot::{line_plot, Series};
use crate::sim::{Recorder, Signal, SignalGroup};

/// Output settings (scenario table `[output]`). `Default` is the one
/// source of the defaults: plots and CSV on, MCAP off, every tick
/// recorded, every signal kept.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSettings {
    /// Write the PNG plots.
    pub plots: bool,
    /// Write `signals.csv`.
    pub csv: bool,
    /// Write `run.mcap`, the record as ROS 2 messages ([`crate::mcap`];
    /// `delayref run --mcap` sets it).
    pub mcap: bool,
    /// Record every `record_every`-th control tick (1: all). A 300 s
    /// polishing run at 1 kHz records 300 000 rows (about 170 MB of CSV);
    /// 10 keeps a 100 Hz record. The summary is computed from every tick
    /// whatever this is.
    pub record_every: usize,
    /// The signals the record keeps, by group (`"q"`, `"tau"`, `"F"`, …:
    /// [`SignalGroup`]); `t` is always kept. The summary is computed from
    /// every signal whatever this is; a plot whose signals are not kept is
    /// not drawn, and a replay needs `q` and `F`.
    pub signals: Vec<SignalGroup>,
}

/// An output setting that is invalid.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// A signal group listed twice.
    #[error("'{0}' is listed twice")]
    DuplicateSignal(SignalGroup),
}

impl OutputSettings {
    /// Checks the settings; the error names the index in `signals` at fault.
    pub fn check(&self) -> Result<(), (usize, OutputError)> {
        for (i, g) in self.signals.iter().enumerate() {
            if self.signals[..i].contains(g) {
                return Err((i, OutputError::DuplicateSignal(*g)));
            }
        }
        Ok(())
    }
}

impl Default for OutputSettings {
    fn default() -> Self {
        Self {
            plots: true,
            csv: true,
            mcap: false,
            record_every: 1,
            signals: SignalGroup::ALL.to_vec(),
        }
    }
}

/// The result of [`Cell::run`](super::Cell::run).
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The recorded signals (at the output settings' record rate).
    pub recorder: Recorder,
    /// The summary, from every tick.
    pub summary: Summary,
    /// The model's joint names, velocity order (the record's `q<i>`).
    pub joint_names: Vec<String>,
}

impl RunOutput {
    /// Writes `signals.csv`, the plots and `run.mcap` (as `settings`
    /// says) and `summary.json` into `dir` (created if needed); returns the
    /// files.
    pub fn write(&self, dir: &Path, settings: &OutputSettings) -> Result<Vec<PathBuf>, CellError> {
        let io = |path: &Path, e: &dyn std::fmt::Display| CellError::Write {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, &e))?;
        let mut files = Vec::new();
        if settings.csv {
            let csv = dir.join("signals.csv");
            self.recorder.write_csv(&csv).map_err(|e| io(&csv, &e))?;
            files.push(csv);
        }
        if settings.plots {
            files.extend(write_plots(&self.recorder, dir)?);
        }
        if settings.mcap {
            files.push(self.write_mcap(&dir.join(crate::mcap::FILE))?);
        }
        let json = dir.join("summary.json");
        let text = serde_json::to_string_pretty(&self.summary).map_err(|e| io(&json, &e))?;
        std::fs::write(&json, text + "\n").map_err(|e| io(&json, &e))?;
        files.push(json);
        Ok(files)
    }
}

impl RunOutput {
    /// Writes the run as MCAP to `path` ([`crate::mcap::write_run`]);
    /// returns the path.
    pub fn write_mcap(&self, path: &Path) -> Result<PathBuf, CellError> {
        crate::mcap::write_run(path, self, &self.joint_names)
            .map_err(|e| CellError::Mcap(std::sync::Arc::new(e)))?;
        Ok(path.to_path_buf())
    }
}

/// Writes the standard plots of a record into `out`; returns the files.
/// A plot of signals the record did not keep (`output.signals`) is not
/// drawn.
pub fn write_plots(rec: &Recorder, out: &Path) -> Result<Vec<PathBuf>, CellError> {
    let sig = |s: Signal| rec.signal(s).unwrap_or_default();
    let t = rec.time();
    let axes: Vec<(String, Vec<f64>)> = ["x", "y", "z"]
        .iter()
        .enumerate()
        .flat_map(|(a, n)| {
            [
                (format!("xd_{n}"), sig(Signal::Reference(a))),
                (format!("x_{n}"), sig(Signal::Tool(a))),
            ]
        })
        .collect();
    let path = vec![
        ("l".to_string(), rec.path_variable()),
        ("T".to_string(), rec.delay()),
    ];
    let forces: Vec<(String, Vec<f64>)> = rec
        .contact_names()
        .iter()
        .enumerate()
        .map(|(k, n)| (n.clone(), sig(Signal::Force(k))))
        .collect();
    let taus: Vec<(String, Vec<f64>)> = (0..rec.nv())
        .map(|j| (format!("τ{j}"), sig(Signal::Tau(j))))
        .collect();
    let plots = [
        (
            "ee_position.png",
            "end-effector position: desired (xd) and actual (x)",
            "[m]",
            &axes,
        ),
        (
            "path_variable.png",
            "path variable l = t − t₀ − T and delay T",
            "[s]",
            &path,
        ),
        (
            "contact_forces.png",
            "normal contact force per contact",
            "F [N]",
            &forces,
        ),
        (
            "joint_torques.png",
            "commanded joint torques",
            "[N·m | N]",
            &taus,
        ),
    ];
    let mut files = Vec::new();
    for (name, title, ylabel, series) in plots {
        let kept: Vec<Series> = series
            .iter()
            .filter(|(_, y)| y.len() == t.len())
            .map(|(label, y)| Series { label, x: &t, y })
            .collect();
        if kept.is_empty() && !series.is_empty() {
            continue;
        }
        let p = out.join(name);
        line_plot(&p, title, "t [s]", ylabel, &kept).map_err(|e| CellError::Write {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        files.push(p);
    }
    Ok(files)
}
