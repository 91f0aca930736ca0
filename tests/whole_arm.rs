//! Contacts on the whole arm (issue 25's second part, and issue 37's
//! vendor meshes): with `robot.contact_links = "all"`, the default, every
//! moving link's shapes touch the environment; a contact on a link that
//! carries no delay law is unexpected: listed in `summary.json` with its
//! first time and peak force (not in `signals.csv`), and with
//! `drc.watchdog.unexpected_contact` the path holds on it.
//!
//! A table is a box here, as in the bundled scenarios. A link under a
//! plane at the start (the arm's base below a half-space's top) is set
//! aside, as `tests/plan_check.rs` shows for the check.

use crate::common;

use std::f64::consts::FRAC_PI_2;

use delayref::scenario::Scenario;

/// `polish_ur5e.toml`'s `initial_q`, the UR arms' home pose.
const HOME: [f64; 6] = [0.0, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0];

/// `polish_ur5e.toml` (its table a 30 × 30 × 4 cm top under the raster)
/// as bundled, every link in contact, run for `duration` s, with `edit`
/// applied to its text.
fn polishing(duration: f64, edit: impl Fn(String) -> String) -> Scenario {
    let mut s = common::edited("polish_ur5e", |text| {
        assert!(!text.contains("contact_links"), "the default, every link");
        assert!(
            text.contains("size = [0.3, 0.3, 0.04]"),
            "polish_ur5e.toml changed"
        );
        edit(text)
    });
    s.set("sim.duration", &duration.to_string()).unwrap();
    s
}

#[test]
fn polishing_with_every_link_in_contact_meets_nothing_unexpected_and_runs_as_with_the_tool_alone() {
    // The scenario's 10⁴ N/m table, and a steel one (3·10⁶ N/m, within
    // its approach's bound).
    for stiffness in ["10000.0", "3e6"] {
        let scenario = |links: Option<&str>| {
            let mut s = common::bundled("polish_ur5e");
            s.set("sim.duration", "4.0").unwrap();
            s.set("environment[0].stiffness", stiffness).unwrap();
            if let Some(links) = links {
                s.set("robot.contact_links", links).unwrap();
            }
            s
        };
        let all = scenario(None).run(None).unwrap();
        // The other links' contacts are there (the six moving links' against
        // the table; not the base, fixed to the world), and none touched.
        let others = common::other_links(&scenario(None));
        assert_eq!(
            others.len(),
            6,
            "every moving link against the table: {others:?}"
        );
        assert!(
            !others.iter().any(|n| n.starts_with("base_link")),
            "{others:?}"
        );
        assert!(
            all.summary.unexpected_contacts.is_empty(),
            "{stiffness}: {:?}",
            all.summary.unexpected_contacts
        );
        assert!(
            all.summary.contacts["table"].max_normal_force > 5.0,
            "{stiffness}: the tool presses"
        );
        // Where no other link touches, the run is the tool-only run's, bit
        // for bit: the same columns, every one equal.
        let tool = scenario(Some("\"tool\"")).run(None).unwrap();
        let header = all.recorder.header();
        assert_eq!(header, tool.recorder.header(), "{stiffness}");
        assert!(header.iter().all(|c| !c.contains('/')), "{header:?}");
        for column in &header {
            assert_eq!(
                all.recorder.column(column),
                tool.recorder.column(column),
                "{stiffness}: {column}"
            );
        }
        assert_eq!(
            all.summary.contacts.keys().collect::<Vec<_>>(),
            tool.summary.contacts.keys().collect::<Vec<_>>()
        );
    }
}

#[test]
fn a_fixture_across_the_forearm_is_an_unexpected_contact_and_the_watchdog_holds_on_it() {
    let run = polishing(2.0, common::fixtures::across_forearm)
        .run(None)
        .unwrap();
    let hit = &run.summary.unexpected_contacts;
    assert_eq!(
        hit.keys().collect::<Vec<_>>(),
        ["forearm_link/fixture"],
        "{hit:?}"
    );
    let f = &hit["forearm_link/fixture"];
    // 3 mm into a 10⁴ N/m box: tens of newtons, from the first tick.
    assert!(f.first_time < 0.01 && f.peak_force > 10.0, "{f:?}");
    assert!(run.summary.safety.as_ref().is_none_or(|s| s.hold.is_none()));

    let held = polishing(2.0, |t| {
        common::fixtures::across_forearm(t).replace(
            "[drc]\n",
            "[drc.watchdog]\nunexpected_contact = 5.0\n\n[drc]\n",
        )
    });
    // The plan check sees the same forearm against the fixture, from the
    // start: `delayref run` refuses the plan unless given `--no-check`,
    // and with it the simulator holds on the contact.
    let report = held.check().unwrap();
    let v = report
        .violation(delayref::plan_check::FindingKind::Collision)
        .unwrap_or_else(|| panic!("{report}"));
    assert!(
        matches!(&v.finding, delayref::plan_check::Finding::Collision { link, object, .. } if link == "forearm_link" && object == "fixture"),
        "{report}"
    );
    assert_eq!(v.place.l, 0.0);
    let run = held.run(None).unwrap();
    let safety = run.summary.safety.expect("a watchdog");
    let hold = safety.hold.expect("the watchdog tripped");
    let forearm = held
        .build()
        .unwrap()
        .contact_names()
        .iter()
        .position(|n| n == "forearm_link/fixture")
        .unwrap();
    assert!(
        matches!(hold.trigger, delayref::drc::HoldReason::UnexpectedContact { contact, force } if contact == forearm && force > 5.0),
        "{hold:?}"
    );
    assert!(hold.t < 0.01, "{hold:?}");
    // Held: the path variable stays where it was from the trip on.
    let l = run.recorder.column("l").unwrap();
    assert!(
        l.last().unwrap().abs() < 0.01,
        "the path moved on: l = {}",
        l.last().unwrap()
    );
}

/// The polishing task on the shared UR5 with its vendor meshes (the
/// replay's `vendor_ur5_scenario`: the raster moved to the UR5's front, a
/// 2 cm ball tool), its table a box top, every link in contact.
fn vendor_polishing(duration: f64, edit: impl Fn(String) -> String) -> Scenario {
    let package = common::robot_data().join("share/example-robot-data");
    let ur5 = common::shared().join("robots/ur5_robot.urdf");
    let s = polishing(duration, |text| {
        let text = text
            .replace(
                "urdf = \"../robots/ur5e.urdf\"",
                &format!(
                    "urdf = \"{}\"\npackages = {{ example-robot-data = \"{}\" }}\nrequire_meshes = true",
                    ur5.display(),
                    package.display()
                ),
            )
            .replace(
                "# Table top at z = 0.40 m",
                "[tool]\nshape = { type = \"sphere\", radius = 0.02 }\n\n# Table top at z = 0.40 m",
            )
            .replace("origin = [-0.55, -0.20, 0.40]", "origin = [0.43, 0.05, 0.40]")
            .replace("position = [-0.49, -0.175, 0.38]", "position = [0.49, 0.075, 0.38]");
        assert!(text.contains("position = [0.49, 0.075, 0.38]"));
        edit(text)
    });
    s
}

/// A 2 cm box across the middle of the UR5's forearm mesh at the start
/// pose, its top at least 3 mm into the mesh's hull.
fn with_vendor_fixture(text: String) -> String {
    let options = delayref::model::LoadOptions::default().package(
        "example-robot-data",
        common::robot_data().join("share/example-robot-data"),
    );
    let model = delayref::Model::from_urdf_file_with(
        common::shared().join("robots/ur5_robot.urdf"),
        &options,
    )
    .unwrap();
    let mut data = delayref::Data::new(&model);
    delayref::dynamics::forward_kinematics(&model, &mut data, &HOME).unwrap();
    let mesh = model
        .collisions()
        .iter()
        .find(|c| c.link == "forearm_link")
        .unwrap();
    let delayref::model::Geometry::Mesh {
        path: Some(file),
        scale,
        ..
    } = &mesh.geometry
    else {
        panic!("the forearm's collision is a found mesh");
    };
    let m = delayref::contact::mesh::read_mesh(file, scale).unwrap();
    let frame = model.frame(mesh.frame);
    let world = delayref::dynamics::frame_placement(&model, &data, mesh.frame)
        .unwrap()
        .compose(&frame.placement.inverse().compose(&mesh.placement));
    let points: Vec<_> = m
        .vertices
        .iter()
        .map(|v| world.transform_point(v))
        .collect();
    let mid = points.iter().sum::<nalgebra::Vector3<f64>>() / points.len() as f64;
    let wrist = model.frame_id("wrist_1_link").unwrap();
    let elbow = model.frame_id("forearm_link").unwrap();
    let axis = (delayref::dynamics::frame_placement(&model, &data, wrist)
        .unwrap()
        .translation
        - delayref::dynamics::frame_placement(&model, &data, elbow)
            .unwrap()
            .translation)
        .normalize();
    // The hull's bottom under the middle: at most the segment between
    // the lowest vertex of each half (a tube's vertices are at its ends).
    let lowest = |side: f64| {
        points
            .iter()
            .filter(|p| side * (*p - mid).dot(&axis) > 0.0)
            .min_by(|a, b| a.z.total_cmp(&b.z))
            .copied()
            .unwrap()
    };
    let (a, b) = (lowest(-1.0), lowest(1.0));
    let (sa, sb) = ((a - mid).dot(&axis), (b - mid).dot(&axis));
    let low = a.z + (b.z - a.z) * (0.0 - sa) / (sb - sa);
    common::fixtures::fixture(text, mid.x, mid.y, low + 0.003, axis.y.atan2(axis.x))
}

#[test]
fn the_vendor_ur5s_meshes_meet_nothing_unexpected_polishing_and_its_forearm_meets_a_fixture() {
    let scenario = vendor_polishing(4.0, |t| t);
    let run = scenario.run(None).unwrap();
    assert!(run.summary.unresolved_meshes.is_empty());
    assert!(
        run.summary.unexpected_contacts.is_empty(),
        "{:?}",
        run.summary.unexpected_contacts
    );
    let links = common::other_links(&scenario);
    assert!(
        links.len() >= 6,
        "every link's mesh against the table: {links:?}"
    );
    let steady = run.summary.contacts["table"].steady_normal_force.unwrap();
    assert!((steady - 10.0).abs() < 0.2, "{steady} N");

    let run = vendor_polishing(1.0, with_vendor_fixture)
        .run(None)
        .unwrap();
    let hit = &run.summary.unexpected_contacts;
    assert_eq!(
        hit.keys().collect::<Vec<_>>(),
        ["forearm_link/fixture"],
        "{hit:?}"
    );
    println!(
        "the UR5's forearm mesh on the fixture: {:?}",
        hit["forearm_link/fixture"]
    );
    assert!(hit["forearm_link/fixture"].peak_force > 10.0, "{hit:?}");
}

#[test]
fn links_under_a_plane_table_at_the_start_are_set_aside_and_the_run_is_the_tools() {
    // polish_ur5e as it was, its table the half-space z < 0.40 m, which
    // holds the shoulder and the upper arm from the start. They are on the
    // plane's other side: set aside (listed in summary.json), and the run
    // is the tool-only run's bit for bit. The forearm, above the plane at
    // the start, still meets it.
    let scenario = |links: &str| {
        let mut s = common::bundled("polish_ur5e");
        common::with_half_space_table(&mut s);
        s.set("sim.duration", "3.0").unwrap();
        s.set("robot.contact_links", links).unwrap();
        s
    };
    let all = scenario("\"all\"");
    let cell = all.build().unwrap();
    assert_eq!(
        cell.contacts_under_planes(),
        [
            ["shoulder_link".to_string(), "table".to_string()],
            ["upper_arm_link".to_string(), "table".to_string()]
        ]
    );
    assert!(cell
        .contact_names()
        .iter()
        .any(|n| n == "forearm_link/table"));
    let (all, tool) = (
        all.run(None).unwrap(),
        scenario("\"tool\"").run(None).unwrap(),
    );
    assert_eq!(
        all.summary.under_planes,
        ["shoulder_link/table", "upper_arm_link/table"]
    );
    assert!(tool.summary.under_planes.is_empty());
    assert!(all.summary.unexpected_contacts.is_empty());
    for column in all.recorder.header() {
        assert_eq!(
            all.recorder.column(&column),
            tool.recorder.column(&column),
            "{column}"
        );
    }
}
