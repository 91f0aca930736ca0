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

use toml_edit::{Document, Item, Value};

use crate::field::FieldPath;

/// The keys under which an infinite number is a setting.
const INFINITY_ALLOWED: [&str; 2] = ["active", "effort"];

/// A number that breaks the rule: its dotted path, its byte span, and the
/// value.
type Found = Option<(FieldPath, Option<std::ops::Range<usize>>, f64)>;

/// The first number of `doc` that breaks the rule.
pub(super) fn first_non_finite(doc: &Document<&str>) -> Found {
    let mut found = None;
    walk_table(doc.as_table(), &FieldPath::root(), false, &mut found);
    found
}

fn walk_table(t: &dyn toml_edit::TableLike, at: &FieldPath, inf_ok: bool, found: &mut Found) {
    for (k, item) in t.iter() {
        if found.is_some() {
            return;
        }
        let here = at.clone().then(k.to_string());
        walk_item(item, here, inf_ok || INFINITY_ALLOWED.contains(&k), found);
    }
}

fn walk_item(item: &Item, at: FieldPath, inf_ok: bool, found: &mut Found) {
    match item {
        Item::Value(v) => walk_value(v, at, inf_ok, found),
        Item::Table(t) => walk_table(t, &at, inf_ok, found),
        Item::ArrayOfTables(a) => {
            for (i, t) in a.iter().enumerate() {
                if found.is_some() {
                    return;
                }
                walk_table(t, &at.clone().at(i), inf_ok, found);
            }
        }
        Item::None => {}
    }
}

fn walk_value(v: &Value, at: FieldPath, inf_ok: bool, found: &mut Found) {
    match v {
        Value::Float(f) => {
            let x = *f.value();
            if x.is_nan() || (x.is_infinite() && !inf_ok) {
                *found = Some((at, f.span(), x));
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                if found.is_some() {
                    return;
                }
                walk_value(x, at.clone().at(i), inf_ok, found);
            }
        }
        Value::InlineTable(t) => walk_table(t, &at, inf_ok, found),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first(text: &str) -> Option<(String, f64)> {
        let doc = Document::parse(text).unwrap();
        first_non_finite(&doc).map(|(p, _, x)| (p.to_string(), x))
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
    }
}
