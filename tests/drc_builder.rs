//! `DrcController::builder`: contacts by name, and one typed error per
//! option that can be wrong.

use crate::common;

use delayref::control::{ContactMeasurement, ControlInput, Controller, TaskPd, TaskPdGains};
use delayref::drc::{
    CutOff, DelayLaw, DelayMode, DrcBuilder, DrcController, DrcError, LawError, Linear,
};
use delayref::path::StraightLine;
use delayref::qp::QpSettings;
use delayref::{robots, Model};
use nalgebra::{DVector, Matrix3, Vector3};

fn builder(model: &Model) -> DrcBuilder {
    let tool = model.frame_id("tool").unwrap();
    let inner = TaskPd::new(model, tool, TaskPdGains::position(4000.0, 370.0)).unwrap();
    let path =
        StraightLine::new(Vector3::zeros(), Vector3::x(), 10.0, Matrix3::identity()).unwrap();
    DrcController::builder(model, Box::new(path), Box::new(inner))
}

/// A law that is negative above 5 N.
#[derive(Clone, Debug)]
struct Negative;
impl DelayLaw for Negative {
    fn rate(&self, f: f64) -> f64 {
        if f > 5.0 {
            -1.0
        } else {
            0.0
        }
    }
    fn slope(&self, _: f64) -> f64 {
        0.0
    }
    fn equilibrium_force(&self, _: f64) -> Option<f64> {
        None
    }
}

#[test]
fn laws_are_attached_by_contact_name_in_measurement_order() {
    let model = robots::PAPER_SDOF.model().unwrap();
    let mut drc = builder(&model)
        .contacts(["wall", "surface"])
        .law("surface", Box::new(Linear::new(0.5).unwrap()))
        .build()
        .unwrap();
    assert!(drc.law(0).is_none());
    assert!(drc.law(1).is_some());
    // A force on contact 0 (no law) does not delay; on contact 1 it does, by αF.
    let touch = |contact| ContactMeasurement {
        contact,
        normal_force: 4.0,
        normal: -Vector3::x(),
        point: Vector3::zeros(),
        force: -Vector3::x() * 4.0,
    };
    let mut tau = DVector::zeros(1);
    let mut rate = vec![0.0; drc.state_len()];
    for (contact, want) in [(0, 0.0), (1, 2.0)] {
        let input = ControlInput {
            t: 1.0,
            q: &[0.1],
            v: &[0.0],
            contacts: &[touch(contact)],
            wrench: None,
            joint_torque: None,
        };
        drc.update(&input, &[0.0], &mut tau, &mut rate).unwrap();
        assert_eq!(rate[0], want, "contact {contact}");
    }
}

#[test]
fn each_bad_option_is_its_own_error() {
    let model = robots::PAPER_SDOF.model().unwrap();
    let law = || Box::new(Linear::new(0.1).unwrap());
    let e = builder(&model).start_time(f64::NAN).build().unwrap_err();
    assert!(matches!(e, DrcError::StartTime(t) if t.is_nan()));
    let e = builder(&model)
        .contacts(["table"])
        .law("wall", law())
        .build()
        .unwrap_err();
    assert_eq!(
        e,
        DrcError::UnknownContact {
            name: "wall".into(),
            known: vec!["table".to_string()]
        }
    );
    let e = builder(&model)
        .contacts(["table"])
        .law("table", law())
        .law("table", law())
        .build()
        .unwrap_err();
    assert_eq!(e, DrcError::DuplicateLaw("table".into()));
    // The approach's touch is one contact's force, named.
    let plan = delayref::drc::approach::ApproachPlan {
        expected: 1.0,
        cap: delayref::drc::approach::SpeedCap {
            start: 0.5,
            end: 1.5,
            speed: 0.002,
        },
        effective_mass: 3.0,
        budget: 10.0,
        law_slope: 0.1,
        touch_threshold: 1.0,
        normal: [0.0, 0.0, 1.0],
        servo_stiffness: None,
        settings: Default::default(),
    };
    let e = builder(&model)
        .contacts(["table"])
        .law("table", law())
        .approach(plan, "tabel")
        .build()
        .unwrap_err();
    assert_eq!(
        e,
        DrcError::UnknownContact {
            name: "tabel".into(),
            known: vec!["table".to_string()]
        }
    );
    let e = builder(&model)
        .contacts(["table"])
        .law("table", Box::new(Negative))
        .build()
        .unwrap_err();
    match e {
        DrcError::Law { contact, source } => {
            assert_eq!(contact, "table");
            assert!(
                matches!(source, LawError::Negative { force, rate } if force > 5.0 && rate == -1.0)
            );
        }
        other => panic!("{other:?}"),
    }
    let e = builder(&model)
        .mode(DelayMode::Directional {
            normal: Vector3::zeros(),
        })
        .build()
        .unwrap_err();
    assert_eq!(e, DrcError::Normal([0.0; 3]));
    let e = builder(&model).force_filter(-50.0).build().unwrap_err();
    assert_eq!(e, DrcError::ForceFilter(CutOff::NotPositive(-50.0)));
    let e = builder(&model)
        .rate_filter(Some(f64::NAN))
        .build()
        .unwrap_err();
    assert!(
        matches!(e, DrcError::RateFilter(CutOff::NotPositive(f)) if f.is_nan()),
        "{e:?}"
    );
    let e = builder(&model).rate_filter(Some(0.0)).build().unwrap_err();
    assert_eq!(e, DrcError::RateFilter(CutOff::NotPositive(0.0)));
    // At a 1 ms control period a 200 Hz cut-off leaves 2π·f_c·period = 1.26.
    let e = builder(&model)
        .control_period(1e-3)
        .force_filter(200.0)
        .build()
        .unwrap_err();
    assert_eq!(
        e,
        DrcError::ForceFilter(CutOff::TooHigh {
            hz: 200.0,
            period: 1e-3
        })
    );
    assert!(builder(&model)
        .control_period(1e-3)
        .force_filter(150.0)
        .build()
        .is_ok());
    let bad = QpSettings {
        max_iter: 0,
        ..QpSettings::default()
    };
    let e = builder(&model)
        .torque_limits(bad, false)
        .build()
        .unwrap_err();
    assert!(matches!(e, DrcError::TorqueLimits(_)), "{e:?}");
}

#[test]
fn options_reach_the_controller() {
    let model = robots::PAPER_SDOF.model().unwrap();
    let drc = builder(&model)
        .start_time(2.5)
        .mode(DelayMode::Directional {
            normal: Vector3::new(0.0, 0.0, 2.0),
        })
        .force_filter(50.0)
        .rate_filter(Some(20.0))
        .torque_limits(QpSettings::default(), true)
        .build()
        .unwrap();
    assert_eq!(drc.start_time(), 2.5);
    assert_eq!(
        drc.mode(),
        DelayMode::Directional {
            normal: Vector3::z()
        }
    );
    let tc = drc.force_filter_time_constant().unwrap();
    assert!((tc - 1.0 / (2.0 * std::f64::consts::PI * 50.0)).abs() < 1e-15);
    assert!(drc.qp_stats().is_some());
    let tc = drc.rate_filter_time_constant().unwrap();
    assert!((tc - 1.0 / (2.0 * std::f64::consts::PI * 20.0)).abs() < 1e-15);
    // T, r, T_τ (timing), no force-filter state without contacts, and ρ̄.
    assert_eq!(drc.state_len(), 4);
    assert_eq!(drc.rate_filter_state(), Some(3));
}

/// While the path is held the rate filter's `ρ̄` stays where it is: its
/// rate is written as 0 (not left as the caller's buffer had it), and it
/// moves at `(1 − αF − ρ̄)/τ` before the hold.
#[test]
fn the_rate_filter_stands_still_while_the_path_is_held() {
    let model = robots::PAPER_SDOF.model().unwrap();
    let alpha = 0.1;
    let mut drc = builder(&model)
        .contacts(["surface"])
        .law("surface", Box::new(Linear::new(alpha).unwrap()))
        .rate_filter(Some(20.0))
        .watchdog(delayref::drc::WatchdogSettings {
            force_limit: Some(5.0),
            ..Default::default()
        })
        .build()
        .unwrap();
    let at = drc.rate_filter_state().unwrap();
    let tau_f = drc.rate_filter_time_constant().unwrap();
    let mut state = vec![0.0; drc.state_len()];
    drc.initial_state(&[0.0], &mut state);
    let mut tau = DVector::zeros(1);
    for (force, want) in [
        (2.0, (1.0 - alpha * 2.0 - 1.0) / tau_f),
        (8.0, 0.0), // over the limit: the watchdog holds the path
        (2.0, 0.0), // and keeps holding it
    ] {
        let touch = common::press_x(0, force);
        let mut rate = vec![f64::NAN; drc.state_len()];
        drc.update(&common::sdof_input(&touch), &state, &mut tau, &mut rate)
            .unwrap();
        assert!(
            (rate[at] - want).abs() < 1e-12,
            "F = {force}: ρ̄ rate {}, want {want}",
            rate[at]
        );
    }
    assert!(drc.safety().watchdog.holding());
}
