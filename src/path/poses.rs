//! Paths from a list of tool poses, as CAM software writes them:
//! [`PoseList`] read from CSV (errors as `file:line: reason`), and
//! [`PosePath`], the path fitted through it with the analytic derivatives
//! every [`Path`] has.
//!
//! ## The file
//!
//! A header row, then one pose per row; `#` starts a comment line. The
//! columns, by name, in any order:
//! * `t` (optional): the time stamp, s. Stamps must increase; the path's
//!   `l` is `t − t₀`. Without `t`, the scenario gives a timing law and the
//!   path is run by it over its chord length;
//! * `x`, `y`, `z`: the tool frame's position, world, m;
//! * the orientation `world_from_tool`, either as the quaternion `qx`, `qy`,
//!   `qz`, `qw` (unit within 10⁻⁶; it is then normalised) or as `roll`,
//!   `pitch`, `yaw`, rad (fixed axes x, y, z: `R = Rz(yaw) Ry(pitch)
//!   Rx(roll)`, as URDF's `rpy`).
//!
//! Any other column is refused, as are a missing one, a row with more or
//! fewer fields than the header, a value that is not a finite number, a
//! stamp that repeats or goes back, a position that repeats the row
//! before's (without stamps: a zero-length chord) and an orientation more
//! than [`MAX_TURN`] from the first one's.
//!
//! ## The fit
//!
//! The parameter `τ` is the stamp (`t − t₀`) or, without stamps, the
//! chord length `Σ |p_k − p_{k−1}|`.
//! * **Position**: a cubic spline through every pose in `τ` (C², the poses
//!   interpolated exactly), clamped at its ends: at rest with stamps, so the
//!   path starts and ends still like every other; along the first and last
//!   chord without (the timing law then starts and stops it).
//! * **Orientation**: `R(τ) = R₀ Exp(φ(τ))`, with `φ` the cubic spline of
//!   the rotation vectors `φ_k = log(R₀ᵀ R_k)` (clamped the same way): C²
//!   on SO(3) inside the chart around the first orientation `R₀`, which
//!   covers every rotation less than π from it. The world angular velocity
//!   is `ω = R₀ J_l(φ) φ̇` (`J_l` the left Jacobian of SO(3)) and its rate
//!   `ω̇ = R₀ (J̇_l φ̇ + J_l φ̈)`, both in closed form (a series near
//!   `φ = 0`).
//!
//! Without stamps, a timing law `s(l)` runs the chord length: the speed it
//! sets is along `τ`, which is the arc length to within the chords'
//! sagitta (for poses 10 mm apart on a 5 mm radius, some 1 %).

use std::path::{Path as FilePath, PathBuf};

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::{Path, PathPoint, TimingLaw};
use crate::spatial::{rotation_log, skew};

/// The largest turn of a pose from the first pose's orientation, rad
/// (170°): the orientation's chart (`log` around the first) covers
/// rotations below π, and near π its rotation vector turns fast.
pub const MAX_TURN: f64 = 170.0 * std::f64::consts::PI / 180.0;

/// A quaternion's norm may differ from 1 by this much (the file's rounding).
pub const QUATERNION_TOLERANCE: f64 = 1e-6;

/// One pose of a list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Position, world, m.
    pub position: Vector3<f64>,
    /// `world_from_tool`.
    pub rotation: Matrix3<f64>,
}

/// A list of tool poses, and their time stamps if it has them.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseList {
    /// The poses, in order.
    pub poses: Vec<Pose>,
    /// Each pose's time stamp, s, when the file has a `t` column.
    pub times: Option<Vec<f64>>,
    /// Each pose's line in its file (1 is the header).
    pub lines: Vec<u64>,
}

/// What is wrong with a pose file: `file:line: reason`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}:{line}: {fault}", path.display())]
pub struct PoseListError {
    /// The file.
    pub path: PathBuf,
    /// The line at fault (1: the header; 0: the file as a whole).
    pub line: u64,
    /// What is wrong there.
    pub fault: PoseFault,
}

/// What is wrong with a line of a pose file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PoseFault {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Io(std::io::ErrorKind),
    /// Not CSV (an unterminated quote, invalid UTF-8).
    #[error("not CSV: {0}")]
    Csv(String),
    /// A column the header lacks.
    #[error("no column '{0}' (a pose list has x, y, z and qx, qy, qz, qw or roll, pitch, yaw, and t if stamped)")]
    MissingColumn(&'static str),
    /// Both orientation forms, or neither.
    #[error("give the orientation as qx, qy, qz, qw or as roll, pitch, yaw, not {0}")]
    Orientation(&'static str),
    /// A column the header names that a pose list has not.
    #[error(
        "unknown column '{0}' (a pose list has t, x, y, z and qx, qy, qz, qw or roll, pitch, yaw)"
    )]
    UnknownColumn(String),
    /// A column named twice.
    #[error("column '{0}' is named twice")]
    DuplicateColumn(String),
    /// A row with another number of fields than the header.
    #[error("{got} fields, the header has {want}")]
    Fields {
        /// The row's.
        got: usize,
        /// The header's.
        want: usize,
    },
    /// A field that is not a finite number.
    #[error("'{column}' is not a finite number: '{text}'")]
    NotANumber {
        /// The column.
        column: &'static str,
        /// The field.
        text: String,
    },
    /// A quaternion whose norm is not 1.
    #[error("the quaternion's norm is {norm}, not 1 (within {QUATERNION_TOLERANCE})")]
    Quaternion {
        /// Its norm.
        norm: f64,
    },
    /// A stamp equal to the one before.
    #[error("time {time} s repeats line {previous}'s (stamps must increase)")]
    RepeatedTime {
        /// The stamp, s.
        time: f64,
        /// The line of the pose before.
        previous: u64,
    },
    /// A stamp before the one before.
    #[error("time {time} s is before line {previous}'s {before} s (stamps must increase)")]
    TimeBackwards {
        /// The stamp, s.
        time: f64,
        /// The line of the pose before.
        previous: u64,
        /// Its stamp, s.
        before: f64,
    },
    /// Without stamps, a position equal to the one before (a chord of
    /// length zero has no direction to run along).
    #[error("the position repeats line {previous}'s: without time stamps, consecutive poses must differ in position")]
    RepeatedPosition {
        /// The line of the pose before.
        previous: u64,
    },
    /// An orientation too far from the first one's.
    #[error("the orientation is {degrees:.1}° from the first pose's; a pose list must stay within {max:.0}° of it", max = MAX_TURN.to_degrees())]
    Turn {
        /// Its angle from the first orientation, degrees.
        degrees: f64,
    },
    /// Fewer than two poses.
    #[error("{0} pose(s): a pose list needs at least two")]
    TooFew(usize),
}

const POSITION: [&str; 3] = ["x", "y", "z"];
const QUATERNION: [&str; 4] = ["qx", "qy", "qz", "qw"];
const RPY: [&str; 3] = ["roll", "pitch", "yaw"];

/// The column of each name a pose list reads, from the header.
struct Columns {
    t: Option<usize>,
    position: [usize; 3],
    orientation: Orientation,
    width: usize,
}

enum Orientation {
    Quaternion([usize; 4]),
    Rpy([usize; 3]),
}

impl Columns {
    fn of(header: &csv::StringRecord) -> Result<Self, PoseFault> {
        let names: Vec<&str> = header.iter().map(str::trim).collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(PoseFault::DuplicateColumn(n.to_string()));
            }
            let known =
                *n == "t" || POSITION.contains(n) || QUATERNION.contains(n) || RPY.contains(n);
            if !known {
                return Err(PoseFault::UnknownColumn(n.to_string()));
            }
        }
        let find = |c: &str| names.iter().position(|n| *n == c);
        let need = |c: &'static str| find(c).ok_or(PoseFault::MissingColumn(c));
        let position = [need("x")?, need("y")?, need("z")?];
        let has_q = QUATERNION.iter().any(|c| find(c).is_some());
        let has_rpy = RPY.iter().any(|c| find(c).is_some());
        let orientation = match (has_q, has_rpy) {
            (true, true) => return Err(PoseFault::Orientation("both")),
            (false, false) => return Err(PoseFault::Orientation("neither")),
            (true, false) => {
                Orientation::Quaternion([need("qx")?, need("qy")?, need("qz")?, need("qw")?])
            }
            (false, true) => Orientation::Rpy([need("roll")?, need("pitch")?, need("yaw")?]),
        };
        Ok(Self {
            t: find("t"),
            position,
            orientation,
            width: names.len(),
        })
    }

    /// One row's stamp and pose.
    fn row(&self, r: &csv::StringRecord) -> Result<(Option<f64>, Pose), PoseFault> {
        if r.len() != self.width {
            return Err(PoseFault::Fields {
                got: r.len(),
                want: self.width,
            });
        }
        let num = |i: usize, column: &'static str| -> Result<f64, PoseFault> {
            let text = r[i].trim();
            text.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| PoseFault::NotANumber {
                    column,
                    text: text.to_string(),
                })
        };
        let t = self.t.map(|i| num(i, "t")).transpose()?;
        let p = self.position;
        let position = Vector3::new(num(p[0], "x")?, num(p[1], "y")?, num(p[2], "z")?);
        let rotation = match self.orientation {
            Orientation::Quaternion(c) => {
                let (x, y, z, w) = (
                    num(c[0], "qx")?,
                    num(c[1], "qy")?,
                    num(c[2], "qz")?,
                    num(c[3], "qw")?,
                );
                let norm = (x * x + y * y + z * z + w * w).sqrt();
                if (norm - 1.0).abs() > QUATERNION_TOLERANCE {
                    return Err(PoseFault::Quaternion { norm });
                }
                UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
                    .to_rotation_matrix()
                    .into_inner()
            }
            Orientation::Rpy(c) => Rotation3::from_euler_angles(
                num(c[0], "roll")?,
                num(c[1], "pitch")?,
                num(c[2], "yaw")?,
            )
            .into_inner(),
        };
        Ok((t, Pose { position, rotation }))
    }
}

impl PoseList {
    /// Reads a pose file (see the module's documentation).
    pub fn from_csv_file(path: &FilePath) -> Result<Self, PoseListError> {
        let at = |line: u64, fault: PoseFault| PoseListError {
            path: path.to_path_buf(),
            line,
            fault,
        };
        let text = std::fs::read(path).map_err(|e| at(0, PoseFault::Io(e.kind())))?;
        Self::from_csv(&text).map_err(|(line, fault)| at(line, fault))
    }

    /// Reads pose-file text; an error is the line and what is wrong there.
    pub fn from_csv(text: &[u8]) -> Result<Self, (u64, PoseFault)> {
        let mut reader = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text);
        let line_of = |e: &csv::Error| e.position().map_or(0, |p| p.line());
        let header = reader
            .headers()
            .map_err(|e| (line_of(&e), PoseFault::Csv(e.to_string())))?
            .clone();
        let header_line = header.position().map_or(1, |p| p.line());
        let columns = Columns::of(&header).map_err(|f| (header_line, f))?;
        let mut list = PoseList {
            poses: Vec::new(),
            times: columns.t.map(|_| Vec::new()),
            lines: Vec::new(),
        };
        for record in reader.records() {
            let record = record.map_err(|e| (line_of(&e), PoseFault::Csv(e.to_string())))?;
            let line = record.position().map_or(0, |p| p.line());
            let (t, pose) = columns.row(&record).map_err(|f| (line, f))?;
            list.check_next(t, &pose).map_err(|f| (line, f))?;
            if let (Some(times), Some(t)) = (list.times.as_mut(), t) {
                times.push(t);
            }
            list.poses.push(pose);
            list.lines.push(line);
        }
        if list.poses.len() < 2 {
            return Err((0, PoseFault::TooFew(list.poses.len())));
        }
        Ok(list)
    }

    /// The checks of a pose against the ones before it.
    fn check_next(&self, t: Option<f64>, pose: &Pose) -> Result<(), PoseFault> {
        let (Some(last), Some(&previous)) = (self.poses.last(), self.lines.last()) else {
            return Ok(());
        };
        match (t, self.times.as_ref().and_then(|v| v.last())) {
            (Some(t), Some(&before)) if t == before => {
                return Err(PoseFault::RepeatedTime { time: t, previous });
            }
            (Some(t), Some(&before)) if t < before => {
                return Err(PoseFault::TimeBackwards {
                    time: t,
                    previous,
                    before,
                });
            }
            (None, _) if pose.position == last.position => {
                return Err(PoseFault::RepeatedPosition { previous });
            }
            _ => {}
        }
        let turn = rotation_log(&(self.poses[0].rotation.transpose() * pose.rotation)).norm();
        if turn > MAX_TURN {
            return Err(PoseFault::Turn {
                degrees: turn.to_degrees(),
            });
        }
        Ok(())
    }
}

/// A clamped cubic spline of 3-vectors: knots `τ_k`, values `y_k`, and the
/// second derivatives `m_k` that make it C² with the given end slopes.
#[derive(Clone, Debug)]
struct Spline {
    knots: Vec<f64>,
    values: Vec<Vector3<f64>>,
    second: Vec<Vector3<f64>>,
}

impl Spline {
    /// The spline through `(knots, values)` (knots increasing, at least two)
    /// with slopes `start` and `end` at its ends, by the tridiagonal
    /// (Thomas) solve of the clamped conditions.
    fn clamped(
        knots: Vec<f64>,
        values: Vec<Vector3<f64>>,
        start: Vector3<f64>,
        end: Vector3<f64>,
    ) -> Self {
        let n = knots.len();
        let h: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
        let slope = |k: usize| (values[k + 1] - values[k]) / h[k];
        // Rows: (sub, diag, sup) · m = rhs.
        let mut diag = vec![0.0; n];
        let mut sup = vec![0.0; n];
        let mut sub = vec![0.0; n];
        let mut rhs = vec![Vector3::zeros(); n];
        diag[0] = 2.0 * h[0];
        sup[0] = h[0];
        rhs[0] = (slope(0) - start) * 6.0;
        for k in 1..n - 1 {
            sub[k] = h[k - 1];
            diag[k] = 2.0 * (h[k - 1] + h[k]);
            sup[k] = h[k];
            rhs[k] = (slope(k) - slope(k - 1)) * 6.0;
        }
        sub[n - 1] = h[n - 2];
        diag[n - 1] = 2.0 * h[n - 2];
        rhs[n - 1] = (end - slope(n - 2)) * 6.0;
        for k in 1..n {
            let w = sub[k] / diag[k - 1];
            diag[k] -= w * sup[k - 1];
            let r = rhs[k - 1] * w;
            rhs[k] -= r;
        }
        let mut second = vec![Vector3::zeros(); n];
        second[n - 1] = rhs[n - 1] / diag[n - 1];
        for k in (0..n - 1).rev() {
            second[k] = (rhs[k] - second[k + 1] * sup[k]) / diag[k];
        }
        Self {
            knots,
            values,
            second,
        }
    }

    fn end(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    /// Value, slope and second derivative at `tau` (inside the knots).
    fn eval(&self, tau: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let k = self
            .knots
            .partition_point(|&x| x <= tau)
            .clamp(1, self.knots.len() - 1)
            - 1;
        let h = self.knots[k + 1] - self.knots[k];
        let a = (self.knots[k + 1] - tau) / h;
        let b = (tau - self.knots[k]) / h;
        let (y0, y1, m0, m1) = (
            self.values[k],
            self.values[k + 1],
            self.second[k],
            self.second[k + 1],
        );
        let y = y0 * a + y1 * b + (m0 * (a * a * a - a) + m1 * (b * b * b - b)) * (h * h / 6.0);
        let dy = (y1 - y0) / h + (m1 * (3.0 * b * b - 1.0) - m0 * (3.0 * a * a - 1.0)) * (h / 6.0);
        let ddy = m0 * a + m1 * b;
        (y, dy, ddy)
    }
}

/// The left Jacobian of SO(3) at `phi` and its rate along `dphi`:
/// `J_l = I + a [φ]× + b [φ]×²` with `a = (1 − cos θ)/θ²`,
/// `b = (θ − sin θ)/θ³`, and `J̇_l = ȧ [φ]× + a [φ̇]× + ḃ [φ]×² + b ([φ̇]×[φ]× + [φ]×[φ̇]×)`,
/// `ȧ = A (φ·φ̇)`, `ḃ = B (φ·φ̇)` with `A = a′/θ`, `B = b′/θ`.
fn left_jacobian(phi: &Vector3<f64>, dphi: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let t2 = phi.norm_squared();
    let (a, b, big_a, big_b) = if t2 < 0.05 * 0.05 {
        // Taylor series; the next terms are below 1e-13 here.
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
            -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0,
            -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0,
        )
    } else {
        let t = t2.sqrt();
        let (s, c) = t.sin_cos();
        (
            (1.0 - c) / t2,
            (t - s) / (t2 * t),
            (t * s - 2.0 * (1.0 - c)) / (t2 * t2),
            (3.0 * s - t * c - 2.0 * t) / (t2 * t2 * t),
        )
    };
    let (p, dp) = (skew(phi), skew(dphi));
    let pp = p * p;
    let j = Matrix3::identity() + p * a + pp * b;
    let rate = phi.dot(dphi);
    let jd = p * (big_a * rate) + dp * a + pp * (big_b * rate) + (dp * p + p * dp) * b;
    (j, jd)
}

/// The path fitted through a [`PoseList`] (see the module's documentation).
#[derive(Clone, Debug)]
pub struct PosePath {
    position: Spline,
    orientation: Spline,
    /// `R₀`, the chart's centre.
    base: Matrix3<f64>,
    /// Without stamps, the timing law over the chord length.
    timing: Option<Box<dyn TimingLaw>>,
}

impl PosePath {
    /// The fit through `list`, run by its stamps, or, when it has none, by
    /// `timing` over its chord length ([`chord_length`](Self::chord_length));
    /// `None` when the list has stamps and a timing law is given too, or
    /// has neither, or the timing law covers another length.
    pub fn new(list: &PoseList, timing: Option<Box<dyn TimingLaw>>) -> Option<Self> {
        let poses = &list.poses;
        let base = poses[0].rotation;
        let knots: Vec<f64> = match (&list.times, &timing) {
            (Some(times), None) => times.iter().map(|t| t - times[0]).collect(),
            (None, Some(_)) => chords(poses),
            _ => return None,
        };
        let n = poses.len();
        let positions: Vec<Vector3<f64>> = poses.iter().map(|p| p.position).collect();
        let phis: Vec<Vector3<f64>> = poses
            .iter()
            .map(|p| rotation_log(&(base.transpose() * p.rotation)))
            .collect();
        let end_slopes = |v: &[Vector3<f64>]| match timing {
            Some(_) => (
                (v[1] - v[0]) / (knots[1] - knots[0]),
                (v[n - 1] - v[n - 2]) / (knots[n - 1] - knots[n - 2]),
            ),
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let (p0, p1) = end_slopes(&positions);
        let (o0, o1) = end_slopes(&phis);
        let path = Self {
            position: Spline::clamped(knots.clone(), positions, p0, p1),
            orientation: Spline::clamped(knots, phis, o0, o1),
            base,
            timing,
        };
        let covers = path.timing.as_ref().is_none_or(|t| {
            (t.length() - path.position.end()).abs() <= 1e-9 * path.position.end().max(1.0)
        });
        covers.then_some(path)
    }

    /// The chord length of a list, `Σ |p_k − p_{k−1}|`, m: the length a
    /// timing law for it must cover.
    pub fn chord_length(list: &PoseList) -> f64 {
        chords(&list.poses).last().copied().unwrap_or(0.0)
    }

    /// The fit's parameter range, `[0, τ_end]` (s with stamps, m without).
    pub fn parameter_end(&self) -> f64 {
        self.position.end()
    }
}

/// The cumulative chord lengths, starting at 0.
fn chords(poses: &[Pose]) -> Vec<f64> {
    let mut s = Vec::with_capacity(poses.len());
    let mut total = 0.0;
    s.push(0.0);
    for w in poses.windows(2) {
        total += (w[1].position - w[0].position).norm();
        s.push(total);
    }
    s
}

impl Path for PosePath {
    fn duration(&self) -> f64 {
        self.timing
            .as_ref()
            .map_or(self.position.end(), |t| t.duration())
    }

    fn sample(&self, l: f64) -> PathPoint {
        let end = self.position.end();
        // τ, τ̇ and τ̈ in l: the stamps themselves, or the timing law.
        let (tau, td, tdd) = match &self.timing {
            Some(t) => t.eval(l),
            None if l <= 0.0 => (0.0, 0.0, 0.0),
            None if l >= end => (end, 0.0, 0.0),
            None => (l, 1.0, 0.0),
        };
        let tau = tau.clamp(0.0, end);
        let (p, dp, ddp) = self.position.eval(tau);
        let (phi, dphi, ddphi) = self.orientation.eval(tau);
        let rotation = self.base * Rotation3::new(phi).matrix();
        let (j, jd) = left_jacobian(&phi, &dphi);
        // ω and ω̇ per unit τ, then by the chain rule in l.
        let w = self.base * (j * dphi);
        let wd = self.base * (jd * dphi + j * ddphi);
        PathPoint {
            position: p,
            rotation,
            velocity: dp * td,
            angular_velocity: w * td,
            acceleration: ddp * (td * td) + dp * tdd,
            angular_acceleration: wd * (td * td) + w * tdd,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spline_interpolates_and_is_c2_with_its_end_slopes() {
        let knots = vec![0.0, 0.4, 1.0, 1.3, 2.0];
        let values: Vec<Vector3<f64>> = knots
            .iter()
            .map(|&x: &f64| Vector3::new(x.sin(), x * x, 1.0 - x))
            .collect();
        let (s0, s1) = (Vector3::new(1.0, 0.0, -1.0), Vector3::new(-0.4, 4.0, -1.0));
        let s = Spline::clamped(knots.clone(), values.clone(), s0, s1);
        for (k, &x) in knots.iter().enumerate() {
            assert!((s.eval(x).0 - values[k]).norm() < 1e-14);
        }
        assert!((s.eval(0.0).1 - s0).norm() < 1e-13 && (s.eval(2.0).1 - s1).norm() < 1e-13);
        for &x in &knots[1..4] {
            let (l, r) = (s.eval(x - 1e-12), s.eval(x + 1e-12));
            assert!(
                (l.1 - r.1).norm() < 1e-9 && (l.2 - r.2).norm() < 1e-9,
                "C² at {x}"
            );
        }
        // A straight line is its own spline: the third component.
        assert!((s.eval(0.7).0.z - 0.3).abs() < 1e-14);
    }

    #[test]
    fn the_left_jacobian_and_its_rate_match_finite_differences() {
        let h = 1e-6;
        for phi in [
            Vector3::new(0.3, -1.1, 0.7),
            Vector3::new(0.01, 0.02, -0.015),
            Vector3::new(2.5, 0.4, -1.0),
        ] {
            let dphi = Vector3::new(-0.4, 0.9, 0.2);
            let (j, jd) = left_jacobian(&phi, &dphi);
            // Ṙ Rᵀ = [J_l φ̇]× for R = Exp(φ(t)).
            let r = |t: f64| *Rotation3::new(phi + dphi * t).matrix();
            let rdot = (r(h) - r(-h)) / (2.0 * h);
            let m = rdot * r(0.0).transpose();
            let w = Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)]);
            assert!((w - j * dphi).norm() < 1e-8, "{phi}: {w} vs {}", j * dphi);
            let jt = |t: f64| left_jacobian(&(phi + dphi * t), &dphi).0;
            let fd = (jt(h) - jt(-h)) / (2.0 * h);
            assert!((fd - jd).norm() < 1e-7, "{phi}: J̇");
        }
    }
}
