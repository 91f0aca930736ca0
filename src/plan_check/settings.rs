//! [`CheckSettings`]: how densely the plan is sampled and what it must keep
//! clear of. `Default` is the one source of the defaults.

use serde::{Deserialize, Serialize};

/// The settings of a plan check (the scenario's `[check]` table).
///
/// Defaults, each stated here and nowhere else:
/// * samples at most 5 mm and 0.05 rad (2.9°) apart, and at most 0.01 s of
///   `l` apart: the timing checks see the timing law where the tool is
///   still, and its short phases (a trapezoid's 20 ms ramp at 0.25 m/s
///   and 12.5 m/s²). A phase shorter than `time_spacing` can fall between
///   two samples: lower it for faster plans;
/// * a pose is out of reach when the IK leaves a weighted residual above
///   1 mm (m + 0.2 m/rad × rad where the loop tracks orientation);
/// * joints keep [`JointLimitSettings::default`](crate::qp::JointLimitSettings)'s
///   margin (0.02 rad or m) from the ends of their URDF ranges, the margin
///   the QP's joint limits keep;
/// * the acceleration limits are the bundled robot's
///   ([`crate::robots::Robot::acceleration`], with their sources), found by
///   the URDF's robot name; another robot's are not checked unless given,
///   and the report says so;
/// * the tool Jacobian's smallest singular value stays above 0.01 (rows
///   m/s and rad/s per rad/s of the joints: the position rows alone where
///   the loop does not track orientation);
/// * links keep 0 m from the objects they carry no law with, and from
///   each other (any penetration is a collision).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CheckSettings {
    /// Largest distance between two consecutive samples' tool positions, m.
    pub position_spacing: f64,
    /// Largest angle between two consecutive samples' tool orientations, rad.
    pub angle_spacing: f64,
    /// Largest step of `l` between two consecutive samples, s.
    pub time_spacing: f64,
    /// IK residual above which a pose is out of reach (m, + weighted rad).
    pub reach_residual: f64,
    /// Kept clear of each end of a joint's range, rad (m).
    pub joint_margin: f64,
    /// Joint acceleration limits, rad/s² (m/s²), joint order; `None`: the
    /// bundled robot's, if the robot is one.
    pub acceleration_limits: Option<Vec<f64>>,
    /// Smallest singular value of the tool Jacobian below which a pose is
    /// singular.
    pub min_singular_value: f64,
    /// Clearance every link keeps from objects it carries no law with, and
    /// from the other links, m.
    pub clearance: f64,
}

impl Default for CheckSettings {
    fn default() -> Self {
        Self {
            position_spacing: 0.005,
            angle_spacing: 0.05,
            time_spacing: 0.01,
            reach_residual: 1e-3,
            joint_margin: crate::qp::JointLimitSettings::default().margin,
            acceleration_limits: None,
            min_singular_value: 0.01,
            clearance: 0.0,
        }
    }
}

/// Orientation weight of the check's IK where the loop tracks orientation,
/// m/rad (the workspace check's).
pub(crate) const ORIENTATION_WEIGHT: f64 = 0.2;

/// A setting of [`CheckSettings`] out of its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("check.{field}: {value} {rule}")]
pub struct CheckSettingsError {
    /// The field, as the scenario's `[check]` table names it
    /// (`acceleration_limits` for any of its entries).
    pub field: &'static str,
    /// Its index, for a per-joint entry.
    pub index: Option<usize>,
    /// The value given.
    pub value: f64,
    /// What it must be.
    pub rule: SettingRule,
}

/// The range a [`CheckSettings`] field must be in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum SettingRule {
    /// Finite and > 0.
    #[error("must be finite and > 0")]
    Positive,
    /// Finite and ≥ 0.
    #[error("must be finite and ≥ 0")]
    NonNegative,
    /// One entry per joint.
    #[error("entries given: the robot has a different number of joints")]
    JointCount,
}

impl CheckSettings {
    /// Checks every field; `nv` is the robot's joint count.
    pub fn validate(&self, nv: usize) -> Result<(), CheckSettingsError> {
        let err = |field, index, value, rule| CheckSettingsError {
            field,
            index,
            value,
            rule,
        };
        for (field, value) in [
            ("position_spacing", self.position_spacing),
            ("angle_spacing", self.angle_spacing),
            ("time_spacing", self.time_spacing),
            ("reach_residual", self.reach_residual),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(err(field, None, value, SettingRule::Positive));
            }
        }
        for (field, value) in [
            ("joint_margin", self.joint_margin),
            ("min_singular_value", self.min_singular_value),
            ("clearance", self.clearance),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(err(field, None, value, SettingRule::NonNegative));
            }
        }
        if let Some(a) = &self.acceleration_limits {
            if a.len() != nv {
                return Err(err(
                    "acceleration_limits",
                    None,
                    a.len() as f64,
                    SettingRule::JointCount,
                ));
            }
            if let Some((i, &v)) = a.iter().enumerate().find(|(_, v)| v.is_nan() || **v <= 0.0) {
                return Err(err(
                    "acceleration_limits",
                    Some(i),
                    v,
                    SettingRule::Positive,
                ));
            }
        }
        Ok(())
    }
}
