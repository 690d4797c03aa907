//! The flexible membrane: bonded-ball lattice, pressure, volume.
//!
//! Geometry and formulas independent of the DEM engine, and the installation
//! of the membrane into it:
//!
//! - [`lattice`]: the rings of balls on the cylinder, their bonds and their
//!   triangle mesh (SPEC §4.1);
//! - [`stiffness`]: bond stiffness from the rubber sheet (§4.3) and the ball
//!   size rule (§4.2);
//! - [`mass`]: the physical and the time-step-neutral ball mass (§4.3);
//! - [`mesh`]: inner face, enclosed volume (§4.5), confining-pressure
//!   follower load (§4.4) and bulging profile, on the current positions;
//! - [`install`]: puts the membrane into a [`crate::world::World`] (balls,
//!   bonds, clamped rings, mass scaling, pressure load) and measures it.

mod error;
pub mod install;
pub mod lattice;
pub mod mass;
pub mod mesh;
pub mod stiffness;

pub use error::{MembraneError, MembraneQuantity};
pub use install::{
    install_membrane, InstallError, InstalledMembrane, MassScaling, MembraneSpec, SpecimenCylinder,
};
pub use lattice::{balls_per_ring, build_lattice, lattice_shape, Lattice, LatticeShape};
pub use mass::{mass_for_critical_time_step, rubber_ball_mass};
pub use mesh::{
    enclosed_volume, inner_area_ratio, inner_face_vertices, pressure_forces, radial_profile,
    MembraneMesh,
};
pub use stiffness::{
    bond_stiffness, choose_ball_radius, BallRadius, BondStiffness, MAX_RADIUS_RATIO,
    MIN_RADIUS_RATIO,
};
