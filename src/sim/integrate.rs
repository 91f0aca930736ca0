//! The plant's equations of motion and the fixed-step integrators
//! (semi-implicit Euler and RK4) over one control period.

use nalgebra::DVector;

use super::{ControlRate, Integrator, SimError, Simulator, JOINT_FRICTION_VELOCITY};
use crate::control::{ControlInput, Controller};
use crate::dynamics;

impl Simulator {
    /// Integrates over one control period (or one step when continuous).
    pub(super) fn advance_control_period(
        &mut self,
        controller: &mut dyn Controller,
        t0: f64,
        tick: u64,
    ) -> Result<(), SimError> {
        let dt = self.settings.dt;
        for s in 0..self.steps_per_control {
            let step = tick * self.steps_per_control as u64 + s as u64;
            let t = self.t;
            let r = match self.settings.integrator {
                Integrator::Rk4 => self.rk4_step(controller, t, dt),
                Integrator::SemiImplicitEuler => self.euler_step(controller, t, dt),
            };
            self.contact_cache_valid = false;
            r?;
            self.t = t0 + (step + 1) as f64 * dt;
            if !self.x.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged { t: self.t });
            }
        }
        Ok(())
    }

    /// `ẋ = f(t, x)` into `k[out]`, with `x` the state (`from_stage = false`)
    /// or the stage buffer; continuous mode evaluates the controller.
    fn derivative(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        from_stage: bool,
        out: usize,
    ) -> Result<(), SimError> {
        let nv = self.model.nv();
        let xs = if from_stage {
            self.x_stage.as_slice()
        } else {
            self.x.as_slice()
        };
        let (q, rest) = xs.split_at(nv);
        let (v, z) = rest.split_at(nv);
        if !from_stage && self.contact_cache_valid {
            // Same state as the control tick that just ran: reuse its contacts.
            self.tau_total.copy_from(&self.tau_contact);
        } else {
            self.tau_total.fill(0.0);
            self.contacts
                .evaluate(&self.model, &mut self.data, t, q, v, &mut self.tau_total)?;
        }
        let continuous = matches!(self.settings.control, ControlRate::Continuous);
        // At the state of the control tick that just ran, its update is the
        // one this stage needs (same t, q, q̇, z): it is not run twice.
        let fresh = !from_stage && self.contact_cache_valid;
        if continuous && !fresh {
            self.contacts.measurements(&mut self.measurements);
            let input = ControlInput {
                t,
                q,
                v,
                contacts: &self.measurements,
            };
            controller
                .update(&input, z, &mut self.tau_cmd, &mut self.z_rate)
                .map_err(|source| SimError::Control { t, source })?;
        }
        let lim = self.model.limits();
        for (i, vi) in v.iter().enumerate() {
            self.tau_total[i] += self.tau_cmd[i]
                - lim.damping[i] * vi
                - lim.friction[i] * (vi / JOINT_FRICTION_VELOCITY).tanh();
        }
        let qdd = dynamics::aba(&self.model, &mut self.data, q, v, self.tau_total.as_slice())?;
        let o = self.k[out].as_mut_slice();
        o[..nv].copy_from_slice(v);
        o[nv..2 * nv].copy_from_slice(qdd.as_slice());
        for (zi, ri) in o[2 * nv..].iter_mut().zip(&self.z_rate) {
            *zi = if continuous { *ri } else { 0.0 };
        }
        Ok(())
    }

    fn rk4_step(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        dt: f64,
    ) -> Result<(), SimError> {
        self.derivative(controller, t, false, 0)?;
        for (stage, h) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
            self.x_stage.copy_from(&self.x);
            self.x_stage.axpy(h * dt, &self.k[stage - 1], 1.0);
            self.derivative(controller, t + h * dt, true, stage)?;
        }
        let [k0, k1, k2, k3] = &self.k;
        for i in 0..self.x.len() {
            self.x[i] += dt / 6.0 * (k0[i] + 2.0 * k1[i] + 2.0 * k2[i] + k3[i]);
        }
        Ok(())
    }

    fn euler_step(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        dt: f64,
    ) -> Result<(), SimError> {
        self.derivative(controller, t, false, 0)?;
        let nv = self.model.nv();
        let k = &self.k[0];
        for i in 0..nv {
            self.x[nv + i] += dt * k[nv + i];
        }
        for i in 0..nv {
            self.x[i] += dt * self.x[nv + i];
        }
        for i in 2 * nv..self.x.len() {
            self.x[i] += dt * k[i];
        }
        Ok(())
    }

    /// The closed-loop state derivative `ẋ = f(t, x)` with the controller
    /// evaluated at `x` (as in continuous mode), `x = (q, q̇, z)`; for
    /// linearisation and equilibrium search. The simulator's own state is
    /// not changed.
    pub fn closed_loop_derivative(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        x: &[f64],
        xdot: &mut [f64],
    ) -> Result<(), SimError> {
        self.attach_sizes(controller);
        let n = self.x_stage.len();
        dynamics::check_len("x", x.len(), n)?;
        dynamics::check_len("xdot", xdot.len(), n)?;
        self.x_stage.as_mut_slice().copy_from_slice(x);
        let saved = self.settings.control;
        self.settings.control = ControlRate::Continuous;
        let r = self.derivative(controller, t, true, 0);
        self.settings.control = saved;
        r?;
        xdot.copy_from_slice(self.k[0].as_slice());
        Ok(())
    }

    pub(super) fn attach_sizes(&mut self, controller: &dyn Controller) {
        let nv = self.model.nv();
        let n = 2 * nv + controller.state_len();
        if self.x_stage.len() != n {
            let mut x = DVector::zeros(n);
            x.rows_mut(0, 2 * nv).copy_from(&self.x.rows(0, 2 * nv));
            self.x = x;
            self.k = std::array::from_fn(|_| DVector::zeros(n));
            self.x_stage = DVector::zeros(n);
            self.z_rate = vec![0.0; controller.state_len()];
        }
    }
}
