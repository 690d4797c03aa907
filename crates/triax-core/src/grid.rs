//! Neighbour search: a multi-level cell grid with a Verlet skin.
//!
//! Grains are binned by size into levels whose radii differ by at most a
//! factor of two; each level has its own dense grid with cells of
//! 2·r_max(level) + skin. A particle looks for partners only in its own and
//! the larger levels, so a small grain never scans the many small grains a
//! cell sized for the largest one would hold, and a large grain finds the
//! small ones because they find it. Membrane balls are never binned: they
//! interact with each other only through bonds, and they look for grains.
//!
//! A pair (i, j) is listed when the gap between the spheres is below the
//! skin. The list is sorted by (i, j), i < j, so everything built from it is
//! deterministic.

use crate::particles::{Family, Particles};
use glam::DVec3;
use rayon::prelude::*;

struct Level {
    r_max: f64,
    cell: f64,
    origin: DVec3,
    dims: [usize; 3],
    /// Start of each cell's entries in `entries` (len = cells + 1).
    start: Vec<u32>,
    entries: Vec<u32>,
}

impl Level {
    #[inline(always)]
    fn coord(&self, x: f64, axis: usize) -> isize {
        ((x - self.origin[axis]) / self.cell).floor() as isize
    }
}

/// Builds the sorted Verlet pair list of `particles` for the given skin (m).
/// Pairs of two membrane balls are skipped.
pub fn build_pairs(p: &Particles, skin: f64) -> Vec<[u32; 2]> {
    let n = p.len();
    let grains: Vec<u32> = (0..n as u32)
        .filter(|&i| p.family[i as usize] == Family::Grain)
        .collect();
    if grains.is_empty() {
        return Vec::new();
    }
    // Levels by radius, counted down from the largest: level k holds radii
    // in (r_max/2^(k+1), r_max/2^k]; empty levels are dropped, so a handful of
    // fines costs a handful of cells, not a level of its own per octave.
    let r_top = grains
        .iter()
        .map(|&i| p.radius[i as usize])
        .fold(0.0, f64::max);
    let octave = |r: f64| -> usize { ((r_top / r).log2().floor().max(0.0)) as usize };
    let n_octaves = grains
        .iter()
        .map(|&i| octave(p.radius[i as usize]))
        .max()
        .unwrap()
        + 1;
    let mut by_octave: Vec<Vec<u32>> = vec![Vec::new(); n_octaves];
    for &i in &grains {
        by_octave[octave(p.radius[i as usize])].push(i);
    }
    // Smallest sizes first (search goes to larger levels), empty ones out.
    let members: Vec<Vec<u32>> = by_octave
        .into_iter()
        .rev()
        .filter(|m| !m.is_empty())
        .collect();
    let mut level_of_grain = vec![0usize; n];
    for (l, m) in members.iter().enumerate() {
        for &i in m {
            level_of_grain[i as usize] = l;
        }
    }
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for x in &p.pos {
        lo = lo.min(*x);
        hi = hi.max(*x);
    }
    let levels: Vec<Level> = members
        .iter()
        .map(|m| {
            let r_max = m.iter().map(|&i| p.radius[i as usize]).fold(0.0, f64::max);
            let mut cell = (2.0 * r_max + skin).max(1e-12);
            let ext = hi - lo;
            // Keep each dense grid in proportion to its members (and bounded
            // even if a particle has flown far away).
            let max_cells = (8 * m.len() + 4096) as f64;
            loop {
                let cells = (ext / cell + 1.0).floor().max(DVec3::ONE);
                if cells.x * cells.y * cells.z <= max_cells {
                    break;
                }
                cell *= 1.5;
            }
            let dims = [
                ((ext.x / cell).floor() as usize) + 1,
                ((ext.y / cell).floor() as usize) + 1,
                ((ext.z / cell).floor() as usize) + 1,
            ];
            let mut lvl = Level {
                r_max,
                cell,
                origin: lo,
                dims,
                start: Vec::new(),
                entries: Vec::new(),
            };
            let ncell = dims[0] * dims[1] * dims[2];
            let cell_of: Vec<usize> = m
                .iter()
                .map(|&i| {
                    let x = p.pos[i as usize];
                    let c = [lvl.coord(x.x, 0), lvl.coord(x.y, 1), lvl.coord(x.z, 2)];
                    (c[2] as usize * dims[1] + c[1] as usize) * dims[0] + c[0] as usize
                })
                .collect();
            let mut start = vec![0u32; ncell + 1];
            for &c in &cell_of {
                start[c + 1] += 1;
            }
            for c in 0..ncell {
                start[c + 1] += start[c];
            }
            let mut fill = start.clone();
            let mut entries = vec![0u32; m.len()];
            for (k, &c) in cell_of.iter().enumerate() {
                entries[fill[c] as usize] = m[k];
                fill[c] += 1;
            }
            lvl.start = start;
            lvl.entries = entries;
            lvl
        })
        .collect();

    let mut pairs: Vec<[u32; 2]> = (0..n as u32)
        .into_par_iter()
        .with_min_len(256)
        .flat_map_iter(|i| {
            let iu = i as usize;
            let xi = p.pos[iu];
            let ri = p.radius[iu];
            let is_grain = p.family[iu] == Family::Grain;
            let own = if is_grain { level_of_grain[iu] } else { 0 };
            let mut found = Vec::new();
            for (l, lvl) in levels.iter().enumerate().skip(own) {
                if lvl.entries.is_empty() {
                    continue;
                }
                let reach = ri + lvl.r_max + skin;
                let mut c0 = [0isize; 3];
                let mut c1 = [0isize; 3];
                for a in 0..3 {
                    c0[a] = lvl.coord(xi[a] - reach, a).max(0);
                    c1[a] = lvl.coord(xi[a] + reach, a).min(lvl.dims[a] as isize - 1);
                }
                for cz in c0[2]..=c1[2] {
                    for cy in c0[1]..=c1[1] {
                        let row = (cz as usize * lvl.dims[1] + cy as usize) * lvl.dims[0];
                        if c0[0] > c1[0] {
                            continue;
                        }
                        let s = lvl.start[row + c0[0] as usize] as usize;
                        let e = lvl.start[row + c1[0] as usize + 1] as usize;
                        for &j in &lvl.entries[s..e] {
                            if is_grain && l == own && j <= i {
                                continue;
                            }
                            let ju = j as usize;
                            let cut = ri + p.radius[ju] + skin;
                            if (p.pos[ju] - xi).length_squared() < cut * cut {
                                found.push([i.min(j), i.max(j)]);
                            }
                        }
                    }
                }
            }
            found
        })
        .collect();
    pairs.par_sort_unstable();
    pairs
}

/// Brute-force O(N²) reference of [`build_pairs`], for tests.
pub fn build_pairs_brute_force(p: &Particles, skin: f64) -> Vec<[u32; 2]> {
    let mut pairs = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            if p.family[i] == Family::Membrane && p.family[j] == Family::Membrane {
                continue;
            }
            let cut = p.radius[i] + p.radius[j] + skin;
            if (p.pos[j] - p.pos[i]).length_squared() < cut * cut {
                pairs.push([i as u32, j as u32]);
            }
        }
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};

    fn cloud(seed: u64, n: usize, rmin: f64, rmax: f64, membrane_every: usize) -> Particles {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut p = Particles::default();
        for k in 0..n {
            let x = DVec3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            ) * 0.05;
            let r = rmin + (rmax - rmin) * rng.random::<f64>().powi(3);
            let fam = if membrane_every > 0 && k % membrane_every == 0 {
                Family::Membrane
            } else {
                Family::Grain
            };
            p.add(x, r, 2650.0, 0, fam);
        }
        p
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn grid_matches_brute_force(seed in 0u64..1_000_000, n in 2usize..600, rmax_mm in 0.6f64..6.0, every in 0usize..5) {
            let p = cloud(seed, n, 0.0005, rmax_mm * 1e-3, every);
            let skin = 0.0003;
            prop_assert_eq!(build_pairs(&p, skin), build_pairs_brute_force(&p, skin));
        }
    }
}
