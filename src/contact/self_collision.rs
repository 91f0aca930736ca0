//! The arm against itself: signed distances between the collision shapes
//! of links that can move relative to each other, less an allowed list,
//! as MoveIt's SRDF `disable_collisions` has. For planning ([`crate::plan_check`]),
//! not the control loop.
//!
//! Never paired, whatever the list says:
//! * shapes on one rigid body (frames moved by the same joint: a link and
//!   the links fixed to it);
//! * shapes on adjacent bodies (one joint apart: the parent link of a
//!   joint and its child), which meet at the joint by construction
//!   (MoveIt's "Adjacent");
//! * shapes on bodies fixed to the world, with each other.
//!
//! A mesh that was not found when the model was loaded has no shape here
//! (its load warning said so).

use super::{convert::to_pose, robot_shapes, ContactError, RobotShape, RobotShapes};
use crate::dynamics::{self, DynamicsError};
use crate::model::{FrameId, Model};
use crate::Data;

/// Self-collision pairs of a model, preallocated.
#[derive(Clone)]
pub struct SelfCollision {
    shapes: Vec<RobotShape>,
    /// Pairs of indices into `shapes`.
    pairs: Vec<(usize, usize)>,
}

impl std::fmt::Debug for SelfCollision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SelfCollision")
            .field("pairs", &self.pairs().collect::<Vec<_>>())
            .finish()
    }
}

/// A link named by an allowed collision that the model does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("no link '{link}' in the model (its links: {})", known.join(", "))]
pub struct UnknownLink {
    /// The entry of the list.
    pub index: usize,
    /// The name given.
    pub link: String,
    /// The model's links.
    pub known: Vec<String>,
}

/// Why the self-collision pairs could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SelfCollisionError {
    /// A name in the allowed list.
    #[error(transparent)]
    UnknownLink(#[from] UnknownLink),
    /// A link's collision shape could not be made.
    #[error(transparent)]
    Contact(#[from] ContactError),
}

impl SelfCollision {
    /// The pairs of `model`'s link shapes that may meet, less those of
    /// `allowed` (link names, either order). `tool` is the tool frame (its
    /// shapes are the arm's like any other link's).
    pub fn new(
        model: &Model,
        tool: FrameId,
        allowed: &[[String; 2]],
    ) -> Result<Self, SelfCollisionError> {
        let known: Vec<String> = model.frames.iter().map(|f| f.name.clone()).collect();
        for (index, pair) in allowed.iter().enumerate() {
            if let Some(link) = pair.iter().find(|l| !known.contains(l)) {
                return Err(UnknownLink {
                    index,
                    link: link.clone(),
                    known,
                }
                .into());
            }
        }
        let shapes = robot_shapes(model, &RobotShapes::AllLinks(tool))?;
        let body = |s: &RobotShape| model.frame(s.1).joint;
        let adjacent = |a: usize, b: usize| {
            a == b || model.joints[a].parent == b || model.joints[b].parent == a
        };
        let is_allowed = |a: &str, b: &str| {
            allowed
                .iter()
                .any(|[x, y]| (x == a && y == b) || (x == b && y == a))
        };
        let mut pairs = Vec::new();
        for i in 0..shapes.len() {
            for j in i + 1..shapes.len() {
                let (bi, bj) = (body(&shapes[i]), body(&shapes[j]));
                if adjacent(bi, bj)
                    || (bi == 0 && bj == 0)
                    || is_allowed(&shapes[i].0, &shapes[j].0)
                {
                    continue;
                }
                pairs.push((i, j));
            }
        }
        Ok(Self { shapes, pairs })
    }

    /// The link pairs checked, each once per pair of shapes.
    pub fn pairs(&self) -> impl Iterator<Item = [&str; 2]> {
        self.pairs
            .iter()
            .map(|&(i, j)| [self.shapes[i].0.as_str(), self.shapes[j].0.as_str()])
    }

    /// The nearest pair at the placements of the last forward kinematics:
    /// its signed distance (m, negative: penetrating) and links, or `None`
    /// when every pair is farther than `max` m apart.
    pub fn nearest(
        &self,
        model: &Model,
        data: &Data,
        max: f64,
    ) -> Result<Option<(f64, [&str; 2])>, DynamicsError> {
        let mut best: Option<(f64, [&str; 2])> = None;
        self.distances(model, data, max, |_, links, d| {
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, links));
            }
        })?;
        Ok(best)
    }

    /// Calls `f(k, links, distance)` for every pair `k` (in
    /// [`pairs`](Self::pairs) order) closer than `max` m at the placements
    /// of the last forward kinematics.
    pub fn distances<'s>(
        &'s self,
        model: &Model,
        data: &Data,
        max: f64,
        mut f: impl FnMut(usize, [&'s str; 2], f64),
    ) -> Result<(), DynamicsError> {
        for (k, &(i, j)) in self.pairs.iter().enumerate() {
            let pose = |s: &RobotShape| -> Result<_, DynamicsError> {
                Ok(to_pose(
                    &dynamics::frame_placement(model, data, s.1)?.compose(&s.2),
                ))
            };
            let (a, b) = (&self.shapes[i], &self.shapes[j]);
            if let Ok(Some(c)) =
                parry3d_f64::query::contact(&pose(a)?, a.3.as_ref(), &pose(b)?, b.3.as_ref(), max)
            {
                f(k, [a.0.as_str(), b.0.as_str()], c.dist);
            }
        }
        Ok(())
    }
}
