//! The chatter MuJoCo shows (docs/validation.md), reproduced in delayref's
//! own simulator with a contact whose force answers the motion within a
//! control period: 10⁶ N/m with 4000 N·s/m (a time constant m/d of about a
//! millisecond at the tool), simulated at 0.1 ms under 1 kHz control.
//! The polishing scenario as it was for issue 14 (before issue 21's
//! `[drc.approach]`, with its 20 Hz rate filter): without a filter the
//! loop chatters at 1/α = 5 N; the rate filter removes it in every case of
//! the table, and the force filter removes it too but chatters against a
//! lighter damper. The price of the rate filter, which `delayref
//! stability` predicts, follows. The last test is the scenario as
//! committed, whose regulated loop does not chatter there even unfiltered.

use crate::common;

use delayref::analysis::stability::{self, StabilityOptions};
use delayref::scenario::Scenario;

/// RMS of the tick-to-tick force change over the last half of the contact,
/// relative to 1/α, and the mean there relative to 1/α.
fn chatter(force: &[f64], alpha: f64) -> (f64, f64) {
    let touching: Vec<usize> = (0..force.len()).filter(|&k| force[k] > 0.0).collect();
    let late = &force[touching[touching.len() / 2]..=touching[touching.len() - 1]];
    let rms = (late.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>()
        / (late.len() - 1) as f64)
        .sqrt();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    (rms * alpha, mean * alpha)
}

/// The polishing scenario on the fast contact, at `1/alpha` N and friction
/// `mu`, with the other settings given as (path, value).
fn stiff_polishing(alpha: f64, mu: f64, sets: &[(&str, &str)]) -> Scenario {
    on_fast_contact(issue_14_polishing(), alpha, mu, sets)
}

/// `s` on the fast contact at `1/alpha` N and friction `mu`, with the other
/// settings given as (path, value).
fn on_fast_contact(mut s: Scenario, alpha: f64, mu: f64, sets: &[(&str, &str)]) -> Scenario {
    for (p, v) in [
        ("environment[0].stiffness", "1e6"),
        ("environment[0].damping", "4000.0"),
        ("sim.dt", "1e-4"),
        ("sim.control_period", "1e-3"),
    ]
    .iter()
    .chain(sets)
    {
        s.set(p, v).unwrap();
    }
    s.set_f64("environment[0].friction", mu).unwrap();
    s.set_f64("drc.law[0].alpha", alpha).unwrap();
    s
}

/// `polish_ur5e.toml` as it was for issue 14: no `[drc.approach]`, the 20
/// Hz rate filter, 12 s, and its table the half-space z < 0.40 m (the
/// plate of issue 32 gives the same signals to rounding, which the
/// force-filtered loop on 10⁶ N/m below, lightly damped, grows into a
/// different run: 6.0 s in contact instead of 8.4 s).
fn issue_14_polishing() -> Scenario {
    let mut s = Scenario::load(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    common::with_half_space_table(&mut s);
    s.unset("drc.approach").unwrap();
    s.set("drc.rate_filter", "20").unwrap();
    s.set("sim.duration", "12").unwrap();
    s
}

/// (RMS, mean, time in contact) of a run.
fn run(s: &Scenario, alpha: f64) -> (f64, f64, f64) {
    let out = s.build().unwrap().run().unwrap();
    let (rms, mean) = chatter(&out.recorder.force("table").unwrap(), alpha);
    (rms, mean, out.summary.contacts["table"].time_in_contact)
}

#[test]
fn the_rate_filter_removes_the_chatter_in_every_case_of_the_table() {
    // μ ∈ {0, 0.3, 0.6} × 1/α ∈ {5, 10, 20} N, before (no filter) and
    // after (the scenario's 20 Hz rate filter). This simulator's friction
    // is regularised and never sticks, so only the sliding gain acts
    // (1.87 at 5 N, 0.92 at 10 N): the unfiltered loop chatters at 5 N
    // only, where MuJoCo's sticking contact also chatters at 10 N.
    for mu in [0.0, 0.3, 0.6] {
        for force in [5.0, 10.0, 20.0] {
            let alpha = 1.0 / force;
            let (raw, _, _) = run(
                &stiff_polishing(alpha, mu, &[("drc.rate_filter", "0")]),
                alpha,
            );
            if force == 5.0 {
                assert!(raw > 1.0, "μ {mu}, {force} N unfiltered: RMS {raw:.3}");
            } else {
                assert!(raw < 0.02, "μ {mu}, {force} N unfiltered: RMS {raw:.4}");
            }
            assert_settles(
                &format!("μ {mu}, {force} N filtered"),
                run(&stiff_polishing(alpha, mu, &[]), alpha),
            );
        }
    }
}

#[test]
fn the_force_filter_also_cures_it_but_chatters_against_a_lighter_damper() {
    let alpha = 0.2;
    let force_filter = [("drc.rate_filter", "0"), ("drc.force_filter", "50")];
    let (rms, mean, contact) = run(&stiff_polishing(alpha, 0.0, &force_filter), alpha);
    assert!(rms < 0.02, "force filter, 4000 N·s/m: RMS {rms:.4}");
    assert!((mean - 1.0).abs() < 0.03, "at 1/α: {mean:.4}");
    assert!(contact > 8.0, "in contact for the raster: {contact:.2} s");
    // 2000 N·s/m: the unfiltered loop and the rate filter are quiet, the
    // force filter's lag closes a loop of its own.
    let light = |extra: &[(&str, &str)]| {
        let mut sets = vec![("environment[0].damping", "2000.0")];
        sets.extend_from_slice(extra);
        run(&stiff_polishing(alpha, 0.0, &sets), alpha)
    };
    let (raw, _, _) = light(&[("drc.rate_filter", "0")]);
    assert!(raw < 0.02, "unfiltered, 2000 N·s/m: RMS {raw:.4}");
    let (rate, _, _) = light(&[]);
    assert!(rate < 0.02, "rate filter, 2000 N·s/m: RMS {rate:.4}");
    let (filtered, _, _) = light(&force_filter);
    assert!(
        filtered > 1.0,
        "force filter, 2000 N·s/m: RMS {filtered:.3}"
    );
}

#[test]
fn the_rate_filter_costs_the_lead_that_holds_an_undamped_soft_contact() {
    // A 2·10⁴ N/m table without damping: unfiltered, the reference
    // velocity's answer to the force is a force-rate lead that keeps the
    // loop stable at any α scanned; the rate filter takes it away, and the
    // analysis finds α_max just above 0.2 (5 N). A run at 0.4 (2.5 N) then
    // loses the table.
    let soft = |rate_filter: &str, alpha: f64| {
        let mut s = issue_14_polishing();
        s.set("environment[0].stiffness", "2e4").unwrap();
        s.set("environment[0].damping", "0").unwrap();
        s.set("drc.rate_filter", rate_filter).unwrap();
        s.set_f64("drc.law[0].alpha", alpha).unwrap();
        s
    };
    let analysis = |rate_filter: &str| {
        let cell = soft(rate_filter, 0.2).build().unwrap();
        stability::analyze(&cell, &StabilityOptions::default()).unwrap()
    };
    assert_eq!(analysis("0").alpha_max, None, "unfiltered: no bound");
    let bound = analysis("20").alpha_max.expect("filtered: a bound");
    assert!(bound > 0.2 && bound < 0.3, "α_max {bound}");
    let (_, mean, contact) = run(&soft("0", 0.4), 0.4);
    assert!(
        (mean - 1.0).abs() < 0.03 && contact > 9.0,
        "unfiltered at 0.4: {mean:.4}, {contact:.2} s"
    );
    let (_, _, contact) = run(&soft("20", 0.4), 0.4);
    assert!(
        contact < 6.0,
        "filtered at 0.4: in contact {contact:.2} s of 9.66"
    );
}

#[test]
fn the_committed_scenario_does_not_chatter_on_the_fast_contact_even_unfiltered() {
    // polish_ur5e.toml as committed ([drc.approach], rate_filter "auto") on
    // the same fast contact: after the touch the reference moves at most
    // G m/s per newton of force error, so the rigid-contact loop's gain is
    // G K_d-sized whatever α, and neither the 5 N cell that chatters above
    // nor the others chatter, with or without the filter.
    let committed = |alpha: f64, mu: f64, sets: &[(&str, &str)]| {
        on_fast_contact(common::bundled("polish_ur5e"), alpha, mu, sets)
    };
    for (mu, force, sets) in [
        (0.0, 5.0, &[][..]),
        (0.6, 5.0, &[("drc.rate_filter", "0")][..]),
        (0.3, 10.0, &[][..]),
        (0.6, 20.0, &[][..]),
    ] {
        let alpha = 1.0 / force;
        assert_settles(
            &format!("μ {mu}, {force} N {sets:?}"),
            run(&committed(alpha, mu, sets), alpha),
        );
    }
}

/// A polishing run's `(RMS, mean, time in contact)` (`run`) within the
/// bars: RMS below 0.02, the mean within 3 % of 1/α, more than 9 s in
/// contact.
fn assert_settles(what: &str, (rms, mean, contact): (f64, f64, f64)) {
    assert!(rms < 0.02, "{what}: RMS {rms:.4}");
    assert!((mean - 1.0).abs() < 0.03, "{what}: {mean:.4} × 1/α");
    assert!(contact > 9.0, "{what}: in contact {contact:.2} s");
}
