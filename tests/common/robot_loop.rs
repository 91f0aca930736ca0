//! A cell's DRC against its simulated robot in the loop runner.

use delayref::cell::Cell;
use delayref::control::Controller;
use delayref::drc::DrcController;
use delayref::robot_interface::{LoopRunner, LoopSettings, SimulatedRobot};

/// A fresh simulated robot, a reset copy of the cell's DRC and a runner
/// for `ticks` ticks at 1 kHz sized for both.
pub fn parts(cell: &Cell, ticks: usize) -> (SimulatedRobot, DrcController, LoopRunner) {
    let robot = SimulatedRobot::from_cell(cell).unwrap();
    let mut drc = cell.controller().clone();
    drc.reset();
    let settings = LoopSettings {
        ticks,
        ..LoopSettings::default()
    };
    let runner = LoopRunner::new(
        settings,
        cell.model().nv(),
        robot.contact_count(),
        drc.state_len(),
    )
    .unwrap();
    (robot, drc, runner)
}
