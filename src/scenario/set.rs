//! Dotted-path access to a scenario's fields: `drc.law[0].alpha`,
//! `environment[1].stiffness`, `robot.initial_q[2]`, `sim.integrator` — the
//! same paths that error messages print.
//!
//! [`Scenario::set`] edits the scenario's TOML document in place (with
//! `toml_edit`, so comments, order and every other line stay as they were
//! and line numbers in later errors still match the file), then parses the
//! whole document into the typed spec again: a wrong type or an unknown
//! field is refused with the path named, and the scenario is left as it
//! was. Values are range-checked when the cell is built.

use toml_edit::{DocumentMut, Item, Table, Value};

use super::{Scenario, ScenarioError};

/// One step of a dotted path.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Result<Vec<Step>, String> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let key_ok = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !key_ok {
            return Err(format!("'{part}' is not a field name"));
        }
        steps.push(Step::Key(key.to_string()));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .filter(|_| rest.starts_with('['))
                .ok_or_else(|| format!("'{part}': an index is written [N]"))?;
            let n: usize = rest[1..close]
                .parse()
                .map_err(|_| format!("'{part}': '{}' is not an index", &rest[1..close]))?;
            steps.push(Step::Index(n));
            rest = &rest[close + 1..];
        }
    }
    Ok(steps)
}

/// Where the walk is: a table item, a table of an array of tables, or a value.
enum Slot<'a> {
    Item(&'a mut Item),
    Table(&'a mut Table),
    Value(&'a mut Value),
}

/// Replaces `old` by `new`, keeping the whitespace and comments around it.
fn replace_value(old: &mut Value, mut new: Value) {
    *new.decor_mut() = old.decor().clone();
    *old = new;
}

fn set_in(slot: Slot<'_>, steps: &[Step], value: Value, at: &str) -> Result<(), String> {
    let Some((step, rest)) = steps.split_first() else {
        return Err("empty path".into());
    };
    match step {
        Step::Key(k) => {
            let here = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            match slot {
                Slot::Value(v) => {
                    let t = v
                        .as_inline_table_mut()
                        .ok_or_else(|| format!("{at} is a value, not a table"))?;
                    match (t.get_mut(k), rest.is_empty()) {
                        (Some(old), true) => replace_value(old, value),
                        (Some(old), false) => return set_in(Slot::Value(old), rest, value, &here),
                        (None, true) => {
                            t.insert(k, value);
                        }
                        (None, false) => {
                            t.insert(k, Value::InlineTable(Default::default()));
                            let new = t.get_mut(k).ok_or("insert failed")?;
                            return set_in(Slot::Value(new), rest, value, &here);
                        }
                    }
                    Ok(())
                }
                Slot::Item(item) => {
                    if item.is_none() {
                        *item = Item::Table(Table::new());
                    }
                    let t = item
                        .as_table_like_mut()
                        .ok_or_else(|| format!("{at} is a value, not a table"))?;
                    set_in_table(t, k, rest, value, &here)
                }
                Slot::Table(t) => set_in_table(t, k, rest, value, &here),
            }
        }
        Step::Index(i) => {
            let here = format!("{at}[{i}]");
            let out_of_range =
                |len: usize| format!("{at} has {len} entries, so there is no {here}");
            match slot {
                Slot::Item(Item::ArrayOfTables(a)) => {
                    let len = a.len();
                    let t = a.get_mut(*i).ok_or_else(|| out_of_range(len))?;
                    if rest.is_empty() {
                        return Err(format!("{here} is a table; name one of its fields"));
                    }
                    set_in(Slot::Table(t), rest, value, &here)
                }
                Slot::Item(Item::Value(v)) | Slot::Value(v) => {
                    let a = v
                        .as_array_mut()
                        .ok_or_else(|| format!("{at} is not a list"))?;
                    let len = a.len();
                    let e = a.get_mut(*i).ok_or_else(|| out_of_range(len))?;
                    if rest.is_empty() {
                        replace_value(e, value);
                        Ok(())
                    } else {
                        set_in(Slot::Value(e), rest, value, &here)
                    }
                }
                _ => Err(format!("{at} is not a list")),
            }
        }
    }
}

fn set_in_table(
    t: &mut dyn toml_edit::TableLike,
    k: &str,
    rest: &[Step],
    value: Value,
    here: &str,
) -> Result<(), String> {
    if rest.is_empty() {
        match t.get_mut(k) {
            Some(Item::Value(old)) => replace_value(old, value),
            Some(Item::None) | None => {
                t.insert(k, Item::Value(value));
            }
            Some(_) => return Err(format!("{here} is a table, not a value")),
        }
        return Ok(());
    }
    if t.get(k).is_none_or(|i| i.is_none()) {
        match rest.first() {
            Some(Step::Key(_)) => {
                t.insert(k, Item::Table(Table::new()));
            }
            _ => return Err(format!("{here} does not exist, so it has no entries")),
        }
    }
    let item = t.get_mut(k).ok_or("insert failed")?;
    set_in(Slot::Item(item), rest, value, here)
}

/// Whether the document holds the path.
fn doc_has(doc: &DocumentMut, steps: &[Step]) -> bool {
    enum R<'a> {
        I(&'a Item),
        T(&'a Table),
        V(&'a Value),
    }
    let mut at = R::I(doc.as_item());
    for s in steps {
        let table: Option<&dyn toml_edit::TableLike> = match &at {
            R::I(i) => i.as_table_like(),
            R::T(t) => Some(*t as &dyn toml_edit::TableLike),
            R::V(_) => None,
        };
        at = match (at, s) {
            (R::V(v), Step::Key(k)) => match v.as_inline_table().and_then(|t| t.get(k)) {
                Some(x) => R::V(x),
                None => return false,
            },
            (_, Step::Key(k)) => match table.and_then(|t| t.get(k)) {
                Some(x) if !x.is_none() => R::I(x),
                _ => return false,
            },
            (R::I(Item::ArrayOfTables(a)), Step::Index(n)) => match a.get(*n) {
                Some(t) => R::T(t),
                None => return false,
            },
            (R::I(Item::Value(v)) | R::V(v), Step::Index(n)) => {
                match v.as_array().and_then(|a| a.get(*n)) {
                    Some(x) => R::V(x),
                    None => return false,
                }
            }
            _ => return false,
        };
    }
    true
}

/// Removes the item at `steps` (its last step a key) from a document.
fn remove_in(root: &mut Item, steps: &[Step]) -> Result<(), String> {
    let Some((Step::Key(last), parents)) = steps.split_last() else {
        return Err("can only remove a field or a table by its name".into());
    };
    let mut item = root;
    for s in parents {
        item = match s {
            Step::Key(k) => item.get_mut(k.as_str()),
            Step::Index(i) => item.get_mut(*i),
        }
        .ok_or_else(|| "is not in the scenario's text".to_string())?;
    }
    item.as_table_like_mut()
        .and_then(|t| t.remove(last))
        .map(|_| ())
        .ok_or_else(|| "is not in the scenario's text".to_string())
}

fn path_text(steps: &[Step]) -> String {
    let mut out = String::new();
    for s in steps {
        match s {
            Step::Key(k) if out.is_empty() => out.push_str(k),
            Step::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// Reads a dotted path out of a TOML value tree.
fn get_in<'a>(mut v: &'a toml::Value, steps: &[Step]) -> Option<&'a toml::Value> {
    for s in steps {
        v = match s {
            Step::Key(k) => v.as_table()?.get(k)?,
            Step::Index(i) => v.as_array()?.get(*i)?,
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
    /// only if the whole scenario still parses.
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
        let parsed = value
            .trim()
            .parse::<Value>()
            .unwrap_or_else(|_| Value::from(value));
        self.set_value(path, parsed)?;
        self.overrides.push((path.to_string(), value.to_string()));
        Ok(())
    }

    /// [`set`](Self::set) with a number.
    pub fn set_f64(&mut self, path: &str, value: f64) -> Result<(), ScenarioError> {
        let v = Value::from(value);
        self.set_value(path, v)?;
        self.overrides.push((path.to_string(), value.to_string()));
        Ok(())
    }

    fn set_value(&mut self, path: &str, value: Value) -> Result<(), ScenarioError> {
        self.edit(path, |me, doc, steps| {
            // A list left to its default (an `rpy`, a `position`) is written
            // out with its current value first, so that one entry can be set.
            for i in 0..steps.len() {
                if matches!(steps.get(i + 1), Some(Step::Index(_))) && !doc_has(doc, &steps[..=i]) {
                    let current = me
                        .get(&path_text(&steps[..=i]))
                        .and_then(|v| v.to_string().parse::<Value>().ok());
                    if let Some(v) = current {
                        set_in(Slot::Item(doc.as_item_mut()), &steps[..=i], v, "")?;
                    }
                }
            }
            set_in(Slot::Item(doc.as_item_mut()), steps, value, "")
        })
    }

    /// Applies `change` to the text's document at the dotted `path`, and
    /// keeps the result only if the whole scenario still parses; errors name
    /// `path`.
    fn edit(
        &mut self,
        path: &str,
        change: impl FnOnce(&Self, &mut DocumentMut, &[Step]) -> Result<(), String>,
    ) -> Result<(), ScenarioError> {
        let bad = |reason: String| ScenarioError::Field {
            path: self.path.clone(),
            line: None,
            field: path.to_string(),
            reason,
        };
        let steps = parse_path(path).map_err(&bad)?;
        let mut doc: DocumentMut = self
            .text
            .parse()
            .map_err(|e: toml_edit::TomlError| bad(e.to_string()))?;
        change(self, &mut doc, &steps).map_err(&bad)?;
        let text = doc.to_string();
        let next = Scenario::from_str_at(&text, self.path.clone()).map_err(|e| match e {
            ScenarioError::Parse { message, .. } => bad(first_line(&message)),
            other => other,
        })?;
        self.spec = next.spec;
        self.text = text;
        Ok(())
    }

    /// Removes the field or table at a dotted `path`, so that its default
    /// applies (`drc.approach`: no approach; `drc.rate_filter`: none). It
    /// is an error when the path is not in the text or the scenario no
    /// longer parses without it; the change is kept only if it does.
    ///
    /// ```
    /// let mut s = delayref::scenario::Scenario::load(
    ///     concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/polish_ur5e.toml")).unwrap();
    /// s.unset("drc.approach").unwrap();
    /// assert!(s.get("drc.approach").is_none());
    /// assert!(s.unset("drc.approach").is_err());
    /// ```
    pub fn unset(&mut self, path: &str) -> Result<(), ScenarioError> {
        self.edit(path, |_, doc, steps| remove_in(doc.as_item_mut(), steps))
    }

    /// The value of the field at a dotted path, with defaults filled in
    /// where the schema has them as values (`None`: no such field, or an
    /// option left unset).
    pub fn get(&self, path: &str) -> Option<toml::Value> {
        let steps = parse_path(path).ok()?;
        let tree = toml::Value::try_from(&self.spec).ok()?;
        get_in(&tree, &steps).cloned()
    }

    /// The `--set` overrides applied so far, in order, as (path, value text).
    pub fn overrides(&self) -> &[(String, String)] {
        &self.overrides
    }

    /// The scenario's TOML text, with every override applied.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The scenario as it ran, as a file of its own: [`text`](Self::text)
    /// (every override applied, comments kept) with its file paths made
    /// absolute, under a header naming the source file and the overrides.
    /// `delayref run` writes it as `scenario.toml`, from which
    /// `delayref replay` rebuilds the cell without the original folder.
    pub fn resolved_toml(&self) -> String {
        let mut doc: DocumentMut = match self.text.parse() {
            Ok(doc) => doc,
            // The text parsed when it was loaded or last set.
            Err(_) => return self.text.clone(),
        };
        let urdf = self.folder().join(&self.spec.robot.get_ref().urdf);
        let urdf = urdf.canonicalize().unwrap_or(urdf);
        doc["robot"]["urdf"] = toml_edit::value(urdf.to_string_lossy().as_ref());
        if let Some(plant) = self
            .spec
            .plant
            .as_ref()
            .and_then(|p| p.get_ref().urdf.as_ref())
        {
            let path = self.folder().join(plant);
            let path = path.canonicalize().unwrap_or(path);
            doc["plant"]["urdf"] = toml_edit::value(path.to_string_lossy().as_ref());
        }
        for (i, o) in self.spec.environment.iter().enumerate() {
            if let super::spec::ShapeSpec::Mesh { file, .. } = &o.get_ref().shape {
                let path = self.folder().join(file);
                let path = path.canonicalize().unwrap_or(path);
                if let Some(t) = doc["environment"]
                    .as_array_of_tables_mut()
                    .and_then(|a| a.get_mut(i))
                {
                    if let Some(shape) = t.get_mut("shape").and_then(|x| x.as_inline_table_mut()) {
                        shape.insert("file", path.to_string_lossy().as_ref().into());
                    } else {
                        t["shape"]["file"] = toml_edit::value(path.to_string_lossy().as_ref());
                    }
                }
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
            for (p, v) in &self.overrides {
                header.push_str(&format!("#   --set {p}={v}\n"));
            }
        }
        header + &doc.to_string()
    }
}

/// The parser's message without its source excerpt (which would show the
/// edited document, not the user's file).
fn first_line(message: &str) -> String {
    let mut lines = message.lines().filter(|l| !l.trim().is_empty());
    let first = lines.next().unwrap_or_default();
    // toml's messages start with "TOML parse error at line …" then the
    // excerpt and the reason last.
    let last = message
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('|') && !l.contains("-->"))
        .unwrap_or(first);
    last.trim().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_into_steps() {
        assert_eq!(
            parse_path("drc.law[0].alpha").unwrap(),
            vec![
                Step::Key("drc".into()),
                Step::Key("law".into()),
                Step::Index(0),
                Step::Key("alpha".into())
            ]
        );
        assert!(parse_path("a..b").is_err());
        assert!(parse_path("a[x]").is_err());
        assert!(parse_path("a[1").is_err());
    }
}
