//! Workpieces from meshes (`[[environment]]` `shape = { type = "mesh" }`,
//! `delayref::contact::mesh`): a sphere on a mesh equals a sphere on the
//! same primitive, exactly on a flat face and within the facet error on a
//! tessellated sphere; missing, empty and open meshes are refused by name;
//! and the polishing task on a mesh table settles as on the plane.

mod common;

use std::path::{Path, PathBuf};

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

/// A box's 12 triangles, counter-clockwise seen from outside.
fn box_mesh(half: Vector3<f64>) -> IndexedMesh {
    let mut vertices = Vec::new();
    for k in 0..8 {
        let s = |bit: usize| if k & bit != 0 { 1.0 } else { -1.0 };
        vertices.push(Vector3::new(s(1) * half.x, s(2) * half.y, s(4) * half.z));
    }
    // Faces by corner indices (bit 1: +x, 2: +y, 4: +z), outward.
    let quads = [
        [0, 4, 6, 2], // −x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // −y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // −z
        [4, 5, 7, 6], // +z
    ];
    let mut triangles = Vec::new();
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    IndexedMesh {
        vertices,
        triangles,
    }
}

/// An icosphere of `radius` subdivided `levels` times, vertices on the sphere.
fn icosphere(radius: f64, levels: usize) -> IndexedMesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector3::new(p[0], p[1], p[2]).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::new();
        let mut midpoint = |a: u32, b: u32, v: &mut Vec<Vector3<f64>>| -> u32 {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a as usize] + v[b as usize]) / 2.0).normalize());
                (v.len() - 1) as u32
            })
        };
        for [a, b, c] in f {
            let (ab, bc, ca) = (
                midpoint(a, b, &mut v),
                midpoint(b, c, &mut v),
                midpoint(c, a, &mut v),
            );
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    IndexedMesh {
        vertices: v.into_iter().map(|p| p * radius).collect(),
        triangles: f,
    }
}

fn write_stl(path: &Path, mesh: &IndexedMesh) {
    let tris: Vec<stl_io::Triangle> = mesh
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| mesh.vertices[i as usize]);
            let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
            let v = |x: Vector3<f64>| stl_io::Vertex::new([x.x as f32, x.y as f32, x.z as f32]);
            stl_io::Triangle {
                normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
                vertices: [v(p[0]), v(p[1]), v(p[2])],
            }
        })
        .collect();
    let mut file = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut file, tris.iter()).unwrap();
}

fn write_obj(path: &Path, mesh: &IndexedMesh) {
    let mut text = String::new();
    for v in &mesh.vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, text).unwrap();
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
    for x in [0.4915, 0.495, 0.498] {
        let (d, n, _, f) = press(mesh_shape(read.clone()), x);
        let (d0, n0, _, f0) = press(EnvShape::Sphere { radius: r }, x);
        assert!(d0 > 0.0 && d > 0.0);
        assert!(
            d <= d0 + 1e-9 && d0 - d <= facet + 1e-9,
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
            "shape = { type = \"plane\", normal = [0.0, 0.0, 1.0] }\nposition = [0.0, 0.0, 0.40]",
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
        e.contains("part.step") && e.contains("only STL and OBJ"),
        "{e}"
    );
}
