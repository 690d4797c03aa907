//! Analysis of test results (one test and several tests).
//!
//! Pure functions on time series and result lists; no files, no plots.
//! Stresses in Pa, strains as fractions, compression positive.
//!
//! - [`one_test`]: peak, residual, φ, ψ, E50, initial modulus (SPEC §5.4);
//! - [`quasi_static`]: the quasi-static criterion of a shear stage (§5.3);
//! - [`mohr_coulomb`]: the envelope of several tests' peak circles (§5.5);
//! - [`mod@linear_fit`]: least-squares lines, for regressions of results against
//!   a size parameter (§5.5);
//! - [`stats`]: mean, standard deviation and Student-t interval of replicated
//!   tests, standard error and interval of a fitted slope.

pub mod linear_fit;
pub mod mohr_coulomb;
pub mod one_test;
pub mod quasi_static;
pub mod stats;

pub use linear_fit::{linear_fit, linear_fit_through_origin, LinearFit};
pub use mohr_coulomb::{fit_mohr_coulomb, MohrCoulombFit};
pub use one_test::{analyse_test, AnalysisOptions, Series, TestAnalysis};
pub use quasi_static::{quasi_static, QuasiStatic, ShearStresses};
pub use stats::{mean_interval, slope_interval, student_t_quantile, MeanInterval, SlopeInterval};
