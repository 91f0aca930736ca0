//! Analysis of the DRC closed loop: the paper's closed forms for one degree
//! of freedom ([`sdof`]) and the generic numerical linearisation that works
//! for any model ([`linearize`]).

pub mod linearize;
pub mod sdof;
pub mod stability;

pub use linearize::{
    characteristic_polynomial, eigenvalues, find_equilibrium, jacobian, max_real_part,
    AnalysisError, DrcClosedLoop, VectorField,
};
pub use sdof::SdofDrc;
