//! Meshes the tests write: a box, an icosphere, and their STL, OBJ and
//! Collada files; and a ROS description package of the paper's cart with
//! them (issue 37). Included by the tests that need it with `#[path]`.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use delayref::contact::mesh::IndexedMesh;
use nalgebra::Vector3;

/// A box's 12 triangles, counter-clockwise seen from outside.
pub fn box_mesh(half: Vector3<f64>) -> IndexedMesh {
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
pub fn icosphere(radius: f64, levels: usize) -> IndexedMesh {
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

/// A binary STL file of `mesh` (normals from the corners' order).
pub fn write_stl(path: &Path, mesh: &IndexedMesh) {
    // stl_io's writer: another project's than the reader under test.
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

/// A Wavefront OBJ file of `mesh`, one-based indices.
pub fn write_obj(path: &Path, mesh: &IndexedMesh) {
    let mut text = String::new();
    for v in &mesh.vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &mesh.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, text).unwrap();
}

/// A Collada 1.4 file of `mesh`: one geometry, instanced once by a node
/// whose matrix moves it by `offset` (m), in a file whose `<unit>` is
/// `meter` metres (a file in mm gives 0.001 and its coordinates in mm).
pub fn write_dae(path: &Path, mesh: &IndexedMesh, offset: Vector3<f64>, meter: f64) {
    write_dae_parts(path, &[(mesh, offset)], meter);
}

/// A Collada 1.4 file with one geometry per part, each instanced by its
/// own node moved by its offset (m).
pub fn write_dae_parts(path: &Path, parts: &[(&IndexedMesh, Vector3<f64>)], meter: f64) {
    let (mut geometries, mut nodes) = (String::new(), String::new());
    for (k, (mesh, offset)) in parts.iter().enumerate() {
        let positions: Vec<String> = mesh
            .vertices
            .iter()
            .map(|v| format!("{} {} {}", v.x / meter, v.y / meter, v.z / meter))
            .collect();
        let indices: Vec<String> = mesh
            .triangles
            .iter()
            .map(|t| format!("{} {} {}", t[0], t[1], t[2]))
            .collect();
        geometries += &format!(
            r##"    <geometry id="shape{k}" name="shape{k}">
      <mesh>
        <source id="shape{k}-positions">
          <float_array id="shape{k}-positions-array" count="{np}">{positions}</float_array>
          <technique_common>
            <accessor source="#shape{k}-positions-array" count="{nv}" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="shape{k}-vertices"><input semantic="POSITION" source="#shape{k}-positions"/></vertices>
        <triangles count="{nt}">
          <input semantic="VERTEX" source="#shape{k}-vertices" offset="0"/>
          <p>{indices}</p>
        </triangles>
      </mesh>
    </geometry>
"##,
            np = 3 * mesh.vertices.len(),
            nv = mesh.vertices.len(),
            nt = mesh.triangles.len(),
            positions = positions.join(" "),
            indices = indices.join(" "),
        );
        let o = offset / meter;
        nodes += &format!(
            r##"      <node id="part{k}" name="part{k}">
        <matrix sid="transform">1 0 0 {} 0 1 0 {} 0 0 1 {} 0 0 0 1</matrix>
        <instance_geometry url="#shape{k}"/>
      </node>
"##,
            o.x, o.y, o.z
        );
    }
    let text = format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="custom" meter="{meter}"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
{geometries}  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene" name="scene">
{nodes}    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"##
    );
    std::fs::write(path, text).unwrap();
}

/// The package's name.
pub const PACKAGE: &str = "dr_cart_description";

/// The cart's half size, m, and the tool's radius, m (the paper rig's).
pub const CART_HALF: f64 = 0.1;
/// The tool sphere's radius, m.
pub const TOOL_RADIUS: f64 = 0.01;

/// A generated ROS workspace with one description package of the paper's
/// cart, its meshes named by `package://`.
pub struct PackageTree {
    /// The folder everything is in.
    pub root: PathBuf,
    /// `ROS_PACKAGE_PATH`'s entry: a workspace whose `src/` holds the package.
    pub workspace: PathBuf,
    /// The package's own folder (in the workspace).
    pub package: PathBuf,
    /// `AMENT_PREFIX_PATH`'s entry: an install prefix with the package in `share/`.
    pub prefix: PathBuf,
    /// The URDF, outside every package (it names its meshes by `package://`).
    pub urdf: PathBuf,
}

/// The paper's cart (`robots/paper_sdof.urdf`) with its shapes as meshes:
/// the cart's 0.2 m box as `cart.stl`, the 1 cm tool sphere as the
/// icosphere `tool.obj` (levels 3, 1280 triangles), and a Collada visual
/// of the cart, `cart.dae` (its box, moved 5 cm up by a node). The
/// package is laid out in a workspace and, again, in an install prefix.
pub fn package_tree(name: &str) -> PackageTree {
    let root = std::env::temp_dir().join(format!("delayref-pkg-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let workspace = root.join("ws");
    let package = workspace.join("src").join("cart_description_folder");
    let prefix = root.join("install");
    for dir in [package.clone(), prefix.join("share").join(PACKAGE)] {
        let meshes = dir.join("meshes");
        std::fs::create_dir_all(&meshes).unwrap();
        std::fs::write(
            dir.join("package.xml"),
            format!(
                "<?xml version=\"1.0\"?>\n<package format=\"3\">\n  <name>{PACKAGE}</name>\n  \
                 <version>0.0.1</version>\n</package>\n"
            ),
        )
        .unwrap();
        write_stl(
            &meshes.join("cart.stl"),
            &box_mesh(Vector3::repeat(CART_HALF)),
        );
        write_obj(&meshes.join("tool.obj"), &icosphere(TOOL_RADIUS, 3));
        write_dae(
            &meshes.join("cart.dae"),
            &box_mesh(Vector3::repeat(CART_HALF)),
            Vector3::new(0.0, 0.0, 0.05),
            1.0,
        );
    }
    let urdf = root.join("cart.urdf");
    std::fs::write(&urdf, cart_urdf()).unwrap();
    PackageTree {
        root,
        workspace,
        package,
        prefix,
        urdf,
    }
}

/// The cart's URDF with `package://` meshes.
pub fn cart_urdf() -> String {
    let paper = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .ancestors()
            .find(|d| d.join("robots/paper_sdof.urdf").is_file())
            .unwrap()
            .join("robots/paper_sdof.urdf"),
    )
    .unwrap();
    let uri = |f: &str| format!("package://{PACKAGE}/meshes/{f}");
    let with_box = paper.replace(
        r#"<geometry><box size="0.2 0.2 0.2"/></geometry>
    </collision>"#,
        &format!(
            r#"<geometry><mesh filename="{}"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.6 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="{}"/></geometry>
    </visual>"#,
            uri("cart.stl"),
            uri("cart.dae")
        ),
    );
    let with_tool = with_box.replace(
        r#"<geometry><sphere radius="0.01"/></geometry>"#,
        &format!(
            r#"<geometry><mesh filename="{}"/></geometry>"#,
            uri("tool.obj")
        ),
    );
    assert_eq!(
        with_tool.matches("package://").count(),
        3,
        "the paper URDF changed"
    );
    with_tool
}
