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
//!
//! # Files
//!
//! The controller is a sequence of stages, each in its file with its state
//! block ([`stage`] has the table, the order and how to add one):
//! * `controller.rs`: [`DrcController`], its tick as the stages' calls,
//!   and the [`Controller`](crate::control::Controller) contract;
//! * `builder.rs`: [`DrcBuilder`], every option's default and check, and
//!   the stages' blocks laid out in their order;
//! * `stage.rs`: [`stage::Block`], the layout, and [`ForceStage`], a
//!   user's stage in front of the laws;
//! * `path_variable.rs`: [`PathVariable`] and the delay stage (`T`, the laws);
//! * `law.rs`: the [`DelayLaw`]s and [`check_law`];
//! * `force_source.rs`: force sensing, the exact contacts or the wrist
//!   sensor ([`ForceSensing`]);
//! * `forces.rs`: the tick's one walk over the contacts;
//! * `filter.rs`: the force filter and the rate filter;
//! * `reference.rs`: [`DelayMode`] and the inner loop's reference;
//! * `approach.rs`: the approach's plan and its slowdown;
//! * `search.rs`: the hole search ([`SpiralSearch`]);
//! * `safety.rs`: the watchdog, the hold clock and the torque-rate limit;
//! * `limiter.rs`: the torque limiter (the QP and torque-aware timing);
//! * `contact_name.rs`: contacts by name ([`UnknownContact`]).

pub mod approach;
mod builder;
mod contact_name;
mod controller;
mod filter;
mod force_source;
mod forces;
mod law;
mod limiter;
mod path_variable;
mod reference;
mod safety;
mod search;
pub mod stage;

pub use builder::{
    CutOff, DrcBuilder, DrcError, EstimateFault, NeedsTorque, SearchSettings, SensorFault,
};
pub(crate) use contact_name::find_contact;
pub use contact_name::UnknownContact;
pub use controller::{DrcController, DrcSignals, SafetyReport, SetLawError};
pub use force_source::{
    ForceEstimation, ForceSensing, RECOMMENDED_ESTIMATE_TARE, RECOMMENDED_OBSERVER_GAIN,
    RECOMMENDED_SENSOR_LOWPASS_HZ, RECOMMENDED_TARE_SPEED,
};
pub use forces::ContactDelay;
pub use reference::DelayMode;
pub use safety::{
    HoldReason, NoContactSettings, StallSettings, TorqueRateLimit, Touch, TriggerCounts, Watchdog,
    WatchdogSettings, STALLED_RATE,
};
pub use search::SearchFault;
pub use search::SpiralSearch;
pub use stage::ForceStage;

/// A cut-off for the DRC's optional low-pass on the measured forces
/// (`drc.force_filter`, [`DrcBuilder::force_filter`]), Hz. It also removes
/// the chatter against MuJoCo's stiff table (docs/validation.md), but its
/// lag closes a loop of its own against a stiff, lightly damped contact
/// (10⁶ N/m with 2000 N·s/m in delayref's simulator), which the rate filter
/// ([`RECOMMENDED_RATE_FILTER_HZ`]) does not. The filter's explicit-Euler
/// step needs `2π f_c · period < 1`.
pub const RECOMMENDED_FORCE_FILTER_HZ: f64 = 50.0;

/// The recommended cut-off of the rate filter ([`DrcBuilder::rate_filter`],
/// `drc.rate_filter`) against stiff, rigid-like contacts, Hz. The filtered
/// loop's tick-to-tick multiplier `1 − a(1 + G)`, `a = 2π f_c · period`,
/// stays inside the unit circle for any rigid-contact gain `G` below 15 at
/// a 1 kHz control rate (the polishing cell's worst is 3.4, which MuJoCo's
/// table makes chatter unfiltered). The cut-off sits in a measured window
/// (docs/validation.md): at 10 Hz and below the filter's lag takes too much
/// of the PD's phase lead, and a Panda under task-space PD pressing into a
/// corner of two undamped contacts bounces at 7 Hz; at 30 Hz and above the
/// filtered loop's crossover (about `G · 2π f_c`) nears a stiff contact's
/// resonance (10⁶ N/m with 2000 N·s/m in delayref's simulator: the tool
/// leaves the table at 30 Hz and chatters at 50). It is not the default:
/// any such filter also takes away the lead that keeps an undamped, soft
/// contact stable (a 2·10⁴ N/m press without damping chatters at 5 N with
/// it, and is stable up to 1.25 N without it).
pub const RECOMMENDED_RATE_FILTER_HZ: f64 = 20.0;
pub use law::{
    check_law, Deadband, DelayLaw, LawConfig, LawError, Linear, Saturating, LAW_CHECK_FORCE,
};
pub use path_variable::{DelayState, PathVariable};
