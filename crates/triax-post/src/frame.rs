//! One snapshot of a test as plain arrays: the grains with their fields, the
//! membrane surface, and the grain–grain contact forces (force chains).
//!
//! A [`Frame`] is what a VTK snapshot holds (the run pipeline writes one,
//! [`Frame::read`] reads one back), and what the pictures are drawn from
//! ([`crate::pictures`]), so `triax render` on a snapshot draws exactly the
//! picture `triax run` would have drawn at that moment.
//!
//! Grain fields are since the start of shear (SPEC §5.6), from
//! [`triax_core::fields::GrainFields`]: displacement and rotation, and the
//! best-fit affine strain of each grain's neighbourhood (neighbours taken at
//! the start of shear within 1.5 (r_i + r_j)) with its non-affine residual
//! D²min. Before shear every field is zero. Lengths are in metres.

use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use glam::DVec3;
use triax_core::fields::{GrainFields, DEFAULT_CUTOFF_FACTOR};
use triax_core::particles::Family;
use triax_core::triaxial::Triaxial;
use triax_core::world::Other;

use crate::vtk::read::{read_vtu, VtuPiece};
pub use crate::vtk::Array;
use crate::vtk::NamedField;

/// Points with named arrays.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointSet {
    /// Positions (m).
    pub points: Vec<[f64; 3]>,
    /// Per-point arrays, in file order.
    pub arrays: Vec<(String, Array)>,
}

impl PointSet {
    /// The array named `name`.
    pub fn get(&self, name: &str) -> Option<&Array> {
        self.arrays.iter().find(|(n, _)| n == name).map(|(_, a)| a)
    }

    /// The arrays in the form the VTK writer takes.
    pub fn named(&self) -> Vec<NamedField<'_>> {
        self.arrays
            .iter()
            .map(|(n, a)| (n.as_str(), a.as_field()))
            .collect()
    }

    /// Positions as vectors.
    pub fn positions(&self) -> Vec<DVec3> {
        self.points.iter().map(|&p| DVec3::from_array(p)).collect()
    }

    fn push(&mut self, name: &str, a: Array) {
        self.arrays.push((name.to_string(), a));
    }
}

/// The membrane: ball centres as the vertices of a triangle surface.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Surface {
    /// Vertices and their arrays (`radius` among them).
    pub vertices: PointSet,
    /// Triangles (vertex indices).
    pub triangles: Vec<[u32; 3]>,
}

/// One snapshot.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// The grains and their fields.
    pub grains: PointSet,
    /// The membrane, when there is one.
    pub membrane: Option<Surface>,
    /// Grain–grain contacts: (grain indices into `grains`, |force| (N)).
    pub chains: Vec<([u32; 2], f64)>,
}

fn arr(v: DVec3) -> [f64; 3] {
    v.to_array()
}

fn radial(v: DVec3, at: DVec3) -> f64 {
    let h = DVec3::new(at.x, at.y, 0.0);
    let len = h.length();
    if len > 0.0 {
        v.dot(h) / len
    } else {
        0.0
    }
}

impl Frame {
    /// The current state of a test (fields since the start of shear).
    pub fn of(t: &Triaxial) -> Frame {
        let p = &t.world.particles;
        let grains: Vec<usize> = (0..p.len())
            .filter(|&i| p.family[i] == Family::Grain)
            .collect();
        let mut local = vec![u32::MAX; p.len()];
        for (k, &i) in grains.iter().enumerate() {
            local[i] = k as u32;
        }
        let pos: Vec<DVec3> = grains.iter().map(|&i| p.pos[i]).collect();
        let radius: Vec<f64> = grains.iter().map(|&i| p.radius[i]).collect();
        let n = grains.len();
        let d50 = t.derived.grading.d50;

        let mut g = PointSet {
            points: pos.iter().map(|&x| arr(x)).collect(),
            arrays: Vec::new(),
        };
        g.push("id", Array::Id(grains.iter().map(|&i| p.id[i]).collect()));
        g.push("radius", Array::Scalar(radius.clone()));
        g.push(
            "velocity",
            Array::Vector(grains.iter().map(|&i| arr(p.vel[i])).collect()),
        );
        g.push(
            "angular_velocity",
            Array::Vector(grains.iter().map(|&i| arr(p.omega[i])).collect()),
        );
        let zero3 = || vec![[0.0; 3]; n];
        let zero = || vec![0.0; n];
        match &t.reference {
            Some(r) => {
                let ref_pos: Vec<DVec3> = grains.iter().map(|&i| r.positions[i]).collect();
                let ref_rot: Vec<DVec3> = grains.iter().map(|&i| r.rotations[i]).collect();
                let cur_rot: Vec<DVec3> = grains.iter().map(|&i| p.rotation[i]).collect();
                let f = GrainFields::compute(
                    &ref_pos,
                    &pos,
                    &radius,
                    &ref_rot,
                    &cur_rot,
                    DEFAULT_CUTOFF_FACTOR,
                );
                let rot: Vec<[f64; 3]> = ref_rot
                    .iter()
                    .zip(&cur_rot)
                    .map(|(&a, &b)| arr(b - a))
                    .collect();
                g.push(
                    "displacement",
                    Array::Vector(f.displacement.iter().map(|&d| arr(d)).collect()),
                );
                g.push(
                    "displacement_magnitude",
                    Array::Scalar(f.displacement_magnitude()),
                );
                g.push("rotation", Array::Vector(rot));
                g.push("rotation_angle", Array::Scalar(f.rotation.clone()));
                g.push(
                    "radial_displacement",
                    Array::Scalar(
                        f.displacement
                            .iter()
                            .zip(&ref_pos)
                            .map(|(&d, &x0)| radial(d, x0))
                            .collect(),
                    ),
                );
                g.push("shear_strain", Array::Scalar(f.shear_strain()));
                g.push("volumetric_strain", Array::Scalar(f.volumetric()));
                let d2 = f.d2min();
                g.push(
                    "d2min_d50",
                    Array::Scalar(d2.iter().map(|v| v / (d50 * d50)).collect()),
                );
                g.push("d2min", Array::Scalar(d2));
            }
            None => {
                g.push("displacement", Array::Vector(zero3()));
                g.push("displacement_magnitude", Array::Scalar(zero()));
                g.push("rotation", Array::Vector(zero3()));
                g.push("rotation_angle", Array::Scalar(zero()));
                g.push("radial_displacement", Array::Scalar(zero()));
                g.push("shear_strain", Array::Scalar(zero()));
                g.push("volumetric_strain", Array::Scalar(zero()));
                g.push("d2min_d50", Array::Scalar(zero()));
                g.push("d2min", Array::Scalar(zero()));
            }
        }

        let membrane = t.world.pressure.as_ref().map(|load| {
            let balls: Vec<usize> = load.balls.iter().map(|&b| b as usize).collect();
            let ball_radius = t.membrane.as_ref().map_or(0.0, |m| m.ball_radius);
            let big_r = 0.5 * t.spec.diameter;
            let mut v = PointSet {
                points: balls.iter().map(|&i| arr(p.pos[i])).collect(),
                arrays: Vec::new(),
            };
            v.push("id", Array::Id(balls.iter().map(|&i| p.id[i]).collect()));
            v.push(
                "radius",
                Array::Scalar(balls.iter().map(|&i| p.radius[i]).collect()),
            );
            let disp: Vec<DVec3> = match &t.reference {
                Some(r) => balls.iter().map(|&i| p.pos[i] - r.positions[i]).collect(),
                None => vec![DVec3::ZERO; balls.len()],
            };
            v.push(
                "displacement",
                Array::Vector(disp.iter().map(|&d| arr(d)).collect()),
            );
            let dist: Vec<f64> = balls
                .iter()
                .map(|&i| (p.pos[i].x.powi(2) + p.pos[i].y.powi(2)).sqrt())
                .collect();
            v.push(
                "radial_expansion",
                Array::Scalar(dist.iter().map(|d| d - ball_radius - big_r).collect()),
            );
            v.push("radial_distance", Array::Scalar(dist));
            Surface {
                vertices: v,
                triangles: load.triangles.clone(),
            }
        });

        let mut chains = Vec::new();
        for c in t.world.touching() {
            let (a, b) = match c.other {
                Other::Particle(j) => (local[c.body as usize], local[j as usize]),
                Other::Wall(_) => continue,
            };
            if a != u32::MAX && b != u32::MAX {
                chains.push(([a, b], c.slot.force.length()));
            }
        }
        Frame {
            grains: g,
            membrane,
            chains,
        }
    }

    /// Reads snapshot `k` of the `vtk/` folder `dir`: `grains_K.vtu`, and
    /// `membrane_K.vtu` and `chains_K.vtu` when present.
    pub fn read(dir: &Path, k: usize) -> Result<Frame> {
        let grains_path = dir.join(format!("grains_{k:04}.vtu"));
        let g = read_vtu(&grains_path)?;
        let grains = PointSet {
            points: g.points,
            arrays: g.point_data,
        };
        let membrane_path = dir.join(format!("membrane_{k:04}.vtu"));
        let membrane = if membrane_path.exists() {
            let m = read_vtu(&membrane_path)?;
            let triangles = cells_of(&m, 3, &membrane_path)?
                .into_iter()
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            Some(Surface {
                vertices: PointSet {
                    points: m.points,
                    arrays: m.point_data,
                },
                triangles,
            })
        } else {
            None
        };
        let chains_path = dir.join(format!("chains_{k:04}.vtu"));
        let chains = if chains_path.exists() {
            let c = read_vtu(&chains_path)?;
            if c.points.len() != grains.points.len() {
                bail!(
                    "{}: {} points, but the grains file has {}",
                    chains_path.display(),
                    c.points.len(),
                    grains.points.len()
                );
            }
            let force = c
                .cell_data
                .iter()
                .find(|(n, _)| n == "force_n")
                .map(|(_, a)| a.scalars(None))
                .ok_or_else(|| anyhow!("{}: no `force_n` array", chains_path.display()))?;
            let segs = cells_of(&c, 2, &chains_path)?;
            if force.len() != segs.len() {
                bail!(
                    "{}: {} forces for {} segments",
                    chains_path.display(),
                    force.len(),
                    segs.len()
                );
            }
            segs.into_iter()
                .zip(force)
                .map(|(s, f)| ([s[0], s[1]], f))
                .collect()
        } else {
            Vec::new()
        };
        Ok(Frame {
            grains,
            membrane,
            chains,
        })
    }
}

/// The cells of a piece whose cells all have `per_cell` points.
fn cells_of(piece: &VtuPiece, per_cell: usize, path: &Path) -> Result<Vec<Vec<u32>>> {
    let n = piece.points.len();
    let mut out = Vec::with_capacity(piece.offsets.len());
    let mut start = 0usize;
    for &end in &piece.offsets {
        let end = usize::try_from(end).context("negative cell offset")?;
        if end < start || end > piece.connectivity.len() || end - start != per_cell {
            bail!(
                "{}: a cell of {} points where {per_cell} were expected",
                path.display(),
                end.saturating_sub(start)
            );
        }
        let cell: Vec<u32> = piece.connectivity[start..end]
            .iter()
            .map(|&i| u32::try_from(i).ok().filter(|&i| (i as usize) < n))
            .collect::<Option<_>>()
            .ok_or_else(|| anyhow!("{}: a cell refers to a missing point", path.display()))?;
        out.push(cell);
        start = end;
    }
    Ok(out)
}
