//! Specimen generation: gradations, statistics, the mould, generation in it.

pub mod generate;
pub mod gradation;
pub mod interior;
pub mod mould;
pub mod stats;
