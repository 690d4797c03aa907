//! Per-grain kinematic fields since a reference state (normally the start of
//! shear): displacement, rotation, and the local strain of each grain's
//! neighbourhood (best-fit affine deformation and D²min, Falk & Langer 1998).
//!
//! Everything here is a pure function of position (and rotation) arrays, so
//! it works equally on a live [`crate::particles::Particles`] and on stored
//! snapshots. Pass grains only: membrane balls follow the membrane, not the
//! granular skeleton, and would pollute the neighbourhoods.
//!
//! Sign conventions: the strain tensor [`LocalStrain::green_lagrange`] is the
//! continuum-mechanics one (extension positive, by its formula), whereas
//! [`LocalStrain::volumetric`] follows the project convention (compression
//! positive). The shear strain [`LocalStrain::shear`] is an invariant, always
//! ≥ 0.

use glam::{DMat3, DVec3};

/// Default neighbourhood cut-off factor: two grains are neighbours when their
/// centres are closer than 1.5 (r_i + r_j). That takes the first coordination
/// shell of a dense packing (touching grains and near-contacts, about 12–18
/// neighbours at porosity 0.38) without reaching the second shell, so the
/// local strain stays local (about 3 radii) but rests on enough vectors to be
/// well conditioned.
pub const DEFAULT_CUTOFF_FACTOR: f64 = 1.5;

/// For each grain, the indices (ascending) of the grains whose centre lies
/// within `cutoff_factor · (r_i + r_j)` of its own, the grain itself
/// excluded. See [`DEFAULT_CUTOFF_FACTOR`] for the usual value.
///
/// A cell list (cells of edge `2 cutoff_factor r_max`, filled in index
/// order) makes this O(N); the result is deterministic and identical to the
/// brute-force search. Non-finite positions get no neighbours.
pub fn neighbourhoods(pos: &[DVec3], radius: &[f64], cutoff_factor: f64) -> Vec<Vec<u32>> {
    let n = pos.len().min(radius.len());
    let mut out = vec![Vec::new(); n];
    let finite: Vec<bool> = (0..n)
        .map(|i| pos[i].is_finite() && radius[i].is_finite())
        .collect();
    let r_max = (0..n)
        .filter(|&i| finite[i])
        .map(|i| radius[i])
        .fold(0.0_f64, f64::max);
    if n == 0 || r_max <= 0.0 || cutoff_factor.is_nan() || cutoff_factor <= 0.0 {
        return out;
    }
    let cell = 2.0 * cutoff_factor * r_max;
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for i in (0..n).filter(|&i| finite[i]) {
        lo = lo.min(pos[i]);
        hi = hi.max(pos[i]);
    }
    if !lo.is_finite() {
        return out;
    }
    // Cap the number of cells (a few stray grains far away must not blow the
    // grid up): past the cap, cells just hold more grains.
    let mut cell = cell;
    let dims = |c: f64| {
        let d = ((hi - lo) / c).floor();
        [d.x as usize + 1, d.y as usize + 1, d.z as usize + 1]
    };
    let mut dim = dims(cell);
    while dim[0] * dim[1] * dim[2] > 8 * n + 64 {
        cell *= 1.5;
        dim = dims(cell);
    }
    let cell_of = |x: DVec3| -> [usize; 3] {
        let c = ((x - lo) / cell).floor();
        [
            (c.x as usize).min(dim[0] - 1),
            (c.y as usize).min(dim[1] - 1),
            (c.z as usize).min(dim[2] - 1),
        ]
    };
    let flat = |c: [usize; 3]| (c[2] * dim[1] + c[1]) * dim[0] + c[0];
    // Counting sort of grains by cell, keeping index order inside a cell.
    let ncell = dim[0] * dim[1] * dim[2];
    let mut start = vec![0usize; ncell + 1];
    let mut which = vec![usize::MAX; n];
    for i in (0..n).filter(|&i| finite[i]) {
        which[i] = flat(cell_of(pos[i]));
        start[which[i] + 1] += 1;
    }
    for c in 0..ncell {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; start[ncell]];
    for i in (0..n).filter(|&i| finite[i]) {
        members[fill[which[i]]] = i as u32;
        fill[which[i]] += 1;
    }
    for i in (0..n).filter(|&i| finite[i]) {
        let c = cell_of(pos[i]);
        let list = &mut out[i];
        for z in c[2].saturating_sub(1)..=(c[2] + 1).min(dim[2] - 1) {
            for y in c[1].saturating_sub(1)..=(c[1] + 1).min(dim[1] - 1) {
                for x in c[0].saturating_sub(1)..=(c[0] + 1).min(dim[0] - 1) {
                    let f = flat([x, y, z]);
                    for &j in &members[start[f]..start[f + 1]] {
                        let j_ = j as usize;
                        if j_ == i {
                            continue;
                        }
                        let reach = cutoff_factor * (radius[i] + radius[j_]);
                        if pos[i].distance_squared(pos[j_]) < reach * reach {
                            list.push(j);
                        }
                    }
                }
            }
        }
        list.sort_unstable();
    }
    out
}

/// The local deformation of one grain's neighbourhood between the reference
/// and the current state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalStrain {
    /// Whether the fit is defined: at least 4 neighbours whose reference
    /// relative vectors span 3-D space (not all coplanar). When false, every
    /// other field holds its undeformed value (F = I, zero strains) so that
    /// no NaN leaks into averages or pictures; skip such grains.
    pub valid: bool,
    /// Best-fit affine deformation gradient F = X Y⁻¹, with X = Σ d d0ᵀ and
    /// Y = Σ d0 d0ᵀ over the neighbours (d: current relative vector to the
    /// neighbour, d0: the same at reference), which minimises Σ |d − F d0|².
    pub f: DMat3,
    /// Green–Lagrange strain E = ½ (FᵀF − I), extension positive. Being
    /// finite-strain, it is exactly zero for any rigid rotation.
    pub green_lagrange: DMat3,
    /// Deviatoric (von Mises-type) shear strain ε_s = sqrt(2/3 e:e), with
    /// e = E − ⅓ tr(E) I the deviator of E. For a small simple shear of
    /// amount γ it is γ/√3; for a small axisymmetric compression (ε1, ε3 = ε3)
    /// it is ⅔ |ε1 − ε3|, the usual triaxial ε_q.
    pub shear: f64,
    /// Volumetric strain 1 − det F = −ΔV/V0, compression positive (the
    /// project convention).
    pub volumetric: f64,
    /// D²min = (1/N) Σ |d − F d0|²: the mean squared non-affine residual per
    /// neighbour (m²). Normalised by the neighbour count N so that it does
    /// not grow with the coordination number; divide by d50² to compare
    /// specimens.
    pub d2min: f64,
    /// Number of neighbours the fit used.
    pub neighbours: u32,
}

impl LocalStrain {
    /// The value of a grain whose fit is undefined (see [`Self::valid`]).
    pub const UNDEFINED: LocalStrain = LocalStrain {
        valid: false,
        f: DMat3::IDENTITY,
        green_lagrange: DMat3::ZERO,
        shear: 0.0,
        volumetric: 0.0,
        d2min: 0.0,
        neighbours: 0,
    };
}

/// Relative conditioning below which the reference neighbour vectors are
/// taken as coplanar: det Y / (tr Y / 3)³ is 1 for an isotropic star of
/// vectors and 0 for a flat one. Below 1e-2 (an out-of-plane spread under
/// about a tenth of the in-plane one) the fit amplifies noise into
/// spurious strains of order one, so such grains are flagged instead.
const MIN_CONDITION: f64 = 1e-2;

/// Best-fit affine deformation of each grain's neighbourhood (see
/// [`LocalStrain`]), for neighbourhoods from [`neighbourhoods`] computed at
/// the reference state. Grains with fewer than 4 neighbours, coplanar
/// neighbours, or non-finite positions get [`LocalStrain::UNDEFINED`].
pub fn local_strain(
    ref_pos: &[DVec3],
    cur_pos: &[DVec3],
    neighbours: &[Vec<u32>],
) -> Vec<LocalStrain> {
    let n = ref_pos.len().min(cur_pos.len()).min(neighbours.len());
    (0..n)
        .map(|i| fit_one(i, ref_pos, cur_pos, &neighbours[i]))
        .collect()
}

fn fit_one(i: usize, ref_pos: &[DVec3], cur_pos: &[DVec3], nb: &[u32]) -> LocalStrain {
    let mut x = DMat3::ZERO;
    let mut y = DMat3::ZERO;
    let mut count = 0u32;
    let rel = |j: usize| (cur_pos[j] - cur_pos[i], ref_pos[j] - ref_pos[i]);
    for &j in nb {
        let j = j as usize;
        if j >= ref_pos.len() || j >= cur_pos.len() || j == i {
            continue;
        }
        let (d, d0) = rel(j);
        if !d.is_finite() || !d0.is_finite() {
            continue;
        }
        x += outer(d, d0);
        y += outer(d0, d0);
        count += 1;
    }
    if count < 4 {
        return LocalStrain::UNDEFINED;
    }
    let tr = (y.x_axis.x + y.y_axis.y + y.z_axis.z) / 3.0;
    let det = y.determinant();
    if tr.is_nan() || tr <= 0.0 || det.is_nan() || det <= MIN_CONDITION * tr * tr * tr {
        return LocalStrain::UNDEFINED;
    }
    let f = x * y.inverse();
    let e = (f.transpose() * f - DMat3::IDENTITY) * 0.5;
    let mean = (e.x_axis.x + e.y_axis.y + e.z_axis.z) / 3.0;
    let dev = e - DMat3::from_diagonal(DVec3::splat(mean));
    let shear = (2.0 / 3.0 * double_dot(dev, dev)).sqrt();
    let mut residual = 0.0;
    for &j in nb {
        let j = j as usize;
        if j >= ref_pos.len() || j >= cur_pos.len() || j == i {
            continue;
        }
        let (d, d0) = rel(j);
        if d.is_finite() && d0.is_finite() {
            residual += (d - f * d0).length_squared();
        }
    }
    let out = LocalStrain {
        valid: true,
        f,
        green_lagrange: e,
        shear,
        volumetric: 1.0 - f.determinant(),
        d2min: residual / count as f64,
        neighbours: count,
    };
    if out.shear.is_finite() && out.volumetric.is_finite() && out.d2min.is_finite() {
        out
    } else {
        LocalStrain::UNDEFINED
    }
}

/// a bᵀ.
fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

/// A:B = Σ A_ij B_ij.
fn double_dot(a: DMat3, b: DMat3) -> f64 {
    a.x_axis.dot(b.x_axis) + a.y_axis.dot(b.y_axis) + a.z_axis.dot(b.z_axis)
}

/// Displacement of each grain since the reference state, `cur − ref` (m).
pub fn displacement(ref_pos: &[DVec3], cur_pos: &[DVec3]) -> Vec<DVec3> {
    ref_pos.iter().zip(cur_pos).map(|(&r, &c)| c - r).collect()
}

/// Rotation of each grain since the reference state (rad): the norm of the
/// difference of the accumulated rotation vectors
/// ([`crate::particles::Particles::rotation`], Σ ω dt), i.e. the total angle
/// turned through about the accumulated axis. Exact for rotation about a
/// fixed axis; otherwise the usual DEM measure of "how much a grain rolled".
pub fn rotation_magnitude(ref_rotation: &[DVec3], cur_rotation: &[DVec3]) -> Vec<f64> {
    ref_rotation
        .iter()
        .zip(cur_rotation)
        .map(|(&r, &c)| (c - r).length())
        .collect()
}

/// All per-grain fields of one state against the reference, as parallel
/// arrays (index = grain index in the arrays given).
#[derive(Debug, Clone, Default)]
pub struct GrainFields {
    /// Displacement since the reference (m).
    pub displacement: Vec<DVec3>,
    /// Rotation angle since the reference (rad); empty when no rotations
    /// were given.
    pub rotation: Vec<f64>,
    /// Local strain of each grain's neighbourhood.
    pub strain: Vec<LocalStrain>,
}

impl GrainFields {
    /// Computes every field: neighbourhoods are taken at the reference state
    /// with `cutoff_factor` (see [`DEFAULT_CUTOFF_FACTOR`]). Pass empty
    /// rotation slices when rotations are not available.
    pub fn compute(
        ref_pos: &[DVec3],
        cur_pos: &[DVec3],
        radius: &[f64],
        ref_rotation: &[DVec3],
        cur_rotation: &[DVec3],
        cutoff_factor: f64,
    ) -> Self {
        let nb = neighbourhoods(ref_pos, radius, cutoff_factor);
        GrainFields {
            displacement: displacement(ref_pos, cur_pos),
            rotation: rotation_magnitude(ref_rotation, cur_rotation),
            strain: local_strain(ref_pos, cur_pos, &nb),
        }
    }

    /// The shear strain ε_s of each grain, NaN where the fit is undefined
    /// (the form [`crate::band::detect_band`] and the renderer expect).
    pub fn shear_strain(&self) -> Vec<f64> {
        self.strain
            .iter()
            .map(|s| if s.valid { s.shear } else { f64::NAN })
            .collect()
    }

    /// D²min of each grain (m²), NaN where the fit is undefined.
    pub fn d2min(&self) -> Vec<f64> {
        self.strain
            .iter()
            .map(|s| if s.valid { s.d2min } else { f64::NAN })
            .collect()
    }

    /// Volumetric strain of each grain (compression positive), NaN where the
    /// fit is undefined.
    pub fn volumetric(&self) -> Vec<f64> {
        self.strain
            .iter()
            .map(|s| if s.valid { s.volumetric } else { f64::NAN })
            .collect()
    }

    /// Displacement magnitude of each grain (m).
    pub fn displacement_magnitude(&self) -> Vec<f64> {
        self.displacement.iter().map(|d| d.length()).collect()
    }
}

/// Test helpers shared with the band tests: a random packing of
/// non-overlapping spheres in a cylinder.
#[cfg(test)]
pub(crate) mod testing {
    use glam::DVec3;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Random sequential addition of spheres with radii uniform in
    /// [0.8, 1.2] d50/2 inside a cylinder (axis z through the origin, base at
    /// z = 0), until `target` grains or the attempts run out.
    pub fn cylinder_packing(
        seed: u64,
        d50: f64,
        cyl_radius: f64,
        height: f64,
        target: usize,
    ) -> (Vec<DVec3>, Vec<f64>) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let r_max = 0.6 * d50;
        let cell = 2.0 * r_max;
        let nx = (2.0 * cyl_radius / cell).ceil() as usize + 1;
        let nz = (height / cell).ceil() as usize + 1;
        let mut grid: Vec<Vec<u32>> = vec![Vec::new(); nx * nx * nz];
        let key = |p: DVec3| {
            let i = ((p.x + cyl_radius) / cell) as usize;
            let j = ((p.y + cyl_radius) / cell) as usize;
            let k = (p.z / cell) as usize;
            (i.min(nx - 1), j.min(nx - 1), k.min(nz - 1))
        };
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        let mut attempts = 0usize;
        while pos.len() < target && attempts < 400 * target {
            attempts += 1;
            let r = d50 * 0.5 * rng.random_range(0.8..1.2);
            let rr = cyl_radius - r;
            let p = DVec3::new(
                rng.random_range(-rr..rr),
                rng.random_range(-rr..rr),
                rng.random_range(r..height - r),
            );
            if p.x * p.x + p.y * p.y > rr * rr {
                continue;
            }
            let (i, j, k) = key(p);
            let mut free = true;
            'search: for kk in k.saturating_sub(1)..=(k + 1).min(nz - 1) {
                for jj in j.saturating_sub(1)..=(j + 1).min(nx - 1) {
                    for ii in i.saturating_sub(1)..=(i + 1).min(nx - 1) {
                        for &q in &grid[(kk * nx + jj) * nx + ii] {
                            let q = q as usize;
                            let s = r + rad[q];
                            if p.distance_squared(pos[q]) < s * s {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                grid[(k * nx + j) * nx + i].push(pos.len() as u32);
                pos.push(p);
                rad.push(r);
            }
        }
        (pos, rad)
    }
}

#[cfg(test)]
mod tests {
    use super::testing::cylinder_packing;
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn packing() -> (Vec<DVec3>, Vec<f64>) {
        cylinder_packing(7, 1.0, 5.0, 10.0, 1500)
    }

    fn mat_close(a: DMat3, b: DMat3, tol: f64) -> bool {
        (0..3).all(|c| (a.col(c) - b.col(c)).abs().max_element() < tol)
    }

    #[test]
    fn cell_list_matches_brute_force() {
        let (pos, rad) = packing();
        let nb = neighbourhoods(&pos, &rad, DEFAULT_CUTOFF_FACTOR);
        for i in 0..pos.len() {
            let brute: Vec<u32> = (0..pos.len())
                .filter(|&j| {
                    j != i && pos[i].distance(pos[j]) < DEFAULT_CUTOFF_FACTOR * (rad[i] + rad[j])
                })
                .map(|j| j as u32)
                .collect();
            assert_eq!(nb[i], brute, "grain {i}");
        }
        let mean = nb.iter().map(Vec::len).sum::<usize>() as f64 / pos.len() as f64;
        assert!(mean > 4.0, "mean neighbour count {mean}");
    }

    #[test]
    fn affine_fit_recovers_homogeneous_gradient() {
        let (pos, rad) = packing();
        let nb = neighbourhoods(&pos, &rad, DEFAULT_CUTOFF_FACTOR);
        let f_true = DMat3::from_cols(
            DVec3::new(1.02, 0.01, -0.03),
            DVec3::new(0.05, 0.97, 0.02),
            DVec3::new(-0.01, 0.04, 0.9),
        );
        let shift = DVec3::new(0.3, -0.2, 1.0);
        let cur: Vec<DVec3> = pos.iter().map(|&p| f_true * p + shift).collect();
        let strain = local_strain(&pos, &cur, &nb);
        let e_true = (f_true.transpose() * f_true - DMat3::IDENTITY) * 0.5;
        let valid = strain.iter().filter(|s| s.valid).count();
        assert!(valid as f64 > 0.9 * pos.len() as f64, "{valid} valid fits");
        for s in strain.iter().filter(|s| s.valid) {
            assert!(mat_close(s.f, f_true, 1e-10), "{:?}", s.f);
            assert!(mat_close(s.green_lagrange, e_true, 1e-10));
            assert!((s.volumetric - (1.0 - f_true.determinant())).abs() < 1e-10);
            // D²min of an affine field is zero (to rounding, relative to d²).
            assert!(s.d2min < 1e-20, "D2min {}", s.d2min);
        }
    }

    #[test]
    fn rigid_rotation_gives_zero_strain() {
        let (pos, rad) = packing();
        let nb = neighbourhoods(&pos, &rad, DEFAULT_CUTOFF_FACTOR);
        let q = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let cur: Vec<DVec3> = pos
            .iter()
            .map(|&p| q * p + DVec3::new(5.0, 0.0, -2.0))
            .collect();
        for s in local_strain(&pos, &cur, &nb).iter().filter(|s| s.valid) {
            assert!(s.shear < 1e-12 && s.volumetric.abs() < 1e-12 && s.d2min < 1e-20);
            assert!(mat_close(s.green_lagrange, DMat3::ZERO, 1e-12));
        }
    }

    #[test]
    fn shear_invariant_of_simple_shear_and_triaxial_compression() {
        let (pos, rad) = packing();
        let nb = neighbourhoods(&pos, &rad, DEFAULT_CUTOFF_FACTOR);
        let gamma = 1e-4;
        let f = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(gamma, 0.0, 1.0));
        let cur: Vec<DVec3> = pos.iter().map(|&p| f * p).collect();
        let s = local_strain(&pos, &cur, &nb)[0];
        assert!((s.shear - gamma / 3f64.sqrt()).abs() < 1e-3 * gamma);
        let (e1, e3) = (1e-4, -3e-5);
        // Compression positive: the axis shortens by e1, the sides by e3 (< 0: they bulge).
        let f = DMat3::from_diagonal(DVec3::new(1.0 - e3, 1.0 - e3, 1.0 - e1));
        let cur: Vec<DVec3> = pos.iter().map(|&p| f * p).collect();
        let s = local_strain(&pos, &cur, &nb)[0];
        assert!((s.shear - 2.0 / 3.0 * (e1 - e3)).abs() < 1e-3 * e1);
        assert!((s.volumetric - (e1 + 2.0 * e3)).abs() < 1e-3 * e1);
    }

    #[test]
    fn non_affine_noise_gives_positive_d2min() {
        let (pos, rad) = packing();
        let nb = neighbourhoods(&pos, &rad, DEFAULT_CUTOFF_FACTOR);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let cur: Vec<DVec3> = pos
            .iter()
            .map(|&p| p + DVec3::new(rng.random(), rng.random(), rng.random()) * 0.01)
            .collect();
        let strain = local_strain(&pos, &cur, &nb);
        assert!(strain.iter().filter(|s| s.valid).all(|s| s.d2min > 0.0));
    }

    #[test]
    fn degenerate_neighbourhoods_are_flagged_not_nan() {
        // Four coplanar neighbours, then three: both undefined.
        let pos = vec![DVec3::ZERO, DVec3::X, DVec3::Y, -DVec3::X, -DVec3::Y];
        let nb = vec![vec![1, 2, 3, 4], vec![], vec![], vec![], vec![]];
        let s = local_strain(&pos, &pos, &nb);
        assert!(!s[0].valid && !s[1].valid);
        assert_eq!(s[0], LocalStrain::UNDEFINED);
        let nb3 = vec![vec![1, 2, 3]];
        assert!(!local_strain(&pos, &pos, &nb3)[0].valid);
    }

    #[test]
    fn displacement_and_rotation() {
        let a = [DVec3::ZERO, DVec3::ONE];
        let b = [DVec3::X, DVec3::ONE * 2.0];
        assert_eq!(displacement(&a, &b), vec![DVec3::X, DVec3::ONE]);
        let r = rotation_magnitude(&[DVec3::Z * 0.5], &[DVec3::Z * 2.0]);
        assert!((r[0] - 1.5).abs() < 1e-15);
    }
}
