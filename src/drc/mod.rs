//! Delayed Reference Control: delay laws, the path variable and the DRC
//! controller.
//!
//! The reference is `x_d = g(l)` with the path variable `l = t − t₀ − T`,
//! and the delay `T = ∫ Σᵢ cᵢ(Fᵢ) dt` grows with the measured contact forces
//! (paper eqs. 3–5). Hence `l̇ = 1 − Σᵢ cᵢ(Fᵢ)`:
//!
//! * with no contact, `l̇ = 1`, `T` stays exactly 0 and the reference is the
//!   planned one;
//! * when force builds, `l̇ < 1`: the reference slows, stops (`Σc = 1`) or
//!   **backs up** (`Σc > 1`, `l̇ < 0`), as in the paper;
//! * at equilibrium `Σᵢ cᵢ(Fᵢ) = 1`; for one linear law `c = αF` that is
//!   `F = 1/α` (eq. 7), whatever the stiffness.
//!
//! Before the path starts (`l < 0`, possible when the reference backs up past
//! its start) and after it ends (`l ≥ l_f`) the reference holds the end
//! point with zero velocity; `T` keeps integrating, so a force at the end of
//! the path still backs the reference up.

mod controller;
mod law;
mod path_variable;

pub use controller::{DelayMode, DrcController, DrcSignals};
pub use law::{check_law, Deadband, DelayLaw, LawConfig, LawError, Linear, Saturating};
pub use path_variable::PathVariable;
