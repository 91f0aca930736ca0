//! Pose lists (`path.type = "poses"`): a bundled raster written as a CSV
//! of its own poses about 10 mm apart polishes like the raster (steady
//! force within 1 %, the path within 0.5 mm), with the directional and the
//! surface-normal delay; the fit interpolates the file; malformed files are
//! `file:line: reason`.

use std::path::{Path as FilePath, PathBuf};

use delayref::path::poses::PoseFault;
use delayref::path::{Path, PoseList, PosePath};
use delayref::scenario::{Scenario, ScenarioError};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

use crate::common;

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("delayref-poses-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The path's own poses every `step` s of `l` (and at its end), as a CSV
/// with stamps and quaternions.
fn write_samples(path: &dyn Path, step: f64, file: &FilePath) -> usize {
    let mut text = String::from("t,x,y,z,qx,qy,qz,qw\n");
    let n = (path.duration() / step).floor() as usize;
    let mut ls: Vec<f64> = (0..=n).map(|k| k as f64 * step).collect();
    if path.duration() - ls[n] > 1e-9 {
        ls.push(path.duration());
    }
    for &l in &ls {
        let p = path.sample(l);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(p.rotation));
        let (x, c) = (p.position, q.coords);
        text += &format!(
            "{l:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            x.x, x.y, x.z, c.x, c.y, c.z, c.w
        );
    }
    std::fs::write(file, text).unwrap();
    ls.len()
}

/// `scenario` with its path replaced by the pose list `file` (and the
/// surface given, TOML).
fn as_pose_list(scenario: &str, file: &FilePath, surface: Option<&str>) -> Scenario {
    let mut s = Scenario::load(common::root().join("scenarios").join(scenario)).unwrap();
    let surface = surface.map_or(String::new(), |s| format!(", surface = {s}"));
    let table = format!(
        "{{ type = \"poses\", file = {:?}{surface} }}",
        file.to_string_lossy()
    );
    s.set("path", &table).unwrap();
    s
}

/// The largest distance between two paths at the same `l`, m.
fn gap(a: &dyn Path, b: &dyn Path) -> f64 {
    assert!((a.duration() - b.duration()).abs() < 1e-9);
    (0..=20_000)
        .map(|k| {
            let l = a.duration() * k as f64 / 20_000.0;
            (a.sample(l).position - b.sample(l).position).norm()
        })
        .fold(0.0, f64::max)
}

/// The largest distance between two runs' tools at the same recorded
/// time, m.
fn tool_gap(a: &delayref::sim::Recorder, b: &delayref::sim::Recorder) -> f64 {
    assert_eq!(a.column("t"), b.column("t"));
    let x = |r: &delayref::sim::Recorder| {
        let c = |n: &str| r.column(n).unwrap();
        let (x, y, z) = (c("x_x"), c("x_y"), c("x_z"));
        (0..x.len())
            .map(move |k| Vector3::new(x[k], y[k], z[k]))
            .collect::<Vec<_>>()
    };
    x(a).iter()
        .zip(x(b))
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

fn polishes_like(scenario: &str, surface: Option<&str>, contact: &str) {
    let d = dir(scenario);
    let raster = Scenario::load(common::root().join("scenarios").join(scenario)).unwrap();
    let mut raster_cell = raster.build().unwrap();
    let file = d.join("poses.csv");
    let rows = write_samples(raster_cell.controller().path(), 0.2, &file);
    let poses = as_pose_list(scenario, &file, surface);
    let mut pose_cell = poses.build().unwrap();
    let gaps: Vec<f64> = {
        let list = PoseList::from_csv_file(&file).unwrap();
        list.poses
            .windows(2)
            .map(|w| (w[1].position - w[0].position).norm())
            .collect()
    };
    let most = gaps.iter().cloned().fold(0.0, f64::max);
    // About 10 mm apart at the raster's 0.05 m/s (a little more on the
    // cylinder, where the approach's points are above its surface).
    assert!((0.009..=0.0115).contains(&most), "{most}");
    assert!(rows > 50);
    // The fit itself: within 0.5 mm of the raster at every l.
    let fit_gap = gap(
        raster_cell.controller().path(),
        pose_cell.controller().path(),
    );
    assert!(
        fit_gap < 0.5e-3,
        "{scenario}: the fit is {fit_gap} m off the raster"
    );

    let a = raster_cell.run().unwrap();
    let b = pose_cell.run().unwrap();
    let fa = a.summary.contacts[contact].steady_normal_force.unwrap();
    let fb = b.summary.contacts[contact].steady_normal_force.unwrap();
    assert!(
        (fb - fa).abs() <= 0.01 * fa,
        "{scenario}: steady force {fb} N from the poses, {fa} N from the raster"
    );
    assert!((fa - 10.0).abs() < 0.3);
    assert_eq!(
        b.summary.completion_time.is_some(),
        a.summary.completion_time.is_some()
    );
    // The path error (the tool's largest distance from its path's
    // geometry) within 0.5 mm of the raster's own.
    let (ea, eb) = (a.summary.max_path_error, b.summary.max_path_error);
    assert!(
        (eb - ea).abs() < 0.5e-3,
        "{scenario}: path error {eb} m from the poses, {ea} m from the raster"
    );
    let tools = tool_gap(&a.recorder, &b.recorder);
    eprintln!(
        "{scenario}: {rows} poses, fit within {:.3} mm; steady {fa:.4} N (raster) vs {fb:.4} N (poses); the tools at most {:.3} mm apart at one time; max path error {:.3} (raster) vs {:.3} mm (poses)",
        fit_gap * 1e3,
        tools * 1e3,
        a.summary.max_path_error * 1e3,
        b.summary.max_path_error * 1e3
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_raster_as_a_pose_list_polishes_like_the_raster_with_the_directional_delay() {
    // The table's top as the planned surface, for [drc.approach].
    let table = r#"{ type = "projected", object = "table", origin = [-0.55, -0.20, 0.40], u = [1.0, 0.0, 0.0], v = [0.0, 1.0, 0.0] }"#;
    polishes_like("polish_ur5e.toml", Some(table), "table");
}

#[test]
fn the_cylinder_raster_as_a_pose_list_polishes_like_it_with_the_surface_normal_delay() {
    let cylinder = r#"{ type = "cylinder", centre = [-0.5, -0.175, 0.25], axis = [1.0, 0.0, 0.0], radius = 0.15 }"#;
    polishes_like("polish_cylinder_ur5e.toml", Some(cylinder), "cylinder");
}

#[test]
fn the_fit_goes_through_every_pose_and_runs_by_stamps_or_by_a_timing_law() {
    let d = dir("fit");
    let file = d.join("p.csv");
    // A wavy line with the tool turning about two axes, in roll-pitch-yaw.
    let mut text = String::from("# a comment line\nx,y,z,roll,pitch,yaw,t\n");
    for k in 0..12 {
        let s = k as f64 * 0.01;
        text += &format!(
            "{},{},{},{},{},{},{}\n",
            0.4 + s,
            0.02 * (30.0 * s).sin(),
            0.3,
            std::f64::consts::PI + 0.3 * s,
            0.2 * s,
            -0.5 * s,
            0.5 + 0.25 * k as f64
        );
    }
    std::fs::write(&file, &text).unwrap();
    let list = PoseList::from_csv_file(&file).unwrap();
    assert_eq!(list.lines[0], 3, "the header on line 2, after the comment");
    let stamped = PosePath::new(&list, None).unwrap();
    assert!((stamped.duration() - 2.75).abs() < 1e-15);
    for (k, pose) in list.poses.iter().enumerate() {
        let p = stamped.sample(0.25 * k as f64);
        assert!((p.position - pose.position).norm() < 1e-14, "{k}");
        assert!((p.rotation - pose.rotation).abs().max() < 1e-14, "{k}");
        let r = Rotation3::from_euler_angles(
            std::f64::consts::PI + 0.003 * k as f64,
            0.002 * k as f64,
            -0.005 * k as f64,
        );
        assert!((pose.rotation - r.matrix()).abs().max() < 1e-14);
    }
    // At rest at both ends, and held beyond them.
    for l in [0.0, 2.75, -1.0, 9.0] {
        let p = stamped.sample(l);
        assert!(
            p.velocity.norm() < 1e-14 && p.angular_velocity.norm() < 1e-14,
            "{l}"
        );
    }
    // Both at once, or neither, are refused; a law over the chord length
    // runs it instead.
    assert!(PosePath::new(
        &list,
        Some(Box::new(
            delayref::path::MinimumJerk::new(1.0, 1.0).unwrap()
        ))
    )
    .is_none());
    let unstamped = PoseList {
        times: None,
        ..list.clone()
    };
    assert!(PosePath::new(&unstamped, None).is_none());
    let length = PosePath::chord_length(&unstamped);
    let law = delayref::path::MinimumJerk::new(length, 3.0).unwrap();
    let timed = PosePath::new(&unstamped, Some(Box::new(law))).unwrap();
    assert!((timed.duration() - 3.0).abs() < 1e-15);
    let end = timed.sample(3.0);
    assert!((end.position - list.poses[11].position).norm() < 1e-12);
    let _ = std::fs::remove_dir_all(&d);
}

/// The fault a malformed file gets, with its line.
fn fault(text: &str) -> (u64, PoseFault) {
    PoseList::from_csv(text.as_bytes()).unwrap_err()
}

#[test]
fn a_malformed_pose_file_is_file_line_reason() {
    let good = "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0.1,0,0,0,0,0,1\n";
    assert!(PoseList::from_csv(good.as_bytes()).is_ok());
    assert_eq!(
        fault("t,x,y,qx,qy,qz,qw\n0,0,0,0,0,0,1\n"),
        (1, PoseFault::MissingColumn("z"))
    );
    assert_eq!(
        fault("t,x,y,z,qx,qy,qz\n0,0,0,0,0,0,0\n"),
        (1, PoseFault::MissingColumn("qw"))
    );
    assert_eq!(
        fault("t,x,y,z,qx,qy,qz,qw,feed\n"),
        (1, PoseFault::UnknownColumn("feed".into()))
    );
    assert_eq!(
        fault("x,y,z,qx,qy,qz,qw,roll,pitch,yaw\n"),
        (1, PoseFault::Orientation("both"))
    );
    let (line, f) = fault("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0.1,NaN,0,0,0,0,1\n");
    assert_eq!(
        (line, f),
        (
            3,
            PoseFault::NotANumber {
                column: "y",
                text: "NaN".into()
            }
        )
    );
    let (line, f) = fault("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0.1,0,0,0,0,0.1,0.98\n");
    assert_eq!(line, 3);
    assert!(
        matches!(f, PoseFault::Quaternion { norm } if (norm - 0.9704f64.sqrt()).abs() < 1e-15),
        "{f:?}"
    );
    assert_eq!(
        fault("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n0.5,0.1,0,0,0,0,0,1\n0.5,0.2,0,0,0,0,0,1\n"),
        (
            4,
            PoseFault::RepeatedTime {
                time: 0.5,
                previous: 3
            }
        )
    );
    assert!(matches!(
        fault("t,x,y,z,qx,qy,qz,qw\n1,0,0,0,0,0,0,1\n0.5,0.1,0,0,0,0,0,1\n"),
        (3, PoseFault::TimeBackwards { .. })
    ));
    assert_eq!(
        fault("x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,1\n0,0,0,0,0,0,1\n"),
        (3, PoseFault::RepeatedPosition { previous: 2 })
    );
    assert_eq!(
        fault("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0,0\n"),
        (3, PoseFault::Fields { got: 3, want: 8 })
    );
    assert!(matches!(
        fault("x,y,z,roll,pitch,yaw\n0,0,0,0,0,0\n0.1,0,0,3.1,0,0\n"),
        (3, PoseFault::Turn { degrees }) if (degrees - 3.1f64.to_degrees()).abs() < 1e-9
    ));
    assert_eq!(
        fault("x,y,z,roll,pitch,yaw\n0,0,0,0,0,0\n"),
        (0, PoseFault::TooFew(1))
    );

    // Through a scenario: the field, the file and the line.
    let d = dir("bad");
    let file = d.join("bad.csv");
    std::fs::write(
        &file,
        "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0.1,NaN,0,0,0,0,1\n",
    )
    .unwrap();
    let s = as_pose_list("polish_ur5e.toml", &file, None);
    let e = s.build().unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("path.file")
            && text.contains(&format!(
                "{}:3: 'y' is not a finite number: 'NaN'",
                file.display()
            )),
        "{text}"
    );
    assert!(matches!(e, ScenarioError::Field { .. }), "{e:?}");
    // A list that does not start at the tool.
    std::fs::write(
        &file,
        "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0.1,0,0,0,0,0,1\n",
    )
    .unwrap();
    let text = as_pose_list("polish_ur5e.toml", &file, None)
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("path.file") && text.contains("from the tool's start pose"),
        "{text}"
    );
    // Stamps and a timing law both.
    let raster = Scenario::load(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    write_samples(raster.build().unwrap().controller().path(), 0.2, &file);
    let mut both = as_pose_list("polish_ur5e.toml", &file, None);
    both.set("path.timing", r#"{ type = "min_jerk", duration = 3.0 }"#)
        .unwrap();
    let text = both.build().unwrap_err().to_string();
    assert!(
        text.contains("path.timing") && text.contains("not both"),
        "{text}"
    );
    // An approach with no planned surface.
    let text = as_pose_list("polish_ur5e.toml", &file, None)
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("drc.approach") && text.contains("pose list with a surface"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
