//! Scenario files: a whole cell (robot, tool, environment, path, delay
//! laws, inner loop, limits, simulation, outputs) in TOML, loaded into the
//! library's types. The schema is [`spec`]; every field is documented in
//! `scenarios/README.md`.
//!
//! Errors name the file, a line and the field, e.g.
//! `scenarios/x.toml:12: environment[0].stiffness: -5 must be finite and
//! non-negative`: the line the file writes the value on, else that of the
//! table holding it. The cause stays typed ([`Reason`]).
//! Relative paths resolve against the scenario file's folder.

mod build;
mod check;
mod lines;
mod numbers;
pub mod ros2;
pub mod rule;
mod run;
mod set;
pub mod spec;
mod tool;
mod write;

pub use crate::cell::{Cell, ContactSummary, Summary};
pub use rule::{Bound, Rule};
pub use run::{RunError, ScenarioRun, RESOLVED_FILE};
pub use set::Override;
pub use spec::ScenarioSpec;
pub use tool::MountedTool;

use std::path::{Path, PathBuf};

/// A scenario that could not be loaded or built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file of the scenario's run could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown field, wrong type, missing
    /// field); the parser's message has the line and column.
    #[error("{}: {}", path.display(), source.to_string().trim_end())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's error (boxed, as [`Reason`]'s are).
        source: Box<toml::de::Error>,
    },
    /// A field has a bad value.
    #[error("{}{}: {field}: {reason}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Field {
        /// The file.
        path: PathBuf,
        /// Line of the value at fault, 1-based, or of the table that holds
        /// it when the file does not write it; `None` when neither is in
        /// the file.
        line: Option<usize>,
        /// Dotted field path, e.g. `environment[1].stiffness`.
        field: String,
        /// What is wrong: the owner's error, unchanged, or the file's rule.
        reason: Reason,
    },
}

/// Why a field of a scenario is refused: the error of the part that owns
/// the value, unchanged (match on it, or follow
/// [`source`](std::error::Error::source)), or a rule of the file's own.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Reason {
    /// The cell's builder refused the setting: the owner's
    /// [`Fault`](crate::cell::Fault).
    #[error(transparent)]
    Cell(Box<crate::cell::Fault>),
    /// The cell could not be built for a reason that is no one setting's.
    #[error(transparent)]
    Build(Box<crate::cell::CellError>),
    /// The robot model refused it (a URDF, a frame name, a limit).
    #[error(transparent)]
    Model(Box<crate::model::ModelError>),
    /// Kinematics refused it.
    #[error(transparent)]
    Dynamics(Box<crate::dynamics::DynamicsError>),
    /// A mesh file could not be read.
    #[error(transparent)]
    Mesh(Box<crate::contact::mesh::MeshError>),
    /// The plant's model change refused it.
    #[error(transparent)]
    Plant(Box<crate::sim::PlantModelError>),
    /// A dotted path that does not parse (`--set`, `Scenario.set`).
    #[error(transparent)]
    Syntax(Box<crate::field::PathSyntax>),
    /// The simulator refused it (a sensor setting): said without the
    /// setting's name, which the field gives.
    #[error("{}", sim_reason(.0))]
    Sim(Box<crate::sim::SimError>),
    /// The plant's settings refused it: said without the setting's name,
    /// which the field gives.
    #[error("{}", .0.reason)]
    PlantSetting(Box<crate::sim::PlantError>),
    /// A path's or timing law's constructor refused its parameter.
    #[error(transparent)]
    Path(Box<crate::path::PathError>),
    /// A pose list's file is malformed (`file:line: reason`).
    #[error(transparent)]
    Poses(Box<crate::path::PoseListError>),
    /// The plan check could not check the plan (its settings, or a path
    /// with no length): a setting's said without its name, which the
    /// field gives.
    #[error("{}", check_reason(.0))]
    Check(Box<crate::plan_check::CheckError>),
    /// A rule of the file's own: a type or field the parser refused, a
    /// name it resolves, a rule between two of its fields ([`Rule`]).
    #[error(transparent)]
    Rule(Box<Rule>),
}

/// The owners' errors are boxed: a [`ScenarioError`] stays small on the
/// `Ok` path of every `Result` that carries it.
macro_rules! reason_from_boxed {
    ($($t:ty => $v:ident),* $(,)?) => {$(
        impl From<$t> for Reason {
            fn from(e: $t) -> Self {
                Reason::$v(Box::new(e))
            }
        }
    )*};
}
reason_from_boxed!(crate::model::ModelError => Model, crate::dynamics::DynamicsError => Dynamics,
    crate::contact::mesh::MeshError => Mesh, crate::sim::PlantModelError => Plant,
    crate::field::PathSyntax => Syntax, crate::path::PathError => Path,
    crate::sim::SimError => Sim, crate::sim::PlantError => PlantSetting, Rule => Rule,
    crate::plan_check::CheckError => Check);

fn check_reason(e: &crate::plan_check::CheckError) -> String {
    match e {
        crate::plan_check::CheckError::Settings(s) => format!("{} {}", s.value, s.rule),
        other => other.to_string(),
    }
}

fn sim_reason(e: &crate::sim::SimError) -> String {
    match e {
        crate::sim::SimError::Setting { reason, .. } => reason.clone(),
        other => other.to_string(),
    }
}

/// A loaded scenario: its typed spec, edited in memory, and where it came
/// from.
///
/// The file is parsed once. [`set`](Self::set) and [`unset`](Self::unset)
/// change [`spec`](Self::spec) itself, never the text; the text is
/// written again only as output ([`text`](Self::text),
/// [`resolved_toml`](Self::resolved_toml)). A clone (a Monte-Carlo sample,
/// a sweep's cell) copies the spec and shares the rest.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The typed spec, every override applied.
    pub spec: ScenarioSpec,
    /// The file.
    pub path: PathBuf,
    /// Its text as loaded, before any override.
    source: std::sync::Arc<str>,
    /// The line of each field the file writes (for `file:line`).
    lines: std::sync::Arc<lines::Lines>,
    /// Overrides applied with [`set`](Self::set) and [`unset`](Self::unset), in order.
    overrides: Vec<Override>,
    /// URDFs read by this scenario and its clones (Monte-Carlo samples,
    /// sweep cells), shared: see [`LoadedModels`].
    loaded: std::sync::Arc<LoadedModels>,
}

/// The URDFs a scenario and its clones have read, each with what it was
/// read with (the file, its modification time, the load options), as
/// read: before `[limits]` and `[tool]`, which every build applies to its
/// copy. A sample that changes the locks, or a file that changed on disk,
/// reads the URDF again. The lock is taken once per build, never in a
/// control loop.
#[derive(Default)]
pub(crate) struct LoadedModels(std::sync::Mutex<Vec<(LoadKey, crate::model::Model)>>);

impl std::fmt::Debug for LoadedModels {
    /// The files kept, not their models (a scenario's `Debug` stays short).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let store = self.0.lock().unwrap_or_else(|p| p.into_inner());
        f.debug_list()
            .entries(store.iter().map(|(k, _)| &k.0))
            .finish()
    }
}

/// What a URDF was read with.
type LoadKey = (
    PathBuf,
    Option<std::time::SystemTime>,
    crate::model::LoadOptions,
);

/// The most URDFs kept (the robot's and a plant's own, with room to spare).
const LOADED_MODELS: usize = 4;

impl LoadedModels {
    /// The model of `path` read with `options`, from the store or read now.
    pub(crate) fn get(
        &self,
        path: &Path,
        options: &crate::model::LoadOptions,
    ) -> Result<crate::model::Model, crate::model::ModelError> {
        let modified = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        let key = (path.to_path_buf(), modified, options.clone());
        // A poisoned store (a panic elsewhere while it was held) is read
        // past: each entry was pushed whole.
        let mut store = self.0.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, m)) = store.iter().find(|(k, _)| *k == key) {
            return Ok(m.clone());
        }
        let model = crate::model::Model::from_urdf_file_with(path, options)?;
        if store.len() >= LOADED_MODELS {
            store.remove(0);
        }
        store.push((key, model.clone()));
        Ok(model)
    }

    /// How many URDFs are kept.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.0.lock().map_or(0, |s| s.len())
    }
}

impl Scenario {
    /// Reads and parses a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&path).map_err(|source| ScenarioError::Io {
            path: path.clone(),
            source,
        })?;
        Self::from_str_at(&text, path)
    }

    /// Parses scenario text as if it were the file `path` (for relative paths and messages).
    pub fn from_str_at(text: &str, path: PathBuf) -> Result<Self, ScenarioError> {
        let parse_error = |source| ScenarioError::Parse {
            path: path.clone(),
            source: Box::new(source),
        };
        let spec: ScenarioSpec = toml::from_str(text).map_err(parse_error)?;
        let me = Self {
            spec,
            path: path.clone(),
            source: text.into(),
            lines: std::sync::Arc::new(lines::Lines::of(text)),
            overrides: Vec::new(),
            loaded: Default::default(),
        };
        // The spec's tree has the file's paths (and finite defaults).
        let tree = write::tree_of(&me.spec).map_err(|r| me.field_error("scenario", r))?;
        if let Some((field, x)) = numbers::first_non_finite(&tree, &crate::field::FieldPath::root())
        {
            return Err(me.field_error(field.to_string(), Rule::not_finite(x)));
        }
        Ok(me)
    }

    /// The text as loaded, before any override: with [`overrides`](Self::overrides)
    /// and the `path` field it rebuilds the scenario (how the Python
    /// package pickles one).
    pub fn source_text(&self) -> &str {
        &self.source
    }

    /// The folder relative paths resolve against.
    pub fn folder(&self) -> PathBuf {
        self.path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    }

    /// A bad value of `field` (the dotted form), at the line the file
    /// writes it or the table that holds it.
    pub(crate) fn field_error(
        &self,
        field: impl Into<String>,
        reason: impl Into<Reason>,
    ) -> ScenarioError {
        let field = field.into();
        ScenarioError::Field {
            path: self.path.clone(),
            line: self.lines.line(&field),
            field,
            reason: reason.into(),
        }
    }
}

/// The scenario file's schema as JSON Schema (draft 2020-12), derived from
/// [`ScenarioSpec`]'s serde types: every table, field, variant and
/// default the parser accepts. Editors validate scenario files with it
/// (`delayref schema`), and `delayref.mujoco`'s tests walk it.
pub fn schema() -> serde_json::Value {
    serde_json::to_value(schemars::schema_for!(ScenarioSpec)).unwrap_or(serde_json::Value::Null)
}

#[cfg(test)]
mod tests {
    use super::Scenario;

    #[test]
    fn clones_share_the_urdf_they_read_and_a_new_lock_reads_it_again() {
        let s = Scenario::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scenarios/polish_ur5e.toml"
        ))
        .unwrap();
        assert_eq!(s.loaded.len(), 0);
        let mut a = s.clone();
        a.set("environment[0].stiffness", "2e4").unwrap();
        let cell_a = a.build().unwrap();
        assert_eq!(s.loaded.len(), 1, "the clone's read is the original's");
        let cell_b = s.clone().build().unwrap();
        assert_eq!(s.loaded.len(), 1, "read once for both");
        // The copies are the same model, each with its own buffers.
        assert_eq!(cell_a.model().nv(), cell_b.model().nv());
        assert_eq!(
            cell_a.model().limits().effort,
            cell_b.model().limits().effort
        );
        // Locking a joint is another model: read again (the build then
        // stops at the initial q's length).
        let mut c = s.clone();
        c.set("robot.lock.wrist_3_joint", "0.0").unwrap();
        assert!(c.build().is_err());
        assert_eq!(s.loaded.len(), 2);
    }
}
