//! Every malformed robot description gets a typed error that names the
//! element at fault; none panics.

use delayref::model::package::{PackageSource, SearchedPlace};
use delayref::model::{GeometryRole, LoadOptions, LoadWarning, Model, ModelError};

const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>"#;

fn two_link(joint_extra: &str, link_b_body: &str) -> String {
    format!(
        r#"<robot name="t"><link name="a">{INERTIAL}</link><link name="b">{link_b_body}</link>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/>{joint_extra}</joint></robot>"#
    )
}

fn err(text: &str) -> ModelError {
    match Model::from_urdf_str(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

#[test]
fn malformed_xml_is_an_xml_error() {
    let e = err(r#"<robot name="t"><link name="a"></robot>"#);
    assert!(matches!(e, ModelError::Xml { .. }), "{e:?}");
    assert!(e.to_string().starts_with("malformed URDF"), "{e}");
}

#[test]
fn missing_parent_link_is_named() {
    let e = err(r#"<robot name="t"><link name="b"/>
        <joint name="j" type="fixed"><parent link="ghost"/><child link="b"/></joint></robot>"#);
    match &e {
        ModelError::MissingLink { joint, role, link } => {
            assert_eq!(
                (joint.as_str(), *role, link.as_str()),
                ("j", "parent", "ghost")
            )
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("'ghost'"));
}

#[test]
fn missing_child_link_is_named() {
    let e = err(r#"<robot name="t"><link name="a"/>
        <joint name="j" type="fixed"><parent link="a"/><child link="nowhere"/></joint></robot>"#);
    assert!(
        matches!(&e, ModelError::MissingLink { role: "child", link, .. } if link == "nowhere"),
        "{e:?}"
    );
}

#[test]
fn two_roots_are_both_named() {
    let e = err(r#"<robot name="t"><link name="a"/><link name="b"/></robot>"#);
    match &e {
        ModelError::Roots { roots } => assert_eq!(roots, &["a", "b"]),
        other => panic!("{other:?}"),
    }
}

#[test]
fn joint_cycle_is_reported_with_its_joints() {
    let e = err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
        <joint name="ca" type="fixed"><parent link="c"/><child link="a"/></joint></robot>"#,
    );
    match &e {
        ModelError::JointCycle { cycle } => {
            let mut c = cycle.clone();
            c.sort();
            assert_eq!(c, ["ab", "bc", "ca"]);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_link_with_two_parents_is_an_error() {
    let e = err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#,
    );
    assert!(
        matches!(&e, ModelError::TwoParents { link, .. } if link == "b"),
        "{e:?}"
    );
}

#[test]
fn unknown_joint_type_names_joint_and_type() {
    let e = err(&two_link("", INERTIAL).replace("type=\"revolute\"", "type=\"revolving\""));
    match &e {
        ModelError::UnknownJointType { joint, joint_type } => {
            assert_eq!((joint.as_str(), joint_type.as_str()), ("j", "revolving"))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn floating_and_planar_joints_are_refused_by_name() {
    for ty in ["floating", "planar"] {
        let e =
            err(&two_link("", INERTIAL).replace("type=\"revolute\"", &format!("type=\"{ty}\"")));
        assert!(
            matches!(&e, ModelError::UnsupportedJoint { joint, joint_type } if joint == "j" && joint_type == ty),
            "{e:?}"
        );
    }
}

#[test]
fn negative_mass_names_the_link() {
    let body = INERTIAL.replace("value=\"1\"", "value=\"-2\"");
    let e = err(&two_link("", &body));
    assert!(
        matches!(&e, ModelError::NegativeMass { link, mass } if link == "b" && *mass == -2.0),
        "{e:?}"
    );
}

#[test]
fn indefinite_inertia_names_the_link() {
    let body = INERTIAL.replace("ixy=\"0\"", "ixy=\"0.5\"");
    let e = err(&two_link("", &body));
    match &e {
        ModelError::InvalidInertia { link, moments, .. } => {
            assert_eq!(link, "b");
            assert!(moments[0] < 0.0, "{moments:?}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn nan_in_a_number_names_element_and_attribute() {
    let e = err(&two_link("<origin xyz=\"0 nan 0\"/>", INERTIAL));
    match &e {
        ModelError::NonFinite {
            element,
            attribute,
            value,
        } => {
            assert!(element.contains("joint 'j' <origin>"), "{element}");
            assert_eq!(*attribute, "xyz");
            assert!(value.is_nan());
        }
        other => panic!("{other:?}"),
    }
    let e = err(&two_link(
        "",
        &INERTIAL.replace("izz=\"0.1\"", "izz=\"NaN\""),
    ));
    assert!(
        matches!(&e, ModelError::NonFinite { element, .. } if element.contains("link 'b'")),
        "{e:?}"
    );
}

#[test]
fn missing_mesh_is_a_warning_for_dynamics_and_an_error_when_required() {
    let body = format!(
        r#"{INERTIAL}<collision><geometry><mesh filename="meshes/not_there.stl"/></geometry></collision>"#
    );
    let text = two_link("", &body);
    let model = Model::from_urdf_str(&text).expect("a missing mesh does not stop dynamics");
    // A string's relative paths resolve against the current folder.
    assert_eq!(
        model.warnings(),
        &[LoadWarning::MissingMesh {
            link: "b".into(),
            role: GeometryRole::Collision,
            filename: "meshes/not_there.stl".into(),
            searched: vec![SearchedPlace {
                via: PackageSource::File,
                path: "meshes/not_there.stl".into()
            }],
        }]
    );
    let e =
        Model::from_urdf_str_with(&text, &LoadOptions::default().require_meshes(true)).unwrap_err();
    assert!(
        matches!(&e, ModelError::MissingMesh { link, filename, .. } if link == "b" && filename.ends_with("not_there.stl")),
        "{e:?}"
    );
    assert!(
        e.to_string()
            .contains("searched file: meshes/not_there.stl"),
        "{e}"
    );
}

#[test]
fn zero_axis_and_inverted_limits_are_errors() {
    let e = err(&two_link("", INERTIAL).replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>"));
    assert!(
        matches!(&e, ModelError::ZeroAxis { joint } if joint == "j"),
        "{e:?}"
    );
    let e = err(
        &two_link("", INERTIAL).replace("lower=\"-1\" upper=\"1\"", "lower=\"1\" upper=\"-1\"")
    );
    assert!(
        matches!(&e, ModelError::InvalidLimit { joint, .. } if joint == "j"),
        "{e:?}"
    );
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let e = Model::from_urdf_file("/definitely/not/here.urdf").unwrap_err();
    assert!(
        matches!(&e, ModelError::Io { path, .. } if path.ends_with("here.urdf")),
        "{e:?}"
    );
}

#[test]
fn locking_an_unknown_or_fixed_joint_or_out_of_limits_is_an_error() {
    let text = two_link("", INERTIAL);
    for (name, value) in [("nope", 0.0), ("j", 5.0), ("j", f64::NAN)] {
        let e = Model::from_urdf_str_with(&text, &LoadOptions::default().lock(name, value))
            .unwrap_err();
        assert!(
            matches!(&e, ModelError::Lock { joint, .. } if joint == name),
            "{e:?}"
        );
    }
}

mod fuzz {
    //! URDFs with arbitrary mesh references (`package://` URIs among them)
    //! and mesh attributes: each loads, with a warning per mesh not found,
    //! or is refused with an error naming its link; nothing panics.

    use super::*;
    use delayref::model::{Geometry, PackageSearch};
    use proptest::prelude::*;

    /// Mesh file names: `package://` with odd names and paths, `file://`,
    /// relative and absolute paths, and junk.
    fn filename() -> impl Strategy<Value = String> {
        let name = prop_oneof![
            Just(String::new()),
            Just("pkg".to_string()),
            Just("..".to_string()),
            "[a-z_ .é/\\\\]{0,12}",
        ];
        let rest = prop_oneof![
            Just(String::new()),
            Just("meshes/a.stl".to_string()),
            Just("/etc/passwd".to_string()),
            Just("../../x.dae".to_string()),
            "[a-zA-Z0-9_./ ]{0,20}",
        ];
        prop_oneof![
            (name, rest).prop_map(|(n, r)| format!("package://{n}/{r}")),
            Just("package://".to_string()),
            Just("package:///".to_string()),
            "[a-z/.]{0,16}".prop_map(|p| format!("file://{p}")),
            "[a-zA-Z0-9_./:&<>]{0,24}",
        ]
    }

    fn scale() -> impl Strategy<Value = String> {
        prop_oneof![
            Just(String::new()),
            Just(" scale=\"1 1 1\"".to_string()),
            Just(" scale=\"NaN 1 1\"".to_string()),
            Just(" scale=\"0 0 0\"".to_string()),
            Just(" scale=\"-1 2\"".to_string()),
            Just(" scale=\"x\"".to_string()),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

        #[test]
        fn any_mesh_reference_loads_with_warnings_or_is_refused_by_name(
            meshes in proptest::collection::vec((filename(), scale(), any::<bool>()), 1..4),
            strict in any::<bool>(),
            named in any::<bool>(),
        ) {
            let body: String = meshes
                .iter()
                .map(|(f, s, visual)| {
                    let f = f.replace('&', "&amp;").replace('<', "&lt;").replace('"', "&quot;");
                    let tag = if *visual { "visual" } else { "collision" };
                    format!("<{tag}><geometry><mesh filename=\"{f}\"{s}/></geometry></{tag}>")
                })
                .collect();
            let text = two_link("", &format!("{INERTIAL}{body}"));
            let mut packages = PackageSearch {
                ros_package_path: vec![std::env::temp_dir().join("delayref-fuzz-no-such-ws")],
                ament_prefix_path: vec![std::env::temp_dir()],
                ..PackageSearch::none()
            };
            if named {
                packages = packages.package("pkg", std::env::temp_dir());
            }
            let options = LoadOptions { packages, require_meshes: strict, ..LoadOptions::default() };
            match Model::from_urdf_str_with(&text, &options) {
                Ok(model) => {
                    let missing = model
                        .collisions()
                        .iter()
                        .chain(model.visuals())
                        .filter(|o| matches!(o.geometry, Geometry::Mesh { path: None, .. }))
                        .count();
                    prop_assert_eq!(model.unresolved_meshes().count(), missing);
                    prop_assert!(!strict || missing == 0);
                    for w in model.unresolved_meshes() {
                        prop_assert!(w.to_string().starts_with("link 'b': "), "{}", w);
                    }
                }
                Err(e) => {
                    let text = e.to_string();
                    prop_assert!(
                        text.contains("link 'b'") || matches!(e, ModelError::Xml { .. }),
                        "{}", text
                    );
                }
            }
        }
    }
}
