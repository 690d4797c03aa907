//! VTK snapshots of a running test for ParaView (SPEC §8): the grains as
//! points with their fields, the membrane as a triangle surface, both added
//! to `vtk/series.pvd` (part 0 grains, part 1 membrane).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use triax_core::particles::Family;
use triax_core::triaxial::Triaxial;

use crate::output::vtk::{write_particles_vtu, write_surface_vtu, Field, PvdWriter};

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

    /// Writes snapshot `k` of the current state; returns the files written.
    /// Displacement and rotation are since the start of shear (zero before).
    pub fn write(&mut self, t: &Triaxial, k: usize) -> Result<Vec<String>> {
        let p = &t.world.particles;
        let grains: Vec<usize> = (0..p.len())
            .filter(|&i| p.family[i] == Family::Grain)
            .collect();
        let arr = |v: triax_core::DVec3| v.to_array();
        let pos: Vec<[f64; 3]> = grains.iter().map(|&i| arr(p.pos[i])).collect();
        let id: Vec<u32> = grains.iter().map(|&i| p.id[i]).collect();
        let radius: Vec<f64> = grains.iter().map(|&i| p.radius[i]).collect();
        let vel: Vec<[f64; 3]> = grains.iter().map(|&i| arr(p.vel[i])).collect();
        let omega: Vec<[f64; 3]> = grains.iter().map(|&i| arr(p.omega[i])).collect();
        let (disp, rot): (Vec<[f64; 3]>, Vec<[f64; 3]>) = match &t.reference {
            Some(r) => grains
                .iter()
                .map(|&i| {
                    (
                        arr(p.pos[i] - r.positions[i]),
                        arr(p.rotation[i] - r.rotations[i]),
                    )
                })
                .unzip(),
            None => (vec![[0.0; 3]; grains.len()], vec![[0.0; 3]; grains.len()]),
        };
        let disp_mag: Vec<f64> = disp
            .iter()
            .map(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
            .collect();
        let grains_file = format!("grains_{k:04}.vtu");
        write_particles_vtu(
            &self.dir.join(&grains_file),
            &pos,
            &[
                ("id", Field::Id(&id)),
                ("radius", Field::Scalar(&radius)),
                ("velocity", Field::Vector(&vel)),
                ("angular_velocity", Field::Vector(&omega)),
                ("displacement", Field::Vector(&disp)),
                ("displacement_magnitude", Field::Scalar(&disp_mag)),
                ("rotation", Field::Vector(&rot)),
            ],
        )?;
        let time = t.world.time;
        self.pvd.add_part(time, 0, &grains_file)?;
        let mut files = vec![grains_file];

        if let Some(load) = t.world.pressure.as_ref() {
            let balls: Vec<usize> = load.balls.iter().map(|&b| b as usize).collect();
            let vertices: Vec<[f64; 3]> = balls.iter().map(|&i| arr(p.pos[i])).collect();
            let id: Vec<u32> = balls.iter().map(|&i| p.id[i]).collect();
            let disp: Vec<[f64; 3]> = match &t.reference {
                Some(r) => balls
                    .iter()
                    .map(|&i| arr(p.pos[i] - r.positions[i]))
                    .collect(),
                None => vec![[0.0; 3]; balls.len()],
            };
            let radial: Vec<f64> = balls
                .iter()
                .map(|&i| (p.pos[i].x.powi(2) + p.pos[i].y.powi(2)).sqrt())
                .collect();
            let membrane_file = format!("membrane_{k:04}.vtu");
            write_surface_vtu(
                &self.dir.join(&membrane_file),
                &vertices,
                &load.triangles,
                &[
                    ("id", Field::Id(&id)),
                    ("displacement", Field::Vector(&disp)),
                    ("radial_distance", Field::Scalar(&radial)),
                ],
                &[],
            )?;
            self.pvd.add_part(time, 1, &membrane_file)?;
            files.push(membrane_file);
        }
        Ok(files)
    }
}
