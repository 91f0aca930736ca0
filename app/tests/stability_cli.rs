//! The `delayref` command's part of `tests/stability.rs`: the tests that run the
//! binary, which is this crate's.

use crate::common;

use delayref::analysis::SdofDrc;
use delayref::scenario::Scenario;

#[test]
fn stability_command_reports_the_bound_and_run_warns_above_it() {
    let text = std::fs::read_to_string(common::root().join("scenarios/paper_sdof.toml"))
        .unwrap()
        .replace("active = [3.0, 6.0]", "active = [0.0, 1000.0]")
        .replace("kd = 370.0", "kd = 50.0")
        .replace("end = [1.0, 0.0, 0.0]", "end = [10.0, 0.0, 0.0]")
        .replace("duration = 10.0 }", "duration = 100.0 }")
        .replace("duration = 25.0", "duration = 20.0")
        .replace("control_period = 0.001", "control_period = \"continuous\"");
    let stable = write_variant(&text, "stable");
    let unstable = write_variant(&text.replace("alpha = 1.0", "alpha = 4.3"), "unstable");
    let dir = std::env::temp_dir().join(format!("delayref_stab_{}", std::process::id()));
    let out = common::delayref_ok(&[
        "stability",
        stable.to_str().unwrap(),
        "--continuous",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in [
        "equilibrium",
        "eigenvalues",
        "alpha_max",
        "min_force",
        "margin",
        "dominant_mode",
    ] {
        assert!(j.get(k).is_some(), "missing {k}");
    }
    let want = SdofDrc {
        m: 19.0,
        c: 20.0,
        ke: 10.0,
        kp: 4000.0,
        kd: 50.0,
        b: 0.1,
    }
    .alpha_max()
    .unwrap();
    assert!((j["alpha_max"].as_f64().unwrap() - want).abs() <= 1e-6 * want);
    for f in ["stability_real_part.png", "root_locus.png"] {
        assert!(
            std::fs::metadata(dir.join(f))
                .map(|m| m.len() > 1000)
                .unwrap_or(false),
            "{f}"
        );
    }
    // `run` warns above the bound, and only there.
    let warn = Scenario::run_file(&unstable, None)
        .unwrap()
        .stability_warning;
    assert!(
        warn.as_deref().unwrap_or("").contains("above α_max"),
        "{warn:?}"
    );
    let none = Scenario::run_file(&stable, None).unwrap().stability_warning;
    assert_eq!(none, None);
    // A parallel sweep writes its CSV and heat map.
    let sweep_dir = dir.join("sweep");
    common::delayref_ok(&[
        "sweep",
        stable.to_str().unwrap(),
        "--alpha",
        "1",
        "8",
        "4",
        "--stiffness",
        "5",
        "20",
        "2",
        "--out",
        sweep_dir.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(sweep_dir.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8);
    // Stability flips where the closed form says: α_max(k_e) from Appendix A.
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (alpha, ke): (f64, f64) = (f[0].parse().unwrap(), f[1].parse().unwrap());
        let bound = SdofDrc {
            m: 19.0,
            c: 20.0,
            ke,
            kp: 4000.0,
            kd: 50.0,
            b: 0.1,
        }
        .alpha_max()
        .unwrap();
        if (alpha / bound - 1.0).abs() > 0.02 {
            assert_eq!(
                f[3],
                (alpha < bound).to_string(),
                "α {alpha} k_e {ke}: bound {bound}"
            );
        }
    }
    assert!(
        std::fs::metadata(sweep_dir.join("sweep.png"))
            .unwrap()
            .len()
            > 1000
    );
    let _ = std::fs::remove_file(&stable);
    let _ = std::fs::remove_file(&unstable);
    let _ = std::fs::remove_dir_all(&dir);
}

fn stability_json(scenario: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "stability",
        scenario.to_str().unwrap(),
        "--continuous",
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = common::delayref_cli(&args);
    assert!(
        out.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn the_paper_scenario_is_analysed_while_its_surface_is_there() {
    // The surface exists for 3 s ≤ t < 6 s and the run ends at 25 s: the
    // equilibrium is taken from the last state in contact.
    let path = common::root().join("scenarios/paper_sdof.toml");
    let j = stability_json(&path, &[]);
    assert!(
        j["alpha_max"].is_null(),
        "the paper's gains: no finite bound, {j}"
    );
    let range: Vec<f64> = j["alpha_range"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(range, vec![0.01, 100.0], "α/100 to 100 α, with α = 1");
    let t = j["equilibrium"]["t"].as_f64().unwrap();
    assert!((3.0..6.0).contains(&t), "t = {t}");
    let f = j["equilibrium"]["forces"]["surface"].as_f64().unwrap();
    assert!((f - 1.0).abs() < 1e-9, "F = 1/α = 1 N: {f}");
    // Appendix A agrees: with k_D = 370 no α makes the loop unstable.
    assert_eq!(
        SdofDrc {
            m: 19.0,
            c: 20.0,
            ke: 10.0,
            kp: 4000.0,
            kd: 370.0,
            b: 0.1
        }
        .alpha_max(),
        None
    );
    // `--at` names the time instead; a time the run does not reach is an error.
    let at = stability_json(&path, &["--at", "5.5"]);
    assert!((at["equilibrium"]["t"].as_f64().unwrap() - 5.5).abs() < 1e-9);
    assert!((at["equilibrium"]["forces"]["surface"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    let late = common::delayref_cli(&["stability", path.to_str().unwrap(), "--at", "40"]);
    // (The sampled analysis, the default, names the same time.)
    assert!(!late.status.success());
    assert!(String::from_utf8_lossy(&late.stderr).contains("before the requested time 40"));
    // The text output states the range and never claims that no bound exists.
    let text = common::delayref_cli(&["stability", path.to_str().unwrap(), "--continuous"]);
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("no α bound in the searched range [0.010000, 100.000000]"),
        "{text}"
    );
    assert!(!text.contains("none exists"), "{text}");
}

#[test]
fn sweep_points_without_an_equilibrium_are_explained_by_their_runs() {
    // Low α asks for more force than the raster's 2 cm press can give:
    // those points are 'not_regulating', and a run shows the force short of 1/α.
    let dir = std::env::temp_dir().join(format!("delayref_sweep_nr_{}", std::process::id()));
    let path = common::root().join("scenarios/polish_ur5e.toml");
    let mut args = vec![
        "sweep",
        path.to_str().unwrap(),
        "--alpha",
        "0.02",
        "0.2",
        "4",
    ];
    args.extend(common::BEFORE_ISSUE_21_ARGS);
    args.extend([
        "--stiffness",
        "3000",
        "30000",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let out = common::delayref_ok(&args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("criteria:"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let mut labels = std::collections::BTreeMap::new();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        *labels.entry(f[3].to_string()).or_insert(0) += 1;
        let (alpha, k): (f64, f64) = (f[0].parse().unwrap(), f[1].parse().unwrap());
        if f[3] == "true" || f[3] == "false" {
            continue;
        }
        let mut s = common::before_issue_21("polish_ur5e");
        s.set_f64("drc.law[0].alpha", alpha).unwrap();
        s.set_f64("environment[0].stiffness", k).unwrap();
        let sum = s.build().unwrap().summary().unwrap();
        let last = sum.contacts["table"].final_normal_force;
        match f[3] {
            "not_regulating" => assert!(
                alpha * last < 0.98,
                "α {alpha} k {k}: Σc = {} should be below 1",
                alpha * last
            ),
            "no_equilibrium" => {} // judged by the settling run itself
            other => panic!("α {alpha} k {k}: {other}"),
        }
    }
    assert!(
        labels.get("not_regulating").copied().unwrap_or(0) >= 1,
        "{labels:?}"
    );
    assert!(labels.get("true").copied().unwrap_or(0) >= 4, "{labels:?}");
    assert!(!labels.contains_key("unresolved"), "{labels:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Writes a scenario text to a temporary file (robot paths made absolute),
/// for the command-line tests.
fn write_variant(s: &str, tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("delayref_stab_files_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("{tag}.toml"));
    let robots = common::root().join("robots");
    std::fs::write(
        &p,
        s.replace("../robots/", &format!("{}/", robots.display())),
    )
    .unwrap();
    p
}

#[test]
fn polishing_variants_that_settle_get_an_answer() {
    // Table stiffness × OSC gains (critically damped), with the scenario's
    // friction μ = 0.3: each run settles at 1/α, and the analysis answers
    // there (friction frozen at its settled value).
    let path = common::root().join("scenarios/polish_ur5e.toml");
    let mut points = 0;
    for (kp, kd) in [(400.0f64, 40.0f64), (1600.0, 80.0)] {
        for k in [3e3, 3e4, 1e5] {
            let sets = [
                format!("inner.kp={kp}"),
                format!("inner.kd={kd}"),
                format!("environment[0].stiffness={k}"),
            ];
            let mut s = common::before_issue_21("polish_ur5e");
            for x in &sets {
                let (p, v) = x.split_once('=').unwrap();
                s.set(p, v).unwrap();
            }
            let summary = s.build().unwrap().summary().unwrap();
            let steady = summary.contacts["table"].steady_normal_force.unwrap();
            assert!(
                (steady - 10.0).abs() < 0.5,
                "kp {kp} k {k}: the run settles near 1/α = 10 N ({steady})"
            );
            let mut args = common::BEFORE_ISSUE_21_ARGS.to_vec();
            for x in &sets {
                args.push("--set");
                args.push(x.as_str());
            }
            let j = stability_json(&path, &args);
            let f = j["equilibrium"]["forces"]["table"].as_f64().unwrap();
            assert!((f - 10.0).abs() < 1e-6, "kp {kp} k {k}: F = {f}");
            assert!(
                j["alpha_max"].is_null() || j["alpha_max"].as_f64().unwrap() > 0.0,
                "{j}"
            );
            assert_eq!(j["alpha_range"][0].as_f64(), Some(0.001));
            assert!(
                j["eigenvalues"][0][0].as_f64().unwrap() < 0.0,
                "stable at α = 0.1"
            );
            points += 1;
        }
    }
    assert_eq!(points, 6);
}
