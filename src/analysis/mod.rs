//! Analysis of the DRC closed loop: the paper's closed forms for one degree
//! of freedom ([`sdof`]), the generic numerical linearisation that works
//! for any model ([`linearize`]), the stability analysis of a cell with its
//! report and plots ([`stability`]), and sweeps of it over α and a
//! stiffness with their heat map ([`sweep`]).

/// `rayon`'s `into_par_iter` with the `parallel` feature, `into_iter`
/// without: a study's runs and a sweep's points go on all cores, or in
/// order, with the same results (each is computed alone and the results
/// are collected in order).
macro_rules! par_iter {
    ($e:expr) => {{
        #[cfg(feature = "parallel")]
        let it = rayon::iter::IntoParallelIterator::into_par_iter($e);
        #[cfg(not(feature = "parallel"))]
        let it = IntoIterator::into_iter($e);
        it
    }};
}
pub(crate) use par_iter;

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
