//! [`LoopRunner`]: a controller at a fixed rate against a
//! [`RobotInterface`](super::RobotInterface), with deadline statistics.

use nalgebra::DVector;

use super::{Clock, RobotError, RobotInterface, RobotState};
use crate::control::{ControlInput, Controller, ControllerSignals};

/// The loop's rate and length, and its jitter histogram's bins.
/// Defaults: 1 kHz, 5000 ticks (5 s), 50 bins of 10 µs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSettings {
    /// The control period, s.
    pub period: f64,
    /// Ticks to run.
    pub ticks: usize,
    /// Width of a jitter bin, s.
    pub bin_width: f64,
    /// Number of bins (the last counts everything beyond).
    pub bins: usize,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            period: 1e-3,
            ticks: 5000,
            bin_width: 10e-6,
            bins: 50,
        }
    }
}

/// How the loop kept its deadlines.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DeadlineStats {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose work (read, update, write) ended after the next deadline.
    pub missed: u64,
    /// The longest tick's work, s.
    pub longest_tick: f64,
    /// The latest wake-up after a deadline, s.
    pub max_lateness: f64,
    /// Period jitter `|Δt − period|` between consecutive ticks: counts per
    /// bin of [`bin_width`](Self::bin_width), the last bin open-ended.
    pub jitter_histogram: Vec<u64>,
    /// s.
    pub bin_width: f64,
    /// The largest period jitter, s.
    pub max_jitter: f64,
    /// Updates that returned an error (the controller's safe command was sent).
    pub control_errors: u64,
}

/// One tick, as the runner's callback sees it.
#[derive(Clone, Copy, Debug)]
pub struct TickSample<'a> {
    /// Tick index.
    pub k: usize,
    /// Its timestamp, s.
    pub t: f64,
    /// The robot's state read this tick.
    pub state: &'a RobotState,
    /// The command written.
    pub command: &'a [f64],
    /// The controller's signals.
    pub signals: ControllerSignals,
}

/// Why a loop ended early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunnerError {
    /// The robot failed at a tick.
    #[error("tick {tick} (t = {t:.4} s): {source}")]
    Robot {
        /// Tick index.
        tick: usize,
        /// Its timestamp, s.
        t: f64,
        /// What the robot reported.
        source: RobotError,
    },
    /// The robot and the controller do not fit (joints, command kind) or
    /// the settings are invalid.
    #[error("loop setup: {0}")]
    Setup(String),
}

/// Runs a [`Controller`] at a fixed rate: each tick it waits for the
/// deadline `k · period`, reads the robot, advances the controller's states
/// over the measured time since the last tick (`z += Δt · ż`), updates the
/// controller and writes its command, and keeps [`DeadlineStats`] and
/// every tick's timestamp ([`timestamps`](Self::timestamps)). Every buffer
/// is allocated when built: a tick allocates nothing.
#[derive(Clone, Debug)]
pub struct LoopRunner {
    settings: LoopSettings,
    state: RobotState,
    command: DVector<f64>,
    z: Vec<f64>,
    z_rate: Vec<f64>,
    timestamps: Vec<f64>,
    stats: DeadlineStats,
}

impl LoopRunner {
    /// A runner for a robot of `dof` joints with up to `contacts` exact
    /// contacts, and a controller of `states` internal states.
    pub fn new(
        settings: LoopSettings,
        dof: usize,
        contacts: usize,
        states: usize,
    ) -> Result<Self, RunnerError> {
        let s = &settings;
        if !(s.period.is_finite() && s.period > 0.0 && s.bin_width.is_finite() && s.bin_width > 0.0)
            || s.bins == 0
        {
            return Err(RunnerError::Setup(format!(
                "period and bin width must be finite and > 0, with at least one bin: {s:?}"
            )));
        }
        Ok(Self {
            state: RobotState::new(dof, contacts),
            command: DVector::zeros(dof),
            z: vec![0.0; states],
            z_rate: vec![0.0; states],
            timestamps: Vec::with_capacity(s.ticks),
            stats: DeadlineStats {
                jitter_histogram: vec![0; s.bins],
                bin_width: s.bin_width,
                ..DeadlineStats::default()
            },
            settings,
        })
    }

    /// The timestamps of the last run's ticks, s from its start: what a
    /// [`ReplayClock`](super::ReplayClock) replays.
    pub fn timestamps(&self) -> &[f64] {
        &self.timestamps
    }

    /// The last run's statistics.
    pub fn stats(&self) -> &DeadlineStats {
        &self.stats
    }

    /// The controller's state at the end of the last run.
    pub fn controller_state(&self) -> &[f64] {
        &self.z
    }

    fn check(
        &self,
        robot: &dyn RobotInterface,
        controller: &dyn Controller,
    ) -> Result<(), RunnerError> {
        if robot.dof() != self.command.len() || controller.state_len() != self.z.len() {
            return Err(RunnerError::Setup(format!(
                "the runner was built for {} joints and {} controller states; the robot has {} joints and the controller {} states",
                self.command.len(),
                self.z.len(),
                robot.dof(),
                controller.state_len()
            )));
        }
        if robot.command_kind() != controller.command_kind() {
            return Err(RunnerError::Setup(format!(
                "the robot takes {:?} commands and the controller writes {:?}",
                robot.command_kind(),
                controller.command_kind()
            )));
        }
        Ok(())
    }

    /// Runs [`LoopSettings::ticks`] ticks, calling `on_tick` after each.
    pub fn run(
        &mut self,
        robot: &mut dyn RobotInterface,
        controller: &mut dyn Controller,
        clock: &mut dyn Clock,
        on_tick: &mut dyn FnMut(&TickSample),
    ) -> Result<&DeadlineStats, RunnerError> {
        self.check(robot, controller)?;
        self.timestamps.clear();
        self.stats.jitter_histogram.fill(0);
        self.stats = DeadlineStats {
            jitter_histogram: std::mem::take(&mut self.stats.jitter_histogram),
            bin_width: self.settings.bin_width,
            ..DeadlineStats::default()
        };
        let period = self.settings.period;
        let start = clock.now();
        let mut last = 0.0;
        for k in 0..self.settings.ticks {
            let deadline = start + k as f64 * period;
            let woke = clock.wait_until(deadline);
            let t = woke - start;
            if self.timestamps.len() < self.timestamps.capacity() {
                self.timestamps.push(t);
            }
            let fail = |source| RunnerError::Robot { tick: k, t, source };
            robot.read(t, &mut self.state).map_err(fail)?;
            if k == 0 {
                controller.initial_state(&self.state.q, &mut self.z);
            } else {
                // From the timestamps themselves, as a replay sees them.
                let dt = t - last;
                for (z, r) in self.z.iter_mut().zip(&self.z_rate) {
                    *z += dt * r;
                }
                self.record_jitter(dt - period);
            }
            last = t;
            let input = ControlInput {
                t,
                q: &self.state.q,
                v: &self.state.v,
                contacts: &self.state.contacts,
                wrench: self.state.wrench,
                joint_torque: self
                    .state
                    .torque_time
                    .map(|time| crate::control::TorqueSample {
                        tau: &self.state.torque,
                        time,
                    }),
            };
            if controller
                .update(&input, &self.z, &mut self.command, &mut self.z_rate)
                .is_err()
            {
                // The controller wrote its safe command (the last valid one).
                self.stats.control_errors += 1;
            }
            robot.write(self.command.as_slice()).map_err(fail)?;
            let done = clock.now();
            let s = &mut self.stats;
            s.ticks += 1;
            s.longest_tick = s.longest_tick.max(done - woke);
            s.max_lateness = s.max_lateness.max(woke - deadline);
            if done > deadline + period {
                s.missed += 1;
            }
            on_tick(&TickSample {
                k,
                t,
                state: &self.state,
                command: self.command.as_slice(),
                signals: controller.signals(),
            });
        }
        Ok(&self.stats)
    }

    fn record_jitter(&mut self, jitter: f64) {
        let s = &mut self.stats;
        let j = jitter.abs();
        s.max_jitter = s.max_jitter.max(j);
        let bin = ((j / s.bin_width) as usize).min(s.jitter_histogram.len() - 1);
        s.jitter_histogram[bin] += 1;
    }
}
