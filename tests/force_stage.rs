//! A new DRC stage, end to end: a force deadband in front of the laws,
//! written here as a user of the library would (`delayref::drc::ForceStage`),
//! added with one line (`DrcBuilder::force_stage`).
//!
//! The deadband gives the laws `max(F − b, 0)`, so the law `c = αF` settles
//! where `α (F − b) = 1`: at `F = b + 1/α` (a closed form, against the
//! paper's rig). It also keeps one state of its own, the time the force
//! has spent inside the band `0 < F < b`, to show that a stage's block
//! sits after the built-in stages' and that its rates are the tick's.

use crate::common;

use delayref::control::{ContactMeasurement, Controller};
use delayref::drc::{DrcController, ForceStage, Linear};
use delayref::paper::{self, PaperParams, SURFACE};
use delayref::sim::Recorder;
use nalgebra::DVector;

/// The deadband: the laws see `max(F − band, 0)`; its state is the time
/// spent with `0 < F < band`.
#[derive(Clone, Debug)]
struct Deadband {
    band: f64,
}

impl ForceStage for Deadband {
    fn state_len(&self) -> usize {
        1
    }

    fn begin(&mut self, _t: f64, _state: &[f64], state_rate: &mut [f64]) {
        state_rate[0] = 0.0;
    }

    fn force(
        &mut self,
        _c: &ContactMeasurement,
        force: f64,
        _state: &[f64],
        state_rate: &mut [f64],
    ) -> f64 {
        if force > 0.0 && force < self.band {
            state_rate[0] = 1.0;
        }
        (force - self.band).max(0.0)
    }
}

/// The paper's DRC (its rig, path, PD and law), with or without the
/// deadband.
fn drc(p: &PaperParams, band: Option<f64>) -> DrcController {
    let (model, path, inner) = common::paper_parts(p);
    let mut b = DrcController::builder(&model, path, inner)
        .contacts([SURFACE])
        .law(SURFACE, Box::new(Linear::new(p.alpha).unwrap()));
    if let Some(band) = band {
        b = b.force_stage(Box::new(Deadband { band }));
    }
    b.build().unwrap()
}

/// The mean contact force over the last tenth of the contact window.
fn steady_force(p: &PaperParams, controller: &mut DrcController) -> f64 {
    let mut cell = paper::build(p).unwrap();
    let mut rec = Recorder::new(1, &[SURFACE]);
    cell.simulator_mut().run(controller, &mut rec).unwrap();
    let t = rec.column("t").unwrap();
    let f = rec.column(&format!("F_{SURFACE}")).unwrap();
    let span = 0.1 * (p.contact_end - p.contact_start);
    let window: Vec<f64> = t
        .iter()
        .zip(&f)
        .filter(|(t, _)| **t >= p.contact_end - span && **t < p.contact_end)
        .map(|(_, f)| *f)
        .collect();
    window.iter().sum::<f64>() / window.len() as f64
}

#[test]
fn the_deadband_moves_the_steady_force_to_band_plus_one_over_alpha() {
    for (alpha, ke) in [(1.0, 1000.0), (0.5, 10.0)] {
        let p = common::paper_settling(alpha, ke);
        let band = 0.5 / alpha;
        let plain = steady_force(&p, &mut drc(&p, None));
        let banded = steady_force(&p, &mut drc(&p, Some(band)));
        let (want_plain, want_banded) = (1.0 / alpha, band + 1.0 / alpha);
        assert!(
            (plain - want_plain).abs() < 1e-3 * want_plain,
            "α {alpha} ke {ke}, without the stage: {plain} N, want {want_plain}"
        );
        assert!(
            (banded - want_banded).abs() < 1e-3 * want_banded,
            "α {alpha} ke {ke}, with the deadband: {banded} N, want {want_banded}"
        );
    }
}

#[test]
fn the_stage_has_its_block_after_the_built_in_stages() {
    let p = PaperParams::default();
    let band = 4.0;
    let plain = drc(&p, None);
    let mut drc = drc(&p, Some(band));
    assert_eq!(drc.state_len(), plain.state_len() + 1);
    // The paper's DRC has T and no other built-in state, and TaskPd none:
    // the deadband's state is index 1.
    assert_eq!((plain.state_len(), drc.delay_state().index), (1, 0));
    let mut state = vec![f64::NAN; drc.state_len()];
    drc.initial_state(&[0.0], &mut state);
    assert_eq!(state, [0.0, 0.0]);
    let mut tau = DVector::zeros(1);
    let mut rate = vec![f64::NAN; drc.state_len()];
    // Inside the band the law sees nothing, and the stage's clock runs;
    // above it the law sees F − b; out of contact the clock stops.
    for (force, delay_rate, clock_rate) in [
        (0.5 * band, 0.0, 1.0),
        (band + 2.0, p.alpha * 2.0, 0.0),
        (0.0, 0.0, 0.0),
    ] {
        let touch = common::press_x(0, force);
        drc.update(&common::sdof_input(&touch), &state, &mut tau, &mut rate)
            .unwrap();
        assert!(
            (rate[0] - delay_rate).abs() < 1e-12,
            "F = {force}: Ṫ = {}, want {delay_rate}",
            rate[0]
        );
        assert_eq!(rate[1], clock_rate, "F = {force}: the stage's rate");
    }
}
