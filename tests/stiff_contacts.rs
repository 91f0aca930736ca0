//! Stiff contacts (issue 19): the simulator at its default 1 ms step
//! against the explicit scheme at 10 µs over the grid of
//! `examples/stiff_grid/cells.rs` (6 s of the polishing run here, the whole
//! 12 s in `docs/stiff_contacts.md`), the stated bound and its refusal,
//! `numerics` against closed forms, and every bundled arm and tool at
//! 3·10⁶ N/m.

use crate::common;

#[path = "../examples/stiff_grid/cells.rs"]
#[allow(dead_code)]
mod cells;

use delayref::analysis::trace::{Bars, Miss};
use delayref::cell::CellError;
use delayref::scenario::{RunError, Scenario};
use delayref::sim::SimError;
use rayon::prelude::*;

/// The cells that miss a bar, each with the bar and the largest relative
/// difference it may reach (the bar is 10 % where the reference
/// does not settle): `docs/stiff_contacts.md` gives the figures and why. A
/// cell missing any other bar, or one of these by more, fails the test.
/// * 10⁵ N/m, ζ = 0.05, μ = 0: the ringing the first-touch bounces leave
///   decays as the reference's (checked below) but its amplitude and phase
///   come from the bounces' free flights, which are first order
///   (symplectic Euler, as out of touch everywhere): RMS, no ceiling here
///   beyond 0.25 of 1/α.
/// * μ = 0.6 cells that bounce and stick-slip without settling: their
///   chatter and time out of contact are a limit cycle at the 10–30 µs
///   scale of the regularised friction; over these 6 s the 1 ms scheme
///   lands within 25 % (the 3·10⁶ N/m, ζ = 0.05 cell within 15 % on its
///   chatter and 40 % on its time out of contact), RK4 with the same
///   substeps within 12 %, and a 1 % change of the damping moves the
///   reference itself by 1.5–4 %. Over the whole 12 s
///   (`docs/stiff_contacts.md`) the 10⁶ N/m cells meet the 10 % and the
///   3·10⁶ N/m, ζ = 0.05 one misses it by 1 %.
const KNOWN_MISSES: &[((f64, f64, f64), Miss, f64)] = &[
    ((1e5, 0.05, 0.0), Miss::Rms, 0.25),
    ((1e6, 0.05, 0.6), Miss::OutOfContact, 0.25),
    ((1e6, 0.2, 0.6), Miss::Chatter, 0.25),
    ((3e6, 0.05, 0.6), Miss::Chatter, 0.15),
    ((3e6, 0.05, 0.6), Miss::OutOfContact, 0.40),
    ((1e7, 0.05, 0.6), Miss::OutOfContact, 0.80),
];

/// How far a comparison is from its reference on `bar`.
fn distance(c: &delayref::analysis::trace::TraceComparison, bar: Miss) -> f64 {
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(f64::MIN_POSITIVE);
    match bar {
        Miss::Rms => c.rms,
        Miss::Peak => (c.run.peak / c.reference.peak).ln().abs().exp() - 1.0,
        Miss::Mean => rel(c.run.mean, c.reference.mean),
        Miss::Chatter => rel(c.run.chatter, c.reference.chatter),
        Miss::OutOfContact => rel(c.run.out_of_contact, c.reference.out_of_contact),
    }
}

/// The grid at 1 ms against its 10 µs references, over 6 s (the approach,
/// the first touch and 3.7 s of polishing: two passes and their corners):
/// every cell meets the bars but the [`KNOWN_MISSES`].
#[test]
fn the_grid_at_1_ms_matches_its_reference() {
    let root = common::root();
    let m = cells::effective_mass(&root);
    assert!((1.0..5.0).contains(&m), "effective mass {m} kg");
    let bars = Bars::default();
    let results: Vec<_> = cells::grid()
        .into_par_iter()
        .map(|c| {
            let run = cells::run(&root, c, m, 6.0, None);
            let reference = cells::run(&root, c, m, 6.0, Some(1e-5));
            let comparison = cells::compare(&run, &reference);
            (c, comparison.misses(&bars), comparison, run, reference)
        })
        .collect();
    let mut report = String::new();
    for (c, misses, comparison, _, _) in &results {
        for miss in misses {
            let known = KNOWN_MISSES
                .iter()
                .find(|(cell, bar, _)| *cell == (c.k, c.zeta, c.mu) && bar == miss);
            let d = distance(comparison, *miss);
            match known {
                Some((_, _, ceiling)) if d <= *ceiling => {}
                _ => report += &format!("{c:?}: {miss:?} at {d:.3}: {comparison:?}\n"),
            }
        }
    }
    assert!(report.is_empty(), "{report}");
    // The listed cell: the ringing decays at the reference's rate (the log
    // of its RMS from the window at 3 s to the one at 4 s, within 10 %);
    // its amplitude is the bounces'.
    let (_, _, _, run, reference) = results
        .iter()
        .find(|r| (r.0.k, r.0.zeta, r.0.mu) == (1e5, 0.05, 0.0))
        .unwrap();
    let window = |f: &[f64], from: usize| {
        let w = &f[from..from + 500];
        (w.windows(2).map(|d| (d[1] - d[0]).powi(2)).sum::<f64>() / 499.0).sqrt()
    };
    let decay = |f: &[f64]| (window(f, 4000) / window(f, 3000)).ln();
    let (a, b) = (decay(&run.force), decay(&reference.force));
    assert!(b < -1.0 && (a / b - 1.0).abs() < 0.1, "decay {a} vs {b}");
    // Nothing is refused, the planner's effective mass (where ω dt
    // peaked, somewhere on the raster) is the first touch's from CRBA and
    // nalgebra's inverse within the raster's spread, and the contacts asked
    // for substeps where they are stiff.
    for (c, _, _, run, _) in &results {
        let n = run.summary.numerics.as_ref().unwrap();
        let table = n.contacts["table"];
        assert!(
            (table.effective_mass / m - 1.0).abs() < 0.1,
            "{c:?}: {} kg against {m} kg",
            table.effective_mass
        );
        let omega_dt = (c.k / m).sqrt() * 1e-3;
        assert!(
            (table.omega_dt.value / omega_dt - 1.0).abs() < 0.1,
            "{c:?}: {table:?}"
        );
        if c.k >= 1e6 {
            assert!(n.run.most_substeps > 1, "{c:?}: {:?}", n.run);
        }
        if c.k <= 1e4 && c.mu == 0.0 {
            assert_eq!(n.run.most_substeps, 1, "{c:?}");
        }
    }
}

/// `numerics` on the paper's 1-DOF rig, where the effective mass is the
/// carriage's: `ω dt = √(k/m) dt` and `(b/m) dt` in closed form.
#[test]
fn numerics_match_the_closed_form_on_the_paper_rig() {
    let mut s = Scenario::load(common::root().join("scenarios/paper_sdof.toml")).unwrap();
    let (k, b) = (4e6, 300.0);
    s.set("environment[0].stiffness", &k.to_string()).unwrap();
    s.set("environment[0].damping", &b.to_string()).unwrap();
    let mut cell = s.build().unwrap();
    let summary = cell.summary().unwrap();
    let model = cell.model();
    let mut data = delayref::Data::new(model);
    let q = vec![0.0; model.nv()];
    // One prismatic joint: M is the moving mass, whatever q is.
    let mass = delayref::dynamics::crba(model, &mut data, &q).unwrap()[(0, 0)];
    let n = summary.numerics.unwrap();
    let (name, c) = n.contacts.iter().next().expect("a contact that touched");
    let dt = n.settings.dt;
    assert!(
        (c.omega_dt.value - (k / mass).sqrt() * dt).abs() < 1e-9,
        "{name}: {c:?}, m = {mass}"
    );
    assert!((c.damping_dt.value - b / mass * dt).abs() < 1e-9, "{c:?}");
    assert!((c.effective_mass - mass).abs() < 1e-9 * mass);
}

/// Past the bound the run is refused with everything the error promises;
/// with explicit contacts the same cell runs and says nothing (the scheme
/// before), and `numerics` still shows what it met.
#[test]
fn past_the_bound_a_contact_is_refused_by_name() {
    let root = common::root();
    let m = cells::effective_mass(&root);
    let mut s = cells::scenario(&root);
    let (k, b) = (1e10, 2000.0);
    s.set("environment[0].stiffness", &k.to_string()).unwrap();
    s.set("environment[0].damping", &b.to_string()).unwrap();
    s.set("sim.duration", "4.0").unwrap();
    let e = s.build().unwrap().summary().unwrap_err();
    let CellError::Run(SimError::StiffContact(refusal)) = &e else {
        panic!("{e:?}");
    };
    let delayref::sim::StiffContact {
        contact,
        t,
        stiffness,
        damping,
        effective_mass,
        omega,
        explicit_bound,
        dt,
        substeps_needed,
        max_substeps,
        resolving_step,
        ..
    } = refusal.as_ref();
    assert_eq!(contact, "table");
    assert!((2.0..3.0).contains(t), "met at the first touch, {t} s");
    assert_eq!((*stiffness, *damping, *dt, *max_substeps), (k, b, 1e-3, 64));
    // The touch's pose differs from the bundled one's by the depth only.
    assert!(
        (effective_mass / m - 1.0).abs() < 0.02,
        "{effective_mass} vs {m}"
    );
    assert!((omega - (k / effective_mass).sqrt()).abs() < 1e-9 * omega);
    let bound = (omega * dt).powi(2) + 2.0 * b / effective_mass * dt;
    assert!((explicit_bound - bound).abs() < 1e-6 * bound);
    assert_eq!(*substeps_needed, (omega * dt / 0.5).ceil() as u64);
    assert!((resolving_step - 0.5 / omega).abs() < 1e-15);
    let text = e.to_string();
    for want in [
        "'table'",
        "sim.max_substeps = 64",
        "1.0000e10 N/m",
        "resolves it",
    ] {
        assert!(text.contains(want), "{want}: {text}");
    }
    // Through the scenario: the run error says the same.
    let run = s.run(None).unwrap_err();
    assert!(
        matches!(
            &run,
            RunError::Cell {
                source: CellError::Run(SimError::StiffContact { .. }),
                ..
            }
        ),
        "{run}"
    );
    // Explicit contacts: the old scheme, silent, and `numerics` shows ω dt.
    s.set("sim.contact_integration", "explicit").unwrap();
    match s.build().unwrap().summary() {
        Ok(summary) => {
            let n = summary.numerics.unwrap();
            assert!(n.contacts["table"].omega_dt.value > 10.0, "{n:?}");
            assert_eq!(n.run.most_substeps, 1);
        }
        // Or it diverged outright, which is what explicit integration does.
        Err(CellError::Run(SimError::Diverged { .. })) => {}
        Err(e) => panic!("{e}"),
    }
}

/// Every bundled scenario with contacts, its environment at 3·10⁶ N/m and
/// a damping ratio of 0.05 and 0.5 (for a 3 kg effective mass), runs at the
/// default 1 ms step through its first touch and 1.5 s after it.
#[test]
fn every_bundled_arm_and_tool_runs_at_3e6_n_per_m_at_1_ms() {
    let root = common::root();
    let names = [
        "polish_ur5e",
        "polish_ur5e_servo",
        "polish_cylinder_ur5e",
        "polish_dome_panda",
        "peg_insert_panda",
        "peg_tight_panda",
        "paper_sdof",
    ];
    let jobs: Vec<(&str, f64)> = names.iter().flat_map(|n| [(*n, 0.05), (*n, 0.5)]).collect();
    let failures: Vec<String> = jobs
        .par_iter()
        .filter_map(|(name, zeta)| {
            let mut s = Scenario::load(root.join(format!("scenarios/{name}.toml"))).unwrap();
            let objects = s.spec.environment.len();
            let k = 3e6;
            let b = 2.0 * zeta * (k * 3.0_f64).sqrt();
            for i in 0..objects {
                s.set(&format!("environment[{i}].stiffness"), &k.to_string())
                    .unwrap();
                s.set(&format!("environment[{i}].damping"), &b.to_string())
                    .unwrap();
            }
            s.set("sim.dt", "0.001").unwrap();
            s.set("sim.control_period", "0.001").unwrap();
            let mut cell = s.build().unwrap();
            // Run to 1.5 s past the first touch.
            let (sim, controller) = cell.parts_mut();
            sim.start(controller).unwrap();
            let mut touched: Option<f64> = None;
            let end = sim.settings().duration;
            while sim.time() < end && touched.is_none_or(|t0| sim.time() < t0 + 1.5) {
                if let Err(e) = sim.step(controller) {
                    return Some(format!("{name} ζ = {zeta}: {e}"));
                }
                if touched.is_none() && sim.contacts().states().iter().any(|c| c.active) {
                    touched = Some(sim.time());
                }
            }
            let n = sim.numerics();
            let peak = n
                .contacts
                .iter()
                .map(|c| c.omega_dt.value)
                .fold(0.0, f64::max);
            // The plan divided the stiffest step it met to ω h ≤ 0.5.
            let resolved = peak / f64::from(n.most_substeps) <= 0.5;
            match touched {
                None => Some(format!("{name} ζ = {zeta}: never touched")),
                Some(_) if peak <= 0.0 => Some(format!("{name} ζ = {zeta}: no ω recorded")),
                Some(_) if !resolved => Some(format!(
                    "{name} ζ = {zeta}: ω dt {peak} in {} substeps",
                    n.most_substeps
                )),
                Some(_) => None,
            }
        })
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The new `[sim]` fields: out of range, a wrong type and an unknown
/// variant are refused naming the field.
#[test]
fn bad_substep_settings_name_their_field() {
    let root = common::root();
    for (path, value, want) in [
        ("sim.max_omega_h", "0.0", "sim.max_omega_h"),
        ("sim.max_omega_h", "2.0", "sim.max_omega_h"),
        ("sim.max_omega_h", "nan", "sim.max_omega_h"),
        ("sim.max_substeps", "0", "sim.max_substeps"),
        ("sim.max_substeps", "5000", "sim.max_substeps"),
        ("sim.max_substeps", "-3", "sim.max_substeps"),
        ("sim.max_substeps", "2.5", "sim.max_substeps"),
        (
            "sim.contact_integration",
            "implicitly",
            "unknown variant `implicitly`",
        ),
        ("environment[0].stiffness", "-1e6", "stiffness"),
        ("environment[0].stiffness", "nan", "stiffness"),
        ("environment[0].damping", "-5.0", "damping"),
        ("environment[0].damping", "inf", "damping"),
    ] {
        let mut s = cells::scenario(&root);
        let e = match s.set(path, value) {
            Err(e) => e.to_string(),
            Ok(()) => match s.build() {
                Err(e) => e.to_string(),
                Ok(_) => panic!("{path} = {value} was accepted"),
            },
        };
        assert!(e.contains(want), "{path} = {value}: {e}");
    }
}

/// A value for a numeric field: ordinary, huge, tiny, negative or not a
/// number (TOML's `nan` and `inf` included).
fn any_number() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    prop_oneof![
        (-1e12f64..1e12).prop_map(|x| x.to_string()),
        (0.0f64..2.0).prop_map(|x| x.to_string()),
        (-5i64..5000).prop_map(|x| x.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e300".to_string()),
        Just("\"stiff\"".to_string()),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 40, ..Default::default() })]

    /// The stiff-contact settings and the contact's stiffness and damping,
    /// fuzzed: each value is refused naming its field, or the cell runs
    /// 0.3 s past its first touch's time (2.3 s) and either finishes or
    /// stops with a typed error; nothing panics.
    #[test]
    fn fuzzed_stiff_contact_settings_are_refused_by_name_or_run(
        field in proptest::sample::select(vec![
            "sim.max_omega_h",
            "sim.max_substeps",
            "environment[0].stiffness",
            "environment[0].damping",
            "environment[0].friction",
        ]),
        value in any_number(),
    ) {
        let root = common::root();
        let mut s = cells::scenario(&root);
        s.set("sim.duration", "2.6").unwrap();
        let short = field.rsplit('.').next().unwrap();
        let refused = match s.set(field, &value) {
            Err(e) => Some(e.to_string()),
            Ok(()) => s.build().err().map(|e| e.to_string()),
        };
        match refused {
            Some(e) => proptest::prop_assert!(e.contains(short), "{field} = {value}: {e}"),
            None => {
                let mut cell = s.build().unwrap();
                match cell.summary() {
                    Ok(summary) => proptest::prop_assert!(summary.numerics.is_some()),
                    Err(CellError::Run(SimError::StiffContact(refusal))) => {
                        proptest::prop_assert_eq!(&refusal.contact, "table")
                    }
                    Err(CellError::Run(SimError::Diverged { .. })) => {}
                    Err(e) => proptest::prop_assert!(false, "{field} = {value}: {e}"),
                }
            }
        }
    }
}

/// In touch, a joint that the plant's dry friction holds (Karnopp: its
/// velocity set to zero within the step) stays where it was, as it does
/// out of touch: the implicit step's trapezoidal position must not move
/// it by half the velocity it had.
#[test]
fn a_joint_held_by_dry_friction_does_not_creep_in_touch() {
    let root = common::root();
    let mut s = cells::scenario(&root);
    s.set("plant.coulomb", "2.0").unwrap();
    s.set("sim.duration", "5.0").unwrap();
    let mut cell = s.build().unwrap();
    let (sim, controller) = cell.parts_mut();
    sim.start(controller).unwrap();
    let (mut held, mut checked) = (0, 0);
    while sim.time() < 5.0 {
        let before = sim.q().to_vec();
        let moving: Vec<bool> = sim.v().iter().map(|v| *v != 0.0).collect();
        sim.step(controller).unwrap();
        if !sim.contacts().states()[0].active {
            continue;
        }
        checked += 1;
        for j in 0..before.len() {
            // Held at the end of this step after moving at its start.
            if moving[j] && sim.v()[j] == 0.0 {
                held += 1;
                assert_eq!(
                    sim.q()[j],
                    before[j],
                    "joint {j} crept at t = {}",
                    sim.time()
                );
            }
        }
    }
    assert!(checked > 1000, "{checked} steps in touch");
    assert!(held > 10, "only {held} joints came to rest in touch");
}
