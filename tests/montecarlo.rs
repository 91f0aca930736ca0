//! Monte-Carlo studies (`delayref montecarlo`, `delayref merge`): draws
//! fixed by (seed, run), shards merged bit for bit, a run repeated from
//! its row, the Wilson interval and Spearman's ρ against textbook values,
//! and bad study files named.

use crate::common;

use std::path::{Path, PathBuf};

use delayref::analysis::montecarlo::{self, report, Outcome, Shard, Study};
use delayref::scenario::Scenario;

fn study() -> Study {
    Study::parse(common::MC_STUDY, Path::new("study.toml")).unwrap()
}

fn polishing() -> Scenario {
    Scenario::load(common::scenario_path("polish_ur5e")).unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    [
        "rows.csv",
        "study.json",
        "report.json",
        "report.md",
        "force_error.png",
    ]
    .iter()
    .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
    .collect()
}

#[test]
fn shards_merged_equal_the_whole_study_bit_for_bit() {
    let (s, mut st) = (polishing(), study());
    let runs = 8;
    let whole = common::scratch("whole");
    // The tolerance at the median force error: about half the runs fail.
    let first = montecarlo::run(&s, &st, (runs, 11, Shard::ALL), &|| {});
    let mut errors: Vec<f64> = first
        .rows
        .iter()
        .map(|r| match &r.outcome {
            Outcome::Finished(f) => f.force_error.unwrap().abs(),
            Outcome::Error(e) => panic!("{e}"),
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    st.success.force_tolerance = errors[runs / 2];
    let mc = montecarlo::run(&s, &st, (runs, 11, Shard::ALL), &|| {});
    assert_eq!(mc.rows, first.rows, "the same study twice");
    assert_eq!(mc.rows.len(), runs);
    report::write(&mc, &whole).unwrap();
    let want = files(&whole);
    for n in [2, 4] {
        let dirs: Vec<PathBuf> = (1..=n)
            .map(|k| {
                let d = common::scratch(&format!("shard{k}of{n}"));
                let part =
                    montecarlo::run(&s, &st, (runs, 11, Shard { index: k, count: n }), &|| {});
                assert_eq!(part.rows.len(), runs / n);
                report::write(&part, &d).unwrap();
                d
            })
            .collect();
        let merged = common::scratch(&format!("merged{n}"));
        let refs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
        report::write(&report::merge(&refs).unwrap(), &merged).unwrap();
        for ((name, a), (_, b)) in want.iter().zip(files(&merged)) {
            assert!(*a == b, "{n} shards: {name} differs from the whole study's");
        }
        // A shard missing is refused, naming the run.
        let e = report::merge(&refs[1..]).unwrap_err().to_string();
        assert!(e.contains("run 0"), "{e}");
    }
    // The tolerance fails some runs, and the report lists them with
    // their seeds and the command that repeats them.
    let r = report::report(&mc);
    assert!(
        !r.failures.is_empty() && r.failures.len() < runs,
        "{:?}",
        r.failures
    );
    let md = std::fs::read_to_string(whole.join("report.md")).unwrap();
    let (run, seed, _) = &r.failures[0];
    assert!(md.contains(&format!("run {run} (seed {seed})")), "{md}");
    assert!(md.contains("Reproduce: `delayref run"), "{md}");
}

#[test]
fn a_run_is_repeated_from_its_row() {
    let (s, st) = (polishing(), study());
    let dir = common::scratch("repeat");
    let mc = montecarlo::run(&s, &st, (3, 5, Shard::ALL), &|| {});
    report::write(&mc, &dir).unwrap();
    let back = report::read(&dir).unwrap();
    for row in &back.rows {
        // The values as written, set as `--set` would.
        let mut again = polishing();
        for (field, v) in back.fields.iter().zip(&row.values) {
            again.set(field, &v.to_string()).unwrap();
        }
        let summary = again.build().unwrap().summary().unwrap();
        let Outcome::Finished(f) = &row.outcome else {
            panic!("run {} failed: {:?}", row.run, row.outcome)
        };
        let peak = summary
            .contacts
            .values()
            .map(|c| c.max_normal_force)
            .fold(0.0, f64::max);
        assert_eq!(peak, f.peak_force, "run {}", row.run);
        assert_eq!(summary.completion_time, f.completion_time);
    }
    // The draws depend on (seed, run) alone.
    assert_eq!(
        montecarlo::draws(&s, &st, 5, 2).unwrap(),
        back.rows[2].values
    );
    assert_ne!(
        montecarlo::draws(&s, &st, 6, 2).unwrap(),
        back.rows[2].values
    );
}

#[test]
fn the_interval_and_the_ranking_match_textbook_values() {
    // Wilson 95 % for 5 of 10: [0.2366, 0.7634]; for 0 of 20: [0, 0.1611].
    let r = report::wilson(5, 10);
    assert!(
        (r.low - 0.2366).abs() < 1e-4 && (r.high - 0.7634).abs() < 1e-4,
        "{r:?}"
    );
    let r = report::wilson(0, 20);
    assert!(r.low == 0.0 && (r.high - 0.1611).abs() < 1e-4, "{r:?}");
    // Spearman: monotone ±1; the classic 10-pair example gives −0.1758.
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    assert!((report::spearman(&x, &[2.0, 4.0, 8.0, 16.0, 32.0]) - 1.0).abs() < 1e-12);
    assert!((report::spearman(&x, &[5.0, 3.0, 1.0, 0.0, -4.0]) + 1.0).abs() < 1e-12);
    let iq = [
        106.0, 100.0, 86.0, 101.0, 99.0, 103.0, 97.0, 113.0, 112.0, 110.0,
    ];
    let tv = [7.0, 27.0, 2.0, 50.0, 28.0, 29.0, 20.0, 12.0, 6.0, 17.0];
    assert!((report::spearman(&iq, &tv) + 0.175_757_575_8).abs() < 1e-9);
}

#[test]
fn bad_studies_are_named_and_failed_runs_are_kept() {
    let bad = |text: &str| {
        Study::parse(text, Path::new("s.toml"))
            .unwrap_err()
            .to_string()
    };
    let e = bad("[[vary]]\nfield = \"a\"\ndist = \"uniform\"\nlow = 2.0\nhigh = 1.0\n");
    assert!(e.starts_with("s.toml:1: vary[0].high:"), "{e}");
    let e = bad("\n[[vary]]\nfield = \"a\"\ndist = \"loguniform\"\nlow = 0.0\nhigh = 1.0\n");
    assert!(
        e.starts_with("s.toml:2: vary[0].low:") && e.contains("> 0"),
        "{e}"
    );
    let e = bad("[[vary]]\nfield = \"a\"\ndist = \"normal\"\nmean = 1.0\n");
    assert!(e.contains("vary[0].std"), "{e}");
    let e = bad("[[vary]]\nfield = \"a\"\ndist = \"gamma\"\n");
    assert!(e.contains("unknown variant"), "{e}");
    let e = bad("[success]\nforce_tolerance = -1.0\n");
    assert!(e.contains("success"), "{e}");
    // A field that cannot be scaled, and one that the scenario refuses:
    // the runs fail, are counted, and say why.
    let st = Study::parse(
        "[[vary]]\nfield = \"drc.mode\"\ndist = \"uniform\"\nlow = 1.0\nhigh = 2.0\napply = \"scale\"\n",
        Path::new("s.toml"),
    )
    .unwrap();
    let mc = montecarlo::run(&polishing(), &st, (2, 0, Shard::ALL), &|| {});
    assert_eq!(mc.rows.len(), 2);
    assert!(
        matches!(&mc.rows[0].outcome, Outcome::Error(e) if e.contains("drc.mode")),
        "{:?}",
        mc.rows[0]
    );
    let st = Study::parse(
        "[[vary]]\nfield = \"environment[0].stiffness\"\ndist = \"uniform\"\nlow = -2.0\nhigh = -1.0\n",
        Path::new("s.toml"),
    )
    .unwrap();
    let mc = montecarlo::run(&polishing(), &st, (1, 0, Shard::ALL), &|| {});
    let r = report::report(&mc);
    assert_eq!(r.rate.successes, 0);
    assert!(r.failures[0].2.contains("stiffness"), "{:?}", r.failures);
    assert!(
        Shard::parse("3/2").is_err() && Shard::parse("0/4").is_err() && Shard::parse("x").is_err()
    );
}

#[test]
fn torque_limit_hits_are_counted() {
    // The torque-limited Panda holds joint 1 at its 5 N·m limit for part
    // of its motion; the polishing UR5e never reaches its limits.
    let count = |name: &str| {
        let s = Scenario::load(common::scenario_path(name)).unwrap();
        match montecarlo::evaluate(&s, &[], &montecarlo::law_contacts_of(&s)) {
            Outcome::Finished(f) => (f.limit_hits, f.peak_torque),
            Outcome::Error(e) => panic!("{name}: {e}"),
        }
    };
    let (hits, peak) = count("heavy_fast_panda");
    assert!(
        hits > 0,
        "heavy_fast_panda: {hits} ticks at a limit (peak {peak} N·m)"
    );
    assert_eq!(count("polish_ur5e").0, 0);
}
