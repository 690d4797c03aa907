//! Specimen generation: gradations, statistics, generation in the mould.

pub mod gradation;
pub mod generate;
pub mod stats;
