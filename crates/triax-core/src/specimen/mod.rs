//! Specimen generation: gradations, statistics, generation in the mould.

pub mod generate;
pub mod gradation;
pub mod stats;
