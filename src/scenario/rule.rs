//! The scenario file's own rules: what it refuses that no part of the
//! library owns (a value's range where the file, not a builder, reads it;
//! a rule between two of its fields; a name it resolves; an edit of its
//! tree). Each is a variant with its values, so a caller matches on the
//! rule, never on words; the words are only the [`Display`](std::fmt::Display).

use std::fmt;
use std::path::PathBuf;

use crate::field::FieldPath;

/// The bound a number broke ([`Rule::Range`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Bound {
    /// Finite and > 0.
    Positive,
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite and above another field's value (`name = value`, same unit).
    Above {
        /// The other field, as the file names it (`-approach_height`).
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

/// A rule of the scenario file's own (see the [module](self)).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Rule {
    /// A number, or a group read together (a point, a position and its
    /// angles), that must be finite is not.
    #[error("{} must be finite", Shown(.values))]
    NotFinite {
        /// The value(s) as given.
        values: Vec<f64>,
    },
    /// A number, or a group read together, outside its range.
    #[error("{}{unit} must be finite and {}", Shown(.values), BoundShown(*.bound, .unit))]
    Range {
        /// The value(s) as given.
        values: Vec<f64>,
        /// Their unit, with its leading space (`" m"`, `" kg·m²"`), or `""`.
        unit: &'static str,
        /// The bound broken.
        bound: Bound,
    },
    /// A list with a count it does not take (a gain per axis or one for all).
    #[error("needs {} values, got {got}", Either(.allowed))]
    Count {
        /// The counts it takes.
        allowed: &'static [usize],
        /// The count given.
        got: usize,
    },
    /// Too few entries.
    #[error("needs at least {need} entries, got {got}")]
    TooFew {
        /// The least it takes.
        need: usize,
        /// The count given.
        got: usize,
    },
    /// Principal moments of inertia that no body has (the triangle
    /// inequality).
    #[error("{moments:?} kg·m²: no moment may exceed the sum of the other two")]
    Triangle {
        /// The moments, kg·m².
        moments: [f64; 3],
    },
    /// Two fields that say the same thing in two ways, both given.
    #[error("give {0} or {1}, not both")]
    Exclusive(&'static str, &'static str),
    /// A field that means something only with another setting.
    #[error("needs {0}")]
    Requires(&'static str),
    /// A field that another setting requires, not given.
    #[error("required by {0}")]
    RequiredBy(&'static str),
    /// A contact to take from the first delay law, and no law.
    #[error("no contact named, and no delay law to take it from")]
    NoLaw,
    /// A file the scenario names that does not exist.
    #[error("file {} does not exist", .0.display())]
    NoFile(PathBuf),
    /// An environment object the scenario names that it does not have.
    #[error("no environment object '{name}' (objects: {})", .known.join(", "))]
    NoObject {
        /// The name given.
        name: String,
        /// The objects there are, a hole's parts (`<hole>_bottom`, …) among
        /// them.
        known: Vec<String>,
    },
    /// An insertion's approach that names a bore for the part it seats on.
    #[error("'{object}' is a bore: an insertion's approach plans on a hole's part (e.g. its bottom), not a bore")]
    Bore {
        /// The object named.
        object: String,
    },
    /// Not a ROS 2 name (`[ros2]`): a topic is absolute, `/` then tokens
    /// of `[A-Za-z0-9_]` not starting with a digit; a node name one token.
    #[error("'{name}' is not a ROS 2 name: a topic is '/' then tokens of letters, digits and '_', none starting with a digit, one '/' between them (e.g. /joint_states); a node name is one such token")]
    RosName {
        /// The name given.
        name: String,
    },
    /// A DDS domain beyond what one host allows.
    #[error("domain {id}: DDS allows 0 to 232 on one host")]
    DomainId {
        /// The domain given.
        id: u16,
    },
    /// A raster whose two directions are parallel: it spans no plane.
    #[error("the raster's u and v are parallel")]
    Parallel,
    /// An approach on a path that plans no surface to approach.
    #[error("needs a raster, a path on a surface (its surface is the planned one), a pose list with a surface, or an approach_insert path (its contact's object)")]
    NoPlannedSurface,
    /// A pose list that does not start at the tool's start pose.
    #[error("the first pose (line {line}) is {distance:.4} m and {degrees:.2}° from the tool's start pose; a pose list starts at the tool (within 1 mm and 1°)")]
    PoseStart {
        /// The first pose's line.
        line: u64,
        /// Its distance from the tool's start position, m.
        distance: f64,
        /// Its angle from the tool's start orientation, degrees.
        degrees: f64,
    },
    /// A joint that needs an effort limit the URDF does not give.
    #[error("joint '{joint}' has no effort limit in the URDF")]
    NoEffortLimit {
        /// The joint.
        joint: String,
    },
    /// A force sensor that does not carry the tool.
    #[error("'{frame}' is not on the tool's body ('{tool}'): the sensor must carry the tool")]
    OffTool {
        /// The sensor's frame.
        frame: String,
        /// The tool's frame.
        tool: String,
    },
    /// The edit of a path as if it held a value, where it holds a table.
    #[error("{0} is a table, not a value")]
    IsTable(FieldPath),
    /// A path that goes through a value as if it were a table.
    #[error("{0} is a value, not a table")]
    IsValue(FieldPath),
    /// An index into a field that is not a list.
    #[error("{0} is not a list")]
    NotList(FieldPath),
    /// An index into a list the file does not have.
    #[error("{0} does not exist, so it has no entries")]
    NoList(FieldPath),
    /// An index past a list's end.
    #[error("{list} has {len} entries, so there is no {list}[{index}]")]
    NoEntry {
        /// The list.
        list: FieldPath,
        /// Its length.
        len: usize,
        /// The index given.
        index: usize,
    },
    /// A removal of a list entry (only a field or a table is removed, by
    /// its name).
    #[error("can only remove a field or a table by its name")]
    RemoveEntry,
    /// A removal of a field that is not set.
    #[error("is not set")]
    NotSet,
    /// The spec, edited, does not read back into its types: a wrong type,
    /// an unknown field or a missing one (`toml`'s own message).
    #[error("{}", .0.message())]
    Schema(Box<toml::de::Error>),
    /// The spec has no TOML form (a value TOML cannot write).
    #[error("the spec has no TOML form: {0}")]
    NoToml(Box<toml::ser::Error>),
}

impl Rule {
    /// [`Rule::NotFinite`] of one value.
    pub fn not_finite(value: f64) -> Self {
        Rule::NotFinite {
            values: vec![value],
        }
    }

    /// [`Rule::Range`] of one value.
    pub fn range(value: f64, unit: &'static str, bound: Bound) -> Self {
        Rule::Range {
            values: vec![value],
            unit,
            bound,
        }
    }
}

/// One value bare, several as a list.
struct Shown<'a>(&'a [f64]);

impl fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            [x] => write!(f, "{x}"),
            xs => write!(f, "{xs:?}"),
        }
    }
}

/// A bound in words, with the unit of the value.
struct BoundShown<'a>(Bound, &'a str);

impl fmt::Display for BoundShown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Bound::Positive => f.write_str("> 0"),
            Bound::NonNegative => f.write_str("≥ 0"),
            Bound::Above { name, value } => write!(f, "above {name} = {value}{}", self.1),
        }
    }
}

/// `1 or 3`.
struct Either<'a>(&'a [usize]);

impl fmt::Display for Either<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, n) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(" or ")?;
            }
            write!(f, "{n}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rule_reads_as_its_values() {
        assert_eq!(Rule::not_finite(f64::NAN).to_string(), "NaN must be finite");
        assert_eq!(
            Rule::range(-0.01, " m", Bound::Positive).to_string(),
            "-0.01 m must be finite and > 0"
        );
        assert_eq!(
            Rule::range(
                -0.2,
                " m",
                Bound::Above {
                    name: "-approach_height",
                    value: -0.01
                }
            )
            .to_string(),
            "-0.2 m must be finite and above -approach_height = -0.01 m"
        );
        assert_eq!(
            Rule::Count {
                allowed: &[1, 3],
                got: 2
            }
            .to_string(),
            "needs 1 or 3 values, got 2"
        );
        assert_eq!(
            Rule::NotFinite {
                values: vec![0.0, f64::INFINITY]
            }
            .to_string(),
            "[0.0, inf] must be finite"
        );
    }
}
