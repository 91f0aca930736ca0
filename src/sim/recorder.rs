use std::io::Write;
use std::path::Path;

use crate::contact::ContactState;
use crate::control::ControllerSignals;

/// What the simulator shows an [`Observer`] after each control tick.
#[derive(Clone, Copy, Debug)]
pub struct SimSample<'a> {
    /// Time, s.
    pub t: f64,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities.
    pub v: &'a [f64],
    /// Controller internal state (DRC: `[T]`).
    pub controller_state: &'a [f64],
    /// Commanded torques (held until the next tick).
    pub tau: &'a [f64],
    /// Every contact, in index order.
    pub contacts: &'a [ContactState],
    /// The controller's signals.
    pub signals: ControllerSignals,
}

/// Watches a simulation (in the spirit of argmin's observers): recorders,
/// progress bars, live checks.
pub trait Observer {
    /// Called once at the start and after every control tick.
    fn observe(&mut self, sample: &SimSample);
    /// Called once when the run ends normally.
    fn finish(&mut self) {}
}

/// An observer that does nothing.
impl Observer for () {
    fn observe(&mut self, _: &SimSample) {}
}

/// Records every signal of every tick, and writes them to CSV.
///
/// Columns: `t`, `q<i>`, `v<i>`, `tau<i>` (joint order), `l`, `T`,
/// `delay_rate`, `xd_x xd_y xd_z` (reference), `x_x x_y x_z` (tool),
/// `ik_residual`, and per
/// contact `F_<name>` (normal force) and `depth_<name>`.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    contact_names: Vec<String>,
    nv: usize,
    /// One row per sample, columns as [`Recorder::header`].
    pub rows: Vec<Vec<f64>>,
}

impl Recorder {
    /// A recorder for `nv` joints and the named contacts.
    pub fn new(nv: usize, contact_names: &[&str]) -> Self {
        Self {
            contact_names: contact_names.iter().map(|s| s.to_string()).collect(),
            nv,
            rows: Vec::new(),
        }
    }

    /// Column names.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["t".to_string()];
        for p in ["q", "v", "tau"] {
            h.extend((0..self.nv).map(|i| format!("{p}{i}")));
        }
        h.extend(
            [
                "l",
                "T",
                "delay_rate",
                "xd_x",
                "xd_y",
                "xd_z",
                "x_x",
                "x_y",
                "x_z",
                "ik_residual",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        for n in &self.contact_names {
            h.push(format!("F_{n}"));
            h.push(format!("depth_{n}"));
        }
        h
    }

    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.header().iter().position(|h| h == name)
    }

    /// A whole column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// Writes the CSV file.
    pub fn write_csv(&self, path: &Path) -> Result<(), std::io::Error> {
        let file = std::fs::File::create(path)?;
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
        w.write_record(self.header())
            .map_err(std::io::Error::other)?;
        for r in &self.rows {
            w.write_record(r.iter().map(|x| format!("{x:.12e}")))
                .map_err(std::io::Error::other)?;
        }
        w.flush()?;
        let mut inner = w
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        inner.flush()
    }
}

impl Observer for Recorder {
    fn observe(&mut self, s: &SimSample) {
        let mut row = Vec::with_capacity(1 + 3 * self.nv + 10 + 2 * self.contact_names.len());
        row.push(s.t);
        row.extend_from_slice(s.q);
        row.extend_from_slice(s.v);
        row.extend_from_slice(s.tau);
        let g = &s.signals;
        row.extend([g.path_variable, g.delay, g.delay_rate]);
        row.extend(g.reference_position.iter());
        row.extend(g.tool_position.iter());
        row.push(g.ik_residual);
        for c in s.contacts.iter().take(self.contact_names.len()) {
            row.push(c.normal_force);
            row.push(c.depth);
        }
        self.rows.push(row);
    }
}
