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
    /// Measured tool orientation `world_from_tool` as a unit quaternion,
    /// component 0..4 = x, y, z, w with w ≥ 0 (`x_qx x_qy x_qz x_qw`).
    ToolOrientation(usize),
    /// Reference orientation, the same components (`xd_qx` … `xd_qw`).
    ReferenceOrientation(usize),
    /// The plan's own, undelayed pose at its clock
    /// ([`ControllerSignals::planned_position`]): component 0..3 the
    /// position, m, 3..7 the quaternion x y z w (`xp_x xp_y xp_z xp_qx xp_qy
    /// xp_qz xp_qw`).
    Planned(usize),
    /// The wrench of contact `k` on the robot, world frame, about the
    /// world origin (Pinocchio's convention for a world-frame force),
    /// component 0..6 = fx fy fz (N) mx my mz (N·m): its total force
    /// applied at its contact point (`fx_<name>` … `mz_<name>`).
    Wrench(usize, usize),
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
    /// `x_qx x_qy x_qz x_qw`.
    #[serde(rename = "x_q")]
    ToolOrientation,
    /// `xd_qx xd_qy xd_qz xd_qw`.
    #[serde(rename = "xd_q")]
    ReferenceOrientation,
    /// `xp_x xp_y xp_z xp_qx xp_qy xp_qz xp_qw`.
    #[serde(rename = "xp")]
    Planned,
    /// `fx_<contact> fy_ fz_ mx_ my_ mz_`.
    #[serde(rename = "wrench")]
    Wrench,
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
            Self::ToolOrientation => "x_q",
            Self::ReferenceOrientation => "xd_q",
            Self::Planned => "xp",
            Self::Wrench => "wrench",
        })
    }
}

impl SignalGroup {
    /// Every group, in column order.
    pub const ALL: [SignalGroup; 16] = [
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
        Self::ToolOrientation,
        Self::ReferenceOrientation,
        Self::Planned,
        Self::Wrench,
    ];

    /// The groups a record from another simulator may leave out
    /// ([`Recorder::from_columns`]): those that only delayref's own
    /// simulator and controller record (the orientations, the plan's own
    /// pose, the contacts' wrenches).
    pub const OPTIONAL: [SignalGroup; 4] = [
        Self::ToolOrientation,
        Self::ReferenceOrientation,
        Self::Planned,
        Self::Wrench,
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
            Signal::ToolOrientation(_) => Self::ToolOrientation,
            Signal::ReferenceOrientation(_) => Self::ReferenceOrientation,
            Signal::Planned(_) => Self::Planned,
            Signal::Wrench(..) => Self::Wrench,
        }
    }
}

/// Records the signals of every `record_every`-th control tick (the first
/// included), and writes them to CSV.
///
/// Columns: `t`, `q<i>`, `v<i>`, `tau<i>` (joint order), `l`, `T`,
/// `delay_rate`, `xd_x xd_y xd_z` (reference), `x_x x_y x_z` (tool),
/// `ik_residual`, per contact `F_<name>` (normal force) and
/// `depth_<name>`, then the tool's and the reference's orientation
/// (`x_q*`, `xd_q*`), the plan's own pose (`xp_*`), and per contact its
/// wrench (`fx_<name>` … `mz_<name>`); of those, the [`SignalGroup`]s it keeps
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
        let full = Self::full_width(nv, contacts.len());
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

    /// The width of the full row: `t`, three blocks of `nv`, the ten path
    /// and pose columns, two per contact, the fifteen orientation and
    /// plan columns, six per contact.
    fn full_width(nv: usize, contacts: usize) -> usize {
        1 + 3 * nv + 10 + 2 * contacts + 15 + 6 * contacts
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
        g.extend([SignalGroup::ToolOrientation; 4]);
        g.extend([SignalGroup::ReferenceOrientation; 4]);
        g.extend([SignalGroup::Planned; 7]);
        for _ in &self.contact_names {
            g.extend([SignalGroup::Wrench; 6]);
        }
        g
    }

    /// A record of columns from elsewhere (another simulator, a robot's
    /// log), by the CSV names of [`header`](Self::header); every column must
    /// be there, with the same length, except that a group of
    /// [`SignalGroup::OPTIONAL`] may be left out whole (the record then
    /// does not keep it).
    pub fn from_columns(
        nv: usize,
        contact_names: &[&str],
        columns: &std::collections::HashMap<String, Vec<f64>>,
    ) -> Result<Self, String> {
        let full = Self::new(nv, contact_names);
        let names = full.full_header();
        let groups = full.full_groups();
        let absent = |g: SignalGroup| {
            SignalGroup::OPTIONAL.contains(&g)
                && names
                    .iter()
                    .zip(&groups)
                    .all(|(n, h)| *h != g || !columns.contains_key(n))
        };
        let kept: Vec<SignalGroup> = SignalGroup::ALL
            .into_iter()
            .filter(|g| !absent(*g))
            .collect();
        let mut rec = full.with_signals(&kept);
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
        for p in ["x_q", "xd_q"] {
            h.extend(["x", "y", "z", "w"].map(|c| format!("{p}{c}")));
        }
        h.extend(["x", "y", "z", "qx", "qy", "qz", "qw"].map(|c| format!("xp_{c}")));
        for n in &self.contact_names {
            h.extend(["fx", "fy", "fz", "mx", "my", "mz"].map(|c| format!("{c}_{n}")));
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
            Signal::ToolOrientation(i) => (i < 4).then_some(base + 10 + 2 * nc + i),
            Signal::ReferenceOrientation(i) => (i < 4).then_some(base + 14 + 2 * nc + i),
            Signal::Planned(i) => (i < 7).then_some(base + 18 + 2 * nc + i),
            Signal::Wrench(k, i) => (k < nc && i < 6).then_some(base + 25 + 2 * nc + 6 * k + i),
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
        row.extend(quaternion(&g.tool_rotation));
        row.extend(quaternion(&g.reference_rotation));
        row.extend(g.planned_position.iter());
        row.extend(quaternion(&g.planned_rotation));
        for &k in contacts {
            match s.contacts.get(k) {
                Some(c) => {
                    let m = c.point.cross(&c.force);
                    row.extend(c.force.iter().chain(m.iter()));
                }
                None => row.extend([0.0; 6]),
            }
        }
    }

    /// Writes the CSV file. Each value is written in the shortest form that
    /// reads back as the same `f64` (Rust's `{:e}`), so the file is the
    /// record exactly.
    pub fn write_csv(&self, path: &Path) -> Result<(), std::io::Error> {
        let file = std::fs::File::create(path)?;
        let mut w = csv::Writer::from_writer(std::io::BufWriter::new(file));
        w.write_record(self.header())
            .map_err(std::io::Error::other)?;
        for r in self.values.chunks(self.width) {
            w.write_record(r.iter().map(|x| format!("{x:e}")))
                .map_err(std::io::Error::other)?;
        }
        w.flush()?;
        let mut inner = w
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        inner.flush()
    }
}

/// A rotation as the unit quaternion `[x, y, z, w]` with `w ≥ 0` (one of
/// the two that give it), by Shepperd's method (nalgebra's), so a rotation
/// has one recorded form.
fn quaternion(r: &nalgebra::Matrix3<f64>) -> [f64; 4] {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(
        &nalgebra::Rotation3::from_matrix_unchecked(*r),
    );
    let c = q.coords;
    if c.w < 0.0 {
        [-c.x, -c.y, -c.z, -c.w]
    } else {
        [c.x, c.y, c.z, c.w]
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
        assert_eq!(full.header().len(), 1 + 3 * 2 + 10 + 2 + 15 + 6);
    }

    #[test]
    fn every_signal_has_the_column_its_name_says() {
        let rec = Recorder::new(2, &["a", "b"]);
        let header = rec.header();
        let named = |s: Signal| header[rec.column_of(s).unwrap()].clone();
        assert_eq!(named(Signal::Depth(1)), "depth_b");
        assert_eq!(named(Signal::ToolOrientation(0)), "x_qx");
        assert_eq!(named(Signal::ReferenceOrientation(3)), "xd_qw");
        assert_eq!(named(Signal::Planned(0)), "xp_x");
        assert_eq!(named(Signal::Planned(6)), "xp_qw");
        assert_eq!(named(Signal::Wrench(0, 0)), "fx_a");
        assert_eq!(named(Signal::Wrench(1, 5)), "mz_b");
        assert_eq!(rec.column_of(Signal::Wrench(2, 0)), None);
        assert_eq!(rec.column_of(Signal::Planned(7)), None);
        let groups = rec.full_groups();
        assert_eq!(groups.len(), header.len());
        let first_wrench = rec.column_of(Signal::Wrench(0, 0)).unwrap();
        for (i, name) in header.iter().enumerate() {
            // A wrench's columns are named by component (`fx_a`).
            let g = match groups[i] {
                SignalGroup::Wrench => {
                    ["fx_", "fy_", "fz_", "mx_", "my_", "mz_"][(i - first_wrench) % 6].to_string()
                }
                g => g.to_string(),
            };
            assert!(name.starts_with(&g), "{name} in group {g}");
        }
    }

    #[test]
    fn a_recorded_contact_wrench_is_its_force_at_its_point() {
        let contact = ContactState {
            active: true,
            normal_force: 3.0,
            point: nalgebra::Vector3::new(1.0, 2.0, 0.5),
            force: nalgebra::Vector3::new(0.5, -0.25, 3.0),
            ..ContactState::default()
        };
        let mut rec = Recorder::new(1, &["table"]);
        rec.observe(&sample(0.0, &[0.1], &[contact]));
        let w: Vec<f64> = (0..6)
            .map(|i| rec.signal(Signal::Wrench(0, i)).unwrap()[0])
            .collect();
        // (1, 2, 0.5) × (0.5, −0.25, 3) by hand.
        assert_eq!(w, [0.5, -0.25, 3.0, 6.125, -2.75, -1.25]);
        // Identity rotations by default: the quaternion (0, 0, 0, 1).
        let quat: Vec<f64> = (0..4)
            .map(|i| rec.signal(Signal::ToolOrientation(i)).unwrap()[0])
            .collect();
        assert_eq!(quat, [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn quaternions_are_the_rotation_with_w_not_negative() {
        // A half turn about (1, 1, 0)/√2 and a 300° turn about z (whose
        // quaternion from the matrix could come out with w < 0).
        let half = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(nalgebra::Vector3::new(1.0, 1.0, 0.0)),
            std::f64::consts::PI,
        );
        let q = quaternion(half.matrix());
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[0] - s).abs() < 1e-15 && (q[1] - s).abs() < 1e-15);
        assert!(q[2].abs() < 1e-15 && q[3].abs() < 1e-15);
        let turn = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Vector3::z_axis(),
            5.0 * std::f64::consts::FRAC_PI_3,
        );
        let q = quaternion(turn.matrix());
        // cos(150°) < 0, so the other sign: (0, 0, −sin 150°, −cos 150°).
        assert!(
            (q[2] + 0.5).abs() < 1e-15 && (q[3] - 0.75f64.sqrt()).abs() < 1e-15,
            "{q:?}"
        );
    }

    #[test]
    fn columns_from_elsewhere_may_leave_out_the_optional_groups_whole() {
        let full = Recorder::new(1, &["table"]);
        let header = full.header();
        let all: std::collections::HashMap<String, Vec<f64>> =
            header.iter().map(|n| (n.clone(), vec![1.0, 2.0])).collect();
        assert_eq!(
            Recorder::from_columns(1, &["table"], &all)
                .unwrap()
                .header(),
            header
        );
        let optional = |n: &str| {
            [
                "x_q", "xd_q", "xp_", "fx_", "fy_", "fz_", "mx_", "my_", "mz_",
            ]
            .iter()
            .any(|p| n.starts_with(p))
        };
        let legacy: std::collections::HashMap<String, Vec<f64>> = all
            .iter()
            .filter(|(n, _)| !optional(n))
            .map(|(n, v)| (n.clone(), v.clone()))
            .collect();
        let rec = Recorder::from_columns(1, &["table"], &legacy).unwrap();
        assert_eq!(rec.header().len(), 1 + 3 + 10 + 2);
        assert_eq!(rec.column_of(Signal::Planned(0)), None);
        // Part of a group is an error that names the missing column.
        let mut part = legacy.clone();
        part.insert("xp_x".into(), vec![0.0, 0.0]);
        let e = Recorder::from_columns(1, &["table"], &part).unwrap_err();
        assert!(e.contains("'xp_y'"), "{e}");
        // A required column is never optional.
        let mut short = legacy;
        short.remove("F_table");
        assert!(Recorder::from_columns(1, &["table"], &short)
            .unwrap_err()
            .contains("'F_table'"));
    }
}
