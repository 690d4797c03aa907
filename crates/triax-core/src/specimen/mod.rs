//! Specimen generation: gradations, statistics, generation in the mould.
