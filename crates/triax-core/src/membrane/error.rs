//! Errors of the membrane set-up (bad membrane parameters).

use std::fmt;

/// A quantity of the membrane set-up that must be positive and finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MembraneQuantity {
    /// The rubber's Young's modulus E (shown in MPa).
    YoungModulus,
    /// The rubber's thickness t (mm).
    Thickness,
    /// The rubber's density (kg/m³).
    Density,
    /// The membrane ball radius r_m (mm).
    BallRadius,
    /// The membrane's mass-scaling factor (dimensionless).
    MassScaling,
    /// A bond's tensile strength (N).
    BondTensileStrength,
    /// A bond's shear strength (N).
    BondShearStrength,
    /// The specimen's diameter (mm).
    SpecimenDiameter,
    /// The specimen's height (mm).
    SpecimenHeight,
    /// The smallest grain diameter d_min (mm).
    SmallestGrainDiameter,
    /// The grains' critical time step (s).
    GrainTimeStep,
}

impl MembraneQuantity {
    /// What it is, in words.
    pub fn name(self) -> &'static str {
        match self {
            Self::YoungModulus => "the rubber's Young's modulus E",
            Self::Thickness => "the rubber's thickness t",
            Self::Density => "the rubber's density",
            Self::BallRadius => "the membrane ball radius r_m",
            Self::MassScaling => "the membrane's mass-scaling factor",
            Self::BondTensileStrength => "the bonds' tensile strength",
            Self::BondShearStrength => "the bonds' shear strength",
            Self::SpecimenDiameter => "the specimen diameter",
            Self::SpecimenHeight => "the specimen height",
            Self::SmallestGrainDiameter => "the smallest grain diameter d_min",
            Self::GrainTimeStep => "the grains' critical time step",
        }
    }

    /// The unit its value is given in (" MPa", " mm", …; empty when none).
    pub fn unit(self) -> &'static str {
        match self {
            Self::YoungModulus => " MPa",
            Self::Thickness
            | Self::BallRadius
            | Self::SpecimenDiameter
            | Self::SpecimenHeight
            | Self::SmallestGrainDiameter => " mm",
            Self::Density => " kg/m³",
            Self::BondTensileStrength | Self::BondShearStrength => " N",
            Self::GrainTimeStep => " s",
            Self::MassScaling => "",
        }
    }
}

/// A membrane parameter that cannot be used.
///
/// Every message names the quantity, its value (in the unit it names) and
/// what is allowed. A front end that reads these from its own keys shows
/// its key with [`MembraneError::value`] and [`MembraneError::allowed`].
#[derive(Debug, Clone, PartialEq)]
pub enum MembraneError {
    /// Poisson's ratio outside the open interval (−1, 1/3).
    PoissonRatio {
        /// The rejected ratio (dimensionless).
        value: f64,
    },
    /// A quantity that must be positive and finite is not.
    NotPositive {
        /// Which quantity.
        quantity: MembraneQuantity,
        /// The rejected value, in the quantity's unit (MPa, mm, ...).
        value: f64,
    },
    /// An explicit membrane ball radius outside the accuracy rule 35 ≤ R/r_m ≤ 100.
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

impl MembraneError {
    /// The rejected value, in the unit of the quantity.
    pub fn value(&self) -> f64 {
        match *self {
            Self::PoissonRatio { value } | Self::NotPositive { value, .. } => value,
            Self::BallRadius { radius_mm, .. } => radius_mm,
        }
    }

    /// What is allowed (and, for the ball radius, what it gives).
    pub fn allowed(&self) -> String {
        match self {
            Self::PoissonRatio { .. } => {
                "a hexagonal lattice of normal and shear springs can only \
                 represent -1 < ν < 1/3 (at 1/3 the shear springs vanish, above it \
                 they would need a negative stiffness)"
                    .into()
            }
            Self::NotPositive { .. } => "must be a positive, finite number".into(),
            Self::BallRadius {
                ratio,
                specimen_radius_mm,
                min_mm,
                max_mm,
                ..
            } => format!(
                "gives R/r_m = {ratio:.1} for a specimen of radius {specimen_radius_mm} mm, but \
                 R/r_m must lie in [35, 100] (below 35 the gaps between balls make the membrane \
                 response wrong by more than about 5%, above 100 the cost explodes); for this \
                 specimen use a radius between {min_mm:.4} mm and {max_mm:.4} mm, or \"auto\""
            ),
        }
    }
}

impl fmt::Display for MembraneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (name, unit) = match self {
            Self::PoissonRatio { .. } => ("the rubber's Poisson's ratio ν", ""),
            Self::NotPositive { quantity, .. } => (quantity.name(), quantity.unit()),
            Self::BallRadius { .. } => (MembraneQuantity::BallRadius.name(), " mm"),
        };
        write!(f, "{name} = {}{unit}: {}", self.value(), self.allowed())
    }
}

impl std::error::Error for MembraneError {}
