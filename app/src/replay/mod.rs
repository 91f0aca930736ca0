//! A run as a 3D replay: one self-contained HTML page (`replay.html`) that
//! opens from `file://` in any browser, with nothing to install.
//!
//! [`write()`] rebuilds a run's cell from the folder `delayref run` wrote (its
//! resolved `scenario.toml` and `signals.csv`) without simulating again, and
//! computes everything the page draws in Rust:
//! * the pose of every collision shape of the robot at every frame (forward
//!   kinematics of the recorded `q`), decimated to at most
//!   [`ReplayOptions::max_fps`] frames per simulated second;
//! * each contact's point and normal at every frame (the contact model
//!   evaluated at the recorded `q`, `v`), with the run's own recorded force;
//! * the planned path `g(l)`, the delayed reference `x_d` and the tool's
//!   path, and the forces, `l` and `T` for the plot.
//!
//! Conventions: world frame, z up, metres, seconds, newtons; poses are
//! `world_from_shape` as position and unit quaternion `(x, y, z, w)`.
//! Shapes are the URDF's collision primitives, and its STL meshes where the
//! files exist ([`mesh`]); a missing mesh is drawn as a placeholder, with a
//! warning in the page. A second run ([`write()`] with two folders) is drawn
//! over the first, its robot translucent: two runs of the same robot, for
//! example delayref's simulator and the MuJoCo co-simulation.
//!
//! The page uses three.js r147, vendored unmodified under
//! `vendor/three-0.147.0` (its README says why that release), inlined with
//! the viewer (`viewer.js`) and the scene as JSON.

mod encode;
mod frames;
pub mod mesh;
mod page;
mod scene;

use std::path::{Path, PathBuf};

pub use page::TEST_HOOK;

/// Options of [`write()`]. `Default` is the one source of the defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayOptions {
    /// Most frames per simulated second (60: a display's rate; the
    /// polishing run's page stays well under 3 MB).
    pub max_fps: f64,
    /// Points per plotted series and per drawn path (2000: finer than the
    /// plot's pixels).
    pub plot_points: usize,
    /// Samples of the planned path `g(l)` (400).
    pub path_samples: usize,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            max_fps: 60.0,
            plot_points: 2000,
            path_samples: 400,
        }
    }
}

/// What [`write()`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayInfo {
    /// The page.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// Frames of the first run.
    pub frames: usize,
    /// What the page warns about (missing meshes, unreadable ones).
    pub warnings: Vec<String>,
}

/// Why a replay could not be written. Each names the run folder or file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// No run folder was given.
    #[error("no run folder given")]
    NoRun,
    /// More than two run folders.
    #[error("{0} run folders given: a replay overlays at most two")]
    TooManyRuns(usize),
    /// The folder's `scenario.toml` is missing or does not build.
    #[error("{dir}: {source}")]
    Scenario {
        /// The run folder.
        dir: PathBuf,
        /// Why.
        source: delayref::scenario::ScenarioError,
    },
    /// `signals.csv` is missing, unreadable or lacks a column.
    #[error("{path}: {reason}")]
    Signals {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The two runs are not of the same robot (by joint names).
    #[error("{a} and {b} are not runs of the same robot (joints {joints_a:?} and {joints_b:?})")]
    DifferentRobots {
        /// The first run folder.
        a: PathBuf,
        /// The second.
        b: PathBuf,
        /// The first run's joints.
        joints_a: Vec<String>,
        /// The second's.
        joints_b: Vec<String>,
    },
    /// Kinematics failed on a recorded state.
    #[error("{dir}: {source}")]
    Dynamics {
        /// The run folder.
        dir: PathBuf,
        /// Why.
        source: delayref::dynamics::DynamicsError,
    },
    /// The page could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The page.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// Writes the replay of the run in `runs[0]`, with `runs[1]` drawn over it
/// when given, to `out` (conventionally `replay.html` in the first run's
/// folder).
pub fn write(
    runs: &[&Path],
    out: &Path,
    options: &ReplayOptions,
) -> Result<ReplayInfo, ReplayError> {
    let (html, frames, warnings) = page::page(runs, options)?;
    std::fs::write(out, &html).map_err(|source| ReplayError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(ReplayInfo {
        path: out.to_path_buf(),
        bytes: html.len() as u64,
        frames,
        warnings,
    })
}
