//! `[tool]` on vendors' URDFs (the shared `ur5_robot.urdf` and
//! `panda.urdf`, used from `../shared`): the tool's shape makes the
//! contact whatever the URDF has at the tool frame, and its mass enters
//! the model. A straight press into a table settles at 1/α.

use crate::common;

use delayref::scenario::Scenario;

/// A press with `urdf` (absolute), its `tool` frame, `lock` and `q0`: the
/// table 1 cm below the tool's 2 cm ball, the path 3 cm down.
fn press(urdf: &std::path::Path, tool: &str, lock: &str, q0: &[f64], with_tool: bool) -> Scenario {
    let mut model = delayref::Model::from_urdf_file(urdf).unwrap();
    if !lock.is_empty() {
        let locked = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)]
            .map(|(n, v)| (n.to_string(), v))
            .into_iter()
            .collect();
        let opts = delayref::model::LoadOptions {
            locked,
            ..Default::default()
        };
        model = delayref::Model::from_urdf_file_with(urdf, &opts).unwrap();
    }
    let mut data = delayref::Data::new(&model);
    delayref::dynamics::forward_kinematics(&model, &mut data, q0).unwrap();
    let frame = model.frame_id(tool).unwrap();
    let x = delayref::dynamics::frame_placement(&model, &data, frame).unwrap();
    // The ball 2 cm out along the tool's z, which points down here.
    let ball = x.translation + x.rotation * nalgebra::Vector3::new(0.0, 0.0, 0.02);
    assert!(
        x.rotation[(2, 2)] < -0.99,
        "the tool points down: {:?}",
        x.rotation
    );
    let table = ball.z - 0.02 - 0.01;
    let q: Vec<String> = q0.iter().map(|v| v.to_string()).collect();
    let tool_section = if with_tool {
        "[tool]\nshape = { type = \"sphere\", radius = 0.02 }\nposition = [0.0, 0.0, 0.02]\nmass = 0.4\n"
    } else {
        ""
    };
    let text = format!(
        r#"
[robot]
urdf = "{urdf}"
tool = "{tool}"
initial_q = [{q}]
{lock}

{tool_section}
[[environment]]
name = "table"
shape = {{ type = "plane", normal = [0.0, 0.0, 1.0] }}
position = [0.0, 0.0, {table}]
stiffness = 10000.0
damping = 50.0

[path]
type = "line"
start = "tool"
end = [{x}, {y}, {z}]
timing = {{ type = "constant", duration = 3.0 }}

[drc]
[[drc.law]]
contact = "table"
type = "linear"
alpha = 0.1

[inner]
type = "osc"
kp = 1600.0
kd = 80.0

[sim]
duration = 6.0
"#,
        urdf = urdf.display(),
        q = q.join(", "),
        x = x.translation.x,
        y = x.translation.y,
        z = x.translation.z - 0.03,
    );
    Scenario::from_str_at(&text, common::root().join("scenarios/press.toml")).unwrap()
}

fn settled(s: &Scenario) -> f64 {
    let run = s.build().unwrap().run().unwrap();
    let f = run.recorder.force("table").unwrap();
    let t = run.recorder.column("t").unwrap();
    let late: Vec<f64> = t
        .iter()
        .zip(&f)
        .filter(|(t, _)| **t >= 5.0)
        .map(|(_, f)| *f)
        .collect();
    late.iter().sum::<f64>() / late.len() as f64
}

#[test]
fn a_ball_tool_on_the_shared_ur5_presses_at_one_over_alpha() {
    let urdf = common::shared().join("robots/ur5_robot.urdf");
    let h = std::f64::consts::FRAC_PI_2;
    let q0 = [0.0, -h, h, -h, -h, 0.0];
    // Without [tool]: the URDF has nothing at tool0 to touch with.
    let e = press(&urdf, "tool0", "", &q0, false)
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no collision shapes") && e.contains("tool0"),
        "{e}"
    );
    let s = press(&urdf, "tool0", "", &q0, true);
    let cell = s.build().unwrap();
    let bare = delayref::Model::from_urdf_file(&urdf).unwrap();
    assert!(
        (cell.model().moving_mass() - bare.moving_mass() - 0.4).abs() < 1e-9,
        "the tool's 0.4 kg"
    );
    let f = settled(&s);
    assert!((f / 10.0 - 1.0).abs() < 0.02, "UR5: {f} N for 1/α = 10 N");
}

#[test]
fn a_ball_tool_on_the_shared_panda_with_locked_fingers_presses_at_one_over_alpha() {
    let urdf = common::shared().join("robots/panda.urdf");
    let q0 = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let lock = "lock = { panda_finger_joint1 = 0.0, panda_finger_joint2 = 0.0 }";
    let s = press(&urdf, "panda_hand_tcp", lock, &q0, true);
    let f = settled(&s);
    assert!((f / 10.0 - 1.0).abs() < 0.02, "Panda: {f} N for 1/α = 10 N");
}

#[test]
fn bad_tools_are_named() {
    let path = common::scenario_path("polish_ur5e");
    let text = std::fs::read_to_string(&path).unwrap();
    // Refused by the parser (a NaN) or by the build (a range).
    let with = |tool: &str| {
        Scenario::from_str_at(&format!("{text}\n[tool]\n{tool}\n"), path.clone())
            .and_then(|s| s.build().map(|_| ()))
            .unwrap_err()
            .to_string()
    };
    let e = with("shape = { type = \"sphere\", radius = -0.01 }");
    assert!(
        e.contains("tool.shape.radius: -0.01 m must be finite and > 0"),
        "{e}"
    );
    let e = with("shape = { type = \"box\", size = [0.01, 0.0, 0.01] }");
    assert!(
        e.contains("tool.shape.size[1]: 0 m must be finite and > 0"),
        "{e}"
    );
    let e = with("shape = { type = \"disc\", radius = 0.03, thickness = 0.005 }\nmass = -1.0");
    assert!(e.contains("tool.mass"), "{e}");
    let e =
        with("shape = { type = \"box\", size = [0.01, 0.01, 0.01] }\nposition = [0.0, 0.0, nan]");
    assert!(e.contains("tool.position[2]: NaN must be finite"), "{e}");
}

/// `polish_ur5e.toml` on UR's own description, its `urdf = …` line
/// replaced by `robot` (ROS-Industrial's base_link faces the other way, so
/// the raster and the plate under it are mirrored into its workspace: the
/// same offsets from the tool's start), with a 2 cm ball as `[tool]`.
fn on_the_vendors_ur5(robot: &str) -> delayref::scenario::Scenario {
    common::edited("polish_ur5e", |s| {
        s.replace("urdf = \"../robots/ur5e.urdf\"", robot)
            // The plate, its top at 0.344 m.
            .replace(
                "position = [-0.49, -0.175, 0.38]",
                "position = [0.485, 0.151, 0.324]",
            )
            .replace(
                "origin = [-0.55, -0.20, 0.40]\nu = [1.0, 0.0, 0.0]\nv = [0.0, 1.0, 0.0]",
                "origin = [0.545, 0.176, 0.344]\nu = [-1.0, 0.0, 0.0]\nv = [0.0, -1.0, 0.0]",
            )
            + "\n[tool]\nshape = { type = \"sphere\", radius = 0.02 }\nmass = 0.2\n"
    })
}

#[test]
fn the_polishing_task_runs_on_the_vendors_ur5_urdf_with_a_tool_and_settles_at_one_over_alpha() {
    // polish_ur5e.toml on UR's own description (ROS-Industrial's base_link
    // faces the other way, so the raster is mirrored into its workspace:
    // the same offsets from the tool's start), with a 2 cm ball as `[tool]`.
    let urdf = common::shared().join("robots/ur5_robot.urdf");
    let s = on_the_vendors_ur5(&format!("urdf = \"{}\"", urdf.display()));
    let (rec, summary) = common::run(&s);
    let steady = summary.contacts["table"].steady_normal_force.unwrap();
    assert!(
        (steady - 10.0).abs() <= 0.2,
        "steady force {steady} N, 1/α = 10 N"
    );
    let passes = common::passes::passes(&rec, "F_table", 0.05, 1.0);
    assert_eq!(passes.len(), 3, "{passes:?}");
    for p in &passes {
        assert!(
            (p.force.0 - 10.0).abs() <= 0.2 && (p.force.1 - 10.0).abs() <= 0.2,
            "each pass settles within 2 % of 1/α: {p:?}"
        );
    }
}

#[test]
fn the_same_polishing_task_with_the_vendor_meshes_on_every_link_meets_nothing_unexpected() {
    // The task above with the UR5's own meshes (example-robot-data, which
    // scripts/test.sh installs and names in DELAYREF_ROBOT_DATA), every
    // link in contact (the default), and the table's 30 × 30 × 4 cm top
    // moved under the raster.
    let package = common::robot_data().join("share/example-robot-data");
    let urdf = common::shared().join("robots/ur5_robot.urdf");
    let s = on_the_vendors_ur5(&format!(
        "urdf = \"{}\"\npackages = {{ example-robot-data = \"{}\" }}\n\
         require_meshes = true",
        urdf.display(),
        package.display()
    ));
    let (_, summary) = common::run(&s);
    assert!(summary.unresolved_meshes.is_empty());
    let links = common::other_links(&s);
    // shoulder, upper arm, forearm, the three wrists and ee_link (base_link
    // is fixed to the world).
    assert!(
        links.len() >= 7,
        "every moving link's mesh against the table: {links:?}"
    );
    assert!(
        summary.unexpected_contacts.is_empty(),
        "{:?}",
        summary.unexpected_contacts
    );
    let steady = summary.contacts["table"].steady_normal_force.unwrap();
    assert!((steady - 10.0).abs() <= 0.2, "steady force {steady} N");
}

/// `polish_ur5e` with a 1 kg `[tool]` 5 cm out along tool0's z, tilted by
/// `rpy`, with principal moments `inertia` (none: a point mass).
fn heavy_tool(rpy: [f64; 3], inertia: Option<[f64; 3]>, plant: &str) -> Scenario {
    let inertia = inertia
        .map(|i| format!("inertia = [{}, {}, {}]\n", i[0], i[1], i[2]))
        .unwrap_or_default();
    common::edited("polish_ur5e", |s| {
        format!(
            "{s}\n[tool]\nshape = {{ type = \"disc\", radius = 0.03, thickness = 0.01 }}\n\
             position = [0.0, 0.0, 0.05]\nrpy = [{}, {}, {}]\nmass = 1.0\n{inertia}{plant}",
            rpy[0], rpy[1], rpy[2]
        )
    })
}

#[test]
fn the_tools_inertia_is_its_principal_moments_turned_by_its_rpy() {
    // M(q) with the inertia minus M(q) with the point mass alone is
    // J_ωᵀ (R_w I R_wᵀ) J_ω: the rotational inertia about the centre of
    // mass, through the tool frame's angular Jacobian (the mass and its
    // offset are in both and cancel), with I = R_rpy diag(I₁, I₂, I₃) R_rpyᵀ
    // in tool0's axes.
    let rpy = [0.4, -0.3, 0.7];
    let moments = [0.002, 0.003, 0.004];
    let point = heavy_tool(rpy, None, "").build().unwrap();
    let solid = heavy_tool(rpy, Some(moments), "").build().unwrap();
    let q = [0.3, -1.2, 1.1, -1.4, -1.3, 0.6];
    let m = |cell: &delayref::scenario::Cell| {
        let mut data = delayref::Data::new(cell.model());
        delayref::dynamics::crba(cell.model(), &mut data, &q)
            .unwrap()
            .clone()
    };
    let model = solid.model();
    let mut data = delayref::Data::new(model);
    delayref::dynamics::forward_kinematics(model, &mut data, &q).unwrap();
    let tool = model.frame_id("tool0").unwrap();
    let x = delayref::dynamics::frame_placement(model, &data, tool).unwrap();
    let mut j = nalgebra::Matrix6xX::zeros(model.nv());
    delayref::dynamics::frame_jacobian(model, &data, tool, &mut j).unwrap();
    let r_rpy = delayref::spatial::Se3::from_rpy_xyz(rpy, [0.0; 3]).rotation;
    let i_tool = r_rpy * nalgebra::Matrix3::from_diagonal(&moments.into()) * r_rpy.transpose();
    let i_world = x.rotation * i_tool * x.rotation.transpose();
    let jw = j.fixed_rows::<3>(3).clone_owned();
    let expected = jw.transpose() * i_world * jw;
    let got = m(&solid) - m(&point);
    assert!(
        (got.clone() - &expected).abs().max() < 1e-12,
        "{got} vs {expected}"
    );
    assert!(expected.abs().max() > 1e-3, "the inertia matters here");
}

#[test]
fn bad_tool_inertias_are_named() {
    for (inertia, mass, why) in [
        ("[-0.001, 0.001, 0.001]", "1.0", "finite and ≥ 0"),
        ("[0.001, 0.001, 0.005]", "1.0", "sum of the other two"),
        ("[0.001, 0.001, 0.001]", "0.0", "needs tool.mass > 0"),
    ] {
        let e = common::edited("polish_ur5e", |s| {
            format!("{s}\n[tool]\nshape = {{ type = \"sphere\", radius = 0.02 }}\nmass = {mass}\ninertia = {inertia}\n")
        })
        .build()
        .unwrap_err()
        .to_string();
        assert!(e.contains("tool.inertia") && e.contains(why), "{e}");
    }
}

#[test]
fn a_plants_own_urdf_carries_the_tool_too() {
    // [plant] urdf is the same arm: the plant's model is the controller's,
    // the tool's mass and shape included (the plant used to lose both).
    let s = heavy_tool(
        [0.0; 3],
        None,
        "\n[plant]\nurdf = \"../robots/ur5e.urdf\"\n",
    );
    let cell = s.build().unwrap();
    let (controller, plant) = (cell.model(), cell.simulator().model());
    assert!(
        (plant.moving_mass() - controller.moving_mass()).abs() < 1e-12,
        "{} vs {} kg",
        plant.moving_mass(),
        controller.moving_mass()
    );
    let bare = delayref::Model::from_urdf_str(delayref::robots::UR5E_URDF).unwrap();
    assert!((plant.moving_mass() - bare.moving_mass() - 1.0).abs() < 1e-12);
    let tool = plant.frame_id("tool0").unwrap();
    let shapes: Vec<_> = plant
        .collisions()
        .iter()
        .filter(|c| c.frame == tool)
        .collect();
    assert_eq!(shapes.len(), 1);
    assert!(
        matches!(shapes[0].geometry, delayref::model::Geometry::Cylinder { radius, length } if radius == 0.03 && length == 0.01),
        "{:?}",
        shapes[0].geometry
    );
}
