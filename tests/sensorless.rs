//! The DRC with its force estimated from joint torques (`[drc.force_estimate]`,
//! issue 33) in closed loop:
//! * on the paper's rig with the estimate in place of the exact force and
//!   the model exact, the steady estimate equals the exact contact force;
//! * the bundled sensorless Panda (link-side torque sensors; a plant with
//!   friction, noise and a payload its model does not know) holds 1/α
//!   within 5 % over the pass interiors, and without its tare it is off by
//!   the payload's weight; it holds 5 % on a stiffer and a rougher table,
//!   with twice the payload, three times the noise and at 5 N too;
//! * the tare waits for the arm to be still (an unknown 3 kg payload);
//! * motor currents read the delivered torque, and a held joint's friction
//!   biases their force;
//! * the committed Monte-Carlo studies (docs/robustness/sensorless) are
//!   reproduced from their seeds;
//! * the sampled analysis maps the observer's states: its error's pole
//!   `1 − K dt` is among the loop's multipliers; on the bundled cell it
//!   leaves the noise out and finds it stable;
//! * missing, stale and non-finite torques hold the path with a reason;
//! * a DRC with several laws, or a wrist sensor as well, is refused.

use crate::common;

use delayref::control::{ControlInput, Controller, TorqueSample};
use delayref::drc::{DrcController, DrcError, EstimateFault, ForceEstimation, HoldReason, Linear};

#[test]
fn on_the_paper_rig_the_steady_estimate_is_the_exact_contact_force() {
    // The surface in touch for the whole run (the paper's is for 3 s), the
    // rail's model exact and no tare (nothing on the rail to take off).
    let mut s = common::bundled("paper_sdof");
    s.set("environment[0].active", "[0.0, 100.0]").unwrap();
    s.set("drc.force_estimate.tare_samples", "0").unwrap();
    s.set("sim.duration", "40").unwrap();
    let (rec, _) = common::run(&s);
    let col = |n: &str| rec.column(n).unwrap();
    let (rate, force) = (col("delay_rate"), col("F_surface"));
    let n = rate.len() - 1;
    // α = 1: the delay rate is the force the law sees.
    let estimate = rate[n];
    assert!(
        (estimate - force[n]).abs() < 1e-9,
        "estimate {estimate} N, contact {} N",
        force[n]
    );
    assert!((force[n] - 1.0).abs() < 1e-6, "{} N, not 1/α", force[n]);
}

#[test]
fn the_sensorless_panda_holds_one_over_alpha_within_five_percent_and_needs_its_tare() {
    let s = common::bundled("polish_panda_sensorless");
    let (rec, summary) = common::run(&s);
    let passes = common::passes::passes(&rec, "F_table", 0.05, 0.5);
    assert!(passes.len() >= 2, "{passes:?}");
    for p in &passes {
        let (lo, hi) = p.force;
        assert!(
            lo > 9.5 && hi < 10.5,
            "pass {:.2}–{:.2} s: force {lo:.3}–{hi:.3} N",
            p.start,
            p.end
        );
    }
    assert!(summary.completion_time.is_some(), "{summary:?}");
    // Without the tare the payload the model does not know (0.3 kg) reads
    // as its weight, a pull into the table that cancels part of the push:
    // the true force settles about m g higher.
    let mut untared = s.clone();
    untared.set("drc.force_estimate.tare_samples", "0").unwrap();
    let (rec, _) = common::run(&untared);
    let off = common::passes::passes(&rec, "F_table", 0.05, 0.5);
    let weight = 0.3 * 9.81;
    for p in &off {
        let mid = 0.5 * (p.force.0 + p.force.1);
        assert!(
            (mid - (10.0 + weight)).abs() < 0.5,
            "untared pass {:.2} s: {mid:.3} N",
            p.start
        );
    }
    assert!(!off.is_empty());
}

#[test]
fn the_sensorless_polish_holds_on_parts_and_plants_it_was_not_tuned_for() {
    // A steel-like table, a rough one, twice the unknown payload, three
    // times the torque noise, dry joint friction, and 5 N: each pass
    // interior within 5 % of 1/α.
    for (field, value, target) in [
        ("environment[0].stiffness", "1e6", 10.0),
        ("environment[0].friction", "0.6", 10.0),
        ("plant.payload.mass", "0.6", 10.0),
        ("plant.torque_sensor.noise", "0.15", 10.0),
        // Dry friction, 2 % of each effort limit, which link-side sensors
        // do not see: the friction's torques are each joint's own (a
        // friction impulse on one joint's velocity alone would be a
        // generalized impulse at the others, read as a force of ~1.6 N).
        ("plant.coulomb_of_effort", "0.02", 10.0),
        ("drc.law[0].alpha", "0.2", 5.0),
    ] {
        let mut s = common::bundled("polish_panda_sensorless");
        s.set(field, value).unwrap();
        let (rec, summary) = common::run(&s);
        let passes = common::passes::passes(&rec, "F_table", 0.05, 0.5);
        assert!(passes.len() >= 2, "{field} = {value}: {passes:?}");
        for p in &passes {
            let (lo, hi) = p.force;
            assert!(
                lo > 0.95 * target && hi < 1.05 * target,
                "{field} = {value}: pass {:.2} s: {lo:.3}–{hi:.3} N",
                p.start
            );
        }
        assert!(summary.completion_time.is_some(), "{field} = {value}");
    }
}

#[test]
fn motor_currents_read_the_delivered_torque_and_a_stuck_joints_friction_biases_the_force() {
    // Motor-current sensing, noise-free: the reading at each tick is the
    // torque the actuators delivered over the step before it, the command
    // of the tick before (ideal actuators).
    let mut s = common::bundled("polish_panda_sensorless");
    s.set("plant.torque_sensor.kind", "\"motor_current\"")
        .unwrap();
    s.set("plant.torque_sensor.noise", "0").unwrap();
    s.set("plant.coulomb_of_effort", "0.02").unwrap();
    let mut cell = s.build().unwrap();
    let (sim, controller) = cell.parts_mut();
    sim.start(controller).unwrap();
    let mut previous = sim.command().to_vec();
    for _ in 0..300 {
        sim.step(controller).unwrap();
        let reading = sim.torque_reading().expect("a motor-current reading");
        assert!((reading.time - sim.time()).abs() < 1e-12);
        for (r, c) in reading.tau.iter().zip(&previous) {
            assert!((r - c).abs() < 1e-12, "t = {}: {r} against {c}", sim.time());
        }
        previous = sim.command().to_vec();
    }
    // In closed loop, with the Coulomb levels known exactly to the
    // observer: joints that the pass leaves still hold any friction within
    // ±their level, which no model of the velocity sees (docs/robustness.md):
    // the true force settles well above 1/α, never held.
    let levels = "[1.74, 1.74, 1.74, 1.74, 0.24, 0.24, 0.24]";
    s.set("drc.force_estimate.friction.coulomb", levels)
        .unwrap();
    let (rec, summary) = common::run(&s);
    let safety = summary.safety.as_ref().unwrap();
    assert!(safety.hold.is_none(), "{:?}", safety.hold);
    assert!(summary.completion_time.is_some());
    let passes = common::passes::passes(&rec, "F_table", 0.05, 0.5);
    assert!(passes.len() >= 2, "{passes:?}");
    for p in &passes {
        let mid = 0.5 * (p.force.0 + p.force.1);
        assert!(
            mid > 11.5 && mid < 15.0,
            "pass {:.2} s: {mid:.3} N",
            p.start
        );
    }
}

/// The paper rig's DRC with the estimate as its force, at 1 kHz.
fn estimating_drc(stale_after: Option<f64>) -> DrcController {
    let p = delayref::paper::PaperParams::default();
    let (model, path, inner) = common::paper_parts(&p);
    let tool = model.frame_id("tool").unwrap();
    let mut estimate = ForceEstimation::new("surface", tool);
    estimate.tare_samples = 0;
    let watchdog = delayref::drc::WatchdogSettings {
        stale_after,
        ..Default::default()
    };
    DrcController::builder(&model, path, inner)
        .contacts(["surface"])
        .law("surface", Box::new(Linear::new(1.0).unwrap()))
        .force_estimate(estimate, 1000.0)
        .watchdog(watchdog)
        .build()
        .unwrap()
}

/// Runs `drc` for `ticks` at rest with torques `tau(k)`; the trip.
fn hold_after(
    drc: &mut DrcController,
    ticks: usize,
    tau: impl Fn(usize) -> Option<(f64, f64)>,
) -> (Option<(f64, HoldReason)>, f64) {
    let mut state = vec![0.0; drc.state_len()];
    drc.initial_state(&[0.0], &mut state);
    let (mut out, mut rate) = (nalgebra::DVector::zeros(1), vec![0.0; drc.state_len()]);
    for k in 0..ticks {
        let t = k as f64 * 1e-3;
        let reading = tau(k).map(|(value, time)| [value, time]);
        let input = ControlInput {
            t,
            q: &[0.0],
            v: &[0.0],
            contacts: &[],
            wrench: None,
            joint_torque: reading.as_ref().map(|r| TorqueSample {
                tau: &r[..1],
                time: r[1],
            }),
        };
        drc.update(&input, &state, &mut out, &mut rate).unwrap();
        assert!(out[0].is_finite());
        for (x, r) in state.iter_mut().zip(&rate) {
            *x += 1e-3 * r;
        }
    }
    (drc.safety().watchdog.trip, rate[0])
}

#[test]
fn missing_stale_and_non_finite_torques_hold_the_path_with_a_reason() {
    // Fresh readings: no hold, the path runs (Ṫ = 0 at rest, no force).
    let mut drc = estimating_drc(Some(0.005));
    let (trip, t_rate) = hold_after(&mut drc, 200, |k| Some((0.0, k as f64 * 1e-3)));
    assert_eq!(trip, None);
    assert!(t_rate.abs() < 1e-12, "{t_rate}");
    // None at all.
    let mut drc = estimating_drc(None);
    let (trip, t_rate) = hold_after(&mut drc, 10, |_| None);
    assert!(
        matches!(trip, Some((_, HoldReason::StaleForce { age })) if age.is_infinite()),
        "{trip:?}"
    );
    assert_eq!(t_rate, 1.0, "held: Ṫ = 1");
    // Readings that stop arriving at t = 0.1 s: held once 5 ms old.
    let mut drc = estimating_drc(Some(0.005));
    let (trip, _) = hold_after(&mut drc, 200, |k| Some((0.0, (k.min(100)) as f64 * 1e-3)));
    match trip {
        Some((t, HoldReason::StaleForce { age })) => {
            assert!(
                (t - 0.106).abs() < 1e-9 && (age - 0.006).abs() < 1e-9,
                "{t} {age}"
            )
        }
        other => panic!("{other:?}"),
    }
    // A NaN from the driver at tick 150: held, naming the joint.
    let mut drc = estimating_drc(Some(0.005));
    let (trip, _) = hold_after(&mut drc, 200, |k| {
        Some((if k == 150 { f64::NAN } else { 0.0 }, k as f64 * 1e-3))
    });
    match trip {
        Some((t, HoldReason::BadTorque { joint: 0, value })) => {
            assert!((t - 0.150).abs() < 1e-9 && value.is_nan())
        }
        other => panic!("{other:?}"),
    }
    let reason = HoldReason::BadTorque {
        joint: 3,
        value: f64::NAN,
    };
    assert_eq!(reason.to_string(), "the measured torque of joint 3 is NaN");
}

#[test]
fn several_laws_or_a_wrist_sensor_as_well_are_refused_with_the_reason() {
    let p = delayref::paper::PaperParams::default();
    let (model, path, inner) = common::paper_parts(&p);
    let tool = model.frame_id("tool").unwrap();
    let two = DrcController::builder(&model, path.clone(), inner.clone())
        .contacts(["surface", "wall"])
        .law("surface", Box::new(Linear::new(1.0).unwrap()))
        .law("wall", Box::new(Linear::new(1.0).unwrap()))
        .force_estimate(ForceEstimation::new("surface", tool), 1000.0)
        .build()
        .unwrap_err();
    assert_eq!(
        two,
        DrcError::ForceEstimate(EstimateFault::Laws { laws: 2 })
    );
    assert!(two.to_string().contains("cannot be told apart"), "{two}");
    let both = DrcController::builder(&model, path, inner)
        .contacts(["surface"])
        .law("surface", Box::new(Linear::new(1.0).unwrap()))
        .force_estimate(ForceEstimation::new("surface", tool), 1000.0)
        .force_sensor(delayref::drc::ForceSensing::new("surface", tool), 1000.0)
        .build()
        .unwrap_err();
    assert_eq!(both, DrcError::ForceEstimate(EstimateFault::WithSensor));
    // In a scenario, a gain the discrete update cannot take names its field.
    let e = common::refusal(
        common::bundled("polish_panda_sensorless"),
        &[("drc.force_estimate.gain", "2500")],
    );
    assert!(e.contains("drc.force_estimate.gain"), "{e}");
    let e = common::refusal(
        common::bundled("polish_panda_sensorless"),
        &[("plant.torque_sensor.noise", "-1")],
    );
    assert!(e.contains("plant.torque_sensor.noise"), "{e}");
}

#[test]
fn the_sampled_analysis_maps_the_observers_states_and_finds_its_pole() {
    use delayref::analysis::sampled::{self, SampledOptions};
    // The sensorless cell with its model exact apart from the viscous
    // friction (which link-side sensors do not see) and noise-free sensors.
    let mut s = common::bundled("polish_panda_sensorless");
    s.unset("plant.payload").unwrap();
    s.set("plant.torque_sensor.noise", "0").unwrap();
    let mut exact = s.clone();
    exact.unset("drc.force_estimate").unwrap();
    let opts = SampledOptions::default();
    let with = sampled::analyze(&s.build().unwrap(), &opts).unwrap();
    let without = sampled::analyze(&exact.build().unwrap(), &opts).unwrap();
    assert!(with.stable && without.stable, "{with:?}");
    let nv = 7;
    let (a, b) = (
        &with.points[with.deciding],
        &without.points[without.deciding],
    );
    // The states the next period reads: the observer's r and last q̇, and
    // the torque sensor's delivered and motor-side torques (which only the
    // estimate reads), 4 nv more.
    assert_eq!(a.multipliers.len(), b.multipliers.len() + 4 * nv);
    // Its error decays as (1 − K dt)^k, K dt = 100 · 1e-3: the multiplier
    // 0.9 for every direction of the joint torques but the one the force
    // loop feeds back (the estimate's error along the normal moves the
    // reference, and that mode moves with the loop's).
    let at_pole = a
        .multipliers
        .iter()
        .filter(|m| (m.z[0] - 0.9).abs() < 1e-6 && m.z[1].abs() < 1e-9)
        .count();
    assert_eq!(at_pole, nv - 1, "multipliers: {:?}", a.multipliers);
}

/// docs/robustness/sensorless (`scripts/sensorless_study.py`): runs of the
/// committed Monte-Carlo studies, run again from their seeds with each
/// cell's recorded overrides, give their rows back exactly; and the
/// studies say what docs/robustness.md says of them: link-side sensing and
/// the wrist sensor hold 5 % on every one of the 200 plants, motor
/// currents on almost none.
#[test]
fn the_committed_sensorless_studies_are_reproduced() {
    use delayref::analysis::montecarlo::{self, report, Shard, Study};
    let root = common::root();
    let study = Study::load(&root.join("scenarios/studies/polish_panda_sensorless.toml")).unwrap();
    // Each cell's runs run again must also meet (or, for motor currents,
    // miss) the 5 % bar themselves: the physics, not only the record.
    for (cell, again, rate, within) in [
        ("link", [0, 117], 1.0..=1.0, true),
        ("motor_current", [0, 1], 0.0..=0.05, false),
        ("wrist", [0, 42], 1.0..=1.0, true),
    ] {
        let dir = root.join("docs/robustness/sensorless").join(cell);
        let committed = report::read(&dir).unwrap();
        assert_eq!(committed.runs, 200);
        let mut s = common::bundled("polish_panda_sensorless");
        for o in &committed.overrides {
            match o.split_once(' ').unwrap() {
                ("--set", pv) => {
                    let (p, v) = pv.split_once('=').unwrap();
                    s.set(p, v).unwrap()
                }
                ("--unset", p) => s.unset(p).unwrap(),
                other => panic!("{cell}: override {other:?}"),
            }
        }
        for i in again {
            let shard = Shard {
                index: i + 1,
                count: committed.runs,
            };
            let mc = montecarlo::run(&s, &study, (committed.runs, committed.seed, shard), &|| {});
            assert_eq!(mc.rows.len(), 1);
            assert_eq!(mc.rows[0], committed.rows[i], "{cell}: run {i}");
            let montecarlo::Outcome::Finished(f) = &mc.rows[0].outcome else {
                panic!("{cell}: run {i} did not finish: {:?}", mc.rows[0].outcome)
            };
            let error = f.force_error.unwrap().abs();
            assert_eq!(
                error <= 0.05,
                within,
                "{cell}: run {i}: force error {error}"
            );
        }
        let r = report::report(&committed).rate.rate;
        assert!(rate.contains(&r), "{cell}: success rate {r}");
    }
}

/// The tare waits for the arm to be still: an unknown 3 kg payload (the
/// Panda's rating) makes the arm sag at the start, and a tare taken while
/// it sags holds that mass's `ΔM q̈` with its weight.
#[test]
fn the_tare_waits_for_the_arm_to_be_still() {
    let mut s = common::bundled("polish_panda_sensorless");
    s.set("plant.payload.mass", "3.0").unwrap();
    s.set("plant.torque_sensor.noise", "0").unwrap();
    let (rec, summary) = common::run(&s);
    let passes = common::passes::passes(&rec, "F_table", 0.05, 0.5);
    assert!(passes.len() >= 2 && summary.completion_time.is_some());
    for p in &passes {
        assert!(
            p.force.0 > 9.5 && p.force.1 < 10.5,
            "still tare: {:?}",
            p.force
        );
    }
    // Tared at once, as the arm sags: the table held well below 1/α.
    s.set("drc.force_estimate.tare_speed", "1e300").unwrap();
    let (rec, _) = common::run(&s);
    let passes = common::passes::passes(&rec, "F_table", 0.05, 0.5);
    assert!(!passes.is_empty());
    for p in &passes {
        assert!(p.force.1 < 9.0, "tared while sagging: {:?}", p.force);
    }
    let e = common::refusal(
        common::bundled("polish_panda_sensorless"),
        &[("drc.force_estimate.tare_speed", "0")],
    );
    assert!(e.contains("drc.force_estimate.tare_speed"), "{e}");
}

/// The sampled analysis of the bundled sensorless cell, payload and noise
/// as bundled: the noise left out (and said so), a fixed point at every
/// operating point, stable, with α_max above the configured α.
#[test]
fn the_sampled_analysis_of_the_bundled_sensorless_cell_leaves_its_noise_out() {
    use delayref::analysis::sampled::{self, SampledOptions};
    let s = common::bundled("polish_panda_sensorless");
    let r = sampled::analyze(&s.build().unwrap(), &SampledOptions::default()).unwrap();
    assert!(r.noise_removed);
    assert!(
        r.points.iter().all(|p| p.operating_point.is_some()),
        "{r:?}"
    );
    assert!(r.stable, "{r:?}");
    let alpha_max = r.alpha_max.unwrap();
    assert!(alpha_max > 0.2 && alpha_max < 1.0, "α_max {alpha_max}");
    // Noise-free already: nothing to leave out.
    let mut quiet = s.clone();
    quiet.set("plant.torque_sensor.noise", "0").unwrap();
    let q = sampled::analyze(&quiet.build().unwrap(), &SampledOptions::default()).unwrap();
    assert!(!q.noise_removed);
    assert_eq!(q.alpha_max, r.alpha_max);
}
