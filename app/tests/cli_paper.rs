//! `delayref paper` end to end: JSON keys, closed forms, files.

use crate::common;

#[test]
fn paper_command_writes_figures_and_reports_the_closed_forms() {
    let dir = std::env::temp_dir().join(format!("delayref_paper_{}", std::process::id()));
    let out = common::delayref_ok(&["paper", "--json", "--out", dir.to_str().unwrap()]);
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "F_eq",
        "x_eq",
        "xd_eq",
        "alpha_max",
        "char_poly",
        "eigenvalues",
        "stable",
        "sim",
    ] {
        assert!(j.get(key).is_some(), "missing {key}");
    }
    for key in [
        "steady_force",
        "T_at_removal",
        "T_ev_formula",
        "completion_time",
    ] {
        assert!(j["sim"].get(key).is_some(), "missing sim.{key}");
    }
    // Closed forms for α = 1, k_e = 10, k_p = 4000 (eqs. 7 and 10).
    assert_eq!(j["F_eq"].as_f64().unwrap(), 1.0);
    assert!((j["x_eq"].as_f64().unwrap() - 0.1).abs() < 1e-15);
    assert!((j["xd_eq"].as_f64().unwrap() - 0.10025).abs() < 1e-12);
    // No α bound for the printed gains.
    assert!(j["alpha_max"].is_null());
    assert_eq!(j["stable"], true);
    // eq. 13: [m, c + k_D, k_p + k_D b α k_e + k_e, k_p b α k_e] with b = 0.1.
    let poly: Vec<f64> = j["char_poly"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let want = [19.0, 390.0, 4000.0 + 370.0 + 10.0, 4000.0];
    for (g, w) in poly.iter().zip(want) {
        assert!((g - w).abs() <= 1e-6 * w, "{poly:?}");
    }
    assert_eq!(j["eigenvalues"].as_array().unwrap().len(), 3);
    assert_eq!(j["unstable_case"]["alpha"].as_f64().unwrap(), 100.0);
    for f in [
        "fig3_position_alpha_1.png",
        "fig6_control_force_alpha_1.png",
        "fig7_position_alpha_100.png",
        "fig10_control_force_alpha_100.png",
        "paper_alpha_1.csv",
    ] {
        let p = dir.join(f);
        let meta = std::fs::metadata(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert!(meta.len() > 1000, "{f} is empty");
    }
    let csv = std::fs::read_to_string(dir.join("paper_alpha_1.csv")).unwrap();
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("t,q0,v0,tau0,l,T,delay_rate"));
    assert_eq!(
        csv.lines().count(),
        25_001 + 1,
        "one row per 1 ms tick plus the header"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn paper_command_rejects_bad_parameters() {
    for args in [
        ["--m", "-1"],
        ["--ke", "-10"],
        ["--alpha", "-1"],
        ["--kp", "nan"],
    ] {
        let tmp = std::env::temp_dir();
        let mut all = vec!["paper"];
        all.extend(args);
        all.extend(["--out", tmp.to_str().unwrap()]);
        let out = common::delayref_cli(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("paper experiment:") || err.contains("invalid value"),
            "{args:?}: {err}"
        );
    }
}
