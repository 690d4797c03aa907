//! Post-processing of triax tests, apart from the run pipeline: what a test
//! writes for people and other programs, and what reads it back.
//!
//! - [`vtk`]: `.vtu` / `.pvd` files for ParaView, and ([`vtk::read`]) the
//!   reader of the `.vtu` files it writes, so that a snapshot can be drawn
//!   again later;
//! - [`frame`]: one snapshot of a test as plain arrays (grains and their
//!   fields, membrane surface, force chains), built from a running test or
//!   read from its snapshot;
//! - [`render`]: the software rasteriser (spheres, triangles, segments,
//!   colour bars) that draws a frame to PNG, and [`pictures`], which chooses
//!   what goes in the end-of-shear pictures;
//! - [`plot`]: PNG + SVG line plots with a vendored font; [`csv`]: streaming
//!   CSV.
//!
//! The physics library (`triax-core`) knows nothing of these; the run
//! pipeline (`triax`) calls them.

pub mod csv;
pub mod frame;
pub mod pictures;
pub mod plot;
pub mod render;
pub mod vtk;

/// Whether python3 can import meshio, the independent VTK reader of the
/// read-back tests (of this crate and of `triax`'s CLI). Where it cannot: a
/// note and `false`, or a panic when `TRIAX_REQUIRE_MESHIO=1` (CI installs
/// meshio, so a check that cannot run there is a failure, not a skip).
#[doc(hidden)]
pub fn meshio_available() -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", "import meshio"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var("TRIAX_REQUIRE_MESHIO").as_deref() != Ok("1"),
            "TRIAX_REQUIRE_MESHIO=1 but python3 cannot import meshio (pip install meshio)"
        );
        eprintln!("skipped: python3 has no meshio (pip install meshio)");
    }
    ok
}
