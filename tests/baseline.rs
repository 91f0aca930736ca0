//! Bit-identity of every bundled scenario's `signals.csv` with the baseline
//! committed before the `Cell` builder existed (`tests/baseline/`). A
//! refactor of how cells are assembled must not move a single signal.

mod common;

use sha2::{Digest, Sha256};

fn baseline() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(common::root().join("tests/baseline/signals_sha256.txt"))
        .expect("tests/baseline/signals_sha256.txt");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (n, h) = l.split_once(' ').expect("name hash");
            (n.to_string(), h.trim().to_string())
        })
        .collect()
}

#[test]
fn every_bundled_scenario_has_a_baseline() {
    let mut names: Vec<String> = std::fs::read_dir(common::root().join("scenarios"))
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            let stem = p.file_stem()?.to_string_lossy().to_string();
            (p.extension()? == "toml" && !stem.starts_with('.')).then_some(stem)
        })
        .collect();
    names.sort();
    let have: Vec<String> = baseline().into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, have);
}

#[test]
fn signals_are_bit_identical_to_the_baseline() {
    let dir = std::env::temp_dir().join(format!("delayref-baseline-{}", std::process::id()));
    for (name, want) in baseline() {
        let out = dir.join(&name);
        let path = common::root().join(format!("scenarios/{name}.toml"));
        let summary = delayref::scenario::Scenario::run_file(&path, Some(&out))
            .unwrap()
            .summary;
        if let Some(qp) = &summary.qp {
            assert_eq!(
                qp.fallbacks, 0,
                "{name}: the QP fell back, so the run depends on the machine"
            );
        }
        let bytes = std::fs::read(out.join("signals.csv")).unwrap();
        let got = format!("{:x}", Sha256::digest(&bytes));
        assert_eq!(got, want, "{name}: signals.csv differs from the baseline");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
