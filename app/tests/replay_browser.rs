//! The replay page in a real browser: Debian's Chromium, headless, with
//! software WebGL (SwiftShader), driven by its command line. Each page is
//! opened at `#t=SECONDS`, where it renders that time once and writes the
//! test hook's report into its `hook` element, which `--dump-dom` prints;
//! `--screenshot` takes the picture.
//!
//! Chromium is a hard requirement of this test (`scripts/test.sh` installs
//! Debian's `chromium`; `DELAYREF_CHROMIUM` names another binary): without
//! it the test fails, it does not skip.

use crate::common;

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use delayref::scenario::Scenario;
use delayref_app::replay::{self, ReplayOptions, TEST_HOOK};

fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("DELAYREF_CHROMIUM") {
        return PathBuf::from(p);
    }
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file());
    found.expect(
        "the replay's browser test needs Chromium: install Debian's `chromium` (scripts/test.sh does) or set DELAYREF_CHROMIUM",
    )
}

/// Runs Chromium on `page` at time `t` with `mode` (`--dump-dom` or
/// `--screenshot=…`); returns stdout, after checking that stderr has no
/// JavaScript error.
fn chromium_at(page: &Path, t: f64, mode: &str, profile: &Path) -> String {
    let url = format!("file://{}#t={t}", page.display());
    let out = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--window-size=1280,800",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(mode)
        .arg(&url)
        .output()
        .expect("start chromium");
    assert!(
        out.status.success(),
        "chromium failed on {url}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    for line in stderr.lines() {
        assert!(
            !(line.contains("Uncaught") || (line.contains("CONSOLE") && line.contains("Error"))),
            "JavaScript error on {url}: {line}"
        );
    }
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// The hook's report at time `t`.
fn hook(page: &Path, t: f64, profile: &Path) -> serde_json::Value {
    let dom = chromium_at(page, t, "--dump-dom", profile);
    let open = format!("<pre id=\"{TEST_HOOK}\">");
    let start = dom.find(&open).expect("the hook element") + open.len();
    let end = start + dom[start..].find("</pre>").expect("the hook's end");
    let text = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    assert!(
        !text.is_empty(),
        "the page did not report (a script failed?):\n{dom}"
    );
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("hook {text}: {e}"))
}

/// The screenshot at time `t`, as RGB triples.
fn screenshot(page: &Path, t: f64, profile: &Path) -> Vec<[u8; 3]> {
    let png = profile.with_extension(format!("{t}.png"));
    chromium_at(page, t, &format!("--screenshot={}", png.display()), profile);
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    buf[..info.buffer_size()]
        .chunks(channels)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// Checks what every page must show, returns the robot's box.
fn check_report(report: &serde_json::Value, what: &str) -> [f64; 4] {
    assert_eq!(
        report["errors"],
        serde_json::json!([]),
        "{what}: JavaScript errors"
    );
    let b = &report["box"];
    let (w, h) = (
        b["canvas"][0].as_f64().unwrap(),
        b["canvas"][1].as_f64().unwrap(),
    );
    let bx = ["x0", "y0", "x1", "y1"].map(|k| b[k].as_f64().unwrap());
    assert!(
        bx[2] - bx[0] > 20.0 && bx[3] - bx[1] > 20.0,
        "{what}: robot box {bx:?} is empty"
    );
    assert!(
        bx[0] >= 0.0 && bx[1] >= 0.0 && bx[2] <= w && bx[3] <= h,
        "{what}: robot box {bx:?} leaves the {w}×{h} canvas"
    );
    bx
}

/// A bundled scenario run into a folder, with its replay.
fn replay_of(name: &str) -> PathBuf {
    let dir = common::scratch(name);
    let path = common::root().join(format!("scenarios/{name}.toml"));
    Scenario::load(&path).unwrap().run(Some(&dir)).unwrap();
    let page = dir.join("replay.html");
    let info = replay::write(&[&dir], &page, &ReplayOptions::default()).unwrap();
    assert!(info.warnings.is_empty(), "{:?}", info.warnings);
    page
}

#[test]
fn the_polishing_and_peg_replays_draw_the_robot_and_follow_the_scrubber() {
    for (name, times) in [
        ("polish_ur5e", [1.0, 6.0]),
        ("peg_insert_panda", [0.5, 4.0]),
        // The analytic bore, drawn as its revolved profile.
        ("peg_tight_panda", [1.0, 6.0]),
    ] {
        let page = replay_of(name);
        let size = std::fs::metadata(&page).unwrap().len();
        assert!(size < 3_000_000, "{name}: replay.html is {size} bytes");
        let profile = page.with_file_name("profile");
        let mut boxes = Vec::new();
        let mut shots = Vec::new();
        for t in times {
            let report = hook(&page, t, &profile);
            assert!((report["time"].as_f64().unwrap() - t).abs() < 1e-9);
            boxes.push(check_report(&report, &format!("{name} at {t} s")));
            let shot = screenshot(&page, t, &profile);
            let colours: HashSet<[u8; 3]> = shot.iter().copied().collect();
            assert!(
                colours.len() >= 50,
                "{name} at {t} s: {} colours",
                colours.len()
            );
            shots.push(shot);
        }
        let moved = boxes[0]
            .iter()
            .zip(&boxes[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            moved > 2.0,
            "{name}: the robot's box did not move ({boxes:?})"
        );
        let changed = shots[0]
            .iter()
            .zip(&shots[1])
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed > 500, "{name}: only {changed} pixels changed");
    }
}

/// The paper's rig with a fixed shell 0.2 m above its cart whose collision
/// is the mesh `shell.stl` (written only if `stl` is given), run for 4 s.
fn rig_with_mesh(name: &str, stl: Option<&[u8]>) -> PathBuf {
    let dir = common::scratch(name);
    let urdf = r#"<?xml version="1.0"?>
<robot name="mesh_rig">
  <link name="rail"/>
  <link name="cart">
    <inertial><mass value="19"/><inertia ixx="0.13" ixy="0" ixz="0" iyy="0.13" iyz="0" izz="0.13"/></inertial>
    <collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision>
  </link>
  <link name="shell">
    <collision><geometry><mesh filename="shell.stl" scale="1 1 1"/></geometry></collision>
  </link>
  <link name="tool">
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="rail"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="10000" velocity="10"/>
    <dynamics damping="20"/>
  </joint>
  <joint name="shell_mount" type="fixed"><parent link="cart"/><child link="shell"/><origin xyz="0 0 0.2"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="cart"/><child link="tool"/></joint>
</robot>
"#;
    std::fs::write(dir.join("mesh_rig.urdf"), urdf).unwrap();
    if let Some(bytes) = stl {
        std::fs::write(dir.join("shell.stl"), bytes).unwrap();
    }
    let text = std::fs::read_to_string(common::root().join("scenarios/paper_sdof.toml"))
        .unwrap()
        .replace("../robots/paper_sdof.urdf", "mesh_rig.urdf");
    let scenario_file = dir.join("rig.toml");
    std::fs::write(&scenario_file, text).unwrap();
    let mut s = Scenario::load(&scenario_file).unwrap();
    s.set("sim.duration", "4.0").unwrap();
    let run = dir.join("run");
    s.run(Some(&run)).unwrap();
    let page = run.join("replay.html");
    replay::write(&[&run], &page, &ReplayOptions::default()).unwrap();
    page
}

/// A binary STL of a tetrahedron, 0.1 m, written byte by byte (80-byte
/// header, triangle count, then normal and three vertices per triangle).
fn tetrahedron_stl() -> Vec<u8> {
    let v = [
        [0.0f32, 0.0, 0.0],
        [0.1, 0.0, 0.0],
        [0.0, 0.1, 0.0],
        [0.0, 0.0, 0.1],
    ];
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let mut out = vec![0u8; 80];
    out.extend((faces.len() as u32).to_le_bytes());
    for f in faces {
        out.extend([0.0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for i in f {
            out.extend(v[i].iter().flat_map(|x| x.to_le_bytes()));
        }
        out.extend([0u8; 2]);
    }
    out
}

#[test]
fn a_missing_mesh_is_a_skeleton_with_one_collapsed_line_and_an_stl_mesh_is_drawn() {
    let missing = rig_with_mesh("missing", None);
    let profile = missing.with_file_name("profile");
    let report = hook(&missing, 3.5, &profile);
    check_report(&report, "missing mesh");
    // The skeleton's one bone: the cart's joint to the shell's frame.
    assert_eq!(
        (report["placeholders"].as_u64(), report["bones"].as_u64()),
        (Some(0), Some(1))
    );
    assert_eq!(report["meshes"], 0);
    let warnings = report["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 1);
    let warning = warnings[0].as_str().unwrap();
    assert!(
        warning.starts_with("link 'shell': collision mesh 'shell.stl' not found (searched file: ")
            && warning.contains("shell.stl"),
        "{warning}"
    );
    // One line over the scene, collapsed; the details inside it.
    let dom = chromium_at(&missing, 3.5, "--dump-dom", &profile);
    assert!(
        dom.contains("<details id=\"warnings\" style=\"display: block;\"><summary>1 mesh not found</summary><ul><li>"),
        "the page does not show the collapsed line:\n{}",
        &dom[dom.find("<details").unwrap_or(0)..][..300.min(dom.len())]
    );
    assert!(
        !dom.contains("<details id=\"warnings\" open"),
        "the details start collapsed"
    );
    let skeleton = screenshot(&missing, 3.5, &profile);

    let present = rig_with_mesh("present", Some(&tetrahedron_stl()));
    let profile = present.with_file_name("profile");
    let report = hook(&present, 3.5, &profile);
    check_report(&report, "STL mesh");
    assert_eq!(report["meshes"], 1);
    assert_eq!(report["meshTriangles"], 4);
    assert_eq!(
        (report["placeholders"].as_u64(), report["bones"].as_u64()),
        (Some(0), Some(0))
    );
    assert_eq!(report["warnings"], serde_json::json!([]));
    let drawn = screenshot(&present, 3.5, &profile);
    let changed = skeleton.iter().zip(&drawn).filter(|(a, b)| a != b).count();
    assert!(
        changed > 200,
        "the mesh draws like the skeleton ({changed} pixels differ)"
    );
}

#[test]
fn a_mesh_workpiece_is_drawn_with_its_triangles() {
    // The paper's rig with its wall as a closed mesh: a tetrahedron 0.1 m
    // across, its face x = 0 towards the cart, at the wall's place.
    let dir = common::scratch("workpiece");
    std::fs::write(dir.join("part.stl"), tetrahedron_stl()).unwrap();
    let text = std::fs::read_to_string(common::root().join("scenarios/paper_sdof.toml"))
        .unwrap()
        .replace(
            "../robots/paper_sdof.urdf",
            &common::root()
                .join("robots/paper_sdof.urdf")
                .display()
                .to_string(),
        )
        .replace(
            "shape = { type = \"plane\", normal = [-1.0, 0.0, 0.0] }",
            "shape = { type = \"mesh\", file = \"part.stl\" }",
        );
    let file = dir.join("rig.toml");
    std::fs::write(&file, text).unwrap();
    let mut s = Scenario::load(&file).unwrap();
    s.set("sim.duration", "4.0").unwrap();
    let run = dir.join("run");
    s.run(Some(&run)).unwrap();
    let page = run.join("replay.html");
    replay::write(&[&run], &page, &ReplayOptions::default()).unwrap();
    let report = hook(&page, 3.5, &page.with_file_name("profile"));
    check_report(&report, "mesh workpiece");
    assert_eq!(report["environmentMeshes"], 1);
    assert_eq!(report["meshTriangles"], 4);
}

use crate::common::meshes;

#[test]
fn a_ros_packages_collada_visual_is_drawn_with_its_triangles() {
    // The generated package's cart: its link draws its Collada visual (a
    // 12-triangle box) instead of its STL collision box, and the tool its
    // collision icosphere (1280 triangles; it has no visual).
    let tree = meshes::package_tree("replay");
    let text = std::fs::read_to_string(common::root().join("scenarios/paper_sdof.toml"))
        .unwrap()
        .replace(
            "urdf = \"../robots/paper_sdof.urdf\"",
            &format!(
                "urdf = \"cart.urdf\"\npackages = {{ {} = \"ws/src/cart_description_folder\" }}",
                meshes::PACKAGE
            ),
        );
    let file = tree.root.join("cart.toml");
    std::fs::write(&file, text).unwrap();
    let mut s = Scenario::load(&file).unwrap();
    s.set("sim.duration", "4.0").unwrap();
    let run = tree.root.join("run");
    s.run(Some(&run)).unwrap();
    let page = run.join("replay.html");
    replay::write(&[&run], &page, &ReplayOptions::default()).unwrap();
    let profile = tree.root.join("profile");
    let report = hook(&page, 3.5, &profile);
    check_report(&report, "Collada visual");
    assert_eq!(report["warnings"], serde_json::json!([]));
    assert_eq!(
        (report["meshes"].as_u64(), report["meshTriangles"].as_u64()),
        (Some(2), Some(12 + 1280))
    );
    assert_eq!(
        (report["placeholders"].as_u64(), report["bones"].as_u64()),
        (Some(0), Some(0))
    );
}

/// `polish_ur5e.toml` on the shared UR5 (a UR5, not the bundled UR5e: its
/// base is turned, so the raster moves to its front) with a 2 cm ball
/// tool and the vendor package named in `[robot] packages`.
pub fn vendor_ur5_scenario(dir: &Path, prefix: &Path) -> PathBuf {
    let text = std::fs::read_to_string(common::root().join("scenarios/polish_ur5e.toml")).unwrap();
    let ur5 = common::shared().join("robots/ur5_robot.urdf");
    let package = prefix.join("share/example-robot-data");
    let edited = text
        .replace(
            "urdf = \"../robots/ur5e.urdf\"",
            &format!(
                "urdf = \"{}\"\npackages = {{ example-robot-data = \"{}\" }}",
                ur5.display(),
                package.display()
            ),
        )
        .replace(
            "# Table top at z = 0.40 m",
            "[tool]\nshape = { type = \"sphere\", radius = 0.02 }\n\n# Table top at z = 0.40 m",
        )
        .replace(
            "origin = [-0.55, -0.20, 0.40]",
            "origin = [0.43, 0.05, 0.40]",
        );
    assert!(
        edited.contains("[0.43, 0.05, 0.40]"),
        "polish_ur5e.toml changed"
    );
    let file = dir.join("polish_ur5_vendor.toml");
    std::fs::write(&file, edited).unwrap();
    file
}

#[test]
fn the_ur5s_vendor_collada_visuals_are_drawn_with_coals_triangle_counts() {
    let prefix = common::robot_data();
    let dir = common::scratch("vendor_ur5");
    let mut s = Scenario::load(vendor_ur5_scenario(&dir, &prefix)).unwrap();
    s.set("sim.duration", "3.0").unwrap();
    let run = dir.join("run");
    let out = s.run(Some(&run)).unwrap();
    assert!(out.summary.unresolved_meshes.is_empty());
    let page = run.join("replay.html");
    replay::write(&[&run], &page, &ReplayOptions::default()).unwrap();
    let report = hook(&page, 2.0, &dir.join("profile"));
    check_report(&report, "vendor UR5");
    // The page draws every triangle of the seven visuals as the library
    // reads them.
    let model = delayref::Model::from_urdf_file_with(
        common::shared().join("robots/ur5_robot.urdf"),
        &delayref::model::LoadOptions::default().package(
            "example-robot-data",
            prefix.join("share/example-robot-data"),
        ),
    )
    .unwrap();
    let read: usize = model
        .visuals()
        .iter()
        .map(|v| match &v.geometry {
            delayref::model::Geometry::Mesh {
                path: Some(p),
                scale,
                ..
            } => delayref::contact::mesh::read_mesh(p, scale)
                .unwrap()
                .triangles
                .len(),
            g => panic!("a UR5 visual that is not a found mesh: {g:?}"),
        })
        .sum();
    assert_eq!(
        (report["meshes"].as_u64(), report["meshTriangles"].as_u64()),
        (Some(7), Some(read as u64))
    );
    // Each Collada visual is the vendor's model of its link, as its STL
    // collision mesh is: their surface areas agree within 1 % (they do to
    // 0.4 %). A file of several meshes merged wrongly (mesh-loader's own
    // merge) left the upper arm and the forearm at 60 %.
    let area = |g: &delayref::model::Geometry| match g {
        delayref::model::Geometry::Mesh {
            path: Some(p),
            scale,
            ..
        } => {
            let m = delayref::contact::mesh::read_mesh(p, scale).unwrap();
            m.triangles
                .iter()
                .map(|t| {
                    let v = t.map(|i| m.vertices[i as usize]);
                    0.5 * (v[1] - v[0]).cross(&(v[2] - v[0])).norm()
                })
                .sum::<f64>()
        }
        g => panic!("not a found mesh: {g:?}"),
    };
    for v in model.visuals() {
        let c = model
            .collisions()
            .iter()
            .find(|c| c.link == v.link)
            .unwrap();
        let (a, b) = (area(&v.geometry), area(&c.geometry));
        assert!(
            (a / b - 1.0).abs() < 0.01,
            "{}: visual {a} m², collision {b} m²",
            v.link
        );
    }
    // Pinocchio's geometry model of the same URDF and package
    // (python/tests/data/packages_pinocchio.json): its visuals' triangles
    // as coal reads them through assimp, which also joins vertices within
    // its own tolerance and so drops a few slivers more (4 of 95 672 on
    // this arm, slivers with an edge under a micrometre).
    let reference =
        common::load_json(&common::root().join("python/tests/data/packages_pinocchio.json"));
    let visuals = reference["robots"]["ur5"]["visual"].as_array().unwrap();
    let coal: usize = visuals
        .iter()
        .map(|v| v["triangles"].as_u64().unwrap() as usize)
        .sum();
    assert_eq!(visuals.len(), 7);
    assert!(
        read >= coal && read - coal <= coal / 10_000,
        "{read} triangles read, coal {coal}"
    );
    assert_eq!(report["warnings"], serde_json::json!([]));
    assert_eq!(
        (report["placeholders"].as_u64(), report["bones"].as_u64()),
        (Some(0), Some(0))
    );
}
