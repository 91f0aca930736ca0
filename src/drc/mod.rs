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

mod builder;
mod controller;
mod law;
mod limiter;
mod path_variable;

pub use builder::{DrcBuilder, DrcError, LAW_CHECK_FORCE};
pub use controller::{DelayMode, DrcController, DrcSignals};

/// The recommended cut-off of the DRC's low-pass on the measured forces
/// (`drc.force_filter`, [`DrcBuilder::force_filter`]), Hz. Against
/// MuJoCo's stiff, frictional table the unfiltered polishing loop chatters
/// between 0 and 20 N at 10 N, and at 5 N even without friction; 50 Hz
/// removes it (`docs/validation.md`) while staying well above the force
/// loop's own bandwidth (the paper's loop settles in seconds) and well
/// below the 1 kHz control rate (the filter's explicit-Euler step needs
/// `2π f_c · period < 1`). The filter is not yet on by default: the
/// stability analysis of the filtered loop fails on some polishing variants
/// that it answers unfiltered, which has to be understood first.
pub const RECOMMENDED_FORCE_FILTER_HZ: f64 = 50.0;
pub use law::{check_law, Deadband, DelayLaw, LawConfig, LawError, Linear, Saturating};
pub use path_variable::PathVariable;
