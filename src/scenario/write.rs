//! Writing a typed spec into the TOML document of the file it came from:
//! where the spec now differs from the file's own reading, the field is
//! replaced (keeping its comments and spacing), added, or removed; every
//! other line stays as the file has it.
//!
//! Both readings are trees of the same typed spec ([`Serialize`] form, with
//! every default filled in), so they compare field by field; the document
//! only gives the layout. A default the file does not write stays unwritten
//! unless it changed.
//!
//! [`Serialize`]: serde::Serialize

use toml::Value;
use toml_edit::{DocumentMut, Item, TableLike};

use super::{Rule, ScenarioSpec};

/// `spec` written into the document of `source` (the text it was loaded
/// from, which parsed then): `source` itself where nothing changed.
pub(super) fn document(source: &str, spec: &ScenarioSpec) -> String {
    let (Ok(mut doc), Ok(base), Ok(now)) = (
        source.parse::<DocumentMut>(),
        toml::from_str::<ScenarioSpec>(source)
            .ok()
            .and_then(|s| tree_of(&s).ok())
            .ok_or(()),
        tree_of(spec),
    ) else {
        return source.to_string();
    };
    table(doc.as_table_mut(), &base, &now);
    doc.to_string()
}

/// Writes into `doc` (a table of the file, read as `base`) each field where
/// `now` differs from `base`.
fn table(doc: &mut dyn TableLike, base: &Value, now: &Value) {
    let (Some(b), Some(n)) = (base.as_table(), now.as_table()) else {
        return;
    };
    for (k, nv) in n {
        match (b.get(k), doc.get_mut(k)) {
            (Some(bv), _) if bv == nv => {}
            (Some(bv), Some(item)) if !item.is_none() => write_item(item, bv, nv),
            _ => {
                doc.insert(k, item_of(nv));
            }
        }
    }
    for k in b.keys() {
        if !n.contains_key(k) {
            doc.remove(k);
        }
    }
}

/// Whether `v` is written as a list of tables (`[[environment]]`).
fn is_tables(v: &Value) -> bool {
    matches!(v, Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_table))
}

fn write_item(item: &mut Item, base: &Value, now: &Value) {
    match item {
        Item::Table(t) if now.is_table() => table(t, base, now),
        Item::ArrayOfTables(a) => match (base.as_array(), now.as_array()) {
            (Some(b), Some(n)) if b.len() == n.len() && a.len() == n.len() && is_tables(now) => {
                for ((t, bv), nv) in a.iter_mut().zip(b).zip(n) {
                    table(t, bv, nv);
                }
            }
            _ => *item = item_of(now),
        },
        Item::Value(v) => write_value(v, base, now),
        _ => *item = item_of(now),
    }
}

fn write_value(v: &mut toml_edit::Value, base: &Value, now: &Value) {
    match (&mut *v, base, now) {
        (toml_edit::Value::InlineTable(t), _, Value::Table(_)) => table(t, base, now),
        (toml_edit::Value::Array(a), Value::Array(b), Value::Array(n))
            if a.len() == b.len() && b.len() == n.len() =>
        {
            for ((x, bv), nv) in a.iter_mut().zip(b).zip(n) {
                if bv != nv {
                    write_value(x, bv, nv);
                }
            }
        }
        _ => {
            let mut new = value_of(now);
            *new.decor_mut() = v.decor().clone();
            *v = new;
        }
    }
}

/// `v` as a document item: a table as `[table]`, a list of tables as
/// `[[table]]`, anything else as a value.
fn item_of(v: &Value) -> Item {
    match v {
        Value::Table(t) => {
            let mut out = toml_edit::Table::new();
            for (k, x) in t {
                out.insert(k, item_of(x));
            }
            Item::Table(out)
        }
        Value::Array(a) if is_tables(v) => {
            let mut out = toml_edit::ArrayOfTables::new();
            for x in a {
                if let Item::Table(t) = item_of(x) {
                    out.push(t);
                }
            }
            Item::ArrayOfTables(out)
        }
        _ => Item::Value(value_of(v)),
    }
}

/// `v` as a document value (tables inline).
fn value_of(v: &Value) -> toml_edit::Value {
    match v {
        Value::String(s) => s.as_str().into(),
        Value::Integer(i) => (*i).into(),
        Value::Float(x) => (*x).into(),
        Value::Boolean(b) => (*b).into(),
        // `toml` and `toml_edit` use different `toml_datetime`s; the text
        // is the datetime's TOML form either way.
        Value::Datetime(d) => d
            .to_string()
            .parse()
            .unwrap_or_else(|_| d.to_string().into()),
        Value::Array(a) => toml_edit::Value::Array(a.iter().map(value_of).collect()),
        Value::Table(t) => toml_edit::Value::InlineTable(
            t.iter().map(|(k, x)| (k.as_str(), value_of(x))).collect(),
        ),
    }
}

/// The spec as its tree, every default filled in.
pub(super) fn tree_of(spec: &ScenarioSpec) -> Result<Value, Rule> {
    Value::try_from(spec).map_err(|e| Rule::NoToml(Box::new(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(text: &str) -> Value {
        Value::Table(text.parse().unwrap())
    }

    #[test]
    fn a_change_keeps_the_comments_and_lines_around_it() {
        let text = "# top\n[a]\nx = 1.0 # the x\ny = [1.0, 2.0]\n\n[[e]]\nk = 3.0\n[b]\nz = true\n";
        let base = tree(text);
        let now = tree(
            "[a]\nx = 2.0\ny = [1.0, 5.0]\nw = 4\n[[e]]\nk = 3.0\ns = { r = 0.5 }\n[c]\nq = \"v\"\n",
        );
        let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
        table(doc.as_table_mut(), &base, &now);
        let out = doc.to_string();
        assert!(
            out.starts_with("# top\n[a]\nx = 2.0 # the x\ny = [1.0, 5.0]\n"),
            "{out}"
        );
        assert!(!out.contains("[b]") && out.contains("[c]"), "{out}");
        assert_eq!(tree(&out), now, "{out}");
    }
}
