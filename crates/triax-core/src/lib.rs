//! triax-core: the DEM engine and the triaxial-test procedure of triax.
//!
//! Physics only: this crate knows nothing of terminals, files or plots.
//! Units are SI throughout; stresses and strains are compression-positive
//! (see `ARCHITECTURE.md`).

pub mod analysis;
pub mod band;
pub mod bonds;
pub mod fields;
pub mod geometry;
pub mod grid;
pub mod isa;
mod lanes;
pub mod law;
pub mod material;
pub mod measure;
pub mod membrane;
pub mod particles;
pub mod pressure;
pub mod scene;
pub mod specimen;
pub mod timers;
pub mod triaxial;
pub mod walls;
pub mod world;

pub use glam::{DMat3, DVec3};
