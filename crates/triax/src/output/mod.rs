//! Everything the CLI writes to disk: streaming CSV, plots (PNG + SVG) and
//! VTK files for ParaView. The physics library knows nothing of these.

// Part of the CLI's public surface; the lead wires the remaining users.
#![allow(dead_code)]

pub mod csv;
pub mod plot;
pub mod vtk;
