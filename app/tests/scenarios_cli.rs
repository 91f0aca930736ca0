//! The `delayref` command's part of `tests/scenarios.rs`: the tests that run the
//! binary, which is this crate's.

use crate::common;

use common::scenario_path;

#[test]
fn run_writes_csv_plots_and_summary() {
    let dir = std::env::temp_dir().join(format!("delayref_run_{}", std::process::id()));
    common::delayref_ok(&[
        "run",
        scenario_path("peg_insert_panda").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    for f in [
        "signals.csv",
        "ee_position.png",
        "path_variable.png",
        "contact_forces.png",
        "joint_torques.png",
        "summary.json",
    ] {
        assert!(
            std::fs::metadata(dir.join(f))
                .map(|m| m.len() > 100)
                .unwrap_or(false),
            "{f} missing"
        );
    }
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for k in [
        "completion_time",
        "final_path_variable",
        "final_delay",
        "contacts",
        "max_abs_torque",
        "max_path_error",
    ] {
        assert!(j.get(k).is_some(), "summary.json lacks {k}");
    }
    assert_eq!(j["max_abs_torque"].as_array().unwrap().len(), 7);
    for k in ["max_normal_force", "steady_normal_force", "time_in_contact"] {
        assert!(
            j["contacts"]["hole_bottom"].get(k).is_some(),
            "contact summary lacks {k}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
