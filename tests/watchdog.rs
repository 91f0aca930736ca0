//! The DRC's watchdog, one test per trigger: a stale force signal, a
//! saturated sensor, a force above the hard limit, an IK residual above
//! its limit, and a jam (the path stalled by force with no progress). Each holds the path (l stops, the reference holds still), is
//! reported with its reason in the summary, and the run goes on without an
//! error.

use crate::common;

use common::passes::col;
use delayref::drc::HoldReason;
use delayref::scenario::Scenario;
use delayref::sim::Recorder;

/// After the trip at `t_trip`: `Ṫ = 1`, `l` and the reference still.
fn assert_held(rec: &Recorder, t_trip: f64, what: &str) {
    let t = col(rec, "t");
    let k0 = t.iter().position(|x| *x > t_trip + 1e-9).unwrap();
    let (l, rate) = (col(rec, "l"), col(rec, "delay_rate"));
    for name in ["xd_x", "xd_y", "xd_z"] {
        let x = col(rec, name);
        let moved = x[k0..]
            .iter()
            .map(|v| (v - x[k0]).abs())
            .fold(0.0, f64::max);
        assert!(
            moved < 1e-12,
            "{what}: {name} moved {moved} m after the trip"
        );
    }
    assert!(
        l[k0..].iter().all(|v| (v - l[k0]).abs() < 1e-9),
        "{what}: l holds at {}",
        l[k0]
    );
    assert!(
        rate[k0..].iter().all(|r| *r == 1.0),
        "{what}: Ṫ = 1 while held"
    );
    assert!(k0 + 100 < t.len(), "{what}: the run goes on after the trip");
}

fn polish_with(extra: &str) -> Scenario {
    common::edited("polish_ur5e", |s| format!("{s}\n{extra}\n"))
}

#[test]
fn a_stale_force_signal_holds_the_path() {
    // The sensor stops sending between 4.0 and 4.5 s; 10 ms later the
    // watchdog holds.
    let s = polish_with(
        "[sensor]\ndropout = [4.0, 4.5]\n\n[drc.sensor]\nlowpass = 0\n\n[drc.watchdog]\nstale_after = 0.01\n",
    );
    let (rec, summary) = common::run(&s);
    let hold = summary
        .safety
        .as_ref()
        .unwrap()
        .hold
        .clone()
        .expect("it trips");
    let HoldReason::StaleForce { age } = hold.trigger else {
        panic!("{hold:?}")
    };
    assert!(
        hold.t > 4.0085 && hold.t < 4.0115,
        "trips 10 ms into the dropout: {}",
        hold.t
    );
    assert!(age > 0.01 && age < 0.0115, "age {age}");
    assert!(hold.reason.contains("stale"), "{}", hold.reason);
    assert!(
        summary.safety.unwrap().triggers.stale_force > 400,
        "counted each stale tick"
    );
    assert_held(&rec, hold.t, "stale");
}

#[test]
fn no_reading_at_all_holds_the_path_from_the_first_tick() {
    use delayref::control::{ControlInput, Controller};
    let s = polish_with("[drc.sensor]\n");
    let mut cell = s.build().unwrap();
    let q = cell.simulator().q().to_vec();
    let drc = cell.controller_mut();
    let mut z = vec![0.0; drc.state_len()];
    drc.initial_state(&q, &mut z);
    let mut rate = vec![0.0; z.len()];
    let mut tau = nalgebra::DVector::zeros(q.len());
    let v = vec![0.0; q.len()];
    let input = ControlInput {
        t: 0.0,
        q: &q,
        v: &v,
        contacts: &[],
        wrench: None,
        joint_torque: None,
    };
    drc.update(&input, &z, &mut tau, &mut rate).unwrap();
    assert_eq!(rate[0], 1.0, "the path holds: Ṫ = 1");
    let trip = drc.safety().watchdog.trip.expect("held");
    assert!(
        matches!(trip.1, HoldReason::StaleForce { age } if age.is_infinite()),
        "{trip:?}"
    );
    assert!(trip.1.to_string().contains("no force reading"));
}

#[test]
fn a_saturated_sensor_holds_the_path() {
    // An 8 N range: the 10 N press saturates it at the first contact.
    let s = polish_with("[sensor]\nrange = 8.0\n\n[drc.sensor]\nlowpass = 0\n\n[drc.watchdog]\nsensor_range = 8.0\n");
    let (rec, summary) = common::run(&s);
    let hold = summary.safety.unwrap().hold.expect("it trips");
    let HoldReason::SensorSaturated { axis, value } = hold.trigger else {
        panic!("{hold:?}")
    };
    // The press pushes the tool up, along the sensor's −z (tool0 points down).
    assert_eq!((axis, value), (2, -8.0));
    let (t, f) = (col(&rec, "t"), col(&rec, "F_table"));
    let at = t.iter().position(|x| *x >= hold.t - 1e-9).unwrap();
    assert!(
        (f[at] - 8.0).abs() < 0.1,
        "trips as the force reaches 8 N: {} N",
        f[at]
    );
    assert!(f.iter().all(|x| *x < 8.1), "and the press goes no further");
    assert_held(&rec, hold.t, "saturation");
}

#[test]
fn a_force_above_the_hard_limit_holds_the_path() {
    // Exact contact forces (no sensor): the limit watches them too.
    let s = polish_with("[drc.watchdog]\nforce_limit = 6.0\n");
    let (rec, summary) = common::run(&s);
    let hold = summary.safety.unwrap().hold.expect("it trips");
    let HoldReason::ForceLimit { contact, force } = hold.trigger else {
        panic!("{hold:?}")
    };
    assert_eq!(contact, 0);
    assert!(force > 6.0 && force < 7.0, "trips just above 6 N: {force}");
    assert!(hold.reason.contains("hard limit"));
    assert_held(&rec, hold.t, "force limit");
    let f = col(&rec, "F_table");
    assert!(
        f.iter().all(|x| *x < 12.0),
        "the force stays near the limit"
    );
}

#[test]
fn an_ik_residual_above_its_limit_holds_the_path() {
    // Targets capped at 2 % of the joints' velocity limits fall behind the
    // approach: the IK residual grows past 5 mm.
    let mut s = common::bundled("polish_ur5e_servo");
    s.set("inner.velocity_scale", "0.02").unwrap();
    s.set("drc.watchdog.ik_residual", "0.005").unwrap();
    let (rec, summary) = common::run(&s);
    let safety = summary.safety.unwrap();
    let hold = safety.hold.expect("it trips");
    let HoldReason::IkResidual { residual } = hold.trigger else {
        panic!("{hold:?}")
    };
    assert!(residual > 0.005, "{residual}");
    assert!(
        safety.stream.unwrap().velocity > 0,
        "the velocity cap binds"
    );
    assert_held(&rec, hold.t, "IK residual");
}

#[test]
fn watchdog_limits_must_be_positive() {
    for (field, value) in [
        ("force_limit", "-1.0"),
        ("stale_after", "0.0"),
        ("ik_residual", "-1e-3"),
        ("stall", "{ force = 0.0 }"),
        ("stall", "{ force = 10.0, window = -1.0 }"),
    ] {
        let mut s = common::bundled("polish_ur5e");
        s.set(&format!("drc.watchdog.{field}"), value).unwrap();
        let e = s.build().unwrap_err().to_string();
        assert!(
            e.contains(":")
                && e.contains("drc")
                && e.contains(field)
                && e.contains("finite and positive"),
            "{field} = {value}: {e}"
        );
    }
    // An infinite limit is refused by the file's rule for numbers, by path.
    let e = common::refusal(
        common::bundled("polish_ur5e"),
        &[("drc.watchdog.ik_residual", "inf")],
    );
    assert!(
        e.contains("drc.watchdog.ik_residual: inf must be finite"),
        "{e}"
    );
}

/// `peg_insert_panda` with the jam trigger at 15 N: above the 10 N that
/// seats the peg on the hole's bottom (α = 0.1), below the 20 N at which
/// the walls' laws (α = 0.05) stall it.
fn peg_with_jam_trigger() -> Scenario {
    let mut s = common::bundled("peg_insert_panda");
    s.set("drc.watchdog.stall", "{ force = 15.0, window = 0.5 }")
        .unwrap();
    s
}

#[test]
fn a_peg_on_a_hole_narrower_than_itself_is_reported_jammed() {
    // The 2 cm-radius ball peg on a hole 1.5 cm in half width: it lands on
    // the walls' edges and can go no deeper.
    let mut s = peg_with_jam_trigger();
    s.set("hole[0].half_width", "0.015").unwrap();
    let (rec, summary) = common::run(&s);
    assert!(summary.completion_time.is_none(), "the insertion fails");
    let hold = summary
        .safety
        .unwrap()
        .hold
        .expect("reported, not a silent stall");
    let HoldReason::Jammed {
        duration,
        force,
        moved,
        path_variable,
    } = hold.trigger
    else {
        panic!("{hold:?}")
    };
    assert!((0.5..0.5 + 2e-3).contains(&duration), "{duration}");
    assert!(force >= 15.0, "{force}");
    assert!(moved <= 5e-4, "{moved}");
    assert!(hold.reason.starts_with("jammed"), "{}", hold.reason);
    // Independently of the trigger's bookkeeping: over the 0.5 s before the
    // trip the tool moved less than 0.5 mm, and the walls pushed ≥ 15 N.
    let t = col(&rec, "t");
    let (x, y, z) = (col(&rec, "x_x"), col(&rec, "x_y"), col(&rec, "x_z"));
    let walls: Vec<f64> = (0..t.len())
        .map(|k| {
            ["px", "nx", "py", "ny"]
                .iter()
                .map(|w| col(&rec, &format!("F_hole_wall_{w}"))[k])
                .sum()
        })
        .collect();
    let k1 = t.iter().position(|v| *v >= hold.t - 1e-9).unwrap();
    let k0 = t.iter().position(|v| *v >= hold.t - 0.5 + 1e-3).unwrap();
    for k in k0..=k1 {
        let d = ((x[k] - x[k0]).powi(2) + (y[k] - y[k0]).powi(2) + (z[k] - z[k0]).powi(2)).sqrt();
        assert!(
            d < 5e-4 && walls[k] >= 15.0 - 1e-9,
            "t {}: moved {d}, walls {}",
            t[k],
            walls[k]
        );
    }
    assert!(
        path_variable < 3.0,
        "stalled before the plan's end: l = {path_variable}"
    );
    assert_held(&rec, hold.t, "jam");
}

#[test]
fn seating_a_peg_and_polishing_are_not_jams() {
    // The bundled peg reaches the bottom and rests there, the path stalled
    // where Σ α F = 1: 0.1·F_bottom + 0.05·F_wall (it leans on one wall,
    // 3 mm off axis), about 9.4 N and 1.2 N, under the 15 N trigger.
    let (rec, summary) = common::run(&peg_with_jam_trigger());
    let safety = summary.safety.expect("the watchdog is on");
    assert!(safety.hold.is_none(), "{:?}", safety.hold);
    let bottom = *col(&rec, "F_hole_bottom").last().unwrap();
    let wall: f64 = ["px", "nx", "py", "ny"]
        .iter()
        .map(|w| *col(&rec, &format!("F_hole_wall_{w}")).last().unwrap())
        .sum();
    assert!(bottom > 9.0, "seated on the bottom: {bottom} N");
    assert!(
        (0.1 * bottom + 0.05 * wall - 1.0).abs() < 0.01,
        "stalled where Σ α F = 1: {bottom} N, {wall} N"
    );
    // Polishing stalls the delayed part at 10 N for seconds, by design:
    // the on-time part carries the tool along, which is progress.
    let mut s = common::bundled("polish_ur5e");
    s.set("drc.watchdog.stall", "{ force = 5.0, window = 0.5 }")
        .unwrap();
    let (rec, summary) = common::run(&s);
    assert!(summary.safety.unwrap().hold.is_none());
    assert!(summary.completion_time.is_some());
    let f = col(&rec, "F_table");
    assert!(
        f.iter().filter(|x| **x > 9.0).count() > 3000,
        "it pressed for seconds"
    );
}
