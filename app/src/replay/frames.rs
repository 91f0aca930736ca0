//! One run folder as the page's frames: its cell rebuilt from the resolved
//! `scenario.toml`, its `signals.csv` read back, and per frame the pose of
//! every robot shape and each contact's point, normal and force.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{DVector, Vector3};
use serde::Serialize;

use super::encode::{floats, quaternion};
use super::{ReplayError, ReplayOptions};
use delayref::cell::Cell;
use delayref::scenario::{Scenario, RESOLVED_FILE};
use delayref::sim::Recorder;
use delayref::spatial::Se3;

/// A run as the viewer reads it (base64 f32 arrays).
#[derive(Serialize)]
pub(super) struct RunFrames {
    pub label: String,
    /// Frame times, s.
    pub t: String,
    /// Per frame, per shape: `x y z qx qy qz qw`.
    pub poses: String,
    pub contact_names: Vec<String>,
    /// Per frame, per contact: point `x y z`, normal `x y z`, force N (0:
    /// not drawn).
    pub contacts: String,
    /// The delayed reference `x_d` and the tool's path, `x y z`.
    pub reference: String,
    pub tool: String,
    pub plot: Plot,
}

#[derive(Serialize)]
pub(super) struct Plot {
    pub t: String,
    pub forces: Vec<Series>,
    pub l: String,
    #[serde(rename = "T")]
    pub delay: String,
}

#[derive(Serialize)]
pub(super) struct Series {
    pub name: String,
    pub values: String,
}

/// A run folder, loaded.
pub(super) struct Run {
    pub dir: PathBuf,
    pub cell: Cell,
    pub record: Recorder,
}

impl Run {
    /// Rebuilds the cell of `dir/scenario.toml` (without running it) and
    /// reads `dir/signals.csv`.
    pub fn load(dir: &Path) -> Result<Self, ReplayError> {
        let scenario_error = |source| ReplayError::Scenario {
            dir: dir.to_path_buf(),
            source,
        };
        let scenario = Scenario::load(dir.join(RESOLVED_FILE)).map_err(scenario_error)?;
        let cell = scenario.build().map_err(scenario_error)?;
        let record = read_signals(&dir.join("signals.csv"), &cell)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            cell,
            record,
        })
    }

    /// The joints' names, to compare two runs' robots.
    pub fn joints(&self) -> Vec<String> {
        self.cell
            .model()
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// The largest recorded contact force, N.
    pub fn peak_force(&self) -> f64 {
        self.cell
            .expected_contacts()
            .iter()
            .filter_map(|(_, n)| self.record.force(n))
            .flatten()
            .fold(0.0, f64::max)
    }

    /// The frames: at most `options.max_fps` per simulated second, with
    /// the pose of each drawn part (`(frame, frame_from_shape)`, the
    /// robot's [`super::scene::Robot::parts`]).
    pub fn frames(
        &self,
        options: &ReplayOptions,
        shapes: &[(delayref::model::FrameId, Se3)],
    ) -> Result<(RunFrames, usize), ReplayError> {
        let column = |name: &str| self.record.column(name).unwrap_or_default();
        let t = column("t");
        let rows = decimate_by_time(&t, 1.0 / options.max_fps);
        let model = self.cell.model();
        let nv = model.nv();
        let mut contacts = self.cell.simulator().contacts().clone();
        let mut data = delayref::Data::new(model);
        let mut scratch = DVector::zeros(nv);
        // The recorded contacts (signals.csv has no column of an
        // unexpected one's force).
        let expected = self.cell.expected_contacts();
        let names: Vec<String> = expected.iter().map(|(_, n)| n.to_string()).collect();
        let forces: Vec<Vec<f64>> = names.iter().map(|n| column(&format!("F_{n}"))).collect();
        let qs: Vec<Vec<f64>> = (0..nv).map(|j| column(&format!("q{j}"))).collect();
        let vs: Vec<Vec<f64>> = (0..nv).map(|j| column(&format!("v{j}"))).collect();
        let dynamics = |source| ReplayError::Dynamics {
            dir: self.dir.clone(),
            source,
        };
        let (mut poses, mut touches) = (Vec::new(), Vec::new());
        for &k in &rows {
            let q: Vec<f64> = qs.iter().map(|c| c[k]).collect();
            let v: Vec<f64> = vs.iter().map(|c| c[k]).collect();
            delayref::dynamics::forward_kinematics(model, &mut data, &q).map_err(dynamics)?;
            for (frame, frame_from_shape) in shapes {
                let world = delayref::dynamics::frame_placement(model, &data, *frame)
                    .map_err(dynamics)?
                    .compose(frame_from_shape);
                poses.extend(world.translation.iter().copied());
                poses.extend(quaternion(&world));
            }
            scratch.fill(0.0);
            contacts
                .evaluate(model, &mut data, t[k], &q, &v, &mut scratch)
                .map_err(dynamics)?;
            for (c, &(index, _)) in expected.iter().enumerate() {
                let state = &contacts.states()[index];
                // The run's own force, where the contact model finds the
                // touch at the recorded state (a co-simulation's contact
                // may differ by a hair).
                let force = if state.active { forces[c][k] } else { 0.0 };
                touches.extend(state.point.iter().copied());
                touches.extend(state.normal.iter().copied());
                touches.push(force.max(0.0));
            }
        }
        let plot_rows = decimate_by_count(t.len(), options.plot_points);
        let pick = |c: &[f64]| floats(plot_rows.iter().map(|&k| c[k]));
        let xyz = |prefix: &str| {
            let cols = ["x", "y", "z"].map(|a| column(&format!("{prefix}_{a}")));
            floats(
                plot_rows
                    .iter()
                    .flat_map(|&k| cols.iter().map(move |c| c[k]).collect::<Vec<_>>()),
            )
        };
        let frames = RunFrames {
            label: self.dir.display().to_string(),
            t: floats(rows.iter().map(|&k| t[k])),
            poses: floats(poses),
            contact_names: names.clone(),
            contacts: floats(touches),
            reference: xyz("xd"),
            tool: xyz("x"),
            plot: Plot {
                t: pick(&t),
                forces: names
                    .iter()
                    .zip(&forces)
                    .map(|(n, f)| Series {
                        name: n.clone(),
                        values: pick(f),
                    })
                    .collect(),
                l: pick(&column("l")),
                delay: pick(&column("T")),
            },
        };
        Ok((frames, rows.len()))
    }

    /// The middle of the tool's path, m.
    pub fn centre(&self) -> Vector3<f64> {
        let cols = ["x_x", "x_y", "x_z"].map(|c| self.record.column(c).unwrap_or_default());
        let n = cols[0].len().max(1) as f64;
        Vector3::new(
            cols[0].iter().sum::<f64>() / n,
            cols[1].iter().sum::<f64>() / n,
            cols[2].iter().sum::<f64>() / n,
        )
    }
}

/// `signals.csv` back into a [`Recorder`] with the columns the cell writes.
fn read_signals(path: &Path, cell: &Cell) -> Result<Recorder, ReplayError> {
    let bad = |reason: String| ReplayError::Signals {
        path: path.to_path_buf(),
        reason,
    };
    let mut reader = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut columns: HashMap<String, Vec<f64>> =
        header.iter().map(|h| (h.clone(), Vec::new())).collect();
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(e.to_string()))?;
        for (name, field) in header.iter().zip(record.iter()) {
            let value: f64 = field.trim().parse().map_err(|_| {
                bad(format!(
                    "row {}: column '{name}': '{field}' is not a number",
                    row + 2
                ))
            })?;
            if let Some(c) = columns.get_mut(name) {
                c.push(value);
            }
        }
    }
    let names: Vec<&str> = cell.expected_contacts().iter().map(|(_, n)| *n).collect();
    let record = Recorder::from_columns(cell.model().nv(), &names, &columns).map_err(bad)?;
    if record.column("t").is_none_or(|t| t.is_empty()) {
        return Err(bad("no rows".into()));
    }
    Ok(record)
}

/// Row indices at the times `t₀ + k·spacing` (the first row at or after
/// each), the last row kept: `1/spacing` frames per simulated second.
fn decimate_by_time(t: &[f64], spacing: f64) -> Vec<usize> {
    let mut rows = Vec::new();
    let Some(&t0) = t.first() else {
        return rows;
    };
    let mut k = 0u64;
    for (i, &ti) in t.iter().enumerate() {
        let target = t0 + k as f64 * spacing;
        if ti >= target - 1e-9 {
            rows.push(i);
            // The next target after this row (rows sparser than the spacing
            // skip targets rather than repeat a row).
            k = ((ti - t0) / spacing + 1e-9).floor() as u64 + 1;
        }
    }
    if let (Some(&last), Some(end)) = (rows.last(), t.len().checked_sub(1)) {
        if last != end {
            rows.push(end);
        }
    }
    rows
}

/// At most about `count` row indices spread over `len` rows, the last kept.
fn decimate_by_count(len: usize, count: usize) -> Vec<usize> {
    let step = len.div_ceil(count.max(1)).max(1);
    let mut rows: Vec<usize> = (0..len).step_by(step).collect();
    if let (Some(&last), Some(end)) = (rows.last(), len.checked_sub(1)) {
        if last != end {
            rows.push(end);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_ends_and_the_rate() {
        let t: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-3).collect();
        let rows = decimate_by_time(&t, 1.0 / 60.0);
        assert_eq!(rows.first(), Some(&0));
        assert_eq!(rows.last(), Some(&1000));
        // 1 s at 60 frames per second: frames at k/60 s, k = 0..=60, on
        // the 1 ms grid (the first row at or after each).
        assert_eq!(rows.len(), 61);
        for (k, &r) in rows.iter().enumerate() {
            let target = k as f64 / 60.0;
            assert!(
                t[r] >= target - 1e-9 && t[r] < target + 1e-3,
                "frame {k} at {}",
                t[r]
            );
        }
        // Rows sparser than the spacing are all kept, once each.
        let sparse: Vec<f64> = (0..=10).map(|k| k as f64 * 0.1).collect();
        assert_eq!(
            decimate_by_time(&sparse, 1.0 / 60.0),
            (0..=10).collect::<Vec<_>>()
        );
        let rows = decimate_by_count(1001, 100);
        assert!(rows.len() <= 102 && rows.last() == Some(&1000));
    }
}
