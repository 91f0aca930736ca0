//! The `delayref` command's part of `tests/tool.rs`: the tests that run the
//! binary, which is this crate's.

use crate::common;

#[test]
fn the_schema_is_the_parsers() {
    // `delayref schema` prints JSON Schema with every table and field the
    // parser accepts, unknown fields refused as the parser refuses them.
    let out = common::delayref_cli(&["schema"]);
    assert!(out.status.success());
    let schema: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(schema["additionalProperties"], false);
    let tool = &schema["$defs"]["ToolSpec"];
    assert_eq!(tool["additionalProperties"], false);
    for field in ["shape", "position", "rpy", "mass", "com", "inertia"] {
        assert!(tool["properties"][field].is_object(), "tool.{field}");
    }
    let top: Vec<&str> = schema["properties"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    for table in [
        "robot",
        "environment",
        "hole",
        "path",
        "drc",
        "inner",
        "limits",
        "qp",
        "sim",
        "plant",
        "tool",
        "sensor",
        "output",
        "check",
    ] {
        assert!(top.contains(&table), "{table} in {top:?}");
        // Each table is documented where users read it.
        let readme = std::fs::read_to_string(common::root().join("scenarios/README.md")).unwrap();
        assert!(
            readme.contains(&format!("[{table}]")) || readme.contains(&format!("[[{table}]]")),
            "{table}"
        );
    }
    assert_eq!(
        schema["required"],
        serde_json::json!(["robot", "path", "drc", "inner"])
    );
}
