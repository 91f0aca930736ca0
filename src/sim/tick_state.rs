//! The simulator's state between two control ticks as one vector, for
//! the sampled stability analysis ([`crate::analysis::sampled`]).
//!
//! What the next control period depends on, in this order:
//!
//! 1. `x = (q, q̇, z)`: the plant and the controller's states, then the
//!    anchor of each point contact's stiction
//!    ([`crate::contact::stiction`]; a bore's bristles are held at their
//!    value, not visited: 4 × 64 samples would triple a peg's map);
//! 2. the actuators' delay line and lag (with a torque latency or
//!    bandwidth), or the servo's target line and filters (a
//!    position-controlled arm);
//! 3. the wrist sensor's low-pass, its latency line and its held sample;
//! 4. the controller's own filters ([`Controller::visit_state`]).
//!
//! Every entry of a delay line that was written during the same control
//! period holds the same command (it is held, zero-order, over the
//! period), so a line is visited **one entry per control period and
//! joint**, newest first: a latency of `d` periods adds `d·n_v` states,
//! not one per simulation step. Entries within a period stay equal under
//! the map (the subspace is invariant), and the differences between them
//! leave the line unread, so the eigenvalues this omits are zero.
//! Rings are visited from their newest entry, so that the same vector
//! means the same state whatever the ring's head.

use nalgebra::DVector;

use super::Simulator;
use crate::control::Controller;

impl Simulator {
    /// Visits every continuous state the next control period depends on
    /// (module docs of `sim::tick_state`), in a fixed order, with the
    /// controller's own last. Call between [`advance_to_tick`](Self::advance_to_tick)
    /// and [`run_tick`](Self::run_tick): the command of the previous tick is
    /// then in the delay lines and not yet replaced.
    pub fn visit_tick_state(
        &mut self,
        controller: &mut dyn Controller,
        f: &mut dyn FnMut(&mut f64),
    ) {
        for x in self.x.iter_mut() {
            f(x);
        }
        self.contacts.visit_stiction_state(f);
        let per = self.steps_per_control;
        if let Some(servo) = self.servo.as_mut() {
            servo.visit_state(per, f);
        } else if !self.plant.ideal_actuators() {
            self.actuator.visit_state(per, f);
        }
        if let Some(sensor) = self.sensor.as_mut() {
            sensor.visit_state(f);
        }
        if let Some(sensor) = self.torque_sensor.as_mut() {
            sensor.visit_state(f);
        }
        controller.visit_state(f);
        // The contact forces of the last tick no longer hold.
        self.contact_cache_valid = false;
        self.mass_plain_valid = false;
    }

    /// The tick state ([`visit_tick_state`](Self::visit_tick_state)) into `out`.
    pub fn read_tick_state(&mut self, controller: &mut dyn Controller, out: &mut Vec<f64>) {
        out.clear();
        self.visit_tick_state(controller, &mut |x| out.push(*x));
    }

    /// Writes the tick state from `w` (as [`read_tick_state`](Self::read_tick_state)
    /// gives it); returns how many entries it took (the state's length).
    pub fn write_tick_state(&mut self, controller: &mut dyn Controller, w: &[f64]) -> usize {
        let mut i = 0;
        self.visit_tick_state(controller, &mut |x| {
            if let Some(v) = w.get(i) {
                *x = *v;
            }
            i += 1;
        });
        i
    }
}

/// Visits a delay line `line` (a ring whose next write is at `head`, one
/// entry per simulation step) one entry per control period of `per`
/// steps and per joint, newest first; the visited value is then copied to
/// the period's other entries.
pub(super) fn visit_line(
    line: &mut [DVector<f64>],
    head: usize,
    per: usize,
    f: &mut dyn FnMut(&mut f64),
) {
    let n = line.len();
    let per = per.max(1);
    let slot = |k: usize| (head + n - 1 - k % n) % n;
    let mut g = 0;
    while g * per < n {
        let len = per.min(n - g * per);
        let first = slot(g * per);
        for v in line[first].iter_mut() {
            f(v);
        }
        for s in 1..len {
            copy_slot(line, first, slot(g * per + s));
        }
        g += 1;
    }
}

/// `line[to] = line[from]` (distinct slots).
fn copy_slot(line: &mut [DVector<f64>], from: usize, to: usize) {
    if from < to {
        let (a, b) = line.split_at_mut(to);
        b[0].copy_from(&a[from]);
    } else if to < from {
        let (a, b) = line.split_at_mut(from);
        a[to].copy_from(&b[0]);
    }
}
