//! Analysis of the DRC closed loop: the paper's closed forms for one degree
//! of freedom ([`sdof`]), the generic numerical linearisation that works
//! for any model ([`linearize`]), the stability analysis of a cell with its
//! report and plots ([`stability`]), and sweeps of it over α and a
//! stiffness with their heat map ([`sweep`]).

pub mod linearize;
pub mod montecarlo;
pub mod sampled;
pub mod sdof;
pub mod stability;
pub mod sweep;
pub mod trace;

pub use linearize::{
    characteristic_polynomial, eigenvalues, find_equilibrium, jacobian, max_real_part,
    AnalysisError, DrcClosedLoop, VectorField,
};
pub use sdof::SdofDrc;
