//! The file format's rule for numbers: every number a scenario writes is
//! finite, except the ends of an object's `active` window and a joint's
//! `limits.effort` (where `inf` says "never" and "no limit").
//!
//! TOML admits `nan` and `inf` as floats; no setting means anything by a
//! NaN, and an infinite one would reach the owner's range check only to
//! be refused there under its table's name. This check names the value's
//! own dotted path and line (`environment[0].position[1]`), once, before
//! the owners see the value. The owners keep their range checks for the
//! library's users, who build cells without a file.

use toml::Value;

use crate::field::{FieldPath, Segment};

/// The keys under which an infinite number is a setting.
const INFINITY_ALLOWED: [&str; 2] = ["active", "effort"];

/// The first number in `v`, which sits at `at`, that breaks the rule: its
/// dotted path and the value. The whole spec is checked when its file is loaded,
/// and each value [`set`](super::Scenario::set) writes before it is kept.
pub(super) fn first_non_finite(v: &Value, at: &FieldPath) -> Option<(FieldPath, f64)> {
    let inf_ok = at
        .segments()
        .iter()
        .any(|s| matches!(s, Segment::Key(k) if INFINITY_ALLOWED.contains(&k.as_ref())));
    walk(v, at, inf_ok)
}

fn walk(v: &Value, at: &FieldPath, inf_ok: bool) -> Option<(FieldPath, f64)> {
    match v {
        Value::Float(x) if x.is_nan() || (x.is_infinite() && !inf_ok) => Some((at.clone(), *x)),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, x)| walk(x, &at.clone().at(i), inf_ok)),
        Value::Table(t) => t.iter().find_map(|(k, x)| {
            let ok = inf_ok || INFINITY_ALLOWED.contains(&k.as_str());
            walk(x, &at.clone().then(k.clone()), ok)
        }),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first(text: &str) -> Option<(String, f64)> {
        let doc = Value::Table(text.parse().unwrap());
        first_non_finite(&doc, &FieldPath::root()).map(|(p, x)| (p.to_string(), x))
    }

    #[test]
    fn the_first_non_finite_number_is_named_by_its_path() {
        let (p, x) = first("[a]\nb = [1.0, nan]\n").unwrap();
        assert_eq!(p, "a.b[1]");
        assert!(x.is_nan());
        assert_eq!(
            first("[[e]]\nx = 1.0\n[[e]]\ns = { r = -inf }\n")
                .unwrap()
                .0,
            "e[1].s.r"
        );
        assert_eq!(first("[[e]]\nactive = [0.0, inf]\n"), None);
        assert!(first("[[e]]\nactive = [nan, 1.0]\n").is_some());
        assert_eq!(first("[limits]\neffort = [inf, 2.0]\n"), None);
        assert_eq!(first("a = 1.0\nb = 2\n"), None);
        // A value set below an `active` window may be infinite.
        let at = FieldPath::key("environment").at(0).then("active");
        assert_eq!(first_non_finite(&Value::Float(f64::INFINITY), &at), None);
        assert!(first_non_finite(&Value::Float(f64::NAN), &at).is_some());
    }
}
