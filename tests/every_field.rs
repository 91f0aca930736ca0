//! Every settable field of every bundled scenario, set to a value of the
//! wrong type and to values out of any range: each is refused naming its
//! own dotted path, once, or (for a field with no range) accepted.

use crate::common;

use delayref::scenario::{Scenario, ScenarioError};

/// The bundled scenarios.
const SCENARIOS: [&str; 8] = [
    "paper_sdof",
    "polish_ur5e",
    "polish_ur5e_servo",
    "peg_insert_panda",
    "peg_tight_panda",
    "polish_cylinder_ur5e",
    "polish_dome_panda",
    "heavy_fast_panda",
];

/// Fields whose every finite value is a setting: coordinates, angles,
/// directions (any non-zero), the path's start time, an object's window
/// and the effort limits (`inf`: none). A far or
/// extreme value of one is accepted, or refused by what it makes
/// impossible: the path leaves the workspace (`path`), or the
/// approach's force loop is too fast for "auto" (`drc.rate_filter`).
const UNBOUNDED: [&str; 15] = [
    "position",
    "rpy",
    "normal",
    "axis",
    "entry",
    "origin",
    "start",
    "end",
    "centre",
    "u",
    "v",
    "start_time",
    "active",
    "effort",
    "approach_height",
];

/// Rules between two fields, reported on the second: a raster's `v` must
/// be perpendicular to its `u`.
const RELATIONS: [(&str, &str); 1] = [("path.u", "path.v")];

/// Every leaf of the scenario's fields, with its value: `a.b[2].c`. A
/// list of numbers is a leaf, and so is each of its entries.
fn leaves(v: &toml::Value, at: &str, out: &mut Vec<(String, toml::Value)>) {
    let join = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    match v {
        toml::Value::Table(t) => t.iter().for_each(|(k, x)| leaves(x, &join(k), out)),
        toml::Value::Array(a) => {
            if !a.is_empty() && a.iter().all(|x| !x.is_table() && !x.is_array()) {
                out.push((at.to_string(), v.clone()));
            }
            for (i, x) in a.iter().enumerate() {
                leaves(x, &format!("{at}[{i}]"), out);
            }
        }
        _ => out.push((at.to_string(), v.clone())),
    }
}

/// The key a path ends in, without its indices: `position` for
/// `environment[0].position[1]`.
fn last_key(path: &str) -> &str {
    let key = path.rsplit('.').next().unwrap_or(path);
    key.split('[').next().unwrap_or(key)
}

enum Outcome {
    Accepted,
    /// Refused by `set` (the parser) or by `build` (the owner): the field
    /// the error names, and its message.
    Refused {
        at_set: bool,
        field: String,
        message: String,
    },
}

fn try_value(s: &Scenario, path: &str, value: &str) -> Outcome {
    let mut t = s.clone();
    let (at_set, e) = match t.set(path, value) {
        Err(e) => (true, e),
        // The plan check's settings are the check's: it refuses them.
        Ok(()) if path.starts_with("check.") => match t.check() {
            Ok(_) => return Outcome::Accepted,
            Err(e) => (false, e),
        },
        Ok(()) => match t.build() {
            Ok(_) => return Outcome::Accepted,
            Err(e) => (false, e),
        },
    };
    let message = e.to_string();
    let field = match &e {
        ScenarioError::Field { field, .. } => field.clone(),
        // The parser's type errors name the path in their message.
        ScenarioError::Parse { .. } => String::new(),
        _ => String::new(),
    };
    Outcome::Refused {
        at_set,
        field,
        message,
    }
}

/// Checks that a refusal names `path` exactly and states one rule.
fn names_exactly(path: &str, field: &str, message: &str) -> Result<(), String> {
    if field != path && !message.contains(&format!("{path}: ")) {
        return Err(format!("names {field:?}: {message}"));
    }
    if message.matches(path).count() != 1 {
        return Err(format!("names the path more than once: {message}"));
    }
    if message.matches(" must ").count() > 1 {
        return Err(format!("states two rules (two layers?): {message}"));
    }
    Ok(())
}

#[test]
fn every_field_is_refused_by_its_own_dotted_path() {
    let mut faults = Vec::new();
    let mut checked = 0;
    for name in SCENARIOS {
        let s = common::bundled(name);
        let tree = toml::Value::try_from(&s.spec).unwrap();
        let mut fields = Vec::new();
        leaves(&tree, "", &mut fields);
        for (path, v) in fields {
            let unbounded = UNBOUNDED.contains(&last_key(&path));
            let mut values: Vec<&str> = vec![if v.is_bool() { "\"text\"" } else { "true" }];
            match v {
                toml::Value::Float(_) => values.extend(["nan", "inf", "-inf", "-1e9", "1e9"]),
                toml::Value::Integer(_) => values.push("-1"),
                _ => {}
            }
            for value in values {
                checked += 1;
                let wrong_type = value == "true" || value == "\"text\"";
                let infinite_ok =
                    value.ends_with("inf") && matches!(last_key(&path), "active" | "effort");
                let fault = match try_value(&s, &path, value) {
                    // A huge value may be a setting (a stiffness); it is tried
                    // for what it must not do: panic, or allocate without bound.
                    Outcome::Accepted if unbounded || infinite_ok || value == "1e9" => None,
                    Outcome::Accepted => Some("accepted".to_string()),
                    Outcome::Refused {
                        at_set,
                        field,
                        message,
                    } => {
                        let related = RELATIONS
                            .iter()
                            .any(|(a, b)| path.starts_with(a) && field == *b);
                        // A rule on a direction as a whole (non-zero,
                        // perpendicular) names the vector, not its entry.
                        let whole = path.strip_suffix(']').and_then(|p| p.rsplit_once('['));
                        let whole = whole.is_some_and(|(vector, _)| field == vector);
                        let consequence = unbounded
                            && !at_set
                            && (field == "path" || field == "drc.rate_filter" || related || whole);
                        if value == "1e9" {
                            // A huge value breaks relations between fields
                            // (a window's end before its start, a raster of
                            // 10¹⁰ passes, a point out of reach), named by
                            // the rule's own field.
                            field
                                .is_empty()
                                .then(|| format!("not a field's error: {message}"))
                        } else if (wrong_type || value == "nan") && !at_set {
                            Some(format!("not refused by the parser: {message}"))
                        } else if consequence {
                            None
                        } else {
                            names_exactly(&path, &field, &message).err()
                        }
                    }
                };
                if let Some(f) = fault {
                    faults.push(format!("{name}: {path} = {value}: {f}"));
                }
            }
        }
    }
    assert!(checked > 2000, "only {checked} values were tried");
    assert!(
        faults.is_empty(),
        "{} of {checked}:\n{}",
        faults.len(),
        faults.join("\n")
    );
}
