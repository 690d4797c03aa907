//! VTK snapshots of a running test for ParaView (SPEC §8): the grains as
//! points with their fields (since the start of shear, see [`Frame::of`]),
//! the membrane as a triangle surface, the force chains as segments, all
//! added to `vtk/series.pvd` (part 0 grains, part 1 membrane, then chains).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use triax_core::triaxial::Triaxial;

use triax_post::frame::Frame;
use triax_post::vtk::{write_lines_vtu, write_particles_vtu, write_surface_vtu, Field, PvdWriter};

/// Writes numbered snapshots into `vtk/`.
pub struct Snapshots {
    dir: PathBuf,
    pvd: PvdWriter,
}

impl Snapshots {
    /// Creates `dir` and an empty `series.pvd` in it.
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let pvd = PvdWriter::create(&dir.join("series.pvd"))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            pvd,
        })
    }

    /// Continues the series in `dir` after a resume: entries later than
    /// `time` (written after the checkpoint) are dropped, to be rewritten.
    pub fn reopen(dir: &Path, time: f64) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut pvd = PvdWriter::open(&dir.join("series.pvd"))?;
        pvd.drop_after(time)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            pvd,
        })
    }

    /// Writes snapshot `k` of the current state; returns the files written.
    /// Fields are since the start of shear (zero before), see [`Frame::of`].
    pub fn write(&mut self, t: &Triaxial, k: usize) -> Result<Vec<String>> {
        let frame = Frame::of(t);
        let files = write_frame(&self.dir, k, &frame)?;
        for (part, file) in files.iter().enumerate() {
            self.pvd.add_part(t.world.time, part as u32, file)?;
        }
        Ok(files)
    }
}

/// Writes the files of snapshot `k` into `dir`: `grains_K.vtu`, then
/// `membrane_K.vtu` (when there is a membrane) and `chains_K.vtu` (the
/// grain–grain contacts as segments between grain centres, the force
/// magnitude `force_n` per segment). Returns their names, in part order.
pub fn write_frame(dir: &Path, k: usize, frame: &Frame) -> Result<Vec<String>> {
    let grains_file = format!("grains_{k:04}.vtu");
    write_particles_vtu(
        &dir.join(&grains_file),
        &frame.grains.points,
        &frame.grains.named(),
    )?;
    let mut files = vec![grains_file];
    if let Some(m) = &frame.membrane {
        let membrane_file = format!("membrane_{k:04}.vtu");
        write_surface_vtu(
            &dir.join(&membrane_file),
            &m.vertices.points,
            &m.triangles,
            &m.vertices.named(),
            &[],
        )?;
        files.push(membrane_file);
    }
    let chains_file = format!("chains_{k:04}.vtu");
    let segments: Vec<[u32; 2]> = frame.chains.iter().map(|c| c.0).collect();
    let force: Vec<f64> = frame.chains.iter().map(|c| c.1).collect();
    write_lines_vtu(
        &dir.join(&chains_file),
        &frame.grains.points,
        &segments,
        &[],
        &[("force_n", Field::Scalar(&force))],
    )?;
    files.push(chains_file);
    Ok(files)
}
