//! Dotted-path access to a scenario's fields: `drc.law[0].alpha`,
//! `environment[1].stiffness`, `robot.initial_q[2]`, `sim.integrator` — the
//! same paths that error messages print ([`FieldPath`]'s dotted form).
//!
//! [`Scenario::set`] edits the typed spec in memory. The path resolves
//! against the spec's own tree (its `Serialize` form, with every default
//! filled in), the value goes in there, and the tree is read back into the
//! typed spec: a wrong type or an unknown field is refused naming the
//! path, and the scenario is left as it was. No text is printed or parsed
//! again. Values are range-checked by their owners when the cell is built.
//!
//! Text is only output: [`Scenario::text`] is the file as loaded, with the
//! fields the overrides changed written into it by `toml_edit`, so that
//! comments, order and every other line stay as they were.

use serde::Deserialize;
use toml::Value;

use super::write::tree_of;
use super::{numbers, Rule, Scenario, ScenarioError, ScenarioSpec};
use crate::field::{FieldPath, Segment};

/// One change made to a loaded scenario, as the command line writes it.
#[derive(Debug, Clone, PartialEq)]
pub enum Override {
    /// `--set PATH=VALUE`.
    Set {
        /// The field's dotted path.
        path: String,
        /// The value, a TOML literal.
        value: String,
    },
    /// `--unset PATH`.
    Unset {
        /// The field's dotted path.
        path: String,
    },
}

impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Set { path, value } => write!(f, "--set {path}={value}"),
            Self::Unset { path } => write!(f, "--unset {path}"),
        }
    }
}

/// The kind of a tree node, for "is a table, not a value".
fn is_table(v: &Value) -> bool {
    match v {
        Value::Table(_) => true,
        Value::Array(a) => !a.is_empty() && a.iter().all(Value::is_table),
        _ => false,
    }
}

/// Puts `value` at `steps` below `v` (which sits at `at`), creating the
/// tables on the way that are missing.
fn set_in(v: &mut Value, steps: &[Segment], value: Value, at: &FieldPath) -> Result<(), Rule> {
    let Some((step, rest)) = steps.split_first() else {
        if is_table(v) && !is_table(&value) {
            return Err(Rule::IsTable(at.clone()));
        }
        *v = value;
        return Ok(());
    };
    match step {
        Segment::Key(k) => {
            let here = at.clone().then(k.clone());
            let t = v.as_table_mut().ok_or_else(|| Rule::IsValue(at.clone()))?;
            if !t.contains_key(k.as_ref()) {
                match rest.first() {
                    None => {
                        t.insert(k.to_string(), value);
                        return Ok(());
                    }
                    Some(Segment::Key(_)) => {
                        t.insert(k.to_string(), Value::Table(Default::default()));
                    }
                    Some(Segment::Index(_)) => return Err(Rule::NoList(here)),
                }
            }
            let next = t
                .get_mut(k.as_ref())
                .ok_or_else(|| Rule::IsValue(at.clone()))?;
            set_in(next, rest, value, &here)
        }
        Segment::Index(i) => {
            let here = at.clone().at(*i);
            let a = v.as_array_mut().ok_or_else(|| Rule::NotList(at.clone()))?;
            let len = a.len();
            let e = a.get_mut(*i).ok_or_else(|| Rule::NoEntry {
                list: at.clone(),
                len,
                index: *i,
            })?;
            set_in(e, rest, value, &here)
        }
    }
}

/// Removes the field at `steps` (its last step a key) from `v`.
fn remove_in(v: &mut Value, steps: &[Segment]) -> Result<(), Rule> {
    let Some((Segment::Key(last), parents)) = steps.split_last() else {
        return Err(Rule::RemoveEntry);
    };
    let not_set = || Rule::NotSet;
    let mut at = v;
    for s in parents {
        at = match s {
            Segment::Key(k) => at.get_mut(k.as_ref()),
            Segment::Index(i) => at.get_mut(*i),
        }
        .ok_or_else(not_set)?;
    }
    at.as_table_mut()
        .and_then(|t| t.remove(last.as_ref()))
        .map(|_| ())
        .ok_or_else(not_set)
}

/// Reads a dotted path out of a TOML value tree.
fn get_in<'a>(mut v: &'a Value, steps: &[Segment]) -> Option<&'a Value> {
    for s in steps {
        v = match s {
            Segment::Key(k) => v.as_table()?.get(k.as_ref())?,
            Segment::Index(i) => v.as_array()?.get(*i)?,
        };
    }
    Some(v)
}

impl Scenario {
    /// Sets the field at a dotted `path` to `value`, a TOML literal (`0.2`,
    /// `3e4`, `"rk4"`, `[0.0, 0.0, 1.0]`, `true`); text that is not a TOML
    /// literal is taken as a string, so `sim.integrator=rk4` works on a
    /// command line. Missing tables and fields are created (a field with a
    /// default can be set without being in the file). The change is kept
    /// only if the whole spec still reads.
    ///
    /// ```
    /// let mut s = delayref::scenario::Scenario::load(
    ///     concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/polish_ur5e.toml")).unwrap();
    /// s.set("drc.law[0].alpha", "0.2").unwrap();
    /// s.set("environment[0].stiffness", "3e4").unwrap();
    /// assert_eq!(s.get("drc.law[0].alpha").unwrap().as_float(), Some(0.2));
    /// let e = s.set("environment[0].stifness", "1.0").unwrap_err().to_string();
    /// assert!(e.contains("environment[0].stifness") && e.contains("unknown field"), "{e}");
    /// ```
    pub fn set(&mut self, path: &str, value: &str) -> Result<(), ScenarioError> {
        let text = value.trim();
        let parsed = text
            .parse::<Value>()
            .unwrap_or_else(|_| Value::String(value.to_string()));
        self.put(path, parsed, text.to_string())
    }

    /// [`set`](Self::set) with a number.
    pub fn set_f64(&mut self, path: &str, value: f64) -> Result<(), ScenarioError> {
        self.set_value(path, Value::Float(value))
    }

    /// [`set`](Self::set) with a value already typed (how Python's
    /// `Scenario.set` passes numbers, lists and tables).
    pub fn set_value(&mut self, path: &str, value: Value) -> Result<(), ScenarioError> {
        let literal = value.to_string();
        self.put(path, value, literal)
    }

    /// Sets `path` to `value`, recorded as the override `path=literal`.
    fn put(&mut self, path: &str, value: Value, literal: String) -> Result<(), ScenarioError> {
        self.edit(path, |tree, field| {
            if let Some((at, x)) = numbers::first_non_finite(&value, field) {
                return Err(At(Some(at), Rule::not_finite(x)));
            }
            set_in(tree, field.segments(), value, &FieldPath::root()).map_err(At::here)
        })?;
        self.overrides.push(Override::Set {
            path: path.to_string(),
            value: literal,
        });
        Ok(())
    }

    /// Removes the field or table at a dotted `path`, so that its default
    /// applies (`drc.approach`: no approach; `drc.rate_filter`: none). It
    /// is an error when the field is not set, or the spec no longer reads
    /// without it (a required field); the change is kept only if it does.
    ///
    /// ```
    /// let mut s = delayref::scenario::Scenario::load(
    ///     concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/polish_ur5e.toml")).unwrap();
    /// s.unset("drc.approach").unwrap();
    /// assert!(s.get("drc.approach").is_none());
    /// assert!(s.unset("drc.approach").is_err());
    /// ```
    pub fn unset(&mut self, path: &str) -> Result<(), ScenarioError> {
        self.edit(path, |tree, field| {
            remove_in(tree, field.segments()).map_err(At::here)
        })?;
        self.overrides.push(Override::Unset {
            path: path.to_string(),
        });
        Ok(())
    }

    /// Applies `change` to the spec's tree at the dotted `path`, and keeps
    /// the result only if it reads back into the typed spec; errors name
    /// `path`, or the field below it that `change` blames.
    fn edit(
        &mut self,
        path: &str,
        change: impl FnOnce(&mut Value, &FieldPath) -> Result<(), At>,
    ) -> Result<(), ScenarioError> {
        let bad = |field: &str, reason: Rule| self.field_error(field, reason);
        let field = FieldPath::parse(path).map_err(|e| self.field_error(path, e))?;
        let mut tree = tree_of(&self.spec).map_err(|r| bad(path, r))?;
        change(&mut tree, &field).map_err(|At(at, reason)| match at {
            Some(at) => bad(&at.to_string(), reason),
            None => bad(path, reason),
        })?;
        let spec =
            ScenarioSpec::deserialize(tree).map_err(|e| bad(path, Rule::Schema(Box::new(e))))?;
        self.spec = spec;
        Ok(())
    }

    /// The value of the field at a dotted path, with defaults filled in
    /// where the schema has them as values (`None`: no such field, or an
    /// option left unset).
    pub fn get(&self, path: &str) -> Option<Value> {
        let field = FieldPath::parse(path).ok()?;
        let tree = tree_of(&self.spec).ok()?;
        get_in(&tree, field.segments()).cloned()
    }

    /// The overrides applied so far, in order.
    pub fn overrides(&self) -> &[Override] {
        &self.overrides
    }

    /// The scenario's TOML text: the file as loaded, with every field the
    /// overrides changed written in (comments, order and the other lines
    /// kept). Parsed again, it gives the same spec.
    pub fn text(&self) -> String {
        super::write::document(&self.source, &self.spec)
    }

    /// The scenario as it ran, as a file of its own: [`text`](Self::text)
    /// (every override applied, comments kept) with its file paths made
    /// absolute, under a header naming the source file and the overrides.
    /// `delayref run` writes it as `scenario.toml`, from which
    /// `delayref replay` rebuilds the cell without the original folder.
    pub fn resolved_toml(&self) -> String {
        let absolute = |file: &mut String| {
            let path = self.folder().join(&*file);
            let path = path.canonicalize().unwrap_or(path);
            *file = path.to_string_lossy().into_owned();
        };
        let mut spec = self.spec.clone();
        absolute(&mut spec.robot.urdf);
        spec.robot.packages.values_mut().for_each(absolute);
        if let Some(plant) = spec.plant.as_mut().and_then(|p| p.urdf.as_mut()) {
            absolute(plant);
        }
        if let super::spec::PathSpec::Poses { file, .. } = &mut spec.path {
            absolute(file);
        }
        for o in &mut spec.environment {
            if let super::spec::ShapeSpec::Mesh { file, .. } = &mut o.shape {
                absolute(file);
            }
        }
        let mut header = format!(
            "# Resolved from {} by delayref: absolute paths",
            self.path.display()
        );
        if self.overrides.is_empty() {
            header.push_str(", no overrides.\n");
        } else {
            header.push_str(" and these overrides applied:\n");
            for o in &self.overrides {
                header.push_str(&format!("#   {o}\n"));
            }
        }
        header + &super::write::document(&self.source, &spec)
    }
}

/// Why a change was refused, and the field below the set path it blames
/// (`None`: the path itself).
struct At(Option<FieldPath>, Rule);

impl At {
    fn here(reason: Rule) -> Self {
        Self(None, reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(text: &str) -> Value {
        Value::Table(text.parse().unwrap())
    }

    fn set(v: &mut Value, path: &str, x: Value) -> Result<(), Rule> {
        set_in(
            v,
            FieldPath::parse(path).unwrap().segments(),
            x,
            &FieldPath::root(),
        )
    }

    #[test]
    fn a_set_walks_the_tree_and_creates_what_is_missing() {
        let mut v = tree("[a]\nb = [1.0, 2.0]\n[[e]]\nx = 1\n");
        set(&mut v, "a.b[1]", Value::Float(3.0)).unwrap();
        set(&mut v, "a.c.d", Value::Integer(4)).unwrap();
        set(&mut v, "e[0].x", Value::Integer(5)).unwrap();
        assert_eq!(
            v,
            tree("[a]\nb = [1.0, 3.0]\nc = { d = 4 }\n[[e]]\nx = 5\n")
        );
        for (path, want) in [
            ("a.b[2]", "a.b has 2 entries, so there is no a.b[2]"),
            ("a.b.x", "a.b is a value, not a table"),
            ("a.z[0]", "a.z does not exist, so it has no entries"),
            ("a[0]", "a is not a list"),
            ("e", "e is a table, not a value"),
        ] {
            assert_eq!(
                set(&mut v, path, Value::Integer(0))
                    .unwrap_err()
                    .to_string(),
                want
            );
        }
        let e = FieldPath::parse("a.c").unwrap();
        remove_in(&mut v, e.segments()).unwrap();
        assert!(matches!(
            set(&mut v, "a.b[5]", Value::Integer(0)),
            Err(Rule::NoEntry {
                len: 2,
                index: 5,
                ..
            })
        ));
        assert_eq!(remove_in(&mut v, e.segments()).unwrap_err(), Rule::NotSet);
        assert_eq!(get_in(&v, e.segments()), None);
    }
}
