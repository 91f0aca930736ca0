//! Where each field of a scenario file is written: the line of every key,
//! table header and list entry, by dotted path, read once when the file is
//! loaded.
//!
//! The typed spec holds no spans: it is edited in memory (`--set`,
//! samples, Python), so a span could only describe the text it was parsed
//! from. An error carries its [`FieldPath`](crate::field::FieldPath); the
//! scenario layer looks the path up here and adds the line: that of the
//! value when the file writes it, else that of the nearest table or entry
//! that holds it (a field left to its default, or set with `--set`).

use std::collections::HashMap;

use toml_edit::{Document, Item, TableLike, Value};

/// The lines of the fields a scenario file writes.
#[derive(Debug, Default)]
pub(crate) struct Lines(HashMap<String, usize>);

impl Lines {
    /// The lines of `text`'s fields (empty when it does not parse: then
    /// the parser's own message has the line).
    pub(crate) fn of(text: &str) -> Self {
        let mut out = Self::default();
        if let Ok(doc) = Document::parse(text) {
            let line = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
            out.table(doc.as_table(), "", &line);
        }
        out
    }

    /// The line of `field` (the dotted form), or of the nearest field that
    /// holds it.
    pub(crate) fn line(&self, field: &str) -> Option<usize> {
        let mut at = field;
        loop {
            if let Some(l) = self.0.get(at) {
                return Some(*l);
            }
            at = &at[..at.rfind(['.', '['])?];
        }
    }

    fn put(
        &mut self,
        path: String,
        span: Option<std::ops::Range<usize>>,
        line: &impl Fn(usize) -> usize,
    ) {
        if let Some(s) = span {
            self.0.entry(path).or_insert_with(|| line(s.start));
        }
    }

    fn table(&mut self, t: &dyn TableLike, at: &str, line: &impl Fn(usize) -> usize) {
        for (k, item) in t.iter() {
            let here = if at.is_empty() {
                k.to_string()
            } else {
                format!("{at}.{k}")
            };
            let key_span = t.key(k).and_then(|k| k.span());
            match item {
                Item::Value(v) => {
                    self.put(here.clone(), key_span.or_else(|| v.span()), line);
                    self.value(v, &here, line);
                }
                Item::Table(sub) => {
                    self.put(here.clone(), sub.span().or(key_span), line);
                    self.table(sub, &here, line);
                }
                Item::ArrayOfTables(a) => {
                    for (i, sub) in a.iter().enumerate() {
                        let entry = format!("{here}[{i}]");
                        self.put(here.clone(), sub.span(), line);
                        self.put(entry.clone(), sub.span(), line);
                        self.table(sub, &entry, line);
                    }
                }
                Item::None => {}
            }
        }
    }

    fn value(&mut self, v: &Value, at: &str, line: &impl Fn(usize) -> usize) {
        match v {
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    let here = format!("{at}[{i}]");
                    self.put(here.clone(), x.span(), line);
                    self.value(x, &here, line);
                }
            }
            Value::InlineTable(t) => self.table(t, at, line),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Lines;

    #[test]
    fn a_field_has_its_own_line_or_that_of_what_holds_it() {
        let text = "# c\n[sim]\ndt = 0.001\n\n[[environment]]\nname = \"a\"\n\
                    position = [\n  0.0,\n  1.0,\n]\nshape = { kind = \"sphere\", radius = 0.1 }\n\
                    [[environment]]\nname = \"b\"\n";
        let l = Lines::of(text);
        assert_eq!(l.line("sim"), Some(2));
        assert_eq!(l.line("sim.dt"), Some(3));
        assert_eq!(l.line("sim.integrator"), Some(2), "a default: its table");
        assert_eq!(l.line("environment[0]"), Some(5));
        assert_eq!(l.line("environment[0].position"), Some(7));
        assert_eq!(l.line("environment[0].position[1]"), Some(9));
        assert_eq!(l.line("environment[0].shape.radius"), Some(11));
        assert_eq!(l.line("environment[1].name"), Some(13));
        assert_eq!(l.line("environment[1].stiffness"), Some(12));
        assert_eq!(l.line("qp.tolerance"), None, "not in the file");
        assert_eq!(Lines::of("[a\n").line("a"), None);
    }
}
