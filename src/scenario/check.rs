//! `Scenario::check`: the plan check of a scenario ([`crate::plan_check`]),
//! with its `[check]` settings.

use super::{Scenario, ScenarioError};
use crate::plan_check::{CheckError, CheckReport};

impl Scenario {
    /// Checks the plan before a run ([`crate::plan_check::check`]) with
    /// the scenario's `[check]` settings. The cell is built without its
    /// workspace check, which the plan check's reach check replaces, with
    /// the place it fails at. A setting out of range names its field
    /// (`check.position_spacing`, `check.acceleration_limits[2]`).
    pub fn check(&self) -> Result<CheckReport, ScenarioError> {
        let cell = self.build_for_check()?;
        crate::plan_check::check(
            &cell,
            &self.spec.check,
            self.spec.robot.allowed_collisions.as_deref(),
        )
        .map_err(|e| {
            let field = match &e {
                CheckError::Settings(s) => match s.index {
                    Some(i) => format!("check.{}[{i}]", s.field),
                    None => format!("check.{}", s.field),
                },
                CheckError::SelfCollision(crate::contact::SelfCollisionError::UnknownLink(u)) => {
                    format!("robot.allowed_collisions[{}]", u.index)
                }
                // The arm's shapes (a link's mesh) and its kinematics are
                // the robot's; a path without length is the path's.
                CheckError::Contact(_) | CheckError::SelfCollision(_) | CheckError::Dynamics(_) => {
                    "robot".to_string()
                }
                _ => "path".to_string(),
            };
            self.field_error(field, e)
        })
    }

    /// The cell [`check`](Self::check) checks: [`build`](Self::build)
    /// without the workspace check (the offline IK along the path), so that
    /// a plan out of reach still builds and the check says where.
    pub fn build_for_check(&self) -> Result<crate::cell::Cell, ScenarioError> {
        let (builder, origins) = self.builder()?;
        builder
            .skip_workspace_check()
            .build()
            .map_err(|e| self.cell_error(e, &origins))
    }
}
