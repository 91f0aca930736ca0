//! The plant's equations of motion and the fixed-step integrators
//! (semi-implicit Euler and RK4) over one control period.

use nalgebra::DVector;

use super::stiff::ImplicitParts;
use super::{
    ContactIntegration, ControlRate, Integrator, SimError, Simulator, JOINT_FRICTION_VELOCITY,
};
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
        let n = self.steps_per_control as u64;
        self.advance_steps(controller, t0, tick * n, n)
    }

    /// Integrates `steps` steps of `dt`, the first being step `first` of
    /// the run that started at `t0` (times are `t0 + k dt`, not sums).
    pub(super) fn advance_steps(
        &mut self,
        controller: &mut dyn Controller,
        t0: f64,
        first: u64,
        steps: u64,
    ) -> Result<(), SimError> {
        let dt = self.settings.dt;
        let nv = self.model.nv();
        for step in first..first + steps {
            let t = self.t;
            if let Some(servo) = self.servo.as_mut() {
                let (q, v) = self.x.as_slice()[..2 * nv].split_at(nv);
                servo.step(step, &self.model, &mut self.data, q, v)?;
            } else if !self.plant.ideal_actuators() {
                self.actuator.step();
            }
            self.contacts_at_step_start(t)?;
            if let Some(sensor) = self.torque_sensor.as_mut() {
                sensor.v_start.copy_from(&self.x.rows(nv, nv));
                sensor.motor_side.fill(0.0);
            }
            let n = self.plan_substeps()?;
            let h = dt / f64::from(n);
            for sub in 0..n {
                let ts = t + f64::from(sub) * h;
                if !self.plant.coulomb.is_empty() {
                    self.q_start.copy_from(&self.x.rows(0, nv));
                }
                let r = match self.settings.integrator {
                    Integrator::Rk4 => self.rk4_step(controller, ts, h),
                    Integrator::SemiImplicitEuler => self.euler_step(controller, ts, h),
                };
                self.contact_cache_valid = false;
                self.mass_plain_valid = false;
                r?;
                if matches!(self.settings.integrator, Integrator::Rk4) {
                    self.dry_friction(h, true)?;
                }
                // Times are t₀ + k dt at the steps, not sums of substeps.
                self.t = if sub + 1 == n {
                    t0 + (step + 1) as f64 * dt
                } else {
                    t + f64::from(sub + 1) * h
                };
                // A bore's stiction advances once per (sub)step, not per stage.
                self.contacts.commit_step(self.t);
                if self.plant.joint_stops {
                    self.joint_stops();
                }
            }
            if !self.x.iter().all(|v| v.is_finite()) {
                return Err(SimError::Diverged { t: self.t });
            }
            self.torque_sensor_step(dt);
        }
        Ok(())
    }

    /// The joint-torque measurement's record of the step just taken: the
    /// torque the actuators delivered, and (link side) the dry friction's
    /// impulses and the rotors' `I_a q̈` over it as torques.
    fn torque_sensor_step(&mut self, dt: f64) {
        let nv = self.model.nv();
        let Some(mut sensor) = self.torque_sensor.take() else {
            return;
        };
        sensor.delivered.copy_from(self.delivered_torque());
        if sensor.link_side() {
            for j in 0..nv {
                let a = self.plant.armature.get(j).copied().unwrap_or(0.0);
                let qdd = (self.x[nv + j] - sensor.v_start[j]) / dt;
                sensor.motor_side[j] = sensor.motor_side[j] / dt + a * qdd;
            }
        }
        self.torque_sensor = Some(sensor);
    }

    /// The torque the actuators deliver during the current step: the
    /// command itself unless the plant's actuators add latency, lag or
    /// noise (sampled control only), or the servo's for a
    /// position-controlled arm.
    pub(super) fn delivered_torque(&self) -> &DVector<f64> {
        let continuous = matches!(self.settings.control, ControlRate::Continuous);
        match &self.servo {
            Some(servo) => &servo.torque,
            None if self.plant.ideal_actuators() || continuous => &self.tau_cmd,
            None => &self.actuator.output,
        }
    }

    /// Joint `j`'s smooth friction at velocity `v`, as the equations of
    /// motion apply it: the URDF's damping and (tanh-smoothed) friction,
    /// and the plant's viscous friction. The dry friction of
    /// `plant.coulomb` acts as an impulse ([`Self::dry_friction`]).
    pub(super) fn smooth_friction(&self, j: usize, v: f64) -> f64 {
        let lim = self.model.limits();
        lim.damping[j] * v
            + lim.friction[j] * (v / JOINT_FRICTION_VELOCITY).tanh()
            + self.plant.viscous.get(j).map_or(0.0, |b| b * v)
    }

    /// Evaluates the contacts at the state a step starts from, unless the
    /// control tick just did, so that the step's plan sees them (under
    /// sampled control the first stage then reuses them).
    fn contacts_at_step_start(&mut self, t: f64) -> Result<(), SimError> {
        if self.contact_cache_valid {
            return Ok(());
        }
        let nv = self.model.nv();
        self.tau_contact.fill(0.0);
        let (q, v) = self.x.as_slice()[..2 * nv].split_at(nv);
        self.contacts
            .evaluate(&self.model, &mut self.data, t, q, v, &mut self.tau_contact)?;
        // Under continuous control the first stage must still run the
        // controller, which a valid cache would skip: it evaluates again.
        self.contact_cache_valid = !matches!(self.settings.control, ControlRate::Continuous);
        Ok(())
    }

    /// `ẋ = f(t, x)` into `k[out]`, with `x` the state (`from_stage = false`)
    /// or the stage buffer; continuous mode evaluates the controller.
    /// `implicit`: semi-implicit Euler's substep `h`, for which a state in
    /// touch gives `(M + h D)⁻¹ (τ − h)` instead of `q̈` ([`crate::sim`]'s
    /// "Stiff contacts"); `None` (RK4, the analysis): `q̈`.
    // About 110 lines: one substep's derivative in the order the
    // dynamics need it (kinematics, contacts, bias, the implicit solve),
    // over the integrator's buffers; it runs every substep.
    fn derivative(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        from_stage: bool,
        out: usize,
        implicit: Option<f64>,
    ) -> Result<(), SimError> {
        let nv = self.model.nv();
        let xs = if from_stage {
            self.x_stage.as_slice()
        } else {
            self.x.as_slice()
        };
        let (q, rest) = xs.split_at(nv);
        let (v, z) = rest.split_at(nv);
        let (z, motor) = z.split_at(self.z_rate.len());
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
                wrench: None,
                joint_torque: None,
            };
            controller
                .update(&input, z, &mut self.tau_cmd, &mut self.z_rate)
                .map_err(|source| SimError::Control { t, source })?;
        }
        // Elastic joints: the links are driven by their springs, the
        // motors by the actuators.
        let elastic = self.motors.len() > 0;
        if elastic {
            let mut motors = std::mem::take(&mut self.motors);
            motors.evaluate(q, v, motor, self.delivered_torque());
            self.motors = motors;
        }
        let lim = self.model.limits();
        // In this order (not through `smooth_friction`): the runs' signals
        // stay bit for bit those of the baseline.
        for (i, vi) in v.iter().enumerate() {
            let drive = if elastic {
                self.motors.drive[i]
            } else {
                self.delivered_torque()[i]
            };
            // A joint without the URDF's friction (most) takes no `tanh`.
            let friction = if lim.friction[i] == 0.0 {
                0.0
            } else {
                lim.friction[i] * (vi / JOINT_FRICTION_VELOCITY).tanh()
            };
            self.tau_total[i] += drive - lim.damping[i] * vi - friction;
        }
        for (i, b) in self.plant.viscous.iter().enumerate() {
            self.tau_total[i] -= b * v[i];
        }
        let implicit = implicit.filter(|_| self.contacts_touch());
        let mut coupled = None;
        if let Some(h) = implicit {
            let parts = ImplicitParts {
                model: &self.model,
                plant: &self.plant,
                contacts: &self.contacts,
                thetas: &self.damping_rates,
            };
            let system = (&mut self.mass, &mut self.stiff_correction);
            let planned = (!from_stage && self.mass_plain_valid).then_some(&self.mass_plain);
            if !parts.system(&mut self.data, system, (q, v, h), planned)? {
                return Err(SimError::Diverged { t });
            }
            for (tau, c) in self.tau_total.iter_mut().zip(self.stiff_correction.iter()) {
                *tau -= c;
            }
            coupled = parts.coupling(v, h, (&mut self.stiff_u, &mut self.stiff_w));
            if let Some(share) = coupled {
                self.tau_total.axpy(share, &self.stiff_u, 1.0);
            }
        }
        self.implicit_step = implicit.is_some();
        let o = self.k[out].as_mut_slice();
        if implicit.is_none() && self.plant.armature.is_empty() {
            let qdd = dynamics::aba(&self.model, &mut self.data, q, v, self.tau_total.as_slice())?;
            o[nv..2 * nv].copy_from_slice(qdd.as_slice());
        } else {
            // (M + diag(armature) [+ h D]) q̈ = τ − h, by Cholesky.
            if implicit.is_none() {
                self.mass
                    .copy_from(dynamics::crba(&self.model, &mut self.data, q)?);
                for (i, a) in self.plant.armature.iter().enumerate() {
                    self.mass[(i, i)] += a;
                }
                if !crate::spatial::linalg::cholesky_in_place(&mut self.mass) {
                    return Err(SimError::Diverged { t });
                }
            }
            let h = dynamics::nonlinear_effects(&self.model, &mut self.data, q, v)?;
            for (r, hi) in o[nv..2 * nv].iter_mut().zip(h.iter()) {
                *r = -hi;
            }
            for (r, t) in o[nv..2 * nv].iter_mut().zip(self.tau_total.iter()) {
                *r += t;
            }
            crate::spatial::linalg::cholesky_solve_in_place(&self.mass, &mut o[nv..2 * nv]);
            if coupled.is_some() {
                // (A − u wᵀ)⁻¹ r = y + z (wᵀy) / (1 − wᵀz), y = A⁻¹r, z = A⁻¹u.
                crate::spatial::linalg::cholesky_solve_in_place(
                    &self.mass,
                    self.stiff_u.as_mut_slice(),
                );
                let y = &mut o[nv..2 * nv];
                let wy: f64 = self.stiff_w.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
                let wz = self.stiff_w.dot(&self.stiff_u);
                if (1.0 - wz).abs() > 1e-9 {
                    for (yi, zi) in y.iter_mut().zip(self.stiff_u.iter()) {
                        *yi += zi * wy / (1.0 - wz);
                    }
                }
            }
        }
        o[..nv].copy_from_slice(v);
        for (zi, ri) in o[2 * nv..].iter_mut().zip(&self.z_rate) {
            *zi = if continuous { *ri } else { 0.0 };
        }
        if elastic {
            let ne = self.motors.len();
            let m = &mut o[2 * nv + z.len()..];
            m[..ne].copy_from_slice(&motor[ne..]);
            m[ne..2 * ne].copy_from_slice(&self.motors.accel);
        }
        Ok(())
    }

    fn rk4_step(
        &mut self,
        controller: &mut dyn Controller,
        t: f64,
        dt: f64,
    ) -> Result<(), SimError> {
        self.derivative(controller, t, false, 0, None)?;
        for (stage, h) in [(1usize, 0.5), (2, 0.5), (3, 1.0)] {
            self.x_stage.copy_from(&self.x);
            self.x_stage.axpy(h * dt, &self.k[stage - 1], 1.0);
            self.derivative(controller, t + h * dt, true, stage, None)?;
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
        let implicit = match self.settings.contact_integration {
            ContactIntegration::Implicit => Some(dt),
            ContactIntegration::Explicit => None,
        };
        self.derivative(controller, t, false, 0, implicit)?;
        let nv = self.model.nv();
        let k = &self.k[0];
        for i in 0..nv {
            self.x[nv + i] += dt * k[nv + i];
        }
        let (off, ne) = self.motor_offset();
        for i in 2 * nv..off {
            self.x[i] += dt * k[i];
        }
        // The motors: θ̇ first, then θ with the new θ̇.
        for j in off..off + ne {
            self.x[j + ne] += dt * k[j + ne];
            self.x[j] += dt * self.x[j + ne];
        }
        self.dry_friction(dt, false)?;
        if self.implicit_step {
            // In touch: the trapezoidal position of the Newmark step
            // (k[0]'s first nv entries are the velocity it started from);
            // a joint that dry friction holds stays where it is.
            let dry = !self.plant.coulomb.is_empty();
            for i in 0..nv {
                if !(dry && self.stuck[i]) {
                    self.x[i] += 0.5 * dt * (self.k[0][i] + self.x[nv + i]);
                }
            }
        } else {
            for i in 0..nv {
                self.x[i] += dt * self.x[nv + i];
            }
        }
        Ok(())
    }

    /// The joint stops: a joint past its range goes back to the limit, its
    /// velocity into the limit removed (an inelastic stop); each arrival
    /// is counted.
    fn joint_stops(&mut self) {
        let nv = self.model.nv();
        let lim = self.model.limits();
        for j in 0..nv {
            let (lo, hi) = (lim.position_lower[j], lim.position_upper[j]);
            let (q, v) = (self.x[j], self.x[nv + j]);
            let side = if q < lo {
                self.x[j] = lo;
                self.x[nv + j] = v.max(0.0);
                -1
            } else if q > hi {
                self.x[j] = hi;
                self.x[nv + j] = v.min(0.0);
                1
            } else {
                0
            };
            if side != 0 && self.at_stop[j] != side {
                self.stop_hits.count[j] += 1;
                self.stop_hits.first[j].get_or_insert(self.t);
            }
            // Leaving a stop takes moving strictly inside the range.
            if side != 0 || (q > lo && q < hi) {
                self.at_stop[j] = side;
            }
        }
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
        let r = self.derivative(controller, t, true, 0, None);
        self.settings.control = saved;
        r?;
        xdot.copy_from_slice(self.k[0].as_slice());
        Ok(())
    }

    pub(super) fn attach_sizes(&mut self, controller: &dyn Controller) {
        self.size_state(controller.state_len());
    }

    /// Sizes `x = (q, q̇, z, θ, θ̇)` for `nz` controller states and the
    /// plant's motors, keeping `q` and `q̇` (the motors start at rest in
    /// [`Simulator::start`]).
    pub(super) fn size_state(&mut self, nz: usize) {
        let nv = self.model.nv();
        let n = 2 * nv + nz + 2 * self.motors.len();
        if self.x_stage.len() != n || self.z_rate.len() != nz {
            let mut x = DVector::zeros(n);
            x.rows_mut(0, 2 * nv).copy_from(&self.x.rows(0, 2 * nv));
            self.x = x;
            self.k = std::array::from_fn(|_| DVector::zeros(n));
            self.x_stage = DVector::zeros(n);
            self.z_rate = vec![0.0; nz];
        }
    }
}
