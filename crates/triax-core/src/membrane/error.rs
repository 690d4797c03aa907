//! Errors of the membrane set-up (bad membrane parameters in the config).

/// A membrane parameter that cannot be used.
///
/// Every message names the config key, the value (in the key's unit) and what
/// is allowed, so that the CLI can show it as it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MembraneError {
    /// Poisson's ratio outside the open interval (−1, 1/3).
    #[error(
        "membrane.poisson_ratio = {value}: a hexagonal lattice of normal and shear springs can \
         only represent -1 < poisson_ratio < 1/3 (at 1/3 the shear springs vanish, above it they \
         would need a negative stiffness)"
    )]
    PoissonRatio {
        /// The rejected ratio (dimensionless).
        value: f64,
    },
    /// A quantity that must be positive and finite is not.
    #[error("{key} = {value}: must be a positive, finite number")]
    NotPositive {
        /// The config key, e.g. `membrane.young_modulus_mpa`.
        key: &'static str,
        /// The rejected value, in the unit of the key (MPa, mm, ...).
        value: f64,
    },
    /// An explicit membrane ball radius outside the accuracy rule 35 ≤ R/r_m ≤ 100.
    #[error(
        "membrane.ball_radius_mm = {radius_mm}: gives R/r_m = {ratio:.1} for a specimen of radius \
         {specimen_radius_mm} mm, but R/r_m must lie in [35, 100] (below 35 the gaps between balls \
         make the membrane response wrong by more than about 5%, above 100 the cost explodes); \
         for this specimen use a radius between {min_mm:.4} mm and {max_mm:.4} mm, or \"auto\""
    )]
    BallRadius {
        /// The rejected radius (mm).
        radius_mm: f64,
        /// The ratio R/r_m it gives (dimensionless).
        ratio: f64,
        /// Specimen radius R (mm).
        specimen_radius_mm: f64,
        /// Smallest allowed radius, R/100 (mm).
        min_mm: f64,
        /// Largest allowed radius, R/35 (mm).
        max_mm: f64,
    },
}
