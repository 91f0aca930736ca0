//! The stability report as JSON: what `delayref stability --json` prints
//! and the Python package returns.

use super::*;

/// A [`StabilityReport`] as `delayref stability --json` prints it (and the
/// Python package's `Scenario.stability()` returns it).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ReportJson {
    /// The equilibrium: `t`, `q`, `path_variable`, `forces` by contact.
    pub equilibrium: EquilibriumJson,
    /// Eigenvalues `[re, im]`, largest real part first, 1/s.
    pub eigenvalues: Vec<[f64; 2]>,
    /// The configured α of the first law.
    pub alpha: f64,
    /// The bound in the searched range (null: none there).
    pub alpha_max: Option<f64>,
    /// The α range searched, 1/(N·s): `alpha_max = null` means no bound in it.
    pub alpha_range: [f64; 2],
    /// `1/α_max`, N.
    pub min_force: Option<f64>,
    /// `α_max / α`.
    pub margin: Option<f64>,
    /// The dominant mode.
    pub dominant_mode: DominantMode,
    /// `[α, max Re λ]` along the search.
    pub curve: Vec<[f64; 2]>,
    /// `|∂F_{k+1}/∂F_k|` through a contact that answers within a tick,
    /// sliding and sticking, per contact: above 1 the loop chatters there.
    pub rigid_contact_gains: Vec<RigidContactGain>,
}

/// The equilibrium part of [`ReportJson`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct EquilibriumJson {
    /// s.
    pub t: f64,
    /// Joint positions.
    pub q: Vec<f64>,
    /// s.
    pub path_variable: f64,
    /// Normal force by contact, N.
    pub forces: std::collections::BTreeMap<String, f64>,
}

impl From<&StabilityReport> for ReportJson {
    fn from(r: &StabilityReport) -> Self {
        Self {
            equilibrium: EquilibriumJson {
                t: r.equilibrium.t,
                q: r.equilibrium.q.clone(),
                path_variable: r.equilibrium.path_variable,
                forces: r.equilibrium.forces.iter().cloned().collect(),
            },
            eigenvalues: r.eigenvalues.iter().map(|(a, b)| [*a, *b]).collect(),
            alpha: r.alpha,
            alpha_max: r.alpha_max,
            alpha_range: [r.searched_range.0, r.searched_range.1],
            min_force: r.min_force,
            margin: r.margin,
            dominant_mode: r.dominant_mode.clone(),
            curve: r.curve.iter().map(|(a, b)| [*a, *b]).collect(),
            rigid_contact_gains: r.rigid_contact_gains.clone(),
        }
    }
}
