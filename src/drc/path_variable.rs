//! [`PathVariable`]: `l = t − t₀ − T` and its bookkeeping.

/// The DRC state: the delay `T` (s) and the path start time `t₀`; the path
/// variable is `l = t − t₀ − T`.
///
/// `T` is the integrated state (`Ṫ = Σ cᵢ(Fᵢ) ≥ 0`, so with no contact it
/// stays exactly 0.0); `l` is derived from it, never integrated separately.
///
/// ```
/// use delayref::drc::PathVariable;
/// let mut p = PathVariable::new(0.0);
/// p.advance(0.5, 0.01); // 10 ms at delay rate 0.5
/// assert!((p.delay() - 0.005).abs() < 1e-15);
/// assert!((p.path_variable(1.0) - 0.995).abs() < 1e-15);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathVariable {
    start_time: f64,
    delay: f64,
}

impl PathVariable {
    /// A path that starts (`l = 0`) at `start_time` s, with no delay yet.
    pub fn new(start_time: f64) -> Self {
        Self {
            start_time,
            delay: 0.0,
        }
    }

    /// With a given delay `T` (s).
    pub fn with_delay(start_time: f64, delay: f64) -> Self {
        Self { start_time, delay }
    }

    /// The delay `T`, s.
    #[inline]
    pub fn delay(&self) -> f64 {
        self.delay
    }

    /// Sets the delay `T`, s (used when an integrator owns the state).
    #[inline]
    pub fn set_delay(&mut self, delay: f64) {
        self.delay = delay;
    }

    /// The path start time `t₀`, s.
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    /// The path variable `l = t − t₀ − T`, s of nominal path time.
    #[inline]
    pub fn path_variable(&self, t: f64) -> f64 {
        t - self.start_time - self.delay
    }

    /// Explicit-Euler step of `Ṫ = rate` over `dt` s (one control tick).
    #[inline]
    pub fn advance(&mut self, rate: f64, dt: f64) {
        self.delay += rate * dt;
    }
}

/// The path variable and delay as the DRC's first stage: the path's start
/// time `t₀`, the delay law of each contact (by contact index; `None`: the
/// contact does not delay the path), and its state block, the delay `T`.
#[derive(Clone, Debug)]
pub(super) struct Delay {
    pub(super) start_time: f64,
    pub(super) laws: Vec<Option<Box<dyn super::DelayLaw>>>,
    /// Each contact's force and rate at the last tick.
    pub(super) seen: Vec<super::forces::ContactDelay>,
    pub(super) block: super::stage::Block,
}

impl Delay {
    /// The stage, with `T` the next state of `layout`.
    pub(super) fn new(
        start_time: f64,
        laws: Vec<Option<Box<dyn super::DelayLaw>>>,
        layout: &mut super::stage::StateLayout,
    ) -> Self {
        Self {
            start_time,
            seen: vec![super::forces::ContactDelay::default(); laws.len()],
            laws,
            block: layout.block(1),
        }
    }

    /// The path variable at the controller's `state`.
    #[inline]
    pub(super) fn at(&self, state: &[f64]) -> PathVariable {
        PathVariable::with_delay(self.start_time, self.block.of(state)[0])
    }

    /// Writes `Ṫ`.
    #[inline]
    pub(super) fn set_rate(&self, rate: f64, state_rate: &mut [f64]) {
        self.block.of_mut(state_rate)[0] = rate;
    }
}

/// Where the DRC keeps its delay `T` and when its path started
/// (`l = t − start_time − T`): [`DrcController::delay_state`](super::DrcController::delay_state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DelayState {
    /// Index of `T` in the controller's internal state.
    pub index: usize,
    /// Path start time `t₀`, s.
    pub start_time: f64,
}
