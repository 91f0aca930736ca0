//! The `delayref` command's part of `tests/montecarlo.rs`: the tests that run the
//! binary, which is this crate's.

use crate::common;

use std::path::{Path, PathBuf};

#[test]
fn the_command_line_runs_a_sharded_study_and_merges_it() {
    let dir = common::scratch("cli");
    let study = dir.join("study.toml");
    std::fs::write(&study, common::MC_STUDY).unwrap();
    let scenario = common::scenario_path("polish_ur5e");
    let mut shards = Vec::new();
    for k in 1..=2 {
        let out = dir.join(format!("part{k}"));
        let o = common::delayref_ok(&[
            "montecarlo",
            scenario.to_str().unwrap(),
            "--study",
            study.to_str().unwrap(),
            "--runs",
            "4",
            "--seed",
            "3",
            "--shard",
            &format!("{k}/2"),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(String::from_utf8_lossy(&o.stdout).starts_with("2 runs in"));
        shards.push(out);
    }
    let merged = dir.join("merged");
    common::delayref_ok(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    let rows = std::fs::read_to_string(merged.join("rows.csv")).unwrap();
    assert_eq!(rows.lines().count(), 5, "{rows}");
    let o = common::delayref_cli(&[
        "montecarlo",
        scenario.to_str().unwrap(),
        "--study",
        study.to_str().unwrap(),
        "--runs",
        "4",
        "--shard",
        "3/2",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 ≤ K ≤ N"));
}

#[test]
fn a_field_sweep_runs_in_shards_and_merges_to_the_whole() {
    let dir = common::scratch("sweep-shards");
    let scenario = common::scenario_path("polish_ur5e");
    let sweep = |out: &Path, shard: Option<&str>| {
        let mut args = vec![
            "sweep",
            scenario.to_str().unwrap(),
            "--field",
            "plant.torque_latency=0,0.004,0.008,0.012",
            "--field",
            "plant.payload.mass=0,1",
            "--set",
            "sim.duration=4",
            "--out",
            out.to_str().unwrap(),
        ];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        let o = common::delayref_ok(&args);
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    let whole = dir.join("whole");
    assert!(sweep(&whole, None).starts_with("8 points"));
    let parts: Vec<PathBuf> = (1..=3).map(|k| dir.join(format!("part{k}"))).collect();
    for (k, p) in parts.iter().enumerate() {
        sweep(p, Some(&format!("{}/3", k + 1)));
    }
    let merged = dir.join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(parts.iter().map(|p| p.display().to_string()));
    args.extend(["--out".into(), merged.display().to_string()]);
    common::delayref_ok(&args);
    let read = |d: &Path| std::fs::read_to_string(d.join("fields.csv")).unwrap();
    assert_eq!(read(&merged), read(&whole));
    // Two of three shards do not make the sweep.
    let o = common::delayref_cli(&[
        "merge",
        parts[0].to_str().unwrap(),
        parts[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("8 points"));
}
