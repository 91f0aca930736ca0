//! The study file: what varies (`[[vary]]`) and what counts as success
//! (`[success]`). Errors are `file:line: field: reason`.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

/// A distribution of one field's draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
    /// Normal with `mean` and standard deviation `std`.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
    /// `exp` of a uniform draw on `[ln low, ln high]` (`0 < low`).
    LogUniform {
        /// Lower end.
        low: f64,
        /// Upper end.
        high: f64,
    },
}

/// How a draw changes its field.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Apply {
    /// The field becomes the draw.
    #[default]
    Value,
    /// The field is multiplied by the draw (`×0.3` to `×3`).
    Scale,
    /// The draw is added to the field (`±5 mm`).
    Offset,
}

/// One `[[vary]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// The dotted path (`environment[0].stiffness`, `plant.payload.mass`).
    pub field: String,
    /// Its distribution.
    pub dist: Distribution,
    /// How the draw applies.
    pub apply: Apply,
}

/// What counts as a successful run. `Default` is the one source of the
/// defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Success {
    /// `|Σ c(F̄) − 1|` at most this, over the last half of the contact
    /// (0.05: the force within ±5 % of a linear law's `1/α`).
    pub force_tolerance: f64,
    /// Completion no later than this times the planned time (1.2).
    pub completion_factor: f64,
}

impl Default for Success {
    fn default() -> Self {
        Self {
            force_tolerance: 0.05,
            completion_factor: 1.2,
        }
    }
}

/// A parsed study file.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// The varied fields, in draw order.
    pub vary: Vec<Vary>,
    /// The tolerances.
    pub success: Success,
}

/// A study file that cannot be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// The file could not be read.
    #[error("cannot read study {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A field is missing, unknown or out of range.
    #[error("{path}:{line}: {field}: {reason}")]
    Field {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The field.
        field: String,
        /// Why.
        reason: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    #[serde(default)]
    vary: Vec<Spanned<VaryFile>>,
    #[serde(default)]
    success: Option<SuccessFile>,
}

impl VaryFile {
    /// The entry checked; `err(field, reason)` names one of its fields.
    fn checked(&self, err: &dyn Fn(&str, String) -> StudyError) -> Result<Vary, StudyError> {
        let need = |x: Option<f64>, what: &str| {
            x.filter(|x| x.is_finite())
                .ok_or_else(|| err(what, "a finite number is needed".into()))
        };
        let dist = match self.dist {
            DistName::Uniform | DistName::Loguniform => {
                let (low, high) = (need(self.low, "low")?, need(self.high, "high")?);
                if high < low {
                    return Err(err("high", format!("{high} is below low = {low}")));
                }
                if matches!(self.dist, DistName::Loguniform) {
                    if low <= 0.0 {
                        return Err(err("low", format!("{low} must be > 0 for loguniform")));
                    }
                    Distribution::LogUniform { low, high }
                } else {
                    Distribution::Uniform { low, high }
                }
            }
            DistName::Normal => {
                let (mean, std) = (need(self.mean, "mean")?, need(self.std, "std")?);
                if std < 0.0 {
                    return Err(err("std", format!("{std} must be ≥ 0")));
                }
                Distribution::Normal { mean, std }
            }
        };
        if self.field.trim().is_empty() {
            return Err(err("field", "empty".into()));
        }
        Ok(Vary {
            field: self.field.clone(),
            dist,
            apply: self.apply,
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VaryFile {
    field: String,
    dist: DistName,
    #[serde(default)]
    low: Option<f64>,
    #[serde(default)]
    high: Option<f64>,
    #[serde(default)]
    mean: Option<f64>,
    #[serde(default)]
    std: Option<f64>,
    #[serde(default)]
    apply: Apply,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum DistName {
    Uniform,
    Normal,
    Loguniform,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SuccessFile {
    #[serde(default)]
    force_tolerance: Option<f64>,
    #[serde(default)]
    completion_factor: Option<f64>,
}

impl Study {
    /// Reads and checks a study file.
    pub fn load(path: &Path) -> Result<Self, StudyError> {
        let text = std::fs::read_to_string(path).map_err(|source| StudyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses study text as if it were the file `path` (for messages).
    pub fn parse(text: &str, path: &Path) -> Result<Self, StudyError> {
        let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
        let field_error = |line: usize, field: &str, reason: String| StudyError::Field {
            path: path.to_path_buf(),
            line,
            field: field.to_string(),
            reason,
        };
        let file: StudyFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(1, |s| line_of(s.start));
            field_error(line, "study", e.message().to_string())
        })?;
        let mut vary = Vec::new();
        for (i, v) in file.vary.iter().enumerate() {
            let line = line_of(v.span().start);
            let err = |what: &str, reason: String| {
                field_error(line, &format!("vary[{i}].{what}"), reason)
            };
            vary.push(v.get_ref().checked(&err)?);
        }
        let d = Success::default();
        let success = match file.success {
            None => d,
            Some(s) => Success {
                force_tolerance: s.force_tolerance.unwrap_or(d.force_tolerance),
                completion_factor: s.completion_factor.unwrap_or(d.completion_factor),
            },
        };
        let usable = success.force_tolerance.is_finite()
            && success.force_tolerance > 0.0
            && success.completion_factor.is_finite()
            && success.completion_factor >= 1.0;
        if !usable {
            return Err(field_error(
                1,
                "success",
                "force_tolerance must be > 0 and completion_factor ≥ 1".into(),
            ));
        }
        Ok(Self { vary, success })
    }
}
