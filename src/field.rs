//! [`FieldPath`]: where a setting sits in a cell's description, as a typed
//! path from the top: `drc.law[0].alpha`, `environment[1].stiffness`.
//!
//! Errors carry one from the layer that owns the setting up: the owner
//! names its own field (`alpha`), each layer above puts its part in front
//! (`drc`, `law[0]`), and the scenario layer only adds `file:line`. The
//! path is built on the error path only; nothing in a control loop makes
//! one. Its text is the scenario file's dotted form, which `--set`,
//! `Scenario.set` and the error messages share.

use std::borrow::Cow;
use std::fmt;

/// One step of a [`FieldPath`]: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Segment {
    /// A key (`drc`, `alpha`). A key may hold dots (`stall.window`) where
    /// its owner names a nested field in one piece.
    Key(Cow<'static, str>),
    /// An index into an array of tables (`law[0]`).
    Index(usize),
}

/// Why a dotted path does not parse ([`FieldPath::parse`]); each names the
/// part of the path at fault.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PathSyntax {
    /// An empty key, or one with characters a key does not have.
    #[error("'{0}' is not a field name")]
    NotAName(String),
    /// An index not written `[N]`.
    #[error("'{0}': an index is written [N]")]
    Unclosed(String),
    /// What is between the brackets is not a number.
    #[error("'{part}': '{index}' is not an index")]
    NotAnIndex {
        /// The path's part (`law[x]`).
        part: String,
        /// What stood between the brackets.
        index: String,
    },
}

/// Where a setting sits, from the top of the cell's description.
///
/// ```
/// use delayref::field::FieldPath;
/// let alpha = FieldPath::key("alpha").under_index("law", 0).under("drc");
/// assert_eq!(alpha.to_string(), "drc.law[0].alpha");
/// assert_eq!(alpha.head(), Some("drc"));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default)]
pub struct FieldPath(Vec<Segment>);

impl FieldPath {
    /// The empty path: the whole description.
    pub fn root() -> Self {
        Self(Vec::new())
    }

    /// A path of these segments.
    pub fn from_segments(segments: Vec<Segment>) -> Self {
        Self(segments)
    }

    /// A path of one key.
    pub fn key(key: impl Into<Cow<'static, str>>) -> Self {
        Self(vec![Segment::Key(key.into())])
    }

    /// Parses the dotted form (`drc.law[0].alpha`), as `--set` and
    /// `Scenario.set` take it. A key is ASCII letters, digits, `_` and `-`.
    pub fn parse(text: &str) -> Result<Self, PathSyntax> {
        let mut out = Vec::new();
        for part in text.split('.') {
            let (key, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            let key_ok = !key.is_empty()
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !key_ok {
                return Err(PathSyntax::NotAName(part.to_string()));
            }
            out.push(Segment::Key(Cow::Owned(key.to_string())));
            while !rest.is_empty() {
                let Some(end) = rest.strip_prefix('[').and_then(|r| r.find(']')) else {
                    return Err(PathSyntax::Unclosed(part.to_string()));
                };
                let index = &rest[1..=end];
                let n = index.parse().map_err(|_| PathSyntax::NotAnIndex {
                    part: part.to_string(),
                    index: index.to_string(),
                })?;
                out.push(Segment::Index(n));
                rest = &rest[end + 2..];
            }
        }
        Ok(Self(out))
    }

    /// This path below the key `key`: `alpha` under `law` is `law.alpha`.
    pub fn under(mut self, key: impl Into<Cow<'static, str>>) -> Self {
        self.0.insert(0, Segment::Key(key.into()));
        self
    }

    /// This path below element `index` of the array `key`: `alpha` under
    /// (`law`, 0) is `law[0].alpha`.
    pub fn under_index(mut self, key: impl Into<Cow<'static, str>>, index: usize) -> Self {
        self.0.insert(0, Segment::Index(index));
        self.0.insert(0, Segment::Key(key.into()));
        self
    }

    /// This path below another: `alpha` under `drc.law[0]` is `drc.law[0].alpha`.
    pub fn under_path(self, parent: &FieldPath) -> Self {
        let mut out = parent.0.clone();
        out.extend(self.0);
        Self(out)
    }

    /// `key` appended: `drc` then `rate_filter` is `drc.rate_filter`.
    pub fn then(mut self, key: impl Into<Cow<'static, str>>) -> Self {
        self.0.push(Segment::Key(key.into()));
        self
    }

    /// `[index]` appended.
    pub fn at(mut self, index: usize) -> Self {
        self.0.push(Segment::Index(index));
        self
    }

    /// The segments, from the top.
    pub fn segments(&self) -> &[Segment] {
        &self.0
    }

    /// The first key (the section: `drc`, `environment`), if the path
    /// starts with one.
    pub fn head(&self) -> Option<&str> {
        match self.0.first() {
            Some(Segment::Key(k)) => Some(k.split('.').next().unwrap_or(k)),
            _ => None,
        }
    }

    /// The index after the first key (`environment[2]` → 2), if any.
    pub fn head_index(&self) -> Option<usize> {
        match self.0.get(1) {
            Some(Segment::Index(i)) => Some(*i),
            _ => None,
        }
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(k) if i == 0 => write!(f, "{k}")?,
                Segment::Key(k) => write!(f, ".{k}")?,
                Segment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dotted_form_round_trips() {
        for text in [
            "drc.law[0].alpha",
            "environment[12].shape.radius",
            "sim",
            "a[1][2].b",
        ] {
            assert_eq!(FieldPath::parse(text).unwrap().to_string(), text);
        }
        for bad in ["", "a..b", "a[x]", "a[1", "[0]", "a[1]b", "a b", "a[-1]"] {
            assert!(FieldPath::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn layers_put_their_part_in_front() {
        let p = FieldPath::key("stall.window")
            .under("watchdog")
            .under("drc");
        assert_eq!(p.to_string(), "drc.watchdog.stall.window");
        assert_eq!(p.head(), Some("drc"));
        let q = FieldPath::key("stiffness").under_index("environment", 3);
        assert_eq!((q.head(), q.head_index()), (Some("environment"), Some(3)));
        assert_eq!(
            FieldPath::key("x").under_path(&FieldPath::key("a").at(1)),
            FieldPath::parse("a[1].x").unwrap()
        );
        assert_eq!(FieldPath::root().to_string(), "");
    }
}
