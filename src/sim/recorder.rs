//! What a run records: the [`Observer`] hook, the per-tick [`SimSample`],
//! and the [`Recorder`] with its typed columns ([`Signal`]) and CSV.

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

/// One recorded signal, by meaning rather than by column name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Time `t`, s (column `t`).
    Time,
    /// Joint position `j`, rad or m (`q<j>`).
    Q(usize),
    /// Joint velocity `j` (`v<j>`).
    V(usize),
    /// Commanded torque `j`, N·m or N (`tau<j>`).
    Tau(usize),
    /// Path variable `l`, s (`l`).
    PathVariable,
    /// Delay `T`, s (`T`).
    Delay,
    /// `Ṫ`, 1 (`delay_rate`).
    DelayRate,
    /// Reference position `x_d` along axis 0, 1, 2 (`xd_x`, `xd_y`, `xd_z`), m.
    Reference(usize),
    /// Tool position along axis 0, 1, 2 (`x_x`, `x_y`, `x_z`), m.
    Tool(usize),
    /// Differential-IK residual (`ik_residual`).
    IkResidual,
    /// Normal force of contact `k` (index order), N (`F_<name>`).
    Force(usize),
    /// Penetration depth of contact `k`, m (`depth_<name>`).
    Depth(usize),
}

/// A group of recorded columns, by the name `[output] signals` gives it
/// (its columns' CSV prefix).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
pub enum SignalGroup {
    /// `t`: always recorded, listed or not.
    #[serde(rename = "t")]
    Time,
    /// `q<i>`.
    #[serde(rename = "q")]
    Q,
    /// `v<i>`.
    #[serde(rename = "v")]
    V,
    /// `tau<i>`.
    #[serde(rename = "tau")]
    Tau,
    /// `l`.
    #[serde(rename = "l")]
    PathVariable,
    /// `T`.
    #[serde(rename = "T")]
    Delay,
    /// `delay_rate`.
    #[serde(rename = "delay_rate")]
    DelayRate,
    /// `xd_x xd_y xd_z`.
    #[serde(rename = "xd")]
    Reference,
    /// `x_x x_y x_z`.
    #[serde(rename = "x")]
    Tool,
    /// `ik_residual`.
    #[serde(rename = "ik_residual")]
    IkResidual,
    /// `F_<contact>`.
    #[serde(rename = "F")]
    Force,
    /// `depth_<contact>`.
    #[serde(rename = "depth")]
    Depth,
}

impl std::fmt::Display for SignalGroup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Time => "t",
            Self::Q => "q",
            Self::V => "v",
            Self::Tau => "tau",
            Self::PathVariable => "l",
            Self::Delay => "T",
            Self::DelayRate => "delay_rate",
            Self::Reference => "xd",
            Self::Tool => "x",
            Self::IkResidual => "ik_residual",
            Self::Force => "F",
            Self::Depth => "depth",
        })
    }
}

impl SignalGroup {
    /// Every group, in column order.
    pub const ALL: [SignalGroup; 12] = [
        Self::Time,
        Self::Q,
        Self::V,
        Self::Tau,
        Self::PathVariable,
        Self::Delay,
        Self::DelayRate,
        Self::Reference,
        Self::Tool,
        Self::IkResidual,
        Self::Force,
        Self::Depth,
    ];

    /// The group of a signal.
    pub fn of(s: Signal) -> Self {
        match s {
            Signal::Time => Self::Time,
            Signal::Q(_) => Self::Q,
            Signal::V(_) => Self::V,
            Signal::Tau(_) => Self::Tau,
            Signal::PathVariable => Self::PathVariable,
            Signal::Delay => Self::Delay,
            Signal::DelayRate => Self::DelayRate,
            Signal::Reference(_) => Self::Reference,
            Signal::Tool(_) => Self::Tool,
            Signal::IkResidual => Self::IkResidual,
            Signal::Force(_) => Self::Force,
            Signal::Depth(_) => Self::Depth,
        }
    }
}

/// Records the signals of every `record_every`-th control tick (the first
/// included), and writes them to CSV.
///
/// Columns: `t`, `q<i>`, `v<i>`, `tau<i>` (joint order), `l`, `T`,
/// `delay_rate`, `xd_x xd_y xd_z` (reference), `x_x x_y x_z` (tool),
/// `ik_residual`, and per contact `F_<name>` (normal force) and
/// `depth_<name>`; of those, the [`SignalGroup`]s it keeps
/// ([`with_signals`](Self::with_signals); all by default). Rows are stored
/// flat, one `f64` per kept value.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    contact_names: Vec<String>,
    /// Per recorded contact: its index among the simulator's contacts.
    contacts: Vec<usize>,
    nv: usize,
    /// Per column of the full row: its index among the kept, if kept.
    kept: Vec<Option<usize>>,
    width: usize,
    every: usize,
    seen: u64,
    /// The full row of the tick being recorded (reused).
    row: Vec<f64>,
    values: Vec<f64>,
}

impl Recorder {
    /// A recorder for `nv` joints and the named contacts (the simulator's
    /// contacts `0..`, in order), recording every tick.
    pub fn new(nv: usize, contact_names: &[&str]) -> Self {
        let contacts: Vec<(usize, &str)> = contact_names.iter().copied().enumerate().collect();
        Self::of_contacts(nv, &contacts)
    }

    /// A recorder for `nv` joints and some of the simulator's contacts,
    /// each given by its index and name (a cell records the contacts it
    /// expects, not those of the other links), recording every tick.
    pub fn of_contacts(nv: usize, contacts: &[(usize, &str)]) -> Self {
        let full = 1 + 3 * nv + 10 + 2 * contacts.len();
        Self {
            contact_names: contacts.iter().map(|(_, s)| s.to_string()).collect(),
            contacts: contacts.iter().map(|(k, _)| *k).collect(),
            nv,
            kept: (0..full).map(Some).collect(),
            width: full,
            every: 1,
            seen: 0,
            row: Vec::with_capacity(full),
            values: Vec::new(),
        }
    }

    /// Keeps only the columns of `groups` (and `t`). Call before recording.
    pub fn with_signals(mut self, groups: &[SignalGroup]) -> Self {
        let mut next = 0;
        self.kept = self
            .full_groups()
            .into_iter()
            .map(|g| {
                (g == SignalGroup::Time || groups.contains(&g)).then(|| {
                    next += 1;
                    next - 1
                })
            })
            .collect();
        self.width = next;
        self
    }

    /// The group of every column of the full row, in order.
    fn full_groups(&self) -> Vec<SignalGroup> {
        let mut g = vec![SignalGroup::Time];
        for p in [SignalGroup::Q, SignalGroup::V, SignalGroup::Tau] {
            g.extend(std::iter::repeat_n(p, self.nv));
        }
        g.extend([
            SignalGroup::PathVariable,
            SignalGroup::Delay,
            SignalGroup::DelayRate,
        ]);
        g.extend([SignalGroup::Reference; 3]);
        g.extend([SignalGroup::Tool; 3]);
        g.push(SignalGroup::IkResidual);
        for _ in &self.contact_names {
            g.extend([SignalGroup::Force, SignalGroup::Depth]);
        }
        g
    }

    /// A record of columns from elsewhere (another simulator, a robot's
    /// log), by the CSV names of [`header`](Self::header); every column must
    /// be there, with the same length.
    pub fn from_columns(
        nv: usize,
        contact_names: &[&str],
        columns: &std::collections::HashMap<String, Vec<f64>>,
    ) -> Result<Self, String> {
        let mut rec = Self::new(nv, contact_names);
        let header = rec.header();
        let mut cols = Vec::with_capacity(header.len());
        for name in &header {
            cols.push(
                columns
                    .get(name)
                    .ok_or_else(|| format!("signals: no column '{name}'"))?,
            );
        }
        let rows = cols.first().map_or(0, |c| c.len());
        if let Some((name, c)) = header.iter().zip(&cols).find(|(_, c)| c.len() != rows) {
            return Err(format!(
                "signals: column '{name}' has {} values, 't' has {rows}",
                c.len()
            ));
        }
        rec.values.reserve(rows * header.len());
        for k in 0..rows {
            rec.values.extend(cols.iter().map(|c| c[k]));
        }
        rec.seen = rows as u64;
        Ok(rec)
    }

    /// Records only every `every`-th tick (0 is taken as 1).
    pub fn with_decimation(mut self, every: usize) -> Self {
        self.every = every.max(1);
        self
    }

    /// Number of recorded rows.
    pub fn len(&self) -> usize {
        self.values.len() / self.width.max(1)
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Contact names, index order.
    pub fn contact_names(&self) -> &[String] {
        &self.contact_names
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.nv
    }

    /// Row `k`, in the order of [`header`](Self::header).
    pub fn row(&self, k: usize) -> &[f64] {
        &self.values[k * self.width..(k + 1) * self.width]
    }

    /// Column names (the kept ones).
    pub fn header(&self) -> Vec<String> {
        self.full_header()
            .into_iter()
            .zip(&self.kept)
            .filter_map(|(name, k)| k.map(|_| name))
            .collect()
    }

    fn full_header(&self) -> Vec<String> {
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

    /// The column of a signal, if the recorder has it (a joint or contact
    /// index in range, its group kept).
    pub fn column_of(&self, s: Signal) -> Option<usize> {
        self.full_column_of(s)
            .and_then(|c| self.kept.get(c).copied().flatten())
    }

    fn full_column_of(&self, s: Signal) -> Option<usize> {
        let (nv, nc) = (self.nv, self.contact_names.len());
        let base = 1 + 3 * nv;
        match s {
            Signal::Time => Some(0),
            Signal::Q(j) => (j < nv).then_some(1 + j),
            Signal::V(j) => (j < nv).then_some(1 + nv + j),
            Signal::Tau(j) => (j < nv).then_some(1 + 2 * nv + j),
            Signal::PathVariable => Some(base),
            Signal::Delay => Some(base + 1),
            Signal::DelayRate => Some(base + 2),
            Signal::Reference(a) => (a < 3).then_some(base + 3 + a),
            Signal::Tool(a) => (a < 3).then_some(base + 6 + a),
            Signal::IkResidual => Some(base + 9),
            Signal::Force(k) => (k < nc).then_some(base + 10 + 2 * k),
            Signal::Depth(k) => (k < nc).then_some(base + 11 + 2 * k),
        }
    }

    /// A signal over the recorded rows (`None`: index out of range).
    pub fn signal(&self, s: Signal) -> Option<Vec<f64>> {
        let c = self.column_of(s)?;
        Some(
            self.values
                .iter()
                .skip(c)
                .step_by(self.width)
                .copied()
                .collect(),
        )
    }

    /// Recorded times, s.
    pub fn time(&self) -> Vec<f64> {
        self.signal(Signal::Time).unwrap_or_default()
    }

    /// Path variable `l`, s.
    pub fn path_variable(&self) -> Vec<f64> {
        self.signal(Signal::PathVariable).unwrap_or_default()
    }

    /// Delay `T`, s.
    pub fn delay(&self) -> Vec<f64> {
        self.signal(Signal::Delay).unwrap_or_default()
    }

    /// Normal force of the contact named `contact`, N (`None`: no such contact).
    pub fn force(&self, contact: &str) -> Option<Vec<f64>> {
        let k = self.contact_names.iter().position(|n| n == contact)?;
        self.signal(Signal::Force(k))
    }

    /// Index of a column by its CSV name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.header().iter().position(|h| h == name)
    }

    /// A whole column by its CSV name (`None`: no such column).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        Some(
            self.values
                .iter()
                .skip(i)
                .step_by(self.width)
                .copied()
                .collect(),
        )
    }

    /// Appends the full row of a tick: the columns of
    /// [`header`](Self::header) with every signal kept.
    fn push_row(row: &mut Vec<f64>, s: &SimSample, contacts: &[usize]) {
        row.push(s.t);
        row.extend_from_slice(s.q);
        row.extend_from_slice(s.v);
        row.extend_from_slice(s.tau);
        let g = &s.signals;
        row.extend([g.path_variable, g.delay, g.delay_rate]);
        row.extend(g.reference_position.iter());
        row.extend(g.tool_position.iter());
        row.push(g.ik_residual);
        for &k in contacts {
            match s.contacts.get(k) {
                Some(c) => row.extend([c.normal_force, c.depth]),
                None => row.extend([0.0, 0.0]),
            }
        }
    }

    /// Writes the CSV file.
    pub fn write_csv(&self, path: &Path) -> Result<(), std::io::Error> {
        let file = std::fs::File::create(path)?;
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
        w.write_record(self.header())
            .map_err(std::io::Error::other)?;
        for r in self.values.chunks(self.width) {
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
        let keep = self.seen % self.every as u64 == 0;
        self.seen += 1;
        if !keep {
            return;
        }
        let full = self.kept.len();
        if self.width == full {
            // Every signal kept (the default): straight into the record.
            Self::push_row(&mut self.values, s, &self.contacts);
        } else {
            self.row.clear();
            Self::push_row(&mut self.row, s, &self.contacts);
            let kept = self.row.iter().zip(&self.kept).filter(|(_, k)| k.is_some());
            self.values.extend(kept.map(|(x, _)| *x));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactState;

    fn sample<'a>(t: f64, q: &'a [f64], contacts: &'a [ContactState]) -> SimSample<'a> {
        SimSample {
            t,
            q,
            v: q,
            controller_state: &[],
            tau: q,
            contacts,
            signals: ControllerSignals::default(),
        }
    }

    #[test]
    fn kept_signals_are_the_full_records_columns() {
        let contacts = [ContactState::default()];
        let mut full = Recorder::new(2, &["table"]);
        let mut thin =
            Recorder::new(2, &["table"]).with_signals(&[SignalGroup::Tau, SignalGroup::Depth]);
        for k in 0..3 {
            let q = [k as f64, 10.0 + k as f64];
            full.observe(&sample(0.1 * k as f64, &q, &contacts));
            thin.observe(&sample(0.1 * k as f64, &q, &contacts));
        }
        assert_eq!(thin.header(), ["t", "tau0", "tau1", "depth_table"]);
        for name in thin.header() {
            assert_eq!(thin.column(&name), full.column(&name), "{name}");
        }
        assert_eq!(thin.row(2), &[0.2, 2.0, 12.0, 0.0]);
        assert_eq!(thin.column_of(Signal::Tau(1)), Some(2));
        assert_eq!(thin.column_of(Signal::Q(0)), None);
        assert_eq!(thin.signal(Signal::Force(0)), None);
        assert_eq!(full.header().len(), 1 + 3 * 2 + 10 + 2);
    }
}
