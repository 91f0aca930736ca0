//! The chatter MuJoCo shows (docs/validation.md), reproduced in delayref's
//! own simulator with a contact whose force answers the motion within a
//! control period: 10⁶ N/m with 4000 N·s/m (a time constant m/d of about a
//! millisecond at the tool), simulated at 0.1 ms under 1 kHz control. At
//! 1/α = 5 N the unfiltered loop chatters; the 50 Hz force filter removes it.

mod common;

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

fn stiff_polishing(filter_hz: f64) -> Scenario {
    let mut s = Scenario::load(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    for (p, v) in [
        ("environment[0].stiffness", "1e6"),
        ("environment[0].damping", "4000.0"),
        ("environment[0].friction", "0.0"),
        ("sim.dt", "1e-4"),
        ("sim.control_period", "1e-3"),
        ("drc.law[0].alpha", "0.2"),
    ] {
        s.set(p, v).unwrap();
    }
    s.set_f64("drc.force_filter", filter_hz).unwrap();
    s
}

#[test]
fn a_fast_contact_makes_the_unfiltered_loop_chatter_and_the_filter_cures_it() {
    let run = |hz: f64| {
        let out = stiff_polishing(hz).build().unwrap().run().unwrap();
        let (rms, mean) = chatter(&out.recorder.force("table").unwrap(), 0.2);
        let contact = out.summary.contacts["table"].time_in_contact;
        (rms, mean, contact)
    };
    let (raw, _, raw_contact) = run(0.0);
    assert!(raw > 1.0, "unfiltered: RMS {raw:.3} × 1/α (chatter)");
    assert!(
        raw_contact < 7.0,
        "and it loses contact: {raw_contact:.2} s of 9.66"
    );
    let (filtered, mean, contact) = run(50.0);
    assert!(filtered < 0.02, "filtered: RMS {filtered:.4} × 1/α");
    assert!((mean - 1.0).abs() < 0.03, "at 1/α: {mean:.4}");
    assert!(contact > 8.0, "in contact for the raster: {contact:.2} s");
}
