//! Everything the CLI writes to disk: streaming CSV, plots (PNG + SVG) and
//! VTK files for ParaView. The physics library knows nothing of these.

// Part of the CLI's public surface; the lead wires the remaining users.
#![allow(dead_code)]

pub mod csv;
pub mod plot;
pub mod vtk;

/// Whether python3 can import meshio (the independent VTK reader of the
/// read-back tests). Where it cannot: a note and `false`, or a panic when
/// `TRIAX_REQUIRE_MESHIO=1` (CI installs meshio, so a check that cannot
/// run there is a failure, not a skip).
#[cfg(test)]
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
