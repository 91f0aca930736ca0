//! The stiff-contact grid of issue 19, shared by `examples/stiff_grid`
//! (the whole grid, its report committed in `docs/stiff_contacts.md`) and
//! `tests/stiff_contacts.rs` (the same cells over a shorter run).
//!
//! A cell is the bundled `polish_ur5e.toml` with only the table's
//! stiffness `k`, its damping `b = 2 ζ √(k m)` and its friction `μ`
//! changed, `m` the effective mass along the table's normal at the first
//! touch, `1/(nᵀ J M⁻¹ Jᵀ n)`, computed here from CRBA and the point
//! Jacobian with nalgebra's own inverse (not the simulator's planner). The
//! run is the default scheme at the default `sim.dt = 1 ms`; the
//! reference is the same cell, control still at 1 kHz, under the explicit
//! scheme at `dt/100` (`sim.contact_integration = "explicit"`).

use std::path::Path;

use delayref::analysis::trace::TraceComparison;
use delayref::dynamics;
use delayref::scenario::Scenario;
use delayref::Data;

/// The target is 1/α = 10 N.
pub const ALPHA: f64 = 0.1;

/// One cell of the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridCell {
    /// Stiffness, N/m.
    pub k: f64,
    /// Damping ratio of the effective mass.
    pub zeta: f64,
    /// Friction coefficient.
    pub mu: f64,
}

/// k ∈ {10³ … 10⁷} N/m, ζ ∈ {0.05, 0.2, 0.5}, μ ∈ {0, 0.6}.
pub fn grid() -> Vec<GridCell> {
    let mut out = Vec::new();
    for k in [1e3, 1e4, 1e5, 1e6, 3e6, 1e7] {
        for zeta in [0.05, 0.2, 0.5] {
            for mu in [0.0, 0.6] {
                out.push(GridCell { k, zeta, mu });
            }
        }
    }
    out
}

/// The bundled polishing scenario as it was for issue 19 (before issue
/// 21's `[drc.approach]` and `rate_filter = "auto"`: the 20 Hz filter, 12
/// s), so that this grid's committed figures stay its own.
pub fn scenario(root: &Path) -> Scenario {
    let mut s = Scenario::load(root.join("scenarios/polish_ur5e.toml")).expect("polish_ur5e.toml");
    s.unset("drc.approach").expect("the bundled approach");
    s.set("drc.rate_filter", "20").expect("a field");
    s.set("sim.duration", "12").expect("a field");
    s
}

/// The effective mass along the normal at the first touch of the bundled
/// cell, kg (see the module doc).
pub fn effective_mass(root: &Path) -> f64 {
    let mut cell = scenario(root).build().expect("builds");
    let (sim, controller) = cell.parts_mut();
    sim.start(controller).expect("starts");
    while !sim.contacts().states()[0].active {
        sim.step(controller).expect("steps");
    }
    let c = sim.contacts().states()[0];
    let frame = sim.contacts().contact_frame(0).expect("the table's frame");
    let model = sim.model().clone();
    let q = sim.q().to_vec();
    let mut data = Data::new(&model);
    let m = dynamics::crba(&model, &mut data, &q).unwrap().clone();
    dynamics::forward_kinematics(&model, &mut data, &q).unwrap();
    let pose = dynamics::frame_placement(&model, &data, frame).unwrap();
    let local = pose.inverse_transform_point(&c.point);
    let mut j = nalgebra::Matrix6xX::zeros(model.nv());
    dynamics::point_jacobian(&model, &data, frame, &local, &mut j).unwrap();
    let jn = j.rows(0, 3).transpose() * c.normal;
    let inv = m.try_inverse().expect("M is invertible");
    1.0 / (jn.transpose() * inv * &jn)[(0, 0)]
}

/// What one run gives: the tick times, the table's force, the summary.
pub struct Trace {
    /// Tick times, s.
    pub t: Vec<f64>,
    /// The table's normal force, N.
    pub force: Vec<f64>,
    /// The run's summary.
    pub summary: delayref::cell::Summary,
}

/// Runs `cell` for `duration` s with effective mass `m`: at the default
/// step, or as the reference at `reference_step` s (explicit contacts).
pub fn run(
    root: &Path,
    cell: GridCell,
    m: f64,
    duration: f64,
    reference_step: Option<f64>,
) -> Trace {
    let mut s = scenario(root);
    let b = 2.0 * cell.zeta * (cell.k * m).sqrt();
    for (path, value) in [
        ("environment[0].stiffness", cell.k.to_string()),
        ("environment[0].damping", b.to_string()),
        ("environment[0].friction", cell.mu.to_string()),
        ("sim.duration", duration.to_string()),
    ] {
        s.set(path, &value).expect("a grid setting");
    }
    if let Some(dt) = reference_step {
        s.set("sim.dt", &dt.to_string()).unwrap();
        s.set("sim.control_period", "0.001").unwrap();
        s.set("sim.contact_integration", "explicit").unwrap();
    }
    let out = s.build().expect("builds").run().expect("runs");
    Trace {
        t: out.recorder.time(),
        force: out.recorder.force("table").expect("the table's force"),
        summary: out.summary,
    }
}

/// The run against its reference.
pub fn compare(run: &Trace, reference: &Trace) -> TraceComparison {
    TraceComparison::new(&run.t, &run.force, &reference.force, ALPHA).expect("both touch")
}
