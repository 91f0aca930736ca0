//! Bit-identity of every bundled scenario's `signals.csv` with the baseline
//! committed before the `Cell` builder existed (`tests/baseline/`), or
//! since a deliberate change of a scenario, which the baseline file then
//! records with the settings that give the old signals back. A refactor of
//! how cells are assembled must not move a single signal.

use crate::common;

/// One baseline line: a scenario, the changes applied to it in order
/// (`PATH=VALUE` a `--set`, `-PATH` an `--unset`; possibly none) and the
/// hash.
struct Baseline {
    name: String,
    sets: Vec<(String, Option<String>)>,
    hash: String,
}

fn baseline() -> Vec<Baseline> {
    let text = std::fs::read_to_string(common::root().join("tests/baseline/signals_sha256.txt"))
        .expect("tests/baseline/signals_sha256.txt");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let words: Vec<&str> = l.split_whitespace().collect();
            let (hash, rest) = words.split_last().expect("name hash");
            let (name, sets) = rest.split_first().expect("name hash");
            let sets = sets
                .iter()
                .map(|s| match s.strip_prefix('-') {
                    Some(p) => (p.to_string(), None),
                    None => {
                        let (p, v) = s.split_once('=').expect("PATH=VALUE or -PATH");
                        (p.to_string(), Some(v.to_string()))
                    }
                })
                .collect();
            Baseline {
                name: name.to_string(),
                sets,
                hash: hash.to_string(),
            }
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
    let have: Vec<String> = baseline()
        .into_iter()
        .filter(|b| b.sets.is_empty())
        .map(|b| b.name)
        .collect();
    assert_eq!(names, have);
}

#[test]
fn signals_are_bit_identical_to_the_baseline() {
    let dir = std::env::temp_dir().join(format!("delayref-baseline-{}", std::process::id()));
    for (i, b) in baseline().into_iter().enumerate() {
        let (name, want) = (&b.name, &b.hash);
        let out = dir.join(format!("{i}-{name}"));
        let path = common::root().join(format!("scenarios/{name}.toml"));
        let mut scenario = delayref::scenario::Scenario::load(&path).unwrap();
        for (p, v) in &b.sets {
            match v {
                Some(v) => scenario.set(p, v).unwrap(),
                None => scenario.unset(p).unwrap(),
            }
        }
        let summary = scenario.run(Some(&out)).unwrap().summary;
        if let Some(qp) = &summary.qp {
            assert_eq!(
                qp.fallbacks, 0,
                "{name}: the QP fell back, so the run depends on the machine"
            );
        }
        let got = common::legacy_csv_sha(&out.join("signals.csv"));
        assert_eq!(
            &got, want,
            "{name} {:?}: signals.csv differs from the baseline",
            b.sets
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
