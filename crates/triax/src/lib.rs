//! `triax`: DEM simulator of the drained triaxial test with a flexible
//! membrane — the run pipeline (configuration, resolution, the run with its
//! outputs, studies, calibration, pictures) as a library under a thin
//! binary (`main.rs`), as ruff's binary sits over its crates.
//!
//! Public: [`cli::main`], the whole command line, and [`api`], a test run
//! driven from another program (the Python package `crates/triax-py`).
//! Everything else is the pipeline's own.

pub mod api;
mod bands;
mod bench;
mod bulging;
mod check;
mod checkpoint;
pub mod cli;
mod config;
#[cfg(test)]
mod config_fuzz;
mod diagnose;
mod generate_cmd;
mod outdir;
mod packing_io;
mod progress;
mod render_cmd;
mod report_test;
mod resolve;
mod resume;
mod run;
mod signals;
mod snapshot;
mod study;
mod summary;
mod testhooks;
