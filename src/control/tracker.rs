//! [`PathTracker`]: a controller tracking the path on time, without the
//! delay (the baseline the DRC is compared with).

use nalgebra::DVector;

use super::{
    ControlError, ControlInput, Controller, ControllerSignals, InnerInput, InnerLoop, TaskReference,
};
use crate::model::Model;
use crate::path::Path;
use crate::Data;

/// Plain time-based tracking, `x_d = g(t − t₀)`: the baseline DRC is
/// compared with (same inner loop, no delay). On a non-finite input it
/// holds the last valid torque.
#[derive(Debug)]
pub struct PathTracker {
    model: Model,
    data: Data,
    path: Box<dyn Path>,
    inner: Box<dyn InnerLoop>,
    start_time: f64,
    signals: ControllerSignals,
    last_tau: DVector<f64>,
}

impl PathTracker {
    /// Tracks `path` from `start_time` with `inner`.
    pub fn new(
        model: &Model,
        path: Box<dyn Path>,
        inner: Box<dyn InnerLoop>,
        start_time: f64,
    ) -> Self {
        Self {
            data: Data::new(model),
            model: model.clone(),
            path,
            inner,
            start_time,
            signals: ControllerSignals::default(),
            last_tau: DVector::zeros(model.nv()),
        }
    }
}

impl Controller for PathTracker {
    fn state_len(&self) -> usize {
        self.inner.state_len()
    }

    fn initial_state(&self, q: &[f64], state: &mut [f64]) {
        self.inner.initial_state(q, state);
    }

    fn update(
        &mut self,
        input: &ControlInput,
        state: &[f64],
        tau: &mut DVector<f64>,
        state_rate: &mut [f64],
    ) -> Result<(), ControlError> {
        super::check_sizes(
            self.model.nv(),
            self.state_len(),
            input,
            state,
            tau,
            state_rate,
        )?;
        let r = super::check_values(input, state).and_then(|_| {
            let l = input.t - self.start_time;
            let g = self.path.sample(l);
            let reference = TaskReference {
                position: g.position,
                rotation: g.rotation,
                velocity: g.velocity,
                angular_velocity: g.angular_velocity,
                acceleration: g.acceleration,
                angular_acceleration: g.angular_acceleration,
            };
            let inner = InnerInput {
                reference: &reference,
                q: input.q,
                v: input.v,
                state,
            };
            self.inner
                .torque(&self.model, &mut self.data, &inner, tau, state_rate)?;
            let tool = self.inner.tool_placement();
            self.signals = ControllerSignals {
                path_variable: l,
                delay: 0.0,
                delay_rate: 0.0,
                reference_position: reference.position,
                reference_velocity: reference.velocity,
                reference_rotation: reference.rotation,
                planned_position: reference.position,
                planned_rotation: reference.rotation,
                tool_position: tool.translation,
                tool_rotation: tool.rotation,
                ik_residual: self.inner.ik_residual(),
                ..ControllerSignals::default()
            };
            Ok(())
        });
        match r {
            Ok(()) => {
                self.last_tau.copy_from(tau);
                Ok(())
            }
            Err(e) => {
                tau.copy_from(&self.last_tau);
                state_rate.fill(0.0);
                Err(e)
            }
        }
    }

    fn signals(&self) -> ControllerSignals {
        self.signals
    }
}
