//! Where each field of a scenario file is written: the line of every key,
//! table header and list entry, by dotted path, read once when the file is
//! loaded (from the spans of `toml`'s own parse; `toml_edit` only writes).
//!
//! The typed spec holds no spans: it is edited in memory (`--set`,
//! samples, Python), so a span could only describe the text it was parsed
//! from. An error carries its [`FieldPath`](crate::field::FieldPath); the
//! scenario layer looks the path up here and adds the line: that of the
//! value when the file writes it, else that of the nearest table or entry
//! that holds it (a field left to its default, or set with `--set`).

use std::collections::HashMap;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The lines of the fields a scenario file writes.
#[derive(Debug, Default)]
pub(crate) struct Lines(HashMap<String, usize>);

impl Lines {
    /// The lines of `text`'s fields (empty when it does not parse: then
    /// the parser's own message has the line).
    pub(crate) fn of(text: &str) -> Self {
        let mut out = Self::default();
        if let Ok(doc) = DeTable::parse(text) {
            // The byte offset each line starts at, searched once per field.
            let starts: Vec<usize> = std::iter::once(0)
                .chain(text.match_indices('\n').map(|(i, _)| i + 1))
                .collect();
            let line = |offset: usize| starts.partition_point(|&s| s <= offset);
            out.table(doc.get_ref(), "", &line);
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

    fn table(&mut self, t: &DeTable<'_>, at: &str, line: &impl Fn(usize) -> usize) {
        for (k, v) in t.iter() {
            let here = if at.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{at}.{}", k.get_ref())
            };
            self.0
                .entry(here.clone())
                .or_insert_with(|| line(k.span().start));
            self.value(v, &here, line);
        }
    }

    fn value(&mut self, v: &Spanned<DeValue<'_>>, at: &str, line: &impl Fn(usize) -> usize) {
        match v.get_ref() {
            DeValue::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    let here = format!("{at}[{i}]");
                    self.0
                        .entry(here.clone())
                        .or_insert_with(|| line(x.span().start));
                    self.value(x, &here, line);
                }
            }
            DeValue::Table(t) => self.table(t, at, line),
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
