//! What a plan check found: [`CheckReport`], its [`Violation`]s and the
//! margins along the path.

use serde::Serialize;

use super::CheckSettings;

/// Which pose of a sample a finding is at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseKind {
    /// The planned pose `g(l)`.
    Planned,
    /// The planned pose backed up along the delayed direction to the
    /// surface it is planned into: where the delayed reference goes when
    /// the force holds it back (the directional delay modes).
    BackedUp,
}

/// What is wrong at a pose.
#[derive(Clone, Debug, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Finding {
    /// The IK did not converge from the previous sample.
    #[error("out of reach: the IK from the previous sample stops at a residual of {residual:.4} (limit {limit})")]
    Unreachable {
        /// The IK's weighted residual, m (+ weighted rad).
        residual: f64,
        /// The residual allowed.
        limit: f64,
    },
    /// A joint is outside its range less the margin.
    #[error("joint '{joint}' at {q:.4} leaves its range [{:.4}, {:.4}] less the margin {margin}", range[0], range[1])]
    JointRange {
        /// The joint.
        joint: String,
        /// Its position, rad (m).
        q: f64,
        /// The URDF range.
        range: [f64; 2],
        /// The margin kept.
        margin: f64,
    },
    /// A joint moves faster than its URDF velocity limit at the planned timing.
    #[error("joint '{joint}' moves at {speed:.3} against its limit {limit:.3} (per s)")]
    JointSpeed {
        /// The joint.
        joint: String,
        /// `|q̇|`, rad/s (m/s).
        speed: f64,
        /// The limit.
        limit: f64,
    },
    /// A joint accelerates beyond its limit at the planned timing.
    #[error(
        "joint '{joint}' accelerates at {acceleration:.3} against its limit {limit:.3} (per s²)"
    )]
    JointAcceleration {
        /// The joint.
        joint: String,
        /// `|q̈|`, rad/s² (m/s²).
        acceleration: f64,
        /// The limit.
        limit: f64,
    },
    /// The tool Jacobian is near singular.
    #[error("near a singularity: the tool Jacobian's smallest singular value is {sigma_min:.4} (threshold {threshold})")]
    Singular {
        /// The smallest singular value.
        sigma_min: f64,
        /// The threshold.
        threshold: f64,
    },
    /// A joint torque exceeds its effort limit (RNEA at the planned timing
    /// with the planned contact force).
    #[error("joint '{joint}' needs {torque:.2} against its effort limit {limit:.2} (N·m or N)")]
    Torque {
        /// The joint.
        joint: String,
        /// The torque needed.
        torque: f64,
        /// The effort limit.
        limit: f64,
    },
    /// A link comes closer to an object than the clearance, or into it.
    #[error("link '{link}' is {distance:.4} m from '{object}' (clearance {clearance} m; negative: inside)")]
    Collision {
        /// The link.
        link: String,
        /// The environment object.
        object: String,
        /// The signed distance, m (negative: penetrating).
        distance: f64,
        /// The clearance kept.
        clearance: f64,
    },
    /// Two links of the arm come closer than the clearance, or into each other.
    #[error("links '{}' and '{}' are {distance:.4} m apart (clearance {clearance} m; negative: inside)", links[0], links[1])]
    SelfCollision {
        /// The two links.
        links: [String; 2],
        /// The signed distance, m (negative: penetrating).
        distance: f64,
        /// The clearance kept.
        clearance: f64,
    },
}

/// The kinds of [`Finding`], in report order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FindingKind {
    /// [`Finding::Unreachable`].
    Unreachable,
    /// [`Finding::JointRange`].
    JointRange,
    /// [`Finding::JointSpeed`].
    JointSpeed,
    /// [`Finding::JointAcceleration`].
    JointAcceleration,
    /// [`Finding::Singular`].
    Singular,
    /// [`Finding::Torque`].
    Torque,
    /// [`Finding::Collision`].
    Collision,
    /// [`Finding::SelfCollision`].
    SelfCollision,
}

impl FindingKind {
    /// The kind's name, as the JSON writes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Unreachable => "unreachable",
            Self::JointRange => "joint_range",
            Self::JointSpeed => "joint_speed",
            Self::JointAcceleration => "joint_acceleration",
            Self::Singular => "singular",
            Self::Torque => "torque",
            Self::Collision => "collision",
            Self::SelfCollision => "self_collision",
        }
    }
}

impl Finding {
    /// Its kind.
    pub fn kind(&self) -> FindingKind {
        match self {
            Self::Unreachable { .. } => FindingKind::Unreachable,
            Self::JointRange { .. } => FindingKind::JointRange,
            Self::JointSpeed { .. } => FindingKind::JointSpeed,
            Self::JointAcceleration { .. } => FindingKind::JointAcceleration,
            Self::Singular { .. } => FindingKind::Singular,
            Self::Torque { .. } => FindingKind::Torque,
            Self::Collision { .. } => FindingKind::Collision,
            Self::SelfCollision { .. } => FindingKind::SelfCollision,
        }
    }
}

/// Where along the plan a finding is.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Place {
    /// The path variable `l`, s.
    pub l: f64,
    /// The planned time `t₀ + l`, s.
    pub time: f64,
    /// Which pose of the sample.
    pub pose: PoseKind,
    /// The tool's target position, world, m.
    pub position: [f64; 3],
    /// The tool's target orientation, roll-pitch-yaw (URDF's), rad.
    pub rpy: [f64; 3],
    /// The joint positions there (joint order).
    pub q: Vec<f64>,
}

/// The first finding of one kind along the plan.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    /// Where.
    #[serde(flatten)]
    pub place: Place,
    /// What.
    pub finding: Finding,
    /// The finding as a sentence.
    pub reason: String,
    /// The samples at which this kind was found (the first is reported).
    pub samples: usize,
}

/// Where torque-aware timing will slow the path: the limits bind there by
/// design, which is information, not a violation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TimingBind {
    /// The first place the limits bind at full speed.
    pub first: Place,
    /// The joint that binds first.
    pub joint: String,
    /// The slowest the path must go there and anywhere, as a fraction of
    /// its planned rate `dl/dt` (the torques are `a (dl/dt)² + b`).
    pub slowest_rate: f64,
    /// The `l` of the slowest rate, s.
    pub slowest_at: f64,
    /// The samples where the limits bind.
    pub samples: usize,
}

/// The margins of one sample, for the plot along `l`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Margin {
    /// The path variable `l`, s.
    pub l: f64,
    /// The smallest distance of a joint to the nearer end of its range, rad
    /// (m) (+∞ without ranges).
    pub joint_range: f64,
    /// The tool Jacobian's smallest singular value.
    pub sigma_min: f64,
    /// The largest `|τᵢ| / τᵢ,max`.
    pub torque_ratio: f64,
    /// The largest `|q̇ᵢ| / q̇ᵢ,max`.
    pub speed_ratio: f64,
    /// The largest `|q̈ᵢ| / q̈ᵢ,max` (0 without acceleration limits).
    pub acceleration_ratio: f64,
    /// The smallest distance of a link to an object it carries no law
    /// with, or to another link, m (capped at 1 m).
    pub clearance: f64,
}

/// A check that was not made, and why: a report never skips one silently.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct NotChecked {
    /// The check.
    pub kind: FindingKind,
    /// Why not.
    pub reason: String,
}

/// The joint acceleration limits a check used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AccelerationLimits {
    /// Per joint, rad/s² (m/s²), joint order.
    pub limits: Vec<f64>,
    /// Where they are from.
    pub source: String,
}

/// The result of [`check`](super::check).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckReport {
    /// The settings used (the spacing, margins and thresholds).
    pub settings: CheckSettings,
    /// The acceleration limits used, and where they are from (`None`:
    /// not checked, which [`not_checked`](Self::not_checked) says).
    pub acceleration_limits: Option<AccelerationLimits>,
    /// The samples of `l` checked.
    pub samples: usize,
    /// The first violation of each kind, in [`FindingKind`] order.
    pub violations: Vec<Violation>,
    /// Where torque-aware timing will slow the path, for a cell with it.
    pub timing_binds: Option<TimingBind>,
    /// Checks not made.
    pub not_checked: Vec<NotChecked>,
    /// Per sample, the margins.
    pub margins: Vec<Margin>,
}

impl CheckReport {
    /// No violation.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }

    /// The violation of `kind`, if any.
    pub fn violation(&self, kind: FindingKind) -> Option<&Violation> {
        self.violations.iter().find(|v| v.finding.kind() == kind)
    }
}

impl std::fmt::Display for CheckReport {
    /// The text report: a line per violation, then the information.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.settings;
        writeln!(
            f,
            "{} samples of l (at most {} m, {} rad and {} s apart)",
            self.samples, s.position_spacing, s.angle_spacing, s.time_spacing
        )?;
        if self.violations.is_empty() {
            writeln!(f, "passed: no violation")?;
        }
        for v in &self.violations {
            let p = &v.place;
            writeln!(
                f,
                "{}: at l = {:.3} s (t = {:.3} s, {:?} pose [{:.4}, {:.4}, {:.4}] m, {} samples): {}",
                v.finding.kind().name(),
                p.l,
                p.time,
                p.pose,
                p.position[0],
                p.position[1],
                p.position[2],
                v.samples,
                v.reason
            )?;
            writeln!(f, "    q = {:.4?}", p.q)?;
        }
        if let Some(b) = &self.timing_binds {
            writeln!(
                f,
                "info: torque-aware timing will slow the path from l = {:.3} s ('{}' binds); slowest {:.3} × the planned rate, at l = {:.3} s",
                b.first.l, b.joint, b.slowest_rate, b.slowest_at
            )?;
        }
        for n in &self.not_checked {
            writeln!(f, "not checked: {}: {}", n.kind.name(), n.reason)?;
        }
        Ok(())
    }
}

impl CheckReport {
    /// Draws the margins along `l` into a PNG: each curve is a margin less
    /// its limit, so that every one crosses 0 where it is violated (joint
    /// range less the margin, rad or m; σ_min less the threshold;
    /// 1 − the torque, speed and acceleration ratios; clearance less the
    /// clearance kept, m).
    pub fn write_plot(&self, path: &std::path::Path) -> Result<(), crate::plot::PlotError> {
        let s = &self.settings;
        let l: Vec<f64> = self.margins.iter().map(|m| m.l).collect();
        let of = |f: &dyn Fn(&Margin) -> f64| -> Vec<f64> { self.margins.iter().map(f).collect() };
        let joint = of(&|m| m.joint_range - s.joint_margin);
        let sigma = of(&|m| m.sigma_min - s.min_singular_value);
        let torque = of(&|m| 1.0 - m.torque_ratio);
        let speed = of(&|m| 1.0 - m.speed_ratio);
        let accel = of(&|m| 1.0 - m.acceleration_ratio);
        let clear = of(&|m| m.clearance - s.clearance);
        let mut curves: Vec<(&str, &[f64])> = vec![
            ("joint range − margin (rad)", &joint),
            ("σ_min − threshold", &sigma),
            ("1 − torque ratio", &torque),
            ("1 − speed ratio", &speed),
            ("clearance (m)", &clear),
        ];
        if self.acceleration_limits.is_some() {
            curves.push(("1 − acceleration ratio", &accel));
        }
        let series: Vec<crate::plot::Series> = curves
            .into_iter()
            .map(|(label, y)| crate::plot::Series { label, x: &l, y })
            .collect();
        crate::plot::line_plot(
            path,
            "Plan check: margins along the path (< 0: violated)",
            "l (s)",
            "margin",
            &series,
        )
    }
}
