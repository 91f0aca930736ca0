//! The `delayref` command's part of `tests/scenario_set.rs`: the tests that run the
//! binary, which is this crate's.

use crate::common;

#[test]
fn run_takes_repeated_set_options() {
    let dir = std::env::temp_dir().join(format!("delayref-set-{}", std::process::id()));
    let scenario = common::root().join("scenarios/polish_ur5e.toml");
    let run = |sets: &[&str]| {
        let mut args = vec![
            "run",
            scenario.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ];
        for s in sets {
            args.extend(["--set", s]);
        }
        common::delayref_cli(&args)
    };
    let out = run(&[
        "drc.law[0].alpha=0.2",
        "output.plots=false",
        "environment[0].position[2]=0.381",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    let f = summary["contacts"]["table"]["steady_normal_force"]
        .as_f64()
        .unwrap();
    assert!((f - 5.0).abs() < 0.15, "1/α = 5 N with α = 0.2: {f}");
    assert!(
        !dir.join("contact_forces.png").exists(),
        "plots were turned off"
    );
    let bad = run(&["drc.law[0].alfa=0.2"]);
    assert_eq!(bad.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(
        msg.contains("drc.law[0].alfa") && msg.contains("unknown field"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
