//! Robots from ROS description packages (issue 37): `package://` meshes
//! resolved through each of the three mechanisms, the meshes as contact
//! shapes against the same shapes as primitives, and bad meshes refused by
//! name. The package tree is generated here (`common/meshes.rs`).

use crate::common::meshes;

use std::path::{Path, PathBuf};

use delayref::contact::mesh::{read_mesh, ColladaLimit, IndexedMesh, MeshError};
use delayref::contact::{
    ContactError, ContactModel, EnvObject, EnvShape, RobotMeshFault, RobotShapes,
};
use delayref::model::package::{PackageSource, SearchedPlace};
use delayref::model::{
    Geometry, GeometryRole, LoadOptions, LoadWarning, Model, ModelError, PackageSearch,
};
use delayref::spatial::Se3;
use delayref::Data;
use meshes::{box_mesh, icosphere, package_tree, PackageTree, CART_HALF, PACKAGE, TOOL_RADIUS};
use nalgebra::{DVector, Matrix3, Vector3};

/// The three mechanisms, each alone (nothing from the environment).
fn mechanisms(tree: &PackageTree) -> [(PackageSource, PackageSearch); 3] {
    [
        (
            PackageSource::Named,
            PackageSearch::none().package(PACKAGE, &tree.package),
        ),
        (
            PackageSource::RosPackagePath,
            PackageSearch {
                ros_package_path: vec![tree.root.join("nothing_here"), tree.workspace.clone()],
                ..PackageSearch::none()
            },
        ),
        (
            PackageSource::AmentPrefixPath,
            PackageSearch {
                ament_prefix_path: vec![tree.root.join("other_prefix"), tree.prefix.clone()],
                ..PackageSearch::none()
            },
        ),
    ]
}

fn load(urdf: &Path, packages: PackageSearch) -> Model {
    let options = LoadOptions {
        packages,
        require_meshes: true,
        ..LoadOptions::default()
    };
    Model::from_urdf_file_with(urdf, &options).unwrap()
}

/// The files a model's meshes resolved to, collision then visual.
fn mesh_files(model: &Model) -> Vec<(GeometryRole, PathBuf)> {
    model
        .geometries()
        .filter_map(|(role, o)| match &o.geometry {
            Geometry::Mesh { path, .. } => Some((role, path.clone().expect("resolved"))),
            _ => None,
        })
        .collect()
}

#[test]
fn a_package_uri_resolves_through_each_of_the_three_mechanisms() {
    let tree = package_tree("three");
    let share = tree.prefix.join("share").join(PACKAGE);
    for (via, search) in mechanisms(&tree) {
        let model = load(&tree.urdf, search);
        assert!(model.warnings().is_empty(), "{via}: {:?}", model.warnings());
        let dir = if via == PackageSource::AmentPrefixPath {
            &share
        } else {
            &tree.package
        };
        let expect = [
            (GeometryRole::Collision, "cart.stl"),
            (GeometryRole::Collision, "tool.obj"),
            (GeometryRole::Visual, "cart.dae"),
        ]
        .map(|(r, f)| (r, dir.join("meshes").join(f)));
        assert_eq!(mesh_files(&model), expect, "{via}");
    }
    // Pinocchio's package_dirs: folders that hold packages by their name.
    let parent = tree.root.join("dirs");
    std::fs::create_dir_all(&parent).unwrap();
    std::os::unix::fs::symlink(&tree.package, parent.join(PACKAGE)).unwrap();
    let search = PackageSearch {
        package_dirs: vec![parent.clone()],
        ..PackageSearch::none()
    };
    let model = load(&tree.urdf, search);
    assert_eq!(
        mesh_files(&model)[0].1,
        parent.join(PACKAGE).join("meshes/cart.stl")
    );
}

#[test]
fn the_first_mechanism_that_has_the_file_wins_in_rosʼs_order() {
    let tree = package_tree("order");
    let [named, ros, ament] = mechanisms(&tree).map(|(_, s)| s);
    let all = PackageSearch {
        named: named.named.clone(),
        ros_package_path: ros.ros_package_path.clone(),
        ament_prefix_path: ament.ament_prefix_path.clone(),
        ..PackageSearch::none()
    };
    let first = |search: &PackageSearch| mesh_files(&load(&tree.urdf, search.clone()))[0].1.clone();
    assert!(first(&all).starts_with(&tree.package));
    // Without the named package, ROS_PACKAGE_PATH's (the same folder) wins
    // over AMENT_PREFIX_PATH's copy.
    let no_named = PackageSearch {
        named: Vec::new(),
        ..all.clone()
    };
    assert!(first(&no_named).starts_with(&tree.package));
    let ament_only = PackageSearch {
        ros_package_path: Vec::new(),
        ..no_named
    };
    assert!(first(&ament_only).starts_with(&tree.prefix));
}

#[test]
fn an_unresolved_package_warns_naming_every_place_searched_and_strict_refuses_it() {
    let tree = package_tree("unresolved");
    let search = PackageSearch {
        named: vec![("some_other_package".into(), tree.package.clone())],
        package_dirs: vec![tree.root.join("dirs")],
        ros_package_path: vec![tree.root.join("empty_ws")],
        ament_prefix_path: vec![tree.root.join("empty_prefix")],
    };
    let text = meshes::cart_urdf().replace(PACKAGE, "missing_description");
    let options = LoadOptions {
        packages: search,
        ..LoadOptions::default()
    };
    let model = Model::from_urdf_str_with(&text, &options).unwrap();
    let warnings: Vec<_> = model.unresolved_meshes().collect();
    assert_eq!(warnings.len(), 3, "{warnings:?}");
    let LoadWarning::MissingMesh {
        link,
        role,
        searched,
        ..
    } = warnings[0]
    else {
        panic!("{:?}", warnings[0]);
    };
    assert_eq!((link.as_str(), *role), ("cart", GeometryRole::Collision));
    // The named package is another's: not a candidate.
    assert_eq!(
        searched,
        &[
            SearchedPlace {
                via: PackageSource::PackageDir,
                path: tree.root.join("dirs/missing_description/meshes/cart.stl"),
            },
            SearchedPlace {
                via: PackageSource::RosPackagePath,
                path: tree.root.join("empty_ws"),
            },
            SearchedPlace {
                via: PackageSource::AmentPrefixPath,
                path: tree
                    .root
                    .join("empty_prefix/share/missing_description/meshes/cart.stl"),
            },
        ]
    );
    let shown = warnings[0].to_string();
    for part in [
        "package directory: ",
        "ROS_PACKAGE_PATH: ",
        "AMENT_PREFIX_PATH: ",
        "cart.stl",
    ] {
        assert!(shown.contains(part), "{part}: {shown}");
    }
    let strict = LoadOptions {
        require_meshes: true,
        ..options
    };
    let e = Model::from_urdf_str_with(&text, &strict).unwrap_err();
    assert!(
        matches!(&e, ModelError::MissingMesh { link, searched, .. } if link == "cart" && searched.len() == 3),
        "{e:?}"
    );
    let nothing = LoadOptions {
        packages: PackageSearch::none(),
        require_meshes: true,
        ..LoadOptions::default()
    };
    let e = Model::from_urdf_str_with(&text, &nothing).unwrap_err();
    assert!(
        e.to_string()
            .contains("ROS_PACKAGE_PATH and AMENT_PREFIX_PATH are unset"),
        "{e}"
    );
}

/// The robot from the package, or its primitives (the paper's URDF).
fn models(tree: &PackageTree) -> (Model, Model) {
    let meshes = load(&tree.urdf, mechanisms(tree)[0].1.clone());
    let primitives = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    (meshes, primitives)
}

/// The states of every contact of `model`'s links against `object`, at
/// cart position `x`: (name, depth, normal).
fn press(model: &Model, object: &EnvObject, x: f64) -> Vec<(String, f64, Vector3<f64>)> {
    let tool = model.frame_id("tool").unwrap();
    let mut cm =
        ContactModel::new(model, RobotShapes::AllLinks(tool), vec![object.clone()]).unwrap();
    let mut data = Data::new(model);
    let mut tau = DVector::zeros(1);
    cm.evaluate(model, &mut data, 0.0, &[x], &[0.0], &mut tau)
        .unwrap();
    let names = cm.names();
    names
        .iter()
        .zip(cm.states())
        .map(|(n, s)| (n.to_string(), s.depth, s.normal))
        .collect()
}

fn slab(at: Vector3<f64>) -> EnvObject {
    let shape = EnvShape::Box {
        half_extents: Vector3::new(0.05, 0.3, 0.3),
    };
    EnvObject::new("slab", shape, Se3::new(Matrix3::identity(), at), 1000.0)
}

/// The largest distance from a facet's plane to the sphere's surface.
fn facet_error(mesh: &IndexedMesh, r: f64) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| mesh.vertices[i as usize]);
            let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
            r - n.dot(&p[0]).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_packages_collision_meshes_touch_as_their_primitives_within_the_facet_error() {
    let tree = package_tree("contacts");
    let (meshes, primitives) = models(&tree);
    let facet = facet_error(&icosphere(TOOL_RADIUS, 3), TOOL_RADIUS);
    // Vertices are read in single precision (as STL stores them).
    let rounding = 4.0 * CART_HALF * f64::from(f32::EPSILON);
    // A slab 5 mm behind the cart's back face (the box spans x from −0.7
    // to −0.5 m, behind the tool): the cart's box touches it as the cart
    // backs up, the tool does not. The box's hull is the box: depths agree
    // to the rounding.
    let object = slab(Vector3::new(-0.755, 0.0, 0.0));
    for x in [-0.008, -0.012, -0.02] {
        let m = press(&meshes, &object, x);
        let p = press(&primitives, &object, x);
        assert_eq!(m.len(), p.len());
        for ((name, dm, nm), (pname, dp, np)) in m.iter().zip(&p) {
            assert_eq!(name, pname);
            assert!(
                (nm - np).norm() < 1e-6 || *dp <= 0.0,
                "{name} at {x}: {nm:?} vs {np:?}"
            );
            let tol = if name.starts_with("cart/") {
                rounding
            } else {
                facet + rounding
            };
            assert!(
                (dm - dp).abs() <= tol,
                "{name} at x {x}: depth {dm} (mesh) vs {dp} (primitive), tolerance {tol}"
            );
        }
        let cart = m.iter().find(|c| c.0.starts_with("cart/")).unwrap();
        assert!(cart.1 > 0.0, "the cart's box touches at {x}");
    }
    // The tool's shape alone on a ball below it, 2 mm deep: its hull lies
    // inside the sphere by at most the facet error.
    let plate = EnvObject::new(
        "plate",
        EnvShape::Sphere { radius: 0.05 },
        Se3::new(Matrix3::identity(), Vector3::new(0.0, 0.0, -0.058)),
        1000.0,
    );
    let tool = |m: &Model| {
        let f = m.frame_id("tool").unwrap();
        let mut cm = ContactModel::new(m, RobotShapes::Tool(f), vec![plate.clone()]).unwrap();
        let mut data = Data::new(m);
        let mut tau = DVector::zeros(1);
        cm.evaluate(m, &mut data, 0.0, &[0.0], &[0.0], &mut tau)
            .unwrap();
        cm.states()[0].depth
    };
    let (dm, dp) = (tool(&meshes), tool(&primitives));
    assert!(
        dp > 0.0 && dm <= dp + rounding && dp - dm <= facet + rounding,
        "{dm} vs {dp} (facet {facet})"
    );
}

#[test]
fn a_collada_mesh_is_read_with_its_unit_or_its_node_transform_and_refused_with_both() {
    let dir = package_tree("collada").root;
    let cube = box_mesh(Vector3::repeat(CART_HALF));
    let bounds = |offset: Vector3<f64>, meter: f64| {
        let file = dir.join(format!("cube_{meter}_{}.dae", offset.z));
        meshes::write_dae(&file, &cube, offset, meter);
        read_mesh(&file, &Vector3::repeat(1.0)).map(|m| {
            assert_eq!((m.triangles.len(), m.open_edges()), (12, 0));
            m.bounds()
        })
    };
    let up = Vector3::new(0.0, 0.0, 0.05);
    let half = Vector3::repeat(CART_HALF);
    // In mm, not moved; in metres, moved 5 cm up by its node.
    for (offset, meter) in [(Vector3::zeros(), 0.001), (up, 1.0)] {
        let (lo, hi) = bounds(offset, meter).unwrap();
        assert!(
            (lo - (offset - half)).norm() < 1e-6 && (hi - (offset + half)).norm() < 1e-6,
            "unit {meter}: {lo:?} {hi:?}"
        );
    }
    // In mm and moved: the reader would leave the move in mm (50 m).
    let e = bounds(up, 0.001).unwrap_err();
    assert!(
        matches!(e, MeshError::Collada { limit: ColladaLimit::TranslationWithUnit { meter }, .. } if meter == 0.001),
        "{e:?}"
    );
}

#[test]
fn a_file_of_several_meshes_keeps_each_meshs_triangles_on_its_own_vertices() {
    // Two closed bodies in one Collada file: a box (its last triangle does
    // not end on its last vertex) and an icosphere 0.3 m away. Merged
    // wrongly, triangles of the second would index the first's vertices.
    let file = package_tree("parts").root.join("two.dae");
    let (cube, ball) = (box_mesh(Vector3::repeat(0.05)), icosphere(0.05, 1));
    let far = Vector3::new(0.3, 0.0, 0.0);
    meshes::write_dae_parts(&file, &[(&cube, Vector3::zeros()), (&ball, far)], 1.0);
    let m = read_mesh(&file, &Vector3::repeat(1.0)).unwrap();
    assert_eq!(m.triangles.len(), 12 + 80);
    assert_eq!(m.open_edges(), 0, "each body stays closed");
    // Every triangle has its three corners on one body: all on the box's
    // corners, or all on the ball's surface.
    let on_box = |v: &Vector3<f64>| v.iter().all(|x| (x.abs() - 0.05).abs() < 1e-6);
    let on_ball = |v: &Vector3<f64>| ((v - far).norm() - 0.05).abs() < 1e-6;
    for t in &m.triangles {
        let v = t.map(|i| m.vertices[i as usize]);
        assert!(
            v.iter().all(on_box) || v.iter().all(on_ball),
            "a triangle across bodies: {v:?}"
        );
    }
}

/// The cart's model with its tool's mesh replaced by `bytes` (as `file`).
fn with_tool_file(name: &str, file: &str, bytes: &[u8]) -> Result<ContactModel, ContactError> {
    let tree = package_tree(name);
    std::fs::write(tree.package.join("meshes").join(file), bytes).unwrap();
    let text = std::fs::read_to_string(&tree.urdf)
        .unwrap()
        .replace("meshes/tool.obj", &format!("meshes/{file}"));
    std::fs::write(&tree.urdf, text).unwrap();
    let model = load(&tree.urdf, mechanisms(&tree)[0].1.clone());
    let tool = model.frame_id("tool").unwrap();
    let object = slab(Vector3::new(0.5, 0.0, 0.0));
    ContactModel::new(&model, RobotShapes::Tool(tool), vec![object])
}

#[test]
fn empty_corrupt_and_triangleless_meshes_are_refused_naming_the_link_and_file() {
    // A well-formed Collada file whose one geometry has vertices and no
    // triangle.
    let scratch = package_tree("scratch").root.join("no_triangles.dae");
    let vertices = box_mesh(Vector3::repeat(0.01)).vertices;
    meshes::write_dae(
        &scratch,
        &IndexedMesh {
            vertices,
            triangles: Vec::new(),
        },
        Vector3::zeros(),
        1.0,
    );
    let no_triangles = std::fs::read(&scratch).unwrap();
    // (file, its bytes, the error expected)
    type Case<'a> = (&'a str, &'a [u8], fn(&MeshError) -> bool);
    let cases: [Case; 5] = [
        ("empty.stl", b"", |e| {
            matches!(e, MeshError::Invalid { reason, .. } if reason.contains("empty"))
        }),
        ("corrupt.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 zero 0\n", |e| {
            matches!(e, MeshError::Invalid { .. })
        }),
        ("corrupt.dae", b"<COLLADA><library_geometries><geometry", |e| {
            matches!(e, MeshError::Invalid { .. })
        }),
        (
            "no_geometry.dae",
            br#"<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1"><asset/><library_geometries/></COLLADA>"#,
            |e| matches!(e, MeshError::Invalid { reason, .. } if reason.contains("geometry")),
        ),
        ("no_triangles.dae", &no_triangles, |e| matches!(e, MeshError::Empty(_))),
    ];
    for (i, (file, bytes, expect)) in cases.into_iter().enumerate() {
        let e = with_tool_file(&format!("bad{i}"), file, bytes).unwrap_err();
        let ContactError::RobotMesh {
            link,
            fault: RobotMeshFault::Read(m),
        } = &e
        else {
            panic!("{file}: {e:?}");
        };
        assert_eq!(link, "tool");
        assert!(expect(m), "{file}: {m:?}");
        assert!(e.to_string().contains(file), "{file}: {e}");
    }
    // A mesh whose vertices span no volume has no hull.
    let flat = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let e = with_tool_file("flat", "flat.obj", flat.as_bytes()).unwrap_err();
    assert!(
        matches!(&e, ContactError::RobotMesh { fault: RobotMeshFault::Flat(p), .. } if p.ends_with("flat.obj")),
        "{e:?}"
    );
}

#[test]
fn a_tool_mesh_that_was_not_found_is_refused_when_contacts_are_built() {
    let tree = package_tree("no_tool");
    let options = LoadOptions {
        packages: PackageSearch::none(),
        ..LoadOptions::default()
    };
    let model = Model::from_urdf_file_with(&tree.urdf, &options).unwrap();
    let tool = model.frame_id("tool").unwrap();
    let e = ContactModel::new(
        &model,
        RobotShapes::Tool(tool),
        vec![slab(Vector3::zeros())],
    )
    .unwrap_err();
    assert!(
        matches!(&e, ContactError::RobotMesh { link, fault: RobotMeshFault::NotFound(f) } if link == "tool" && f.ends_with("tool.obj")),
        "{e:?}"
    );
}

/// The paper's scenario on the package's cart, written beside its URDF,
/// with `[robot]`'s extra lines.
fn cart_scenario(tree: &PackageTree, robot_lines: &str) -> delayref::scenario::Scenario {
    let paper = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_sdof.toml"),
    )
    .unwrap();
    let text = paper.replace(
        "urdf = \"../robots/paper_sdof.urdf\"",
        &format!("urdf = \"cart.urdf\"\n{robot_lines}"),
    );
    assert_ne!(text, paper);
    let file = tree.root.join("cart.toml");
    std::fs::write(&file, &text).unwrap();
    delayref::scenario::Scenario::load(&file).unwrap()
}

#[test]
fn a_scenario_finds_its_packages_relative_to_itself_and_its_mesh_tool_presses_as_the_sphere() {
    let tree = package_tree("scenario");
    let line = format!("packages = {{ {PACKAGE} = \"ws/src/cart_description_folder\" }}");
    let summary = cart_scenario(&tree, &line).run(None).unwrap().summary;
    assert!(
        summary.unresolved_meshes.is_empty(),
        "{:?}",
        summary.unresolved_meshes
    );
    // The paper's run with its primitive sphere: the icosphere's hull
    // stands back from the sphere by at most the facet error, which on the
    // 10 N/m surface moves the force by at most 10 N/m times it.
    let paper = delayref::scenario::Scenario::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_sdof.toml"),
    )
    .unwrap();
    let primitive = paper.run(None).unwrap().summary;
    let bound = 10.0 * facet_error(&icosphere(TOOL_RADIUS, 3), TOOL_RADIUS);
    let (m, p) = (&summary.contacts["surface"], &primitive.contacts["surface"]);
    let (ms, ps) = (
        m.steady_normal_force.unwrap(),
        p.steady_normal_force.unwrap(),
    );
    assert!(
        (ms - ps).abs() <= bound,
        "steady: {ms} N (mesh) vs {ps} N (sphere), bound {bound}"
    );
    // The peak comes after the cart's dynamics, which carry the offset
    // on: within 0.1 % (3 mN of 3 N).
    let (mp, pp) = (m.max_normal_force, p.max_normal_force);
    assert!(
        (mp - pp).abs() <= 1e-3 * pp,
        "peak: {mp} N (mesh) vs {pp} N (sphere)"
    );
    // Without the package the tool has no shape: refused naming the field's
    // file and the mesh.
    let e = cart_scenario(&tree, "")
        .build()
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tool") && e.contains("tool.obj"), "{e}");
    // A missing visual (drawing only) is reported in the summary, naming
    // what was searched; with require_meshes it is an error.
    std::fs::remove_file(tree.package.join("meshes/cart.dae")).unwrap();
    let summary = cart_scenario(&tree, &line).run(None).unwrap().summary;
    let missing = &summary.unresolved_meshes;
    assert_eq!(missing.len(), 1, "{missing:?}");
    assert_eq!(
        (missing[0].link.as_str(), missing[0].role.as_str()),
        ("cart", "visual")
    );
    assert!(
        missing[0].searched[0].starts_with("named package: ")
            && missing[0].searched[0].ends_with("meshes/cart.dae"),
        "{missing:?}"
    );
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(
        json["unresolved_meshes"][0]["filename"],
        format!("package://{PACKAGE}/meshes/cart.dae")
    );
    let strict = cart_scenario(&tree, &format!("{line}\nrequire_meshes = true")).build();
    let e = strict.map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("robot.urdf") && e.contains("cart.dae"), "{e}");
}
