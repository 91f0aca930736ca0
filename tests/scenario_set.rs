//! `Scenario::set` and `delayref run --set`: every numeric field can be set
//! by its dotted path, and a bad path or value is refused with the path named.

use crate::common;

use delayref::scenario::Scenario;

fn load(name: &str) -> Scenario {
    Scenario::load(common::root().join(format!("scenarios/{name}.toml"))).unwrap()
}

/// Every numeric leaf of a TOML tree, as (dotted path, value).
fn numeric_leaves(v: &toml::Value, at: String, out: &mut Vec<(String, toml::Value)>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let p = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                numeric_leaves(x, p, out);
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                numeric_leaves(x, format!("{at}[{i}]"), out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push((at, v.clone())),
        _ => {}
    }
}

fn tree(s: &Scenario) -> toml::Value {
    toml::Value::try_from(&s.spec).unwrap()
}

#[test]
fn every_numeric_field_of_every_bundled_scenario_can_be_set() {
    let mut count = 0;
    for name in [
        "polish_ur5e",
        "peg_insert_panda",
        "heavy_fast_panda",
        "paper_sdof",
    ] {
        let base = load(name);
        let mut leaves = Vec::new();
        numeric_leaves(&tree(&base), String::new(), &mut leaves);
        assert!(leaves.len() > 15, "{name}: {} numeric fields", leaves.len());
        for (path, old) in &leaves {
            let mut s = base.clone();
            let new = match old {
                toml::Value::Integer(i) => toml::Value::Integer(i + 1),
                toml::Value::Float(x) => toml::Value::Float(if *x == 0.0 { 0.5 } else { 1.25 * x }),
                _ => unreachable!(),
            };
            s.set(path, &new.to_string())
                .unwrap_or_else(|e| panic!("{name}: set {path} = {new}: {e}"));
            assert_eq!(s.get(path).as_ref(), Some(&new), "{name}: {path}");
            // Nothing else moved.
            let mut after = Vec::new();
            numeric_leaves(&tree(&s), String::new(), &mut after);
            for ((p0, v0), (p1, v1)) in leaves.iter().zip(&after) {
                assert_eq!(p0, p1);
                if p0 != path {
                    assert_eq!(v0, v1, "{name}: setting {path} moved {p0}");
                }
            }
            count += 1;
        }
    }
    assert!(count > 100, "{count} fields");
}

#[test]
fn fields_left_to_their_defaults_can_be_set_too() {
    let mut s = load("polish_ur5e");
    for (path, value) in [
        ("sim.dt", "0.0005"),
        ("sim.control_period", "0.001"),
        ("sim.integrator", "rk4"),
        ("inner.kp_null", "30.0"),
        ("inner.kd_null", "12.0"),
        ("environment[0].rpy[1]", "0.01"),
        ("output.record_every", "10"),
        ("qp.enable", "true"),
        ("qp.max_iter", "80"),
        ("qp.tolerance", "1e-8"),
        ("qp.regularization", "0.002"),
        ("qp.time_limit", "0.001"),
        ("qp.path_rate_change_limit", "4.0"),
        ("qp.joint_acceleration_limit", "50.0"),
        ("path.start_time", "0.5"),
    ] {
        s.set(path, value)
            .unwrap_or_else(|e| panic!("set {path} = {value}: {e}"));
        let got = s.get(path).unwrap_or_else(|| panic!("{path} reads back"));
        let want: toml::Value = format!("x = {value}")
            .parse::<toml::Table>()
            .map(|t| t["x"].clone())
            .unwrap_or_else(|_| toml::Value::String(value.into()));
        assert_eq!(got, want, "{path}");
    }
    let cell = s.build().unwrap();
    assert_eq!(cell.simulator().settings().dt, 0.0005);
    assert_eq!(cell.output().record_every, 10);
    // The text keeps the file's own lines and comments.
    assert!(s
        .text()
        .contains("# Table top at z = 0.40 m: a 30 × 30 × 4 cm plate under the raster (a"));
    assert_eq!(s.overrides().len(), 15);
}

#[test]
fn a_bad_path_or_value_names_the_path() {
    let mut s = load("polish_ur5e");
    let text = s.text().to_string();
    for (path, value, want) in [
        ("environment[0].stifness", "1.0", "unknown field `stifness`"),
        (
            "environment[3].stiffness",
            "1.0",
            "environment has 1 entries",
        ),
        (
            "environment[0].stiffness",
            "\"stiff\"",
            "invalid type: string",
        ),
        ("drc.law[0].alpha", "[1.0]", "invalid type"),
        ("sim.integrator", "euler", "unknown variant `euler`"),
        ("robot.initial_q[9]", "0.0", "robot.initial_q has 6 entries"),
        ("drc..alpha", "1.0", "not a field name"),
        ("drc.law[x].alpha", "1.0", "not an index"),
        ("robot.urdf.x", "1.0", "robot.urdf is a value, not a table"),
        ("drc.law", "1.0", "drc.law is a table"),
    ] {
        let e = s.set(path, value).unwrap_err().to_string();
        assert!(
            e.contains(path) && e.contains(want),
            "{path} = {value}: {e}"
        );
        assert_eq!(
            s.text(),
            text,
            "a refused change leaves the scenario as it was"
        );
    }
    assert!(s.overrides().is_empty());
    // A value of the right type but out of range is refused when the cell
    // is built, with the field and the line of its table.
    s.set("environment[0].stiffness", "-5").unwrap();
    let e = s.build().unwrap_err().to_string();
    assert!(
        e.contains("polish_ur5e.toml:")
            && e.contains("environment[0].stiffness: -5 must be finite and non-negative"),
        "{e}"
    );
}

#[test]
fn the_text_written_back_reads_as_the_spec_and_keeps_the_file() {
    for path in std::fs::read_dir(common::root().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
    {
        let name = path.display().to_string();
        let mut s = Scenario::load(&path).unwrap();
        let source = s.source_text().to_string();
        // Unchanged, it is the file byte for byte.
        assert_eq!(s.text(), source, "{name}");
        // Every number changed, a default written, an option removed.
        let mut leaves = Vec::new();
        numeric_leaves(&tree(&s), String::new(), &mut leaves);
        for (field, old) in &leaves {
            let new = match old {
                toml::Value::Integer(i) => toml::Value::Integer(i + 1),
                toml::Value::Float(x) if x.is_finite() => toml::Value::Float(1.25 * x + 0.5),
                _ => continue,
            };
            s.set_value(field, new).unwrap();
        }
        s.set("qp.tolerance", "1e-7").unwrap();
        let reads_back = |s: &Scenario| {
            let text = s.text();
            let back = Scenario::from_str_at(&text, path.clone())
                .unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
            assert_eq!(tree(&back), tree(s), "{name}: the text reads as the spec");
            text
        };
        let text = reads_back(&s);
        // The file's comments and tables stay, in order.
        let kept = |t: &str| -> Vec<String> {
            t.lines()
                .filter(|l| l.trim_start().starts_with('#') || l.trim_start().starts_with('['))
                .map(str::to_string)
                .collect()
        };
        let mut have = kept(&text).into_iter();
        for l in kept(&source) {
            assert!(have.any(|h| h == l), "{name}: lost or moved: {l}");
        }
        assert!(
            s.get("qp.tolerance").and_then(|v| v.as_float()) == Some(1e-7)
                && text.lines().any(|l| l.starts_with("tolerance = ")),
            "{name}: a default written: {text}"
        );
        if s.get("drc.approach").is_some() {
            s.unset("drc.approach").unwrap();
            let text = reads_back(&s);
            assert!(!text.contains("[drc.approach]"), "{name}");
        }
    }
}

#[test]
fn a_file_laid_out_its_own_way_is_written_back_in_its_layout() {
    // A user's file need not look like the bundled ones: the shape as a
    // sub-table, dotted keys, integers where floats are read, a second
    // object added, the law written inline.
    let path = common::root().join("scenarios/polish_ur5e.toml");
    let source = std::fs::read_to_string(&path)
        .unwrap()
        .replace(
            "shape = { type = \"box\", size = [0.3, 0.3, 0.04] }\nposition = [-0.49, -0.175, 0.38]\nstiffness = 10000.0\n",
            "position = [0, 0, 0.40]\nstiffness = 20000\n",
        )
        .replace(
            "friction = 0.3\n\n",
            "friction = 0.3\n[environment.shape]\ntype = \"plane\" # the table's top\nnormal = [0, 0, 1]\n\n\
             [[environment]]\nname = \"wall\"\nshape.type = \"box\"\nshape.size = [0.1, 0.1, 0.1]\n\
             position = [1.0, 0.0, 0.5]\nstiffness = 1e5\n\n",
        );
    let mut s = Scenario::from_str_at(&source, path.clone()).unwrap();
    assert_eq!(s.text(), source, "unchanged, the file as it is");
    s.set("environment[0].shape.normal[2]", "0.5").unwrap();
    s.set("environment[1].shape.size[1]", "0.3").unwrap();
    s.set("environment[0].stiffness", "30000").unwrap();
    s.set("drc.law[0].alpha", "0.2").unwrap();
    let text = s.text();
    let back = Scenario::from_str_at(&text, path).unwrap();
    assert_eq!(tree(&back), tree(&s), "{text}");
    // Each change is made where the file has the field, in its layout.
    assert!(
        text.contains(
            "[environment.shape]\ntype = \"plane\" # the table's top\nnormal = [0, 0, 0.5]\n"
        ),
        "{text}"
    );
    assert!(text.contains("shape.size = [0.1, 0.3, 0.1]\n"), "{text}");
    // The value is written as the spec types it (a float); the untouched
    // integers stay as the file has them.
    assert!(
        text.contains("stiffness = 30000.0\n") && text.contains("position = [0, 0, 0.40]\n"),
        "{text}"
    );
    assert_eq!(text.matches("[[environment]]").count(), 2, "{text}");
    // An error points at the line of the value in this layout too: the
    // dotted `shape.size` line, and the sub-table's `normal`.
    let line_of = |needle: &str| source.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    for (field, value, needle) in [
        ("environment[1].shape.size[1]", "-0.3", "shape.size = "),
        (
            "environment[0].shape.normal",
            "[0.0, 0.0, 0.0]",
            "normal = [0, 0, 1]",
        ),
    ] {
        let e = common::refusal(back.clone(), &[(field, value)]);
        let want = format!("polish_ur5e.toml:{}: {field}: ", line_of(needle));
        assert!(e.contains(&want), "{e}\nwants {want}");
    }
}
