//! The `delayref` command's part of `tests/sampled_stability.rs`: the tests that run the
//! binary, which is this crate's.

use crate::common;

#[test]
fn the_command_line_defaults_to_the_sampled_analysis_and_names_each() {
    let path = common::scenario_path("polish_ur5e");
    let path = path.to_str().unwrap();
    let dir = std::env::temp_dir().join(format!("delayref_sampled_{}", std::process::id()));
    let run = |args: &[&str]| {
        let out = common::delayref_ok(args);
        String::from_utf8(out.stdout).unwrap()
    };
    let text = run(&["stability", path, "--out", dir.to_str().unwrap()]);
    // What [drc.approach] and rate_filter = "auto" chose, and why, first.
    assert!(text.starts_with("approach: the band"), "{text}");
    assert!(
        text.contains("a force loop of rate 9.00 s⁻¹") && text.contains("K = 3805 N/m"),
        "{text}"
    );
    assert!(
        text.contains("rate filter \"auto\": 4.30 Hz = 3 × 9.00 s⁻¹ / 2π"),
        "{text}"
    );
    assert!(text.contains("\nsampled-loop analysis"), "{text}");
    assert!(
        text.contains("sliding at [0.0500") && text.contains("sliding at [-0.0500"),
        "{text}"
    );
    assert!(text.contains("at rest (the last tick in touch)"), "{text}");
    assert!(
        text.contains("verdict: stable (every operating point)"),
        "{text}"
    );
    assert!(text.contains("latency margin: unstable with"), "{text}");
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("stability.json")).unwrap())
            .unwrap();
    assert_eq!(saved["analysis"], "sampled");
    assert_eq!(saved["points"].as_array().unwrap().len(), 3);
    // The approach and the rate filter it chose, in the JSON too.
    let approach = &saved["approach"];
    let rate = approach["force_loop_rate"].as_f64().unwrap();
    assert_eq!(rate, 9.0, "{approach}");
    let fc = saved["rate_filter_hz"].as_f64().unwrap();
    assert!((fc - approach["auto_rate_filter_hz"].as_f64().unwrap()).abs() < 1e-12);
    assert!(
        (fc - 3.0 * rate / (2.0 * std::f64::consts::PI)).abs() < 1e-12,
        "{fc}"
    );
    assert_eq!(approach["settings"]["stiffness_bound"].as_f64(), Some(3e6));
    // --latency-cap bounds the margin's search: capped at one period, the
    // cell is reported stable up to it when its margin is longer.
    let margin = saved["latency_margin"]["periods"].as_u64().unwrap();
    let capped = run(&["stability", path, "--latency-cap", "1"]);
    let want = if margin > 1 {
        "latency margin: stable up to 1 control periods"
    } else {
        "latency margin: unstable with 1 control periods"
    };
    assert!(capped.contains(want), "margin {margin}: {capped}");
    let continuous = run(&["stability", path, "--continuous"]);
    assert!(
        continuous.starts_with("approach: the band")
            && continuous.contains("\ncontinuous-time analysis"),
        "{continuous}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
