//! `delayref dynamics` end to end: its JSON equals Pinocchio's golden values,
//! and bad arguments give clear errors.

use crate::common;

use common::*;

#[test]
fn dynamics_json_matches_pinocchio_golden_for_ur5() {
    let s = shared();
    let golden = load_json(&s.join("golden/ur5_robot.json"));
    let sample = &golden["samples"][3];
    let fmt = |v: &serde_json::Value| -> Vec<String> {
        vec_of(v).iter().map(|x| format!("{x:e}")).collect()
    };
    let (q, v, a) = (fmt(&sample["q"]), fmt(&sample["v"]), fmt(&sample["a"]));
    let urdf = s.join("robots/ur5_robot.urdf");
    let mut args: Vec<&str> = vec!["dynamics", urdf.to_str().unwrap(), "--json", "--q"];
    args.extend(q.iter().map(String::as_str));
    args.push("--v");
    args.extend(v.iter().map(String::as_str));
    args.push("--a");
    args.extend(a.iter().map(String::as_str));
    args.extend(["--link", "tool0", "--link", "forearm_link"]);
    let out = delayref_ok(&args);
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(got["joint_names"], golden["joint_names"]);
    for key in ["tau", "g", "h"] {
        assert_close(key, &vec_of(&got[key]), &vec_of(&sample[key]), 1e-9, 1e-12);
    }
    assert_close(
        "M",
        mat_of(&got["M"]).as_slice(),
        mat_of(&sample["M"]).as_slice(),
        1e-9,
        1e-12,
    );
    for key in ["kinetic_energy", "potential_energy"] {
        assert_close(
            key,
            &[got[key].as_f64().unwrap()],
            &[sample[key].as_f64().unwrap()],
            1e-9,
            1e-12,
        );
    }
    for link in ["tool0", "forearm_link"] {
        let (g, w) = (&got["links"][link], &sample["links"][link]);
        assert_close(
            "translation",
            &vec_of(&g["translation"]),
            &vec_of(&w["translation"]),
            1e-9,
            1e-12,
        );
        assert_close(
            "rotation",
            mat_of(&g["rotation"]).as_slice(),
            mat_of(&w["rotation"]).as_slice(),
            1e-9,
            1e-12,
        );
        assert_close(
            "jacobian",
            mat_of(&g["jacobian"]).as_slice(),
            mat_of(&w["jacobian"]).as_slice(),
            1e-9,
            1e-12,
        );
        assert_close(
            "bias",
            &vec_of(&g["bias_acceleration"]),
            &vec_of(&w["bias_acceleration"]),
            1e-9,
            1e-12,
        );
    }
}

#[test]
fn dynamics_with_locked_fingers_has_seven_joints() {
    let urdf = shared().join("robots/panda.urdf");
    let out = delayref_ok(&[
        "dynamics",
        urdf.to_str().unwrap(),
        "--lock",
        "panda_finger_joint1=0.02",
        "--lock",
        "panda_finger_joint2=0.02",
        "--q",
        "0",
        "-0.5",
        "0",
        "-2",
        "0",
        "1.5",
        "0.8",
        "--json",
    ]);
    let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(got["joint_names"].as_array().unwrap().len(), 7);
    assert_eq!(got["M"].as_array().unwrap().len(), 7);
}

#[test]
fn wrong_vector_length_and_unknown_link_are_clear_errors() {
    let urdf = root().join("robots/ur5e.urdf");
    let u = urdf.to_str().unwrap();
    let out = delayref_cli(&["dynamics", u, "--q", "0", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--q has 2 values but the model has 6 joints"),
        "{err}"
    );
    let out = delayref_cli(&[
        "dynamics",
        u,
        "--q",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "--link",
        "elbow_of_nowhere",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown frame 'elbow_of_nowhere'"));
    let out = delayref_cli(&[
        "dynamics", u, "--q", "0", "0", "0", "0", "0", "0", "--v", "1",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--v has 1 values"));
    let out = delayref_cli(&["dynamics", "/no/such.urdf", "--q", "0"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read URDF file /no/such.urdf"));
}

use crate::common::meshes;

/// `delayref dynamics URDF --json` for the 1-DOF cart, with the
/// environment's ROS variables as `env` gives them (the others removed).
fn cart_meshes(
    urdf: &std::path::Path,
    extra: &[&str],
    env: &[(&str, &std::path::Path)],
) -> (Vec<serde_json::Value>, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_delayref"));
    cmd.args(["dynamics", urdf.to_str().unwrap(), "--json", "--q", "0"])
        .args(extra)
        .env_remove("ROS_PACKAGE_PATH")
        .env_remove("AMENT_PREFIX_PATH");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{stderr}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    (json["meshes"].as_array().unwrap().clone(), stderr)
}

#[test]
fn the_command_resolves_package_uris_from_the_environment_and_its_options() {
    let tree = meshes::package_tree("cli");
    let share = tree.prefix.join("share").join(meshes::PACKAGE);
    let ws = tree.workspace.as_path();
    let prefix = tree.prefix.as_path();
    let package_arg = format!("{}={}", meshes::PACKAGE, tree.package.display());
    // (extra arguments, environment, the folder the meshes come from)
    type Case<'a> = (
        &'a [&'a str],
        Vec<(&'a str, &'a std::path::Path)>,
        &'a std::path::Path,
    );
    let cases: [Case; 3] = [
        (&[], vec![("ROS_PACKAGE_PATH", ws)], &tree.package),
        (&[], vec![("AMENT_PREFIX_PATH", prefix)], &share),
        (&["--package", &package_arg], vec![], &tree.package),
    ];
    for (extra, env, dir) in cases {
        let (meshes, stderr) = cart_meshes(&tree.urdf, extra, &env);
        assert!(stderr.is_empty(), "{env:?}: {stderr}");
        let files: Vec<&str> = meshes.iter().map(|m| m["file"].as_str().unwrap()).collect();
        let want: Vec<String> = ["cart.stl", "tool.obj", "cart.dae"]
            .iter()
            .map(|f| dir.join("meshes").join(f).display().to_string())
            .collect();
        assert_eq!(files, want, "{env:?} {extra:?}");
        assert_eq!(meshes[2]["role"], "visual");
    }
    // Nothing given: each mesh is a warning on stderr naming its link and
    // that nothing was searched; --require-meshes makes it an error.
    let (meshes, stderr) = cart_meshes(&tree.urdf, &[], &[]);
    assert!(meshes.iter().all(|m| m["file"].is_null()));
    assert_eq!(stderr.matches("warning: link '").count(), 3, "{stderr}");
    assert!(
        stderr.contains("ROS_PACKAGE_PATH and AMENT_PREFIX_PATH are unset"),
        "{stderr}"
    );
    let out = delayref_cli(&[
        "dynamics",
        tree.urdf.to_str().unwrap(),
        "--q",
        "0",
        "--require-meshes",
    ]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("link 'cart': collision mesh"), "{stderr}");
}
