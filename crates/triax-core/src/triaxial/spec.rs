//! What a triaxial test needs, in SI units, resolved from the user's config.

use crate::material::ContactProps;
use crate::membrane::MassScaling;
use serde::{Deserialize, Serialize};

/// Lateral boundary of the specimen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Boundary {
    /// Flexible membrane of bonded balls with a follower pressure (SPEC §4).
    Membrane,
    /// Rigid cylinder whose radius is servo-controlled to σ3.
    RigidCylinder,
    /// Four rigid side walls, each servo-controlled to σ3 (cuboid specimen).
    RigidBox,
}

/// How fast the platens move in shear.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ShearRate {
    /// From a target inertial number I = ε̇·d50·sqrt(ρ/σ3) (SPEC §5.3).
    InertialNumber(f64),
    /// Each platen's speed (m/s).
    PlatenSpeed(f64),
}

/// What velocity the local damping of the shear stage opposes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DampedVelocity {
    /// The absolute velocity, as PFC's local damping: it also resists the
    /// grains' drift with the imposed deformation.
    Absolute,
    /// The fluctuating velocity: relative to the specimen's mean deformation
    /// field (the grains' own least-squares affine velocity field, low-pass
    /// filtered over 0.1% of axial strain), as periodic-cell codes damp only
    /// the velocity fluctuation.
    Fluctuating,
}

/// The damping of the shear stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShearDamping {
    /// Local damping α in shear (grains and membrane).
    pub local_damping: f64,
    /// What velocity it opposes.
    pub velocity: DampedVelocity,
}

/// The membrane's material and lattice.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MembraneParams {
    /// Rubber Young's modulus (Pa).
    pub young_modulus: f64,
    /// Rubber thickness (m).
    pub thickness: f64,
    /// Rubber Poisson's ratio.
    pub poisson: f64,
    /// Ball radius (m), already chosen.
    pub ball_radius: f64,
    /// Rubber density (kg/m³).
    pub density: f64,
    /// Mass scaling.
    pub mass_scaling: MassScaling,
    /// Bond tensile strength (N).
    pub tensile_strength: f64,
    /// Bond shear strength (N).
    pub shear_strength: f64,
    /// Membrane ball against grain: linear contact.
    pub grain_contact: ContactProps,
}

/// Everything a test needs (SI; compression positive).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TriaxialSpec {
    /// Specimen (mould) diameter (m); for a rigid box, its width.
    pub diameter: f64,
    /// Specimen height (m).
    pub height: f64,
    /// Grain density (kg/m³).
    pub density: f64,
    /// Grain–grain contact.
    pub grain_contact: ContactProps,
    /// Platen (and rigid wall) against grains and membrane balls.
    pub platen_contact: ContactProps,
    /// Membrane (used when the boundary is the membrane).
    pub membrane: MembraneParams,
    /// Lateral boundary.
    pub boundary: Boundary,
    /// Confining pressure σ3 (Pa).
    pub confining_pressure: f64,
    /// Final axial strain (fraction).
    pub final_axial_strain: f64,
    /// Shear rate.
    pub rate: ShearRate,
    /// Local damping α of the stages before shear (settle, confine,
    /// consolidate), on the absolute velocity.
    pub local_damping: f64,
    /// The damping of the shear stage.
    pub shear_damping: ShearDamping,
    /// Time-step safety factor (dt = safety × critical).
    pub time_step_safety: f64,
    /// An explicit time step (s), checked against the critical one.
    pub time_step: Option<f64>,
    /// Unbalanced-force ratio that ends the settle and consolidate stages.
    pub unbalanced_ratio: f64,
    /// Axial-strain interval between records in shear.
    pub record_every_axial_strain: f64,
    /// Number of snapshots during shear.
    pub snapshots: usize,
    /// Step cap of each stage.
    pub max_steps_per_stage: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
}
