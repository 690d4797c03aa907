//! triax-core: the DEM engine and the triaxial-test procedure of triax.
//!
//! Physics only: this crate knows nothing of terminals, files or plots.
//! Units are SI throughout; stresses and strains are compression-positive
//! (see `ARCHITECTURE.md`).

pub mod analysis;
pub mod membrane;
pub mod specimen;
