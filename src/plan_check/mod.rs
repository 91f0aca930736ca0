//! **Plan checks** before a run (`delayref check`, `Scenario.check()` in
//! Python): can the arm do what the plan asks, at the poses DRC's delayed
//! reference can take? Nothing is simulated.
//!
//! # What is checked
//! The planned path `g(l)` is sampled so that consecutive samples are at
//! most [`CheckSettings::position_spacing`] apart in position,
//! [`angle_spacing`](CheckSettings::angle_spacing) in orientation (the
//! chord: the angle of `R₁ᵀ R₂`) and [`time_spacing`](CheckSettings::time_spacing)
//! in `l`. At each sample ([`sample`]):
//! * **reach**: damped-least-squares IK from the previous sample's joints
//!   ([`control::inverse_kinematics`](crate::control::inverse_kinematics)); a
//!   residual above [`reach_residual`](CheckSettings::reach_residual) is out
//!   of reach;
//! * **joint ranges**: the URDF's, less [`joint_margin`](CheckSettings::joint_margin);
//! * **speeds and accelerations** at the planned timing (`dl/dt = 1`, the
//!   fastest DRC goes): `q̇ = J⁺ g′(l)`, `q̈ = J⁺ (g″(l) − J̇ q̇)`, with `J⁺`
//!   the minimum-norm pseudo-inverse of the tool Jacobian's tracked rows,
//!   against the URDF's velocity limits and the acceleration limits;
//! * **singularities**: the smallest singular value of those rows;
//! * **torques**: RNEA at `(q, q̇, q̈)` less `Jᵀ f` of the planned contact
//!   force, each law's equilibrium force `c(F) = 1` (`1/α` for the linear
//!   law) along the object's normal at the nearest point, where the plan
//!   goes into the object (with several contacts at once each gets its
//!   own law's force, more than their shared `Σ c(Fᵢ) = 1` gives: the
//!   check errs on the safe side); against the URDF's effort limits (those of
//!   `[limits]`). With torque-aware timing the limits binding is
//!   information ([`TimingBind`]), not a violation, unless the torques at
//!   rest already exceed them;
//! * **collisions**: every moving link's collision shapes against every
//!   object it carries no law with. The links of the tool's rigid body
//!   (moved by the tool frame's joint: the flange, the tool) may touch the
//!   objects the laws press on, as the tool may; links fixed to the world
//!   (the base) are where the user mounted them and are not checked. A
//!   plane ([`EnvShape::Plane`](crate::contact::EnvShape::Plane)) is a
//!   surface without extent: a link already under it at the start (an arm
//!   mounted below the table's top) is on its other side and is not
//!   checked against it, which the report lists;
//! * **self-collision**: every pair of the arm's link shapes that can move
//!   relative to each other, less the allowed list ([`SelfCollision`]).
//!
//! Where DRC's delay is directional ([`DelayMode::Directional`],
//! [`DelayMode::SurfaceNormal`]) and the sample is planned into a law's
//! object, the pose **backed up** along the delayed direction to the
//! object's surface is checked too (reach, ranges, singularity,
//! collisions): the force holds the reference there. Under the scalar
//! delay the reference is `g(l′)` for some `l′ ≤ l`, a pose already sampled.
//!
//! # Report
//! [`CheckReport`]: the first violation of each kind with its `l`, planned
//! time, pose, joints, link and object and the reason; how many samples
//! had each kind; the margins along `l` for a plot; and every check not
//! made, with why (acceleration limits not known, a bore's force).

mod report;
mod settings;

pub use report::{
    AccelerationLimits, CheckReport, Finding, FindingKind, Margin, NotChecked, Place, PoseKind,
    TimingBind, Violation,
};
pub use settings::{CheckSettings, CheckSettingsError, SettingRule};

use nalgebra::{DMatrix, DVector, Matrix6xX, Vector3, Vector6};

use crate::cell::Cell;
use crate::contact::{ContactError, ContactModel, RobotShapes, SelfCollision, SelfCollisionError};
use crate::control::{inverse_kinematics, IkOptions};
use crate::drc::DelayMode;
use crate::dynamics::{self, DynamicsError};
use crate::model::{FrameId, Model};
use crate::path::{Path, PathPoint};
use crate::spatial::Se3;
use crate::Data;

/// Why a plan could not be checked (a violation is a report, not an error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    /// A setting is out of range.
    #[error(transparent)]
    Settings(#[from] CheckSettingsError),
    /// The path has no length in `l`.
    #[error("the path's duration is {0} s: there is nothing to check")]
    EmptyPath(f64),
    /// The path gives a non-finite pose.
    #[error("the path's pose at l = {0} s is not finite")]
    NonFinitePath(f64),
    /// The kinematics or dynamics failed.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The arm's collision shapes could not be paired with the objects.
    #[error(transparent)]
    Contact(#[from] ContactError),
    /// The arm's shapes could not be paired with each other (a link of the
    /// allowed list that the model does not have).
    #[error(transparent)]
    SelfCollision(#[from] SelfCollisionError),
}

/// Largest distance reported as clearance, m (the margins' cap).
const CLEARANCE_CAP: f64 = 1.0;
/// Singular values below this are zero in `J⁺`.
const PINV_EPS: f64 = 1e-12;
/// Smallest `|n_delay · n_surface|` a backed-up pose divides by.
const MIN_COSINE: f64 = 0.1;

/// Checks `cell`'s plan; see the [module docs](self).
///
/// `allowed` lists the link pairs that may touch (MoveIt's
/// `disable_collisions`); `None` takes the bundled robot's list
/// ([`Robot::allowed_collisions`](crate::robots::Robot::allowed_collisions))
/// for a robot of [`crate::robots`], found by its URDF name, and none for
/// another. Adjacent links are never paired ([`SelfCollision`]).
pub fn check(
    cell: &Cell,
    settings: &CheckSettings,
    allowed: Option<&[[String; 2]]>,
) -> Result<CheckReport, CheckError> {
    let model = cell.model();
    settings.validate(model.nv())?;
    let path = cell.controller().path();
    let ls = sample(path, settings)?;
    let bundled: Vec<[String; 2]>;
    let allowed = match allowed {
        Some(a) => a,
        None => {
            bundled = crate::robots::by_robot_name(model.name())
                .map(|r| {
                    r.allowed_collisions
                        .iter()
                        .map(|[a, b]| [a.to_string(), b.to_string()])
                        .collect()
                })
                .unwrap_or_default();
            &bundled
        }
    };
    let arm = SelfCollision::new(model, cell.tool(), allowed)?;
    let mut checker = Checker::new(cell, settings, arm)?;
    for &l in &ls {
        checker.sample(l, &path.sample(l))?;
    }
    Ok(checker.finish(ls.len()))
}

/// The path's sample points: from 0 to `l_f`, each step halved until the
/// two poses are within the spacing.
pub fn sample(path: &dyn Path, settings: &CheckSettings) -> Result<Vec<f64>, CheckError> {
    let lf = path.duration();
    if !(lf.is_finite() && lf > 0.0) {
        return Err(CheckError::EmptyPath(lf));
    }
    let finite = |l: f64| -> Result<PathPoint, CheckError> {
        let p = path.sample(l);
        let ok = p
            .position
            .iter()
            .chain(p.rotation.iter())
            .all(|x| x.is_finite());
        ok.then_some(p).ok_or(CheckError::NonFinitePath(l))
    };
    let mut ls = vec![0.0];
    let mut a = finite(0.0)?;
    let mut l = 0.0;
    // A floor on the step: a jump in the path (none of the bundled kinds
    // has one) is sampled at 1e-9 l_f, not forever.
    let floor = 1e-9 * lf;
    while l < lf {
        let mut dl = settings.time_spacing.min(lf - l);
        let b = loop {
            let b = finite((l + dl).min(lf))?;
            let dp = (b.position - a.position).norm();
            let da = crate::spatial::rotation_log(&(a.rotation.transpose() * b.rotation)).norm();
            if (dp <= settings.position_spacing && da <= settings.angle_spacing) || dl <= floor {
                break b;
            }
            dl *= 0.5;
        };
        l = if lf - (l + dl) <= floor { lf } else { l + dl };
        ls.push(l);
        a = b;
    }
    Ok(ls)
}

/// A law's contact, as the check's own contact model numbers it.
struct LawContact {
    /// The pair's frame (the tool's).
    frame: FrameId,
    /// Its object's index.
    object: usize,
    /// The planned force, N.
    force: f64,
}

/// What [`Checker::pose`] found at one target.
struct PoseEval {
    /// The joints the IK reached.
    q: Vec<f64>,
    findings: Vec<Finding>,
    /// The margins, where the target is reachable.
    margin: Option<Margin>,
}

/// A (moving link, object) group that must keep clear.
struct Keep {
    frame: FrameId,
    object: usize,
    link: String,
    object_name: String,
}

/// The check's state along the path.
struct Checker<'a> {
    model: &'a Model,
    tool: FrameId,
    settings: &'a CheckSettings,
    data: Data,
    contacts: ContactModel,
    arm: SelfCollision,
    laws: Vec<LawContact>,
    keep: Vec<Keep>,
    /// Tracked rows of the tool Jacobian (3 or 6).
    rows: usize,
    ik: IkOptions,
    mode: DelayMode,
    acceleration: Option<AccelerationLimits>,
    path_timing: bool,
    path_start: f64,
    seed: Vec<f64>,
    jacobian: Matrix6xX<f64>,
    report: Vec<Violation>,
    counts: std::collections::BTreeMap<FindingKind, usize>,
    bind: Option<TimingBind>,
    not_checked: Vec<NotChecked>,
    margins: Vec<Margin>,
}

/// The laws' contacts as `contacts` numbers them, with their planned
/// forces; a law on a bore (no distance query) is noted as not checked.
fn law_contacts(
    cell: &Cell,
    contacts: &ContactModel,
    not_checked: &mut Vec<NotChecked>,
) -> Vec<LawContact> {
    let names = contacts.names();
    let mut laws = Vec::new();
    for (i, (name, _)) in cell.laws().iter().enumerate() {
        let Some(k) = names.iter().position(|n| n == name) else {
            continue;
        };
        let (Some(frame), Some(object)) = (contacts.contact_frame(k), contacts.contact_object(k))
        else {
            continue;
        };
        if object.parry_shape().is_none() {
            not_checked.push(NotChecked {
                kind: FindingKind::Torque,
                reason: format!(
                    "contact '{name}' is on a bore, which has no distance query: the torques omit its planned force"
                ),
            });
            continue;
        }
        let force = cell
            .controller()
            .law(i)
            .and_then(|law| law.equilibrium_force(1.0))
            .unwrap_or(0.0);
        laws.push(LawContact {
            frame,
            object: contacts.object_index(&object.name).unwrap_or(0),
            force,
        });
    }
    laws
}

/// The (moving link, object) groups that must keep clear: every pair but
/// the laws' own, the tool body's with its laws' objects, a fixed link's
/// and a bore's (the links under a plane at the start are set aside
/// before, [`ContactModel::set_aside_under_planes`]).
fn keep_clear(cell: &Cell, contacts: &ContactModel) -> Vec<Keep> {
    let model = cell.model();
    let law_names: Vec<&str> = cell.laws().iter().map(|(n, _)| n.as_str()).collect();
    let names = contacts.names();
    // The objects the laws press on, which the tool's body may touch.
    let law_objects: Vec<usize> = names
        .iter()
        .enumerate()
        .filter(|(_, n)| law_names.contains(n))
        .filter_map(|(k, _)| contacts.contact_object(k))
        .filter_map(|o| contacts.object_index(&o.name))
        .collect();
    let tool_body = model.frame(cell.tool()).joint;
    let mut keep: Vec<Keep> = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let (Some(frame), Some(object)) = (contacts.contact_frame(k), contacts.contact_object(k))
        else {
            continue;
        };
        let body = model.frame(frame).joint;
        let index = contacts.object_index(&object.name).unwrap_or(0);
        let expected =
            law_names.contains(name) || (body == tool_body && law_objects.contains(&index));
        let bore = object.parry_shape().is_none();
        let listed = keep.iter().any(|g| g.frame == frame && g.object == index);
        if body == 0 || expected || bore || listed {
            continue;
        }
        keep.push(Keep {
            frame,
            object: index,
            link: model.frame(frame).name.clone(),
            object_name: object.name.clone(),
        });
    }
    keep
}

/// The acceleration limits: the settings', else the bundled robot's by its
/// URDF name; none is noted as not checked.
fn acceleration_limits(
    model: &Model,
    settings: &CheckSettings,
    not_checked: &mut Vec<NotChecked>,
) -> Option<AccelerationLimits> {
    let limits = match &settings.acceleration_limits {
        Some(a) => Some(AccelerationLimits {
            limits: a.clone(),
            source: "the scenario's [check] acceleration_limits".to_string(),
        }),
        None => crate::robots::by_robot_name(model.name())
            .and_then(|r| r.acceleration)
            .filter(|(a, _)| a.len() == model.nv())
            .map(|(a, source)| AccelerationLimits {
                limits: a.to_vec(),
                source: source.to_string(),
            }),
    };
    if limits.is_none() {
        not_checked.push(NotChecked {
            kind: FindingKind::JointAcceleration,
            reason: format!(
                "no acceleration limits for robot '{}': give [check] acceleration_limits",
                model.name()
            ),
        });
    }
    limits
}

impl<'a> Checker<'a> {
    fn new(
        cell: &'a Cell,
        settings: &'a CheckSettings,
        arm: SelfCollision,
    ) -> Result<Self, CheckError> {
        let model = cell.model();
        let tool = cell.tool();
        let objects = cell.simulator().contacts().objects().to_vec();
        let mut contacts = ContactModel::new(model, RobotShapes::AllLinks(tool), objects)?;
        let mut not_checked = Vec::new();
        // As the simulator does: a plane is a surface without extent, and a
        // link already under it at the start (an arm mounted below the
        // table's top) is on its other side, not in it.
        let under = contacts.set_aside_under_planes(model, cell.initial_q())?;
        if !under.is_empty() {
            not_checked.push(NotChecked {
                kind: FindingKind::Collision,
                reason: format!(
                    "links under a plane at the start, on its other side: {}",
                    under
                        .iter()
                        .map(|[link, object]| format!("{link}/{object}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        let laws = law_contacts(cell, &contacts, &mut not_checked);
        let keep = keep_clear(cell, &contacts);
        not_checked.extend(bare_links(model).into_iter().map(|(link, why)| NotChecked {
            kind: FindingKind::Collision,
            reason: format!(
                "link '{link}' {why}: its collisions with the objects and the other links are not checked"
            ),
        }));
        let acceleration = acceleration_limits(model, settings, &mut not_checked);
        let orientation = cell.controls_orientation();
        Ok(Self {
            model,
            tool,
            settings,
            data: Data::new(model),
            contacts,
            arm,
            laws,
            keep,
            rows: if orientation { 6 } else { 3 },
            ik: IkOptions {
                orientation_weight: if orientation {
                    settings::ORIENTATION_WEIGHT
                } else {
                    0.0
                },
                tolerance: 1e-7,
                max_iter: 300,
            },
            mode: cell.controller().mode(),
            acceleration,
            path_timing: cell.torque_limits().is_some_and(|t| t.path_timing),
            path_start: cell.path_start(),
            seed: cell.initial_q().to_vec(),
            jacobian: Matrix6xX::zeros(model.nv()),
            report: Vec::new(),
            counts: Default::default(),
            bind: None,
            not_checked,
            margins: Vec::new(),
        })
    }

    fn place(&self, l: f64, kind: PoseKind, target: &Se3, q: &[f64]) -> Place {
        let (r, p, y) = nalgebra::Rotation3::from_matrix_unchecked(target.rotation).euler_angles();
        Place {
            l,
            time: self.path_start + l,
            pose: kind,
            position: target.translation.into(),
            rpy: [r, p, y],
            q: q.to_vec(),
        }
    }

    /// Records the findings of one pose (at most one per kind).
    fn found(&mut self, place: &Place, findings: Vec<Finding>) {
        for finding in findings {
            let kind = finding.kind();
            *self.counts.entry(kind).or_default() += 1;
            if self.report.iter().all(|v| v.finding.kind() != kind) {
                self.report.push(Violation {
                    place: place.clone(),
                    reason: finding.to_string(),
                    finding,
                    samples: 0,
                });
            }
        }
    }

    /// Every check at one sample.
    fn sample(&mut self, l: f64, g: &PathPoint) -> Result<(), CheckError> {
        let target = Se3::new(g.rotation, g.position);
        let seed = self.seed.clone();
        let PoseEval {
            q,
            mut findings,
            margin,
        } = self.pose(l, &target, &seed)?;
        let place = self.place(l, PoseKind::Planned, &target, &q);
        let Some(mut margin) = margin else {
            self.found(&place, findings);
            return Ok(());
        };
        self.seed.clone_from(&q);
        self.timing(&q, g, &place, &mut findings, &mut margin)?;
        self.found(&place, findings);
        // The pose the force holds the delayed reference at.
        if let Some(backed) = self.backed_up(&target, &q)? {
            let eval = self.pose(l, &backed, &q)?;
            let place = self.place(l, PoseKind::BackedUp, &backed, &eval.q);
            if let Some(m) = eval.margin {
                margin.joint_range = margin.joint_range.min(m.joint_range);
                margin.sigma_min = margin.sigma_min.min(m.sigma_min);
                margin.clearance = margin.clearance.min(m.clearance);
            }
            self.found(&place, eval.findings);
        }
        self.margins.push(margin);
        Ok(())
    }

    /// Reach, ranges, singularity and collisions at one target: the joints,
    /// the findings, and the margins where the target is reachable.
    fn pose(&mut self, l: f64, target: &Se3, seed: &[f64]) -> Result<PoseEval, CheckError> {
        let sol = inverse_kinematics(
            self.model,
            &mut self.data,
            self.tool,
            target,
            seed,
            &self.ik,
        )?;
        let limit = self.settings.reach_residual;
        if sol.residual.is_nan() || sol.residual > limit {
            let f = Finding::Unreachable {
                residual: sol.residual,
                limit,
            };
            return Ok(PoseEval {
                q: sol.q,
                findings: vec![f],
                margin: None,
            });
        }
        let q = sol.q;
        let mut findings = Vec::new();
        let lim = self.model.limits();
        let margin = self.settings.joint_margin;
        let names = self.model.joint_names();
        if let Some(i) = (0..q.len()).find(|&i| {
            q[i] < lim.position_lower[i] + margin || q[i] > lim.position_upper[i] - margin
        }) {
            findings.push(Finding::JointRange {
                joint: names[i].to_string(),
                q: q[i],
                range: [lim.position_lower[i], lim.position_upper[i]],
                margin,
            });
        }
        let joint_range = (0..q.len())
            .map(|i| (q[i] - lim.position_lower[i]).min(lim.position_upper[i] - q[i]))
            .fold(f64::INFINITY, f64::min);
        dynamics::forward_kinematics(self.model, &mut self.data, &q)?;
        let sigma_min = self.sigma_min()?;
        if sigma_min < self.settings.min_singular_value {
            findings.push(Finding::Singular {
                sigma_min,
                threshold: self.settings.min_singular_value,
            });
        }
        let clearance = self.settings.clearance;
        let mut nearest = CLEARANCE_CAP;
        if let Some((d, keep)) = self.nearest_object()? {
            nearest = nearest.min(d);
            if d < clearance {
                findings.push(Finding::Collision {
                    link: self.keep[keep].link.clone(),
                    object: self.keep[keep].object_name.clone(),
                    distance: d,
                    clearance,
                });
            }
        }
        if let Some((d, links)) = self.arm.nearest(self.model, &self.data, CLEARANCE_CAP)? {
            nearest = nearest.min(d);
            if d < clearance {
                findings.push(Finding::SelfCollision {
                    links: links.map(str::to_string),
                    distance: d,
                    clearance,
                });
            }
        }
        Ok(PoseEval {
            q,
            findings,
            margin: Some(Margin {
                l,
                joint_range,
                sigma_min,
                torque_ratio: 0.0,
                speed_ratio: 0.0,
                acceleration_ratio: 0.0,
                clearance: nearest,
            }),
        })
    }

    /// The tracked rows of the tool Jacobian at the last kinematics.
    fn task_jacobian(&mut self) -> Result<DMatrix<f64>, CheckError> {
        dynamics::frame_jacobian(self.model, &self.data, self.tool, &mut self.jacobian)?;
        Ok(DMatrix::from_fn(self.rows, self.model.nv(), |r, c| {
            self.jacobian[(r, c)]
        }))
    }

    fn sigma_min(&mut self) -> Result<f64, CheckError> {
        let j = self.task_jacobian()?;
        // min(rows, nv) values: an arm with fewer joints than tracked rows
        // (the paper's cart) is judged on the directions it has.
        Ok(j.singular_values()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min))
    }

    /// The nearest (moving link, object) pair that must keep clear, at the
    /// last kinematics: `(distance, index into keep)`.
    fn nearest_object(&self) -> Result<Option<(f64, usize)>, CheckError> {
        let mut best: Option<(f64, usize)> = None;
        for (i, k) in self.keep.iter().enumerate() {
            let pose = dynamics::frame_placement(self.model, &self.data, k.frame)?;
            if let Some((d, _, _)) =
                self.contacts
                    .clearance(k.frame, &pose, k.object, CLEARANCE_CAP)
            {
                if best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, i));
                }
            }
        }
        Ok(best)
    }

    /// Speeds, accelerations and torques at the planned timing.
    fn timing(
        &mut self,
        q: &[f64],
        g: &PathPoint,
        place: &Place,
        findings: &mut Vec<Finding>,
        margin: &mut Margin,
    ) -> Result<(), CheckError> {
        let nv = self.model.nv();
        let names: Vec<String> = self
            .model
            .joint_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        dynamics::forward_kinematics(self.model, &mut self.data, q)?;
        let j = self.task_jacobian()?;
        let svd = j.svd(true, true);
        let rows = self.rows;
        let task = |v: Vector3<f64>, w: Vector3<f64>| {
            DVector::from_iterator(rows, v.iter().chain(w.iter()).copied().take(rows))
        };
        let qd = svd
            .solve(&task(g.velocity, g.angular_velocity), PINV_EPS)
            .map_err(|_| CheckError::NonFinitePath(place.l))?;
        let bias = dynamics::frame_bias_acceleration(
            self.model,
            &mut self.data,
            q,
            qd.as_slice(),
            self.tool,
        )?;
        let xdd = task(
            g.acceleration - Vector3::new(bias[0], bias[1], bias[2]),
            g.angular_acceleration - Vector3::new(bias[3], bias[4], bias[5]),
        );
        let qdd = svd
            .solve(&xdd, PINV_EPS)
            .map_err(|_| CheckError::NonFinitePath(place.l))?;
        let lim = self.model.limits();
        let ratio = |x: &DVector<f64>, max: &dyn Fn(usize) -> f64| {
            (0..nv)
                .map(|i| (i, x[i].abs() / max(i)))
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a })
        };
        let (i, r) = ratio(&qd, &|i| lim.velocity[i]);
        margin.speed_ratio = r;
        if r > 1.0 {
            findings.push(Finding::JointSpeed {
                joint: names[i].clone(),
                speed: qd[i].abs(),
                limit: lim.velocity[i],
            });
        }
        if let Some(AccelerationLimits { limits: a, .. }) = &self.acceleration {
            let (i, r) = ratio(&qdd, &|i| a[i]);
            margin.acceleration_ratio = r;
            if r > 1.0 {
                findings.push(Finding::JointAcceleration {
                    joint: names[i].clone(),
                    acceleration: qdd[i].abs(),
                    limit: a[i],
                });
            }
        }
        // τ = a s² + b at the rate s = dl/dt: b at rest, a the rest.
        let tau_ext = self.contact_torques(q)?;
        let b: Vec<f64> = dynamics::gravity_torques(self.model, &mut self.data, q)?
            .iter()
            .zip(&tau_ext)
            .map(|(g, e)| g - e)
            .collect();
        let tau: Vec<f64> =
            dynamics::rnea(self.model, &mut self.data, q, qd.as_slice(), qdd.as_slice())?
                .iter()
                .zip(&tau_ext)
                .map(|(t, e)| t - e)
                .collect();
        let effort = &lim.effort;
        let (i, r) = (0..nv)
            .map(|i| (i, tau[i].abs() / effort[i]))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        margin.torque_ratio = r;
        let at_rest = (0..nv).any(|i| b[i].abs() > effort[i]);
        if r > 1.0 && (at_rest || !self.path_timing) {
            findings.push(Finding::Torque {
                joint: names[i].clone(),
                torque: tau[i].abs(),
                limit: effort[i],
            });
        } else if r > 1.0 {
            let s = slowest_rate(&tau, &b, effort.as_slice());
            let bind = self.bind.get_or_insert_with(|| TimingBind {
                first: place.clone(),
                joint: names[i].clone(),
                slowest_rate: s,
                slowest_at: place.l,
                samples: 0,
            });
            bind.samples += 1;
            if s < bind.slowest_rate {
                bind.slowest_rate = s;
                bind.slowest_at = place.l;
            }
        }
        Ok(())
    }

    /// `Jᵀ f` of the laws' planned forces where the plan is into their
    /// objects, at the last kinematics of `q`.
    fn contact_torques(&mut self, q: &[f64]) -> Result<Vec<f64>, CheckError> {
        let nv = self.model.nv();
        let mut out = vec![0.0; nv];
        dynamics::forward_kinematics(self.model, &mut self.data, q)?;
        for law in &self.laws {
            let pose = dynamics::frame_placement(self.model, &self.data, law.frame)?;
            let Some((d, n, point)) = self.contacts.clearance(law.frame, &pose, law.object, 0.0)
            else {
                continue;
            };
            if d >= 0.0 {
                continue;
            }
            let local = pose.inverse_transform_point(&point);
            let mut jp = Matrix6xX::zeros(nv);
            dynamics::point_jacobian(self.model, &self.data, law.frame, &local, &mut jp)?;
            let f = law.force * n;
            let w = Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0);
            for (c, o) in out.iter_mut().enumerate() {
                *o += jp.column(c).dot(&w);
            }
        }
        Ok(out)
    }

    /// The target backed up along the delayed direction to the surface of
    /// the law object it is planned into (directional modes only).
    fn backed_up(&mut self, target: &Se3, q: &[f64]) -> Result<Option<Se3>, CheckError> {
        let fixed = match self.mode {
            DelayMode::Scalar => return Ok(None),
            DelayMode::Directional { normal } => Some(normal),
            DelayMode::SurfaceNormal => None,
        };
        dynamics::forward_kinematics(self.model, &mut self.data, q)?;
        let mut deepest: Option<(f64, Vector3<f64>)> = None;
        for law in &self.laws {
            let pose = dynamics::frame_placement(self.model, &self.data, law.frame)?;
            if let Some((d, n, _)) = self.contacts.clearance(law.frame, &pose, law.object, 0.0) {
                if d < 0.0 && deepest.is_none_or(|(e, _)| d < e) {
                    deepest = Some((d, n));
                }
            }
        }
        Ok(deepest.map(|(d, n)| {
            let dir = fixed.unwrap_or(n);
            let cos = dir.dot(&n).abs().max(MIN_COSINE);
            Se3::new(target.rotation, target.translation + dir * (-d / cos))
        }))
    }

    fn finish(mut self, samples: usize) -> CheckReport {
        for v in &mut self.report {
            v.samples = self.counts.get(&v.finding.kind()).copied().unwrap_or(0);
        }
        self.report.sort_by_key(|v| v.finding.kind());
        CheckReport {
            settings: self.settings.clone(),
            acceleration_limits: self.acceleration,
            samples,
            violations: self.report,
            timing_binds: self.bind,
            not_checked: self.not_checked,
            margins: self.margins,
        }
    }
}

/// The moving links that have something to collide with but no collision
/// shape to do it with: a `<visual>` and no `<collision>`, or a collision
/// mesh that was not found when the model was loaded.
fn bare_links(model: &Model) -> Vec<(String, &'static str)> {
    use crate::model::Geometry;
    let mut out: Vec<(String, &'static str)> = Vec::new();
    let usable = |link: &str| {
        model
            .collisions()
            .iter()
            .any(|c| c.link == link && !matches!(c.geometry, Geometry::Mesh { path: None, .. }))
    };
    for c in model.collisions() {
        if c.joint != 0 && !usable(&c.link) && !out.iter().any(|(l, _)| *l == c.link) {
            out.push((c.link.clone(), "has a collision mesh that was not found"));
        }
    }
    for v in model.visuals() {
        let listed = out.iter().any(|(l, _)| *l == v.link);
        if v.joint != 0 && !listed && !model.collisions().iter().any(|c| c.link == v.link) {
            out.push((v.link.clone(), "has a visual and no collision geometry"));
        }
    }
    out
}

/// The largest rate `s ≤ 1` with `|aᵢ s² + bᵢ| ≤ τᵢ,max` for every joint,
/// where `τ = a + b` at `s = 1` and `b` at rest.
fn slowest_rate(tau: &[f64], b: &[f64], effort: &[f64]) -> f64 {
    let mut s2 = 1.0_f64;
    for i in 0..tau.len() {
        let a = tau[i] - b[i];
        let room = if a > 0.0 {
            (effort[i] - b[i]) / a
        } else if a < 0.0 {
            (effort[i] + b[i]) / -a
        } else {
            continue;
        };
        s2 = s2.min(room.max(0.0));
    }
    s2.sqrt()
}
