//! Workpieces from meshes (`[[environment]]` `shape = { type = "mesh" }`,
//! `delayref::contact::mesh`): a sphere on a mesh equals a sphere on the
//! same primitive, exactly on a flat face and within the facet error on a
//! tessellated sphere; missing, empty and open meshes are refused by name;
//! and the polishing task on a mesh table settles as on the plane.

use crate::common;

use std::path::{Path, PathBuf};

use crate::common::meshes;
use meshes::{box_mesh, icosphere, write_obj, write_stl};

use delayref::contact::mesh::{read_mesh, IndexedMesh};
use delayref::contact::{ContactModel, EnvObject, EnvShape, RobotShapes};
use delayref::spatial::Se3;
use delayref::{Data, Model};
use nalgebra::{DVector, Matrix3, Vector3};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("delayref-mesh-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The paper rig's 1 cm tool sphere on the cart (along x) against `shape`
/// centred at (0.6, 0, 0): (depth, normal, point, force) at cart position x.
fn press(shape: EnvShape, x: f64) -> (f64, Vector3<f64>, Vector3<f64>, f64) {
    let model = Model::from_urdf_str(delayref::robots::PAPER_SDOF_URDF).unwrap();
    let tool = model.frame_id("tool").unwrap();
    let object = EnvObject::new(
        "part",
        shape,
        Se3::new(Matrix3::identity(), Vector3::new(0.6, 0.0, 0.0)),
        1000.0,
    );
    let mut cm = ContactModel::new(&model, RobotShapes::Tool(tool), vec![object]).unwrap();
    let mut data = Data::new(&model);
    let mut tau = DVector::zeros(1);
    cm.evaluate(&model, &mut data, 0.0, &[x], &[0.0], &mut tau)
        .unwrap();
    let s = cm.states()[0];
    (s.depth, s.normal, s.point, s.normal_force)
}

fn mesh_shape(mesh: IndexedMesh) -> EnvShape {
    EnvShape::Mesh {
        mesh: std::sync::Arc::new(mesh),
        source: "test".into(),
        solid: true,
    }
}

#[test]
fn a_sphere_on_a_mesh_box_equals_a_sphere_on_the_box() {
    // Face x = 0.5; the tool meets it on the face's diagonal, the edge
    // between its two triangles.
    let half = Vector3::new(0.1, 0.2, 0.2);
    let dir = temp("box");
    let file = dir.join("box.stl");
    write_stl(&file, &box_mesh(half));
    let mesh = read_mesh(&file, &Vector3::repeat(1.0)).unwrap();
    assert_eq!((mesh.triangles.len(), mesh.open_edges()), (12, 0));
    for x in [0.492, 0.495, 0.498] {
        let (d, n, p, f) = press(mesh_shape(mesh.clone()), x);
        let (d0, n0, p0, f0) = press(EnvShape::Box { half_extents: half }, x);
        assert!(d0 > 0.0);
        assert!(
            (d - d0).abs() < 1e-6 && (n - n0).norm() < 1e-9,
            "x {x}: {d} {n:?} vs {d0} {n0:?}"
        );
        assert!(
            (p - p0).norm() < 1e-6 && (f - f0).abs() < 1e-3,
            "x {x}: {p:?} {f} vs {p0:?} {f0}"
        );
    }
}

#[test]
fn a_sphere_on_a_tessellated_sphere_equals_the_sphere_within_the_facet_error() {
    let r = 0.1;
    let mesh = icosphere(r, 3);
    let dir = temp("ico");
    let file = dir.join("ico.obj");
    write_obj(&file, &mesh);
    let read = read_mesh(&file, &Vector3::repeat(1.0)).unwrap();
    assert_eq!(read.triangles.len(), 1280);
    assert_eq!(read.open_edges(), 0, "a closed icosphere");
    // The facets lie inside the sphere by at most R − (distance of the
    // nearest face plane): the facet error.
    let facet = read
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| read.vertices[i as usize]);
            let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
            r - n.dot(&p[0]).abs()
        })
        .fold(0.0, f64::max);
    assert!(facet > 1e-5 && facet < 1e-3, "facet error {facet} m");
    // The reader gives single-precision vertices (as STL stores them), so
    // a vertex may stand outside the sphere by its rounding.
    let rounding = r * f64::from(f32::EPSILON);
    for x in [0.4915, 0.495, 0.498] {
        let (d, n, _, f) = press(mesh_shape(read.clone()), x);
        let (d0, n0, _, f0) = press(EnvShape::Sphere { radius: r }, x);
        assert!(d0 > 0.0 && d > 0.0);
        assert!(
            d <= d0 + rounding && d0 - d <= facet + rounding,
            "x {x}: depth {d} vs {d0} (facet {facet})"
        );
        assert!((f - f0).abs() <= 1000.0 * facet + 1e-6);
        assert!(
            n.dot(&n0) > (facet / r * 40.0).cos(),
            "normal {n:?} vs {n0:?}"
        );
    }
}

fn scenario_with_mesh(
    dir: &Path,
    shape: &str,
) -> Result<delayref::scenario::Scenario, delayref::scenario::ScenarioError> {
    let text = std::fs::read_to_string(common::scenario_path("polish_ur5e")).unwrap();
    let urdf = common::root().join("robots/ur5e.urdf");
    let text = text
        .replace(
            "urdf = \"../robots/ur5e.urdf\"",
            &format!("urdf = \"{}\"", urdf.display()),
        )
        .replace(
            "shape = { type = \"box\", size = [0.3, 0.3, 0.04] }\nposition = [-0.49, -0.175, 0.38]",
            &format!("{shape}\nposition = [-0.5, -0.2, 0.35]"),
        );
    let file = dir.join("polish_mesh.toml");
    std::fs::write(&file, text).unwrap();
    delayref::scenario::Scenario::load(&file)
}

#[test]
fn the_polishing_task_on_a_mesh_table_settles_as_on_the_plane() {
    // A 60 × 60 × 10 cm slab in mm (an STL as CAD writes it), top at 0.40 m.
    let dir = temp("table");
    let mesh = box_mesh(Vector3::new(300.0, 300.0, 50.0));
    write_stl(&dir.join("slab_mm.stl"), &mesh);
    let s = scenario_with_mesh(
        &dir,
        "shape = { type = \"mesh\", file = \"slab_mm.stl\", scale = 0.001 }",
    )
    .unwrap();
    let resolved = s.resolved_toml();
    assert!(resolved.contains(
        &dir.join("slab_mm.stl")
            .canonicalize()
            .unwrap()
            .display()
            .to_string()
    ));
    let (rec, summary) = common::run(&s);
    let steady = summary.contacts["table"].steady_normal_force.unwrap();
    assert!((steady - 10.0).abs() <= 0.2, "steady {steady}");
    let passes = common::passes::passes(&rec, "F_table", 0.05, 0.3);
    assert_eq!(passes.len(), 3);
    let (_, plane) = common::run(&common::bundled("polish_ur5e"));
    let on_plane = plane.contacts["table"].steady_normal_force.unwrap();
    assert!(
        (steady - on_plane).abs() < 1e-6,
        "mesh {steady} vs plane {on_plane}"
    );
}

#[test]
fn missing_empty_open_and_unknown_meshes_are_refused_by_name() {
    let dir = temp("bad");
    let e = scenario_with_mesh(&dir, "shape = { type = \"mesh\", file = \"nothing.stl\" }")
        .and_then(|s| s.build().map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("environment[0].shape.file") && e.contains("nothing.stl"),
        "{e}"
    );
    std::fs::write(dir.join("empty.obj"), "# no faces\nv 0 0 0\n").unwrap();
    let e = scenario_with_mesh(&dir, "shape = { type = \"mesh\", file = \"empty.obj\" }")
        .and_then(|s| s.build().map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(e.contains("empty.obj") && e.contains("no triangles"), "{e}");
    let mut open = box_mesh(Vector3::new(0.3, 0.3, 0.05));
    open.triangles.pop();
    write_stl(&dir.join("open.stl"), &open);
    let e = scenario_with_mesh(&dir, "shape = { type = \"mesh\", file = \"open.stl\" }")
        .and_then(|s| s.build().map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("open.stl") && e.contains("3 edges") && e.contains("solid = false"),
        "{e}"
    );
    // As a one-sided sheet the same mesh is fine.
    let sheet = scenario_with_mesh(
        &dir,
        "shape = { type = \"mesh\", file = \"open.stl\", solid = false }",
    )
    .unwrap();
    assert!(sheet.build().is_ok());
    std::fs::write(dir.join("part.step"), "ISO-10303-21;").unwrap();
    let e = scenario_with_mesh(&dir, "shape = { type = \"mesh\", file = \"part.step\" }")
        .and_then(|s| s.build().map(|_| ()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("part.step") && e.contains("only STL, OBJ and Collada"),
        "{e}"
    );
}
