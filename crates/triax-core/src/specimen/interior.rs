//! The porosity of a specimen's interior, away from its boundaries.
//!
//! The porosity over the whole mould averages a loose layer along the
//! walls (grains cannot fill the space against a flat or curved wall) with
//! the core. The interior porosity is measured in a coaxial cylinder a
//! margin in from the lateral wall and from both platens: the fraction of
//! that cylinder's volume outside every grain, by Monte Carlo over points
//! drawn uniformly in it (a fixed seed: the same packing gives the same
//! answer). Overlapping grains are counted once (the union of the spheres).

use glam::DVec3;
use rand_xoshiro::rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// A cylinder with a vertical axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalCylinder {
    /// Axis position (x, y) (m).
    pub centre_xy: (f64, f64),
    /// Radius (m).
    pub radius: f64,
    /// Bottom face height (m).
    pub z_bottom: f64,
    /// Top face height (m).
    pub z_top: f64,
}

impl VerticalCylinder {
    /// The cylinder `margin` in from every face; `None` if nothing is left.
    pub fn shrunk(&self, margin: f64) -> Option<Self> {
        let c = VerticalCylinder {
            radius: self.radius - margin,
            z_bottom: self.z_bottom + margin,
            z_top: self.z_top - margin,
            ..*self
        };
        (c.radius > 0.0 && c.z_top > c.z_bottom).then_some(c)
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        std::f64::consts::PI * self.radius * self.radius * (self.z_top - self.z_bottom)
    }
}

/// A porosity measured by sampling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampledPorosity {
    /// The fraction of sampled points outside every grain.
    pub porosity: f64,
    /// Its standard error, sqrt(n(1 − n)/samples).
    pub standard_error: f64,
    /// Points sampled.
    pub samples: usize,
    /// The region measured.
    pub region: VerticalCylinder,
}

/// Points sampled by [`interior_porosity`]: a standard error below 5e-4
/// at the porosities of granular packings.
pub const DEFAULT_SAMPLES: usize = 1_000_000;

/// The seed of [`interior_porosity`]'s points.
const SEED: u64 = 0x7269_6178;

/// The porosity of the packing inside `specimen` (the mould, or the
/// specimen's current cylinder) `margin` in from its lateral face and from
/// both ends; `None` if nothing is left of the cylinder.
pub fn interior_porosity(
    pos: &[DVec3],
    radius: &[f64],
    specimen: VerticalCylinder,
    margin: f64,
) -> Option<SampledPorosity> {
    sampled_porosity(pos, radius, specimen.shrunk(margin)?, DEFAULT_SAMPLES, SEED)
}

/// The porosity of `region` in the packing of spheres (`pos`, `radius`):
/// the fraction of `samples` uniform random points (seed `seed`) that lie
/// in no sphere. `None` for an empty region or no sample.
pub fn sampled_porosity(
    pos: &[DVec3],
    radius: &[f64],
    region: VerticalCylinder,
    samples: usize,
    seed: u64,
) -> Option<SampledPorosity> {
    if samples == 0 || region.radius <= 0.0 || region.z_top <= region.z_bottom {
        return None;
    }
    let grid = CellGrid::new(pos, radius, region);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut unit = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    let (cx, cy) = region.centre_xy;
    let mut empty = 0usize;
    for _ in 0..samples {
        // Uniform in the disc: r = R·sqrt(u), θ = 2πv.
        let r = region.radius * unit().sqrt();
        let th = std::f64::consts::TAU * unit();
        let z = region.z_bottom + (region.z_top - region.z_bottom) * unit();
        let x = DVec3::new(cx + r * th.cos(), cy + r * th.sin(), z);
        if !grid.inside_any(pos, radius, x) {
            empty += 1;
        }
    }
    let n = empty as f64 / samples as f64;
    Some(SampledPorosity {
        porosity: n,
        standard_error: (n * (1.0 - n) / samples as f64).sqrt(),
        samples,
        region,
    })
}

/// A uniform grid over the region's bounding box; each sphere is listed in
/// every cell its bounding box touches, so a point checks its own cell only.
struct CellGrid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    entries: Vec<u32>,
}

impl CellGrid {
    fn new(pos: &[DVec3], radius: &[f64], region: VerticalCylinder) -> Self {
        let (cx, cy) = region.centre_xy;
        let origin = DVec3::new(cx - region.radius, cy - region.radius, region.z_bottom);
        let extent = DVec3::new(
            2.0 * region.radius,
            2.0 * region.radius,
            region.z_top - region.z_bottom,
        );
        // Cells of the median diameter: few grains per cell, few cells per grain.
        let mut d: Vec<f64> = radius.iter().map(|r| 2.0 * r).collect();
        d.sort_by(f64::total_cmp);
        let median = d.get(d.len() / 2).copied().unwrap_or(extent.max_element());
        // At most ~4M cells whatever the grain size.
        let cell = median.max((extent.x * extent.y * extent.z / 4e6).cbrt());
        let dims = [0, 1, 2].map(|k| ((extent[k] / cell).ceil() as usize).max(1));
        let index = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
        let range = |lo: f64, hi: f64, k: usize| -> Option<(usize, usize)> {
            let a = ((lo - origin[k]) / cell).floor();
            let b = ((hi - origin[k]) / cell).floor();
            if b < 0.0 || a >= dims[k] as f64 {
                return None;
            }
            Some((a.max(0.0) as usize, (b as usize).min(dims[k] - 1)))
        };
        let mut cells_of: Vec<([usize; 2], [usize; 2], [usize; 2])> = Vec::new();
        let mut owner: Vec<u32> = Vec::new();
        let mut count = vec![0u32; dims[0] * dims[1] * dims[2] + 1];
        for (i, (x, &r)) in pos.iter().zip(radius).enumerate() {
            let (Some(ax), Some(ay), Some(az)) = (
                range(x.x - r, x.x + r, 0),
                range(x.y - r, x.y + r, 1),
                range(x.z - r, x.z + r, 2),
            ) else {
                continue;
            };
            for k in az.0..=az.1 {
                for j in ay.0..=ay.1 {
                    for l in ax.0..=ax.1 {
                        count[index([l, j, k])] += 1;
                    }
                }
            }
            cells_of.push(([ax.0, ax.1], [ay.0, ay.1], [az.0, az.1]));
            owner.push(i as u32);
        }
        let mut start = vec![0u32; count.len()];
        for c in 1..count.len() {
            start[c] = start[c - 1] + count[c - 1];
        }
        let mut fill = start.clone();
        let mut entries = vec![0u32; *start.last().unwrap() as usize];
        for (&i, (ax, ay, az)) in owner.iter().zip(&cells_of) {
            for k in az[0]..=az[1] {
                for j in ay[0]..=ay[1] {
                    for l in ax[0]..=ax[1] {
                        let c = index([l, j, k]);
                        entries[fill[c] as usize] = i;
                        fill[c] += 1;
                    }
                }
            }
        }
        CellGrid {
            origin,
            cell,
            dims,
            start,
            entries,
        }
    }

    fn inside_any(&self, pos: &[DVec3], radius: &[f64], x: DVec3) -> bool {
        let c = [0, 1, 2].map(|k| {
            (((x[k] - self.origin[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
        });
        let cell = (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0];
        self.entries[self.start[cell] as usize..self.start[cell + 1] as usize]
            .iter()
            .any(|&i| {
                let r = radius[i as usize];
                (x - pos[i as usize]).length_squared() < r * r
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Face-centred cubic spheres in contact: solid fraction π/(3√2), so
    /// the porosity of any region well inside the lattice is 1 − π/(3√2) =
    /// 0.25952 (to the sampling error).
    #[test]
    fn fcc_lattice_porosity_is_exact_to_the_sampling_error() {
        let r = 1e-3;
        let a = 2.0 * 2f64.sqrt() * r; // cubic cell side of touching spheres
        let basis = [
            DVec3::ZERO,
            DVec3::new(0.5, 0.5, 0.0),
            DVec3::new(0.5, 0.0, 0.5),
            DVec3::new(0.0, 0.5, 0.5),
        ];
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        let n = 12;
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    for b in &basis {
                        pos.push((DVec3::new(i as f64, j as f64, k as f64) + *b) * a);
                        rad.push(r);
                    }
                }
            }
        }
        let half = 0.5 * n as f64 * a;
        let outer = VerticalCylinder {
            centre_xy: (half, half),
            radius: half,
            z_bottom: 0.0,
            z_top: n as f64 * a,
        };
        let region = outer.shrunk(2.0 * a).unwrap();
        let got = sampled_porosity(&pos, &rad, region, 400_000, 7).unwrap();
        let exact = 1.0 - std::f64::consts::PI / (3.0 * 2f64.sqrt());
        assert!(
            (got.porosity - exact).abs() < 4.0 * got.standard_error,
            "{} vs {exact} ± {}",
            got.porosity,
            got.standard_error
        );
        assert!(got.standard_error < 1e-3);
        // Same seed, same answer; another seed, within the error.
        assert_eq!(
            sampled_porosity(&pos, &rad, region, 400_000, 7).unwrap(),
            got
        );
        let other = sampled_porosity(&pos, &rad, region, 400_000, 8).unwrap();
        assert!((other.porosity - exact).abs() < 4.0 * other.standard_error);
    }

    /// One sphere in a larger cylinder: the porosity is 1 − (4/3)πr³/V;
    /// two coincident spheres count once (the union).
    #[test]
    fn overlapping_spheres_count_once() {
        let region = VerticalCylinder {
            centre_xy: (0.0, 0.0),
            radius: 2.0,
            z_bottom: -2.0,
            z_top: 2.0,
        };
        let one = sampled_porosity(&[DVec3::ZERO], &[1.0], region, 200_000, 1).unwrap();
        let exact = 1.0 - (4.0 / 3.0) * std::f64::consts::PI / region.volume();
        assert!((one.porosity - exact).abs() < 4.0 * one.standard_error);
        let two =
            sampled_porosity(&[DVec3::ZERO, DVec3::ZERO], &[1.0, 1.0], region, 200_000, 1).unwrap();
        assert_eq!(two.porosity, one.porosity);
        // A sphere outside the region is not seen.
        let out = sampled_porosity(&[DVec3::new(10.0, 0.0, 0.0)], &[1.0], region, 1000, 1).unwrap();
        assert_eq!(out.porosity, 1.0);
        assert!(region.shrunk(2.0).is_none());
    }
}
