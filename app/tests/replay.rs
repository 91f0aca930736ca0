//! `delayref run --replay`, `delayref replay` and the resolved
//! `scenario.toml` they rest on, without a browser (tests/replay_browser.rs
//! opens the pages).

use crate::common;

use std::path::Path;

use delayref_app::replay::{self, ReplayError, ReplayOptions};
use sha2::{Digest, Sha256};

fn sha(path: &Path) -> String {
    format!("{:x}", Sha256::digest(std::fs::read(path).unwrap()))
}

/// The scene JSON a page carries.
fn scene_of(page: &Path) -> serde_json::Value {
    let html = std::fs::read_to_string(page).unwrap();
    let open = "<script type=\"application/json\" id=\"scene\">";
    let start = html.find(open).unwrap() + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end].replace("<\\/", "</")).unwrap()
}

#[test]
fn run_writes_the_resolved_scenario_which_reruns_bit_for_bit_and_replays_alone() {
    let root = common::root();
    let dir = common::scratch("resolved");
    let scenario = root.join("scenarios/peg_insert_panda.toml");
    let first = dir.join("first");
    common::delayref_ok(&[
        "run",
        scenario.to_str().unwrap(),
        "--out",
        first.to_str().unwrap(),
        "--set",
        "drc.law[0].alpha=0.15",
        "--set",
        "sim.duration=2.0",
        "--replay",
    ]);
    let resolved = std::fs::read_to_string(first.join("scenario.toml")).unwrap();
    assert!(
        resolved.contains("--set drc.law[0].alpha=0.15"),
        "{resolved}"
    );
    let urdf = root.join("robots/panda_arm.urdf").canonicalize().unwrap();
    assert!(
        resolved.contains(&format!("urdf = \"{}\"", urdf.display())),
        "{resolved}"
    );
    // Moved away from the scenarios folder, the resolved file runs the
    // same signals, bit for bit.
    let moved = dir.join("elsewhere.toml");
    std::fs::write(&moved, &resolved).unwrap();
    let second = dir.join("second");
    common::delayref_ok(&[
        "run",
        moved.to_str().unwrap(),
        "--out",
        second.to_str().unwrap(),
    ]);
    assert_eq!(
        sha(&first.join("signals.csv")),
        sha(&second.join("signals.csv"))
    );
    // The page, and the same page rebuilt from the folder alone.
    let page = first.join("replay.html");
    let before = sha(&page);
    let out = common::delayref_ok(&["replay", first.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("121 frames"));
    assert_eq!(
        sha(&page),
        before,
        "replay rebuilds the page run --replay wrote"
    );
    let scene = scene_of(&page);
    assert_eq!(scene["runs"].as_array().unwrap().len(), 1);
    assert_eq!(
        scene["shapes"].as_array().unwrap().len(),
        delayref::robots::PANDA_ARM
            .model()
            .unwrap()
            .collisions()
            .len()
    );
    assert_eq!(scene["warnings"], serde_json::json!([]));
}

#[test]
fn two_runs_overlay_and_two_robots_are_refused() {
    let root = common::root();
    let dir = common::scratch("overlay");
    let run = |name: &str, folder: &str, sets: &[&str]| {
        let out = dir.join(folder);
        let mut s = delayref::scenario::Scenario::load(root.join(format!("scenarios/{name}.toml")))
            .unwrap();
        s.set("sim.duration", "1.0").unwrap();
        for kv in sets {
            let (p, v) = kv.split_once('=').unwrap();
            s.set(p, v).unwrap();
        }
        s.run(Some(&out)).unwrap();
        out
    };
    let polish = run("polish_ur5e", "polish", &[]);
    let peg = run("peg_insert_panda", "peg", &[]);
    let other = run("polish_ur5e", "polish_again", &["drc.law[0].alpha=0.2"]);
    let page = dir.join("both.html");
    let info = replay::write(&[&polish, &other], &page, &ReplayOptions::default()).unwrap();
    assert_eq!(info.frames, 61);
    let scene = scene_of(&page);
    let labels: Vec<&str> = scene["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, [polish.to_str().unwrap(), other.to_str().unwrap()]);
    let e = replay::write(&[&polish, &peg], &page, &ReplayOptions::default()).unwrap_err();
    assert!(matches!(e, ReplayError::DifferentRobots { .. }), "{e}");
    assert!(e.to_string().contains("not runs of the same robot"), "{e}");
    // Through the command line too, with the folders named.
    let out = common::delayref_cli(&["replay", polish.to_str().unwrap(), peg.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains(peg.to_str().unwrap()) && err.contains("same robot"),
        "{err}"
    );
}

#[test]
fn bad_run_folders_are_named() {
    let root = common::root();
    let dir = common::scratch("bad");
    let e = replay::write(&[&dir], &dir.join("r.html"), &ReplayOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("scenario.toml") && e.to_string().contains(dir.to_str().unwrap()),
        "{e}"
    );
    let run = dir.join("run");
    let mut s = delayref::scenario::Scenario::load(root.join("scenarios/paper_sdof.toml")).unwrap();
    s.set("sim.duration", "1.0").unwrap();
    s.run(Some(&run)).unwrap();
    // A column the robot needs, gone.
    let csv = std::fs::read_to_string(run.join("signals.csv")).unwrap();
    let (header, rest) = csv.split_once('\n').unwrap();
    std::fs::write(
        run.join("signals.csv"),
        format!("{}\n{rest}", header.replace("q0", "qq")),
    )
    .unwrap();
    let e = replay::write(&[&run], &dir.join("r.html"), &ReplayOptions::default()).unwrap_err();
    assert!(matches!(e, ReplayError::Signals { .. }), "{e}");
    assert!(
        e.to_string().contains("signals.csv") && e.to_string().contains("'q0'"),
        "{e}"
    );
    // A value that is not a number names its row and column.
    std::fs::write(
        run.join("signals.csv"),
        format!("{header}\n{}", rest.replacen("0", "x", 1)),
    )
    .unwrap();
    let e = replay::write(&[&run], &dir.join("r.html"), &ReplayOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("row 2") && e.to_string().contains("not a number"),
        "{e}"
    );
    assert!(matches!(
        replay::write(&[], &dir.join("r.html"), &ReplayOptions::default()),
        Err(ReplayError::NoRun)
    ));
    assert!(matches!(
        replay::write(
            &[&run, &run, &run],
            &dir.join("r.html"),
            &ReplayOptions::default()
        ),
        Err(ReplayError::TooManyRuns(3))
    ));
}
