//! The paper's 1-DOF case (eqs. 7–13, Appendix A) through the generic
//! pipeline: the URDF rig, the task-space PD, the DRC controller, the
//! parry contact and the simulator. Golden values are the closed forms.

use crate::common;

use delayref::analysis::{self, DrcClosedLoop, SdofDrc};
use delayref::paper::{self, PaperParams};
use delayref::sim::{ControlRate, Recorder};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

use common::paper_settling as settling;

#[test]
fn steady_force_is_one_over_alpha_whatever_the_stiffness() {
    for ke in [10.0, 1000.0] {
        for alpha in [0.5, 1.0, 4.0] {
            let p = settling(alpha, ke);
            let r = paper::run(&p).unwrap();
            let s = p.sdof();
            assert!(
                rel(r.steady_force, s.equilibrium_force(alpha)) <= 1e-4,
                "α {alpha} ke {ke}: F {} vs {}",
                r.steady_force,
                1.0 / alpha
            );
            assert!(
                rel(r.steady_penetration, s.equilibrium_position(alpha)) <= 1e-4,
                "α {alpha} ke {ke}: x {}",
                r.steady_penetration
            );
            // eq. 10 and 11 at the same equilibrium
            assert!(
                rel(r.steady_reference, s.equilibrium_reference(alpha)) <= 1e-4,
                "x_d,eq {}",
                r.steady_reference
            );
            assert!(
                rel(r.steady_path_variable, s.equilibrium_path_variable(alpha)) <= 1e-4,
                "l_eq {}",
                r.steady_path_variable
            );
        }
    }
}

fn check_delay_after_removal(p: &PaperParams, tol: f64) {
    let r = paper::run(p).unwrap();
    // eq. 8: T_ev = α k_e ∫ x dt over the contact.
    assert!(
        r.delay_at_removal > 1.0,
        "the contact delayed the path: {}",
        r.delay_at_removal
    );
    assert!(
        rel(r.delay_at_removal, r.delay_formula) <= tol,
        "T {} vs α k_e ∫x dt {}",
        r.delay_at_removal,
        r.delay_formula
    );
    // T is constant after the surface is gone.
    let t = r.recorder.column("t").unwrap();
    let delay = r.recorder.column("T").unwrap();
    let after: Vec<f64> = t
        .iter()
        .zip(&delay)
        .filter(|(ti, _)| **ti > p.contact_end + 2.0 * p.dt)
        .map(|(_, d)| *d)
        .collect();
    assert!(!after.is_empty());
    assert!(
        after.iter().all(|d| *d == after[0]),
        "T changes after removal"
    );
    assert!(
        (after[0] - r.delay_at_removal).abs() <= 1e-12 * r.delay_at_removal.max(1.0) + 0.0,
        "T at removal {} vs after {}",
        r.delay_at_removal,
        after[0]
    );
    // The task completes at l_f + T_ev.
    let done = r.completion_time.expect("path completes");
    assert!(
        (done - (p.path_duration + after[0])).abs() <= 2.0 * p.dt,
        "completion {done} vs {}",
        p.path_duration + after[0]
    );
}

#[test]
fn delay_after_removal_is_alpha_ke_integral_of_x_and_stays() {
    // Sampled control at 1 kHz: T advances by explicit Euler at the ticks,
    // the formula integrates x by trapezoids: O(dt) apart.
    check_delay_after_removal(&PaperParams::default(), 1e-3);
    // Continuous control: T is integrated with the plant by RK4; the surface
    // goes in the middle of a step, where RK4 sees a discontinuous integrand,
    // so the two can differ by up to about α k_e x dt = 1.1e-3 s (2e-4 of T).
    check_delay_after_removal(
        &PaperParams {
            control: ControlRate::Continuous,
            ..PaperParams::default()
        },
        2e-4,
    );
}

/// Linearises the simulated closed loop at its equilibrium (Newton from a
/// rough guess), in (x, ẋ, l).
fn numeric_linearization(p: &PaperParams) -> nalgebra::DMatrix<f64> {
    let mut cell = paper::build(p).unwrap();
    let s = p.sdof();
    let t = 0.5 * (p.contact_start + p.contact_end);
    let (sim, controller) = cell.parts_mut();
    let mut lin = DrcClosedLoop::new(sim, controller, t).unwrap();
    let guess = [
        1.2 * s.equilibrium_position(p.alpha),
        0.0,
        0.9 * s.equilibrium_path_variable(p.alpha),
    ];
    let w = lin.equilibrium(&guess, 1e-12).unwrap();
    assert!(
        rel(w[0], s.equilibrium_position(p.alpha)) < 1e-9,
        "Newton x_eq {}",
        w[0]
    );
    assert!(
        rel(w[2], s.equilibrium_path_variable(p.alpha)) < 1e-9,
        "Newton l_eq {}",
        w[2]
    );
    lin.linearize(&w).unwrap()
}

fn cubic_roots(c: &[f64; 4]) -> Vec<(f64, f64)> {
    // Companion matrix of the monic cubic.
    let (a2, a1, a0) = (c[1] / c[0], c[2] / c[0], c[3] / c[0]);
    let m = nalgebra::DMatrix::from_row_slice(3, 3, &[-a2, -a1, -a0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    analysis::eigenvalues(&m)
}

#[test]
fn linearized_closed_loop_has_the_characteristic_polynomial_of_eq13() {
    for (alpha, ke, kd) in [(1.0, 10.0, 370.0), (2.0, 100.0, 370.0), (3.0, 10.0, 50.0)] {
        let p = PaperParams {
            alpha,
            ke,
            kd,
            control: ControlRate::Continuous,
            ..settling(alpha, ke)
        };
        let a = numeric_linearization(&p);
        let num = analysis::characteristic_polynomial(&a);
        let closed = p.sdof().characteristic_polynomial(alpha);
        for k in 0..4 {
            let want = closed[k] / closed[0];
            assert!(
                rel(num[k], want) <= 1e-6,
                "α {alpha} ke {ke}: coefficient {k}: {} vs {want}",
                num[k]
            );
        }
        let ev = analysis::eigenvalues(&a);
        let roots = cubic_roots(&closed);
        for (e, r) in ev.iter().zip(&roots) {
            let scale = (r.0 * r.0 + r.1 * r.1).sqrt();
            assert!(
                ((e.0 - r.0).powi(2) + (e.1 - r.1).powi(2)).sqrt() <= 1e-6 * scale,
                "root {e:?} vs {r:?}"
            );
        }
    }
}

/// Gains with k_D (c + k_D) < k_p m, where an α bound exists.
fn bounded() -> PaperParams {
    PaperParams {
        kd: 50.0,
        control: ControlRate::Continuous,
        ..settling(1.0, 10.0)
    }
}

fn max_real_part(alpha: f64) -> f64 {
    let p = PaperParams { alpha, ..bounded() };
    analysis::max_real_part(&numeric_linearization(&p))
}

#[test]
fn alpha_max_from_routh_hurwitz_equals_the_eigenvalue_crossing() {
    let s = bounded().sdof();
    let closed = s.alpha_max().expect("a bound exists for k_D = 50");
    // Bisection on the numerically linearised loop.
    let (mut lo, mut hi) = (0.5 * closed, 2.0 * closed);
    assert!(max_real_part(lo) < 0.0 && max_real_part(hi) > 0.0);
    while (hi - lo) / lo > 1e-8 {
        let mid = 0.5 * (lo + hi);
        if max_real_part(mid) < 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let numeric = 0.5 * (lo + hi);
    assert!(
        rel(numeric, closed) <= 1e-6,
        "bisection {numeric} vs Routh–Hurwitz {closed}"
    );
}

/// Amplitude of the contact-force oscillation in a time window.
fn force_amplitude(rec: &Recorder, from: f64, to: f64) -> f64 {
    let t = rec.column("t").unwrap();
    let f = rec.column("F_surface").unwrap();
    let w: Vec<f64> = t
        .iter()
        .zip(&f)
        .filter(|(ti, _)| **ti >= from && **ti < to)
        .map(|(_, x)| *x)
        .collect();
    let max = w.iter().cloned().fold(f64::MIN, f64::max);
    let min = w.iter().cloned().fold(f64::MAX, f64::min);
    max - min
}

#[test]
fn simulations_just_below_alpha_max_decay_and_just_above_grow() {
    let alpha_max = bounded().sdof().alpha_max().unwrap();
    let run = |alpha: f64| {
        let p = PaperParams {
            alpha,
            duration: 40.0,
            ..bounded()
        };
        paper::run(&p).unwrap()
    };
    let below = run(0.9 * alpha_max);
    let (early, late) = (
        force_amplitude(&below.recorder, 2.0, 4.0),
        force_amplitude(&below.recorder, 10.0, 12.0),
    );
    assert!(
        late < 0.5 * early,
        "0.9 α_max: oscillation {early} → {late} should decay"
    );
    assert!(
        force_amplitude(&below.recorder, 38.0, 40.0) < 1e-3,
        "0.9 α_max settles"
    );
    let above = run(1.1 * alpha_max);
    let (early, late) = (
        force_amplitude(&above.recorder, 2.0, 4.0),
        force_amplitude(&above.recorder, 10.0, 12.0),
    );
    assert!(
        late > 1.5 * early,
        "1.1 α_max: oscillation {early} → {late} should grow"
    );
    // It grows until the tool leaves the surface every cycle: a limit cycle of
    // contact lost and regained (the unilateral contact bounds it).
    let t = above.recorder.column("t").unwrap();
    let f = above.recorder.column("F_surface").unwrap();
    let lost = t
        .iter()
        .zip(&f)
        .filter(|(ti, _)| **ti >= 30.0)
        .any(|(_, x)| *x == 0.0);
    assert!(lost, "1.1 α_max: contact should be lost and regained");
}

#[test]
fn the_papers_printed_gains_admit_no_alpha_bound() {
    let s = PaperParams::default().sdof();
    // k_D (c + k_D) = 144 300 > k_p m = 76 000: Appendix A's condition fails,
    // so Routh–Hurwitz gives no upper bound and α = 100 is linearly stable.
    assert!(s.kd * (s.c + s.kd) > s.kp * s.m);
    assert_eq!(s.alpha_max(), None);
    assert!(s.is_stable(1.0) && s.is_stable(100.0) && s.is_stable(1e6));
    // The numerically linearised loop agrees at α = 100.
    let p = PaperParams {
        alpha: 100.0,
        control: ControlRate::Continuous,
        ..settling(100.0, 10.0)
    };
    assert!(analysis::max_real_part(&numeric_linearization(&p)) < 0.0);
    // 40.57 comes from eq. 13b as printed (k_D missing), with b ≈ 0.051 m/s.
    let b = 0.0509829;
    let printed = SdofDrc { b, ..s }.alpha_max_as_printed_in_eq13b().unwrap();
    assert!((printed - 40.57).abs() < 0.005, "{printed}");
}

#[test]
fn without_contact_drc_is_plain_pd_tracking_and_t_stays_zero() {
    use delayref::control::PathTracker;
    // The surface never appears within the run.
    let p = PaperParams {
        contact_start: 100.0,
        contact_end: 200.0,
        duration: 12.0,
        ..PaperParams::default()
    };
    let drc = paper::run(&p).unwrap();
    let delay = drc.recorder.column("T").unwrap();
    assert!(delay.iter().all(|d| *d == 0.0), "T must stay exactly 0");
    let mut cell = paper::build(&p).unwrap();
    let (model, path, inner) = common::paper_parts(&p);
    let mut plain = PathTracker::new(&model, path, inner, 0.0);
    let mut rec = Recorder::new(1, &["surface"]);
    cell.simulator_mut().run(&mut plain, &mut rec).unwrap();
    assert_eq!(rec.len(), drc.recorder.len());
    for name in ["q0", "v0", "tau0", "xd_x"] {
        assert_eq!(
            rec.column(name).unwrap(),
            drc.recorder.column(name).unwrap(),
            "{name} differs"
        );
    }
    // and the PD tracks: the steady ramp lag of a PD on a damped mass is c·b/k_p.
    let x = drc.recorder.column("q0").unwrap();
    let xd = drc.recorder.column("xd_x").unwrap();
    let t = drc.recorder.column("t").unwrap();
    let k = t.iter().position(|ti| *ti >= 8.0).unwrap();
    assert!(
        rel(xd[k] - x[k], p.c * p.speed / p.kp) < 1e-3,
        "lag {}",
        xd[k] - x[k]
    );
}

#[test]
fn bad_parameters_are_errors_not_panics() {
    let bad = [
        PaperParams {
            m: -1.0,
            ..PaperParams::default()
        },
        PaperParams {
            ke: -10.0,
            ..PaperParams::default()
        },
        PaperParams {
            alpha: -1.0,
            ..PaperParams::default()
        },
        PaperParams {
            dt: 0.0,
            ..PaperParams::default()
        },
        PaperParams {
            dt: -1e-3,
            ..PaperParams::default()
        },
        PaperParams {
            kp: f64::NAN,
            ..PaperParams::default()
        },
        PaperParams {
            contact_end: 1.0,
            ..PaperParams::default()
        },
    ];
    for p in bad {
        let e = paper::run(&p).unwrap_err();
        assert!(matches!(e, paper::PaperError::Param(_)), "{e}");
    }
    // A law with c(0) ≠ 0 is refused by the controller.
    #[derive(Clone, Debug)]
    struct Offset;
    impl delayref::drc::DelayLaw for Offset {
        fn rate(&self, f: f64) -> f64 {
            0.1 + f
        }
        fn slope(&self, _: f64) -> f64 {
            1.0
        }
        fn equilibrium_force(&self, _: f64) -> Option<f64> {
            None
        }
    }
    let e = delayref::drc::check_law(&Offset, 10.0).unwrap_err();
    assert_eq!(e, delayref::drc::LawError::NonzeroAtZero(0.1));
    assert!(delayref::drc::Linear::new(-1.0).is_err());
    assert!(delayref::drc::Saturating::new(1.0, 0.0).is_err());
    // A negative stiffness is refused by the contact model.
    let model = paper::model(19.0, 20.0).unwrap();
    let tool = model.frame_id("tool").unwrap();
    let mut s = paper::surface(&PaperParams::default());
    s.stiffness = -5.0;
    let e = delayref::contact::ContactModel::new(
        &model,
        delayref::contact::RobotShapes::Tool(tool),
        vec![s],
    )
    .unwrap_err();
    assert!(
        matches!(
            &e,
            delayref::contact::ContactError::Object {
                field: "stiffness",
                fault: delayref::contact::ObjectFault::Negative(k),
                ..
            } if *k == -5.0
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "environment object 'surface': stiffness: -5 must be finite and non-negative"
    );
}

#[test]
fn defaults_come_from_the_bundled_scenario_and_are_the_papers() {
    // Section 4 of the paper: m = 19 kg, c = 20 N·s/m, k_e = 10 N/m,
    // k_p = 4000 N/m, k_D = 370 N·s/m, α = 1, contact from 3 s to 6 s.
    let p = PaperParams::default();
    assert_eq!(
        (p.m, p.c, p.ke, p.kp, p.kd),
        (19.0, 20.0, 10.0, 4000.0, 370.0)
    );
    assert_eq!((p.alpha, p.contact_start, p.contact_end), (1.0, 3.0, 6.0));
    // Chosen in the scenario file (not in the paper): 0.1 m/s for 10 s, 25 s at 1 ms, RK4.
    assert!((p.speed - 0.1).abs() < 1e-15);
    assert_eq!((p.path_duration, p.duration, p.dt), (10.0, 25.0, 1e-3));
    assert_eq!(p.integrator, delayref::sim::Integrator::Rk4);
    assert_eq!(
        paper::SCENARIO_TOML,
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenarios/paper_sdof.toml"
        ))
        .unwrap()
    );
}
