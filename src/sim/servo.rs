//! A position-controlled arm's own servo, as the plant's inner loop
//! (`[plant.servo]`): what a controller streaming joint targets talks to.
//!
//! **The model, and why.** UR documents servoJ by two parameters only:
//! `lookahead_time` (0.03–0.2 s) "smoothens the trajectory", and `gain`
//! (100–2000) is the "proportional gain for following the target
//! position"; the targets arrive at the controller's rate (500 Hz on the
//! e-Series, 125 Hz on CB3). The model takes each at its word, with the
//! fewest extra assumptions:
//! 1. **latency**: a target reaches the servo `latency` s after it is sent
//!    (whole simulation steps), and the servo samples the newest one at its
//!    own `rate`;
//! 2. **lookahead**: the sampled target passes a first-order smoothing
//!    filter of time constant `lookahead_time` (more lookahead: smoother,
//!    and later), giving `q_s` and its rate `q̇_s` by difference;
//! 3. **gain**: the servo tracks `q_s` as a critically damped joint-space
//!    computed torque on the arm's own model, `τ = M(q) (g (q_s − q) +
//!    2√g (q̇_s − q̇)) + h(q, q̇)`, with `g = gain` in s⁻² (so `gain = 300`,
//!    UR's default, is a 17 rad/s joint loop), held over the servo period.
//!
//! The servo does not see the contact force: pushing on the tool deflects
//! the arm as a joint stiffness `g · M(q)`, which is how a stiff position
//! loop meets a contact. It is not an identification of a UR controller;
//! its latency and lookahead are what set the force loop's margin, and
//! `delayref sweep --field plant.servo.latency=…` measures that margin.

use nalgebra::DVector;

use crate::dynamics;
use crate::model::Model;
use crate::Data;

/// `[plant.servo]`: a position-controlled arm. Defaults are URScript's
/// `servoj` defaults and the e-Series rate: `rate = 500 Hz`,
/// `latency = 0`, `lookahead_time = 0.1 s`, `gain = 300`. The scenario
/// file reads this type itself; a field left out takes its `Default`.
#[derive(
    Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields, default)]
pub struct ServoSettings {
    /// The servo's rate, Hz.
    pub rate: f64,
    /// Time from a streamed target to the servo, s.
    pub latency: f64,
    /// The smoothing filter's time constant, s.
    pub lookahead_time: f64,
    /// The position gain, s⁻² (the joint loop's ω²).
    pub gain: f64,
}

impl Default for ServoSettings {
    fn default() -> Self {
        Self {
            rate: 500.0,
            latency: 0.0,
            lookahead_time: 0.1,
            gain: 300.0,
        }
    }
}

impl ServoSettings {
    /// Checks the settings against the simulation step `dt`: the servo's
    /// period must be a whole number of steps. Returns the field at fault.
    pub(crate) fn validate(&self, dt: f64) -> Result<(), (&'static str, String)> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.rate) {
            return Err((
                "servo.rate",
                format!("{} Hz must be finite and > 0", self.rate),
            ));
        }
        let steps = 1.0 / (self.rate * dt);
        if (steps - steps.round()).abs() > 1e-6 || steps.round() < 1.0 {
            return Err((
                "servo.rate",
                format!(
                    "its period 1/{} s is not a whole number of simulation steps ({dt} s)",
                    self.rate
                ),
            ));
        }
        if !(self.latency.is_finite() && (0.0..=super::plant::MAX_LATENCY).contains(&self.latency))
        {
            return Err((
                "servo.latency",
                format!(
                    "{} s must be finite, ≥ 0 and at most {} s",
                    self.latency,
                    super::plant::MAX_LATENCY
                ),
            ));
        }
        if !positive(self.lookahead_time) {
            return Err((
                "servo.lookahead_time",
                format!("{} s must be finite and > 0", self.lookahead_time),
            ));
        }
        if !positive(self.gain) {
            return Err((
                "servo.gain",
                format!("{} must be finite and > 0", self.gain),
            ));
        }
        Ok(())
    }
}

/// The servo's state and buffers; steps allocate nothing.
#[derive(Clone, Debug)]
pub(crate) struct Servo {
    settings: ServoSettings,
    steps_per_tick: u64,
    /// Targets of the last `latency_steps + 1` steps, a ring.
    line: Vec<DVector<f64>>,
    head: usize,
    /// The newest target sent.
    sent: DVector<f64>,
    smoothed: DVector<f64>,
    previous: DVector<f64>,
    acc: DVector<f64>,
    /// The torque held over the servo period.
    pub(crate) torque: DVector<f64>,
    /// Servo ticks since the start.
    pub(crate) ticks: u64,
}

impl Servo {
    pub(crate) fn new(settings: ServoSettings, nv: usize, dt: f64) -> Self {
        let steps = (settings.latency / dt).round() as usize;
        Self {
            steps_per_tick: (1.0 / (settings.rate * dt)).round().max(1.0) as u64,
            settings,
            line: vec![DVector::zeros(nv); steps + 1],
            head: 0,
            sent: DVector::zeros(nv),
            smoothed: DVector::zeros(nv),
            previous: DVector::zeros(nv),
            acc: DVector::zeros(nv),
            torque: DVector::zeros(nv),
            ticks: 0,
        }
    }

    /// The start of a run at rest at `q`: every target so far is `q`.
    pub(crate) fn start(&mut self, q: &[f64]) {
        for slot in &mut self.line {
            slot.as_mut_slice().copy_from_slice(q);
        }
        self.sent.as_mut_slice().copy_from_slice(q);
        self.smoothed.as_mut_slice().copy_from_slice(q);
        self.previous.as_mut_slice().copy_from_slice(q);
        self.ticks = 0;
    }

    /// The target line, one entry per control period of `per` steps, then
    /// the smoothed target, its previous value and the held torque.
    pub(crate) fn visit_state(&mut self, per: usize, f: &mut dyn FnMut(&mut f64)) {
        super::tick_state::visit_line(&mut self.line, self.head, per, f);
        for v in self
            .smoothed
            .iter_mut()
            .chain(self.previous.iter_mut())
            .chain(self.torque.iter_mut())
        {
            f(v);
        }
    }

    /// A new target from the controller.
    pub(crate) fn command(&mut self, target: &DVector<f64>) {
        self.sent.copy_from(target);
    }

    /// One simulation step `step` (counted from the run's start) at the
    /// plant state `(q, v)`: the newest target enters the latency line, and
    /// on a servo tick the servo samples the line's end and sets its torque.
    pub(crate) fn step(
        &mut self,
        step: u64,
        model: &Model,
        data: &mut Data,
        q: &[f64],
        v: &[f64],
    ) -> Result<(), dynamics::DynamicsError> {
        let n = self.line.len();
        self.line[self.head].copy_from(&self.sent);
        self.head = (self.head + 1) % n;
        if step % self.steps_per_tick != 0 {
            return Ok(());
        }
        let period = 1.0 / self.settings.rate;
        let a = 1.0 - (-period / self.settings.lookahead_time).exp();
        let target = &self.line[self.head];
        self.previous.copy_from(&self.smoothed);
        for (s, t) in self.smoothed.iter_mut().zip(target.iter()) {
            *s += a * (t - *s);
        }
        let g = self.settings.gain;
        let kd = 2.0 * g.sqrt();
        for i in 0..q.len() {
            let rate = (self.smoothed[i] - self.previous[i]) / period;
            self.acc[i] = g * (self.smoothed[i] - q[i]) + kd * (rate - v[i]);
        }
        dynamics::crba(model, data, q)?;
        self.torque.gemv(1.0, data.mass_matrix(), &self.acc, 0.0);
        dynamics::nonlinear_effects(model, data, q, v)?;
        self.torque += data.nle();
        self.ticks += 1;
        Ok(())
    }
}
