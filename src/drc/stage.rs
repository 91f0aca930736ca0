//! The DRC as a sequence of stages, and the controller's state layout
//! built from the blocks they declare.
//!
//! A tick runs, in order ([`DrcController`](super::DrcController)'s
//! `tick`):
//!
//! | stage | file | its state block |
//! | --- | --- | --- |
//! | the path variable and delay, `l = t − t₀ − T` | `path_variable.rs` | `T` |
//! | the torque limiter (and torque-aware timing) | `limiter.rs` | `r`, `T_τ` with timing |
//! | force sensing: the exact contacts, or the wrist sensor | `force_source.rs` | none (the sensor's Butterworth is [`visit_state`](crate::control::Controller::visit_state)'s) |
//! | the force stages in front of the laws ([`ForceStage`], user-given) | their own | each its own |
//! | the force filter `F̄` | `filter.rs` | one per contact |
//! | the rate filter `ρ̄` | `filter.rs` | one |
//! | the torque-rate limit | `safety.rs` | `τ_p` (one per joint), a started flag `s` |
//! | safety: the watchdog and the hold clock `H` | `safety.rs` | `H`, when anything can hold |
//! | the hole search | `search.rs` | its phase `σ` |
//! | the approach's slowdown | `approach.rs` | none |
//! | the inner loop | [`InnerLoop`](crate::control::InnerLoop) | its own |
//!
//! The blocks are laid out in the order the builder declares them
//! (`StateLayout::block`): `T` first (the analysis's delay index is 0),
//! the inner loop's last. The order of the table's rows is the order of the
//! tick's calls; the layout's order is the declarations', which the
//! builder keeps as it was before the stages (`T`, timing, force filter,
//! rate filter, torque rate, hold clock, search, the force stages, the
//! inner loop), so that a state index in a saved run means what it did.
//!
//! The contacts are walked once per tick (`forces.rs`): each
//! measurement goes through the force stages, and each delay law is
//! evaluated once, on the force it sees.
//!
//! **Adding a stage in front of the laws** takes a type implementing
//! [`ForceStage`] and one line, [`DrcBuilder::force_stage`](super::DrcBuilder::force_stage):
//! the builder gives it a block of [`ForceStage::state_len`] states after
//! the built-in ones, and the tick calls it on every measurement
//! (`tests/force_stage.rs` adds a deadband that way).

use crate::control::ContactMeasurement;

/// A block of the DRC controller's state vector that one stage owns:
/// `len` states from `start`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Block {
    start: usize,
    len: usize,
}

impl Block {
    /// The empty block (a stage that is off, or keeps no state).
    pub const EMPTY: Self = Self { start: 0, len: 0 };

    /// The block's first index in the controller's state.
    pub fn start(&self) -> usize {
        self.start
    }

    /// The number of states.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the block holds no state.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The indices.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }

    /// The block's states in the controller's `state`.
    #[inline]
    pub fn of<'a>(&self, state: &'a [f64]) -> &'a [f64] {
        &state[self.range()]
    }

    /// The block's rates in the controller's `state_rate`.
    #[inline]
    pub fn of_mut<'a>(&self, state_rate: &'a mut [f64]) -> &'a mut [f64] {
        &mut state_rate[self.range()]
    }
}

/// The controller's state layout as it is declared: each stage, in the
/// builder's order, asks for its block.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct StateLayout {
    next: usize,
}

impl StateLayout {
    /// The next `len` states, for one stage.
    pub(super) fn block(&mut self, len: usize) -> Block {
        let block = Block {
            start: self.next,
            len,
        };
        self.next += len;
        block
    }

    /// The number of states declared so far.
    pub(super) fn len(&self) -> usize {
        self.next
    }
}

/// A stage in front of the delay laws: it sees every contact measurement
/// the laws will see (after the force source: the exact contacts, or the
/// wrist sensor's one), in the tick's one walk over the contacts, and
/// gives the normal force the laws, the force filter, the approach's touch
/// and the hole search go on with. The watchdog's force limit sees the
/// force before the stages.
///
/// A stage keeps its continuous states in the controller's state, in the
/// block the builder gives it ([`DrcBuilder::force_stage`](super::DrcBuilder::force_stage)):
/// `state` and `state_rate` are that block's. It must write every rate of
/// its block each tick (in [`begin`](Self::begin)), allocate nothing and be
/// deterministic, as the rest of the controller.
///
/// A stage that halves every force, added in one line:
/// ```
/// use delayref::control::{ContactMeasurement, ControlInput, Controller, TaskPd, TaskPdGains};
/// use delayref::drc::{DrcController, ForceStage, Linear};
/// use delayref::path::StraightLine;
/// use nalgebra::{DVector, Matrix3, Vector3};
///
/// #[derive(Clone, Debug)]
/// struct Half;
/// impl ForceStage for Half {
///     fn force(&mut self, _: &ContactMeasurement, f: f64, _: &[f64], _: &mut [f64]) -> f64 {
///         0.5 * f
///     }
/// }
///
/// let model = delayref::Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
/// let tool = model.frame_id("tool").unwrap();
/// let inner = TaskPd::new(&model, tool, TaskPdGains::position(4000.0, 370.0)).unwrap();
/// let path = StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, Matrix3::identity()).unwrap();
/// let mut drc = DrcController::builder(&model, Box::new(path), Box::new(inner))
///     .contacts(["surface"])
///     .law("surface", Box::new(Linear::new(1.0).unwrap()))
///     .force_stage(Box::new(Half))
///     .build()
///     .unwrap();
/// let touch = [ContactMeasurement { contact: 0, normal_force: 0.5, normal: -Vector3::x(),
///     point: Vector3::zeros(), force: -Vector3::x() * 0.5 }];
/// let (mut tau, mut rate) = (DVector::zeros(1), [0.0]);
/// let input = ControlInput { t: 1.0, q: &[0.1], v: &[0.1], contacts: &touch, wrench: None, joint_torque: None };
/// drc.update(&input, &[0.0], &mut tau, &mut rate).unwrap();
/// assert_eq!(rate[0], 0.25); // Ṫ = α · F/2
/// ```
pub trait ForceStage: Send + Sync + std::fmt::Debug + dyn_clone::DynClone {
    /// The number of continuous states it keeps (none by default).
    fn state_len(&self) -> usize {
        0
    }

    /// Writes its initial states.
    fn initial_state(&self, state: &mut [f64]) {
        state.fill(0.0);
    }

    /// The start of a tick at time `t`, before any measurement: the stage
    /// writes its states' rates here.
    fn begin(&mut self, _t: f64, _state: &[f64], _state_rate: &mut [f64]) {}

    /// The normal force the laws see for measurement `c`, given `force`,
    /// the force so far (`c.normal_force` before any stage), N.
    fn force(
        &mut self,
        c: &ContactMeasurement,
        force: f64,
        state: &[f64],
        state_rate: &mut [f64],
    ) -> f64;
}

dyn_clone::clone_trait_object!(ForceStage);

/// A [`ForceStage`] with the block the builder gave it.
#[derive(Clone, Debug)]
pub(super) struct Placed {
    pub(super) stage: Box<dyn ForceStage>,
    pub(super) block: Block,
}
