//! [`SimulatedRobot`]: the simulator behind the [`RobotInterface`].

use super::{RobotError, RobotInterface, RobotState};
use crate::cell::Cell;
use crate::control::CommandKind;
use crate::sim::Simulator;

/// A robot played by the simulator: a cell's plant (its servo and sensor
/// included) from the cell's initial state. `read(t)` advances the plant,
/// holding the last command, to the simulation step nearest `t` (whole
/// steps of the cell's `dt` from the start, so the same timestamps give the
/// same states bit for bit) and reports its state, the sensor's reading and
/// the exact contacts; `write` sets the held command.
#[derive(Clone, Debug)]
pub struct SimulatedRobot {
    sim: Simulator,
    kind: CommandKind,
}

impl SimulatedRobot {
    /// The plant of `cell`, at rest at its initial joint positions at t = 0.
    pub fn from_cell(cell: &Cell) -> Result<Self, RobotError> {
        use crate::control::Controller;
        let mut probe = cell.clone();
        probe.reset().map_err(|e| match e {
            crate::cell::CellError::Run(s) => RobotError::Sim(s),
            other => RobotError::Communication(other.to_string()),
        })?;
        let kind = probe.controller().command_kind();
        let mut sim = probe.simulator().clone();
        sim.start_plant()?;
        Ok(Self { sim, kind })
    }

    /// The simulator (its state is the robot's).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// Number of contacts it measures.
    pub fn contact_count(&self) -> usize {
        self.sim.contacts().len()
    }
}

impl RobotInterface for SimulatedRobot {
    fn dof(&self) -> usize {
        self.sim.model().nv()
    }

    fn command_kind(&self) -> CommandKind {
        self.kind
    }

    fn read(&mut self, t: f64, state: &mut RobotState) -> Result<(), RobotError> {
        self.sim.advance_plant_to(t)?;
        state.q.copy_from_slice(self.sim.q());
        state.v.copy_from_slice(self.sim.v());
        state.wrench = self.sim.sensor_reading();
        state.torque_time = match self.sim.torque_reading() {
            Some(r) => {
                state.torque.copy_from_slice(r.tau);
                Some(r.time)
            }
            None => None,
        };
        self.sim.contacts().measurements(&mut state.contacts);
        Ok(())
    }

    fn write(&mut self, command: &[f64]) -> Result<(), RobotError> {
        self.sim.command_plant(command)?;
        Ok(())
    }
}
