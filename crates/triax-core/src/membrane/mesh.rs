//! The membrane as a triangle surface: its inner face, the volume it
//! encloses with the platens (SPEC §4.5), the confining-pressure follower
//! load (SPEC §4.4) and the bulging profile.
//!
//! Every function takes the **current** ball centres, so it follows the
//! deformed membrane. Triangles are the ball-centre mesh of
//! [`super::Lattice::triangles`]: counter-clockwise seen from outside, so
//! (b − a) × (c − a) points outward, away from the specimen.
//!
//! The ball-centre mesh lies r_m outside the specimen surface. The
//! membrane's **inner face** is that mesh moved inward by r_m: vertex v goes
//! to q_v = p_v − r_m n_v, n_v the unit area-weighted vertex normal
//! (Σ of the outward area vectors of the triangles around v, normalised).
//! For the undeformed lattice q_v lies on the specimen cylinder of radius R.
//! The volume is that of the inner face; the pressure load is carried by
//! the ball-centre mesh, scaled by the inner face's share of its area
//! ([`inner_area_ratio`]).
//!
//! Determinism: per-triangle results go into their own slots, then each ball
//! sums the slots of its triangles in increasing triangle order. The
//! free functions (one thread, scatter in triangle order) and
//! [`MembraneMesh`] (rayon, gather) therefore give bit-identical results,
//! whatever the number of threads.

use crate::isa::InstructionSet;
use glam::DVec3;
use rayon::prelude::*;

/// Work items per rayon task: below this a mesh is done on one thread.
const MIN_PARALLEL_LEN: usize = 4096;

/// True when a loop of `n` items runs on the calling thread: too short to
/// split, or a pool of one thread (no fork-join to pay for).
#[inline]
fn serial(n: usize) -> bool {
    n < MIN_PARALLEL_LEN || rayon::current_num_threads() == 1
}

/// The length of the parts a loop of `n` items is cut into for the
/// threads: as equal as can be, and [`MIN_PARALLEL_LEN`] or more (the
/// parts rayon's `with_min_len` would make).
fn part_len(n: usize) -> usize {
    n.div_ceil((n / MIN_PARALLEL_LEN).max(1))
}

/// (b − a) × (c − a): twice the outward area vector of triangle `t` (m²).
#[inline(always)]
fn doubled_area_vector(points: &[DVec3], t: [u32; 3]) -> DVec3 {
    let a = points[t[0] as usize];
    (points[t[1] as usize] - a).cross(points[t[2] as usize] - a)
}

/// The doubled area vectors of a run of triangles.
struct AreaVectors<'a> {
    positions: &'a [DVec3],
    triangles: &'a [[u32; 3]],
    doubled: &'a mut [DVec3],
}

impl pulp::WithSimd for AreaVectors<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        for (d, &t) in self.doubled.iter_mut().zip(self.triangles) {
            *d = doubled_area_vector(self.positions, t);
        }
    }
}

/// The pressure loads of consecutive balls from ball `start` on: each the
/// sum of its triangles' doubled area vectors in increasing triangle
/// order, times `scale`, added onto its entry of `out` or written over it.
struct BallLoads<'a> {
    start: usize,
    out: &'a mut [DVec3],
    adjacency_start: &'a [u32],
    adjacency: &'a [u32],
    doubled: &'a [DVec3],
    scale: f64,
    overwrite: bool,
}

impl pulp::WithSimd for BallLoads<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) {
        for (k, o) in self.out.iter_mut().enumerate() {
            let v = self.start + k;
            let mut sum = DVec3::ZERO;
            for &t in MembraneMesh::triangles_of(self.adjacency_start, self.adjacency, v) {
                sum += self.doubled[t as usize];
            }
            if self.overwrite {
                *o = sum * self.scale;
            } else {
                *o += sum * self.scale;
            }
        }
    }
}

/// Inner-face vertex from a ball centre and the sum of the area vectors
/// around it. A ball in no triangle (or a degenerate fan) stays where it is.
#[inline]
fn inner_vertex(centre: DVec3, area_vector_sum: DVec3, ball_radius: f64) -> DVec3 {
    centre - ball_radius * area_vector_sum.normalize_or_zero()
}

/// Flux of F = ((x − cx), (y − cy), 0)/2 through the planar triangle
/// (a, b, c), oriented by (b − a) × (c − a): F(centroid)·(area vector),
/// exact because F is linear (m³).
#[inline]
fn flux(a: DVec3, b: DVec3, c: DVec3, axis: (f64, f64)) -> f64 {
    let area2 = (b - a).cross(c - a); // twice the area vector
    let centroid = (a + b + c) / 3.0;
    0.25 * ((centroid.x - axis.0) * area2.x + (centroid.y - axis.1) * area2.y)
}

/// The edges that belong to one triangle only (the open ends of the
/// membrane tube), each directed as in its triangle, in a fixed order
/// (sorted by vertex pair).
fn boundary_edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut edges: Vec<([u32; 2], [u32; 2])> = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            edges.push(([a.min(b), a.max(b)], [a, b]));
        }
    }
    edges.sort_unstable();
    let mut boundary = Vec::new();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 {
            j += 1;
        }
        if j == i + 1 {
            boundary.push(edges[i].1);
        }
        i = j;
    }
    boundary
}

/// Volume (m³) enclosed by the inner face, the vertical skirts that join its
/// open ends to the platen planes, and the platens; see [`enclosed_volume`].
fn volume_from_inner_face(
    inner: &[DVec3],
    triangles: &[[u32; 3]],
    boundary: &[[u32; 2]],
    axis: (f64, f64),
    z_bottom_platen: f64,
    z_top_platen: f64,
) -> f64 {
    let mut volume = 0.0;
    for t in triangles {
        let [a, b, c] = t.map(|i| inner[i as usize]);
        volume += flux(a, b, c, axis);
    }
    let z_mid = 0.5 * (z_bottom_platen + z_top_platen);
    for &[i, j] in boundary {
        let (a, b) = (inner[i as usize], inner[j as usize]);
        let z_platen = if a.z + b.z < 2.0 * z_mid {
            z_bottom_platen
        } else {
            z_top_platen
        };
        let (a_p, b_p) = (a.with_z(z_platen), b.with_z(z_platen));
        // The skirt quad (b, a, a_p, b_p) runs the edge a → b backwards, as
        // a consistently oriented closed surface must.
        volume += flux(b, a, a_p, axis) + flux(b, a_p, b_p, axis);
    }
    volume
}

/// Writes into `out` the inner face of the membrane: each ball centre moved
/// inward by `ball_radius` r_m (m) along its unit area-weighted vertex
/// normal (module documentation). `out` is resized to `positions.len()`.
pub fn inner_face_vertices(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    ball_radius: f64,
    out: &mut Vec<DVec3>,
) {
    out.clear();
    out.resize(positions.len(), DVec3::ZERO);
    for &t in triangles {
        let d = doubled_area_vector(positions, t);
        for v in t {
            out[v as usize] += d;
        }
    }
    for (q, &p) in out.iter_mut().zip(positions) {
        *q = inner_vertex(p, *q, ball_radius);
    }
}

/// The volume (m³) enclosed by the inner face of the membrane and the two
/// platen planes z = `z_bottom_platen` and z = `z_top_platen` (SPEC §4.5).
///
/// Divergence theorem with F = ((x − cx), (y − cy), 0)/2, div F = 1, whose
/// flux through the horizontal platens is zero:
///
/// ```text
/// V = Σ_triangles F(centroid)·A  (inner face)  +  Σ_skirts F(centroid)·A
/// ```
///
/// exact for the polyhedron of planar triangles. Where an open end of the
/// inner face is not on its platen plane (the inner-face vertices of the
/// end rings are not exactly on it, or a caller places the end rings
/// elsewhere), each boundary edge is extended vertically to the nearer
/// platen plane by a quad (the skirt). Positive for the outward-oriented
/// lattice mesh. `axis_centre_xy` = (cx, cy) (m).
///
/// This free function finds the boundary and allocates each call; for
/// repeated use prefer [`MembraneMesh::enclosed_volume`] (same result, bit
/// for bit).
pub fn enclosed_volume(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    ball_radius: f64,
    axis_centre_xy: (f64, f64),
    z_bottom_platen: f64,
    z_top_platen: f64,
) -> f64 {
    let mut inner = Vec::new();
    inner_face_vertices(positions, triangles, ball_radius, &mut inner);
    volume_from_inner_face(
        &inner,
        triangles,
        &boundary_edges(triangles),
        axis_centre_xy,
        z_bottom_platen,
        z_top_platen,
    )
}

/// The fraction of the ball-centre mesh's area that the membrane's inner
/// face has (Σ inner-face triangle areas / Σ ball-centre triangle areas)
/// for the balls at `positions`: R/(R + r_m) for the undeformed lattice
/// around a specimen of radius R. 0 for a mesh of no area.
pub fn inner_area_ratio(positions: &[DVec3], triangles: &[[u32; 3]], ball_radius: f64) -> f64 {
    let mut inner = Vec::new();
    inner_face_vertices(positions, triangles, ball_radius, &mut inner);
    let (mut a_inner, mut a_centre) = (0.0, 0.0);
    for &t in triangles {
        a_inner += doubled_area_vector(&inner, t).length();
        a_centre += doubled_area_vector(positions, t).length();
    }
    if a_centre > 0.0 {
        a_inner / a_centre
    } else {
        0.0
    }
}

/// Adds to `out` the follower load (N) of a pressure `sigma` σ (Pa,
/// compression positive) on the ball-centre mesh, scaled by `area_ratio`
/// c: triangle i of area S_i and inward unit normal n_i receives
/// c·σ·S_i·n_i, one third to each of its balls (SPEC §4.4), so ball v
/// carries −(c σ / 6) Σ (b − a) × (c − a) over its triangles. With c =
/// [`inner_area_ratio`] of the undeformed membrane the load is that of σ on
/// the membrane's inner face, which lies on the specimen surface (the
/// centre mesh overstates it by r_m/R); see [`MembraneMesh::pressure_forces`]
/// for how close that stays as the membrane bulges.
///
/// `out` (one entry per ball) is accumulated into, not cleared; the caller
/// zeroes it. Forces on the clamped end rings are included (a third of the
/// load of the triangles next to each platen): the caller decides where
/// they go.
///
/// This free function allocates each call; for the per-step load use
/// [`MembraneMesh::pressure_forces`] (same result, bit for bit).
pub fn pressure_forces(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    area_ratio: f64,
    sigma: f64,
    out: &mut [DVec3],
) {
    assert_eq!(out.len(), positions.len(), "one force per ball");
    let mut sum = vec![DVec3::ZERO; positions.len()];
    for &t in triangles {
        let d = doubled_area_vector(positions, t);
        for v in t {
            sum[v as usize] += d;
        }
    }
    let scale = load_scale(sigma, area_ratio);
    for (o, s) in out.iter_mut().zip(sum) {
        *o += s * scale;
    }
}

/// The factor from a ball's sum of doubled outward area vectors to its
/// pressure load: −c σ / 6 (a third of half of each, inward).
#[inline]
fn load_scale(sigma: f64, area_ratio: f64) -> f64 {
    -sigma * area_ratio / 6.0
}

/// The bulging profile: for each ring (bottom first), the mean height of
/// its ball centres and the mean inner radius, i.e. the mean horizontal
/// distance of its centres from the axis minus `ball_radius` (m).
///
/// `ring[i]` is the ring of ball i (< `n_rings`); rings with no ball are
/// left out. The inner radius is exact for a vertical membrane and too small
/// by r_m (1 − cos α) where the membrane leans by α.
pub fn radial_profile(
    positions: &[DVec3],
    ring: &[u32],
    n_rings: usize,
    axis_centre_xy: (f64, f64),
    ball_radius: f64,
) -> Vec<(f64, f64)> {
    let mut sums = vec![(0.0, 0.0, 0usize); n_rings];
    for (p, &k) in positions.iter().zip(ring) {
        let s = &mut sums[k as usize];
        s.0 += p.z;
        s.1 += (p.x - axis_centre_xy.0).hypot(p.y - axis_centre_xy.1);
        s.2 += 1;
    }
    sums.into_iter()
        .filter(|s| s.2 > 0)
        .map(|(z, r, n)| (z / n as f64, r / n as f64 - ball_radius))
        .collect()
}

/// The membrane mesh with its precomputed topology (ball → triangles
/// adjacency, open-end edges) and scratch buffers, for the per-step
/// pressure load and volume without allocation, in parallel and
/// deterministic (module documentation). `Default` is the empty mesh (a
/// placeholder, e.g. for a `#[serde(skip)]` field rebuilt after loading).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct MembraneMesh {
    triangles: Vec<[u32; 3]>,
    ball_radius: f64,
    /// Triangles of ball v: `adjacency[adjacency_start[v]..adjacency_start[v + 1]]`,
    /// increasing.
    adjacency_start: Vec<u32>,
    adjacency: Vec<u32>,
    boundary: Vec<[u32; 2]>,
    /// Per triangle: doubled area vector of the ball-centre triangle.
    doubled: Vec<DVec3>,
    /// Inner-face vertices of the last update.
    inner: Vec<DVec3>,
}

impl MembraneMesh {
    /// The mesh of `n_balls` balls and these triangles (outward, as
    /// [`super::Lattice::triangles`]), for balls of radius `ball_radius` (m).
    ///
    /// # Panics
    ///
    /// If a triangle refers to a ball index ≥ `n_balls`.
    pub fn new(n_balls: usize, triangles: Vec<[u32; 3]>, ball_radius: f64) -> Self {
        let mut count = vec![0u32; n_balls + 1];
        for t in &triangles {
            for &v in t {
                assert!(
                    (v as usize) < n_balls,
                    "MembraneMesh: triangle vertex {v} out of {n_balls} balls"
                );
                count[v as usize + 1] += 1;
            }
        }
        for v in 0..n_balls {
            count[v + 1] += count[v];
        }
        let adjacency_start = count;
        let mut fill = adjacency_start.clone();
        let mut adjacency = vec![0u32; 3 * triangles.len()];
        for (i, t) in triangles.iter().enumerate() {
            for &v in t {
                adjacency[fill[v as usize] as usize] = i as u32;
                fill[v as usize] += 1;
            }
        }
        let boundary = boundary_edges(&triangles);
        let n_tri = triangles.len();
        Self {
            triangles,
            ball_radius,
            adjacency_start,
            adjacency,
            boundary,
            doubled: vec![DVec3::ZERO; n_tri],
            inner: vec![DVec3::ZERO; n_balls],
        }
    }

    /// The mesh of a lattice.
    pub fn from_lattice(lattice: &super::Lattice) -> Self {
        Self::new(
            lattice.len(),
            lattice.triangles.clone(),
            lattice.ball_radius,
        )
    }

    /// The triangles (outward).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The open-end edges, directed as in their triangles.
    pub fn boundary_edges(&self) -> &[[u32; 2]] {
        &self.boundary
    }

    /// The inner-face vertices (m) computed by the last call of
    /// [`Self::update_inner_face`] or [`Self::enclosed_volume`] (the
    /// pressure load does not need it).
    pub fn inner_face(&self) -> &[DVec3] {
        &self.inner
    }

    /// Triangles of ball `v`, increasing.
    #[inline(always)]
    fn triangles_of<'a>(adjacency_start: &[u32], adjacency: &'a [u32], v: usize) -> &'a [u32] {
        &adjacency[adjacency_start[v] as usize..adjacency_start[v + 1] as usize]
    }

    /// Recomputes the doubled outward area vector of every ball-centre
    /// triangle from the current centres.
    fn update_area_vectors(&mut self, positions: &[DVec3], isa: InstructionSet) {
        let Self {
            triangles, doubled, ..
        } = self;
        if serial(triangles.len()) {
            isa.run(AreaVectors {
                positions,
                triangles,
                doubled,
            });
        } else {
            let part = part_len(triangles.len());
            doubled
                .par_chunks_mut(part)
                .zip(triangles.par_chunks(part))
                .for_each(|(doubled, triangles)| {
                    isa.run(AreaVectors {
                        positions,
                        triangles,
                        doubled,
                    })
                });
        }
    }

    /// Recomputes the inner face (and the triangle area vectors) from the
    /// current ball centres, as [`inner_face_vertices`]: the area vectors
    /// per triangle, then each ball sums those of its triangles in
    /// increasing triangle order.
    ///
    /// # Panics
    ///
    /// If `positions` does not hold one centre per ball.
    pub fn update_inner_face(&mut self, positions: &[DVec3]) {
        assert_eq!(positions.len(), self.inner.len(), "one position per ball");
        self.update_area_vectors(positions, InstructionSet::Widest);
        let Self {
            ball_radius,
            adjacency_start,
            adjacency,
            doubled,
            inner,
            ..
        } = self;
        let r = *ball_radius;
        let (adjacency_start, adjacency): (&[u32], &[u32]) = (adjacency_start, adjacency);
        let doubled: &[DVec3] = doubled;
        let per_ball = |(v, q): (usize, &mut DVec3)| {
            let mut n = DVec3::ZERO;
            for &t in Self::triangles_of(adjacency_start, adjacency, v) {
                n += doubled[t as usize];
            }
            *q = inner_vertex(positions[v], n, r);
        };
        if serial(inner.len()) {
            inner.iter_mut().enumerate().for_each(per_ball);
        } else {
            inner
                .par_iter_mut()
                .enumerate()
                .with_min_len(MIN_PARALLEL_LEN)
                .for_each(per_ball);
        }
    }

    /// Adds to `out` the follower load of a pressure `sigma` (Pa) on the
    /// ball-centre mesh scaled by `area_ratio`, as [`pressure_forces`]. No
    /// allocation, no square root: two passes (doubled area vector per
    /// triangle, then each ball sums those of its triangles in increasing
    /// triangle order), each parallel.
    ///
    /// With `area_ratio` c = [`inner_area_ratio`] of the undeformed
    /// membrane, c·(ball-centre area) is the inner face's area exactly for
    /// the undeformed cylinder; where the membrane bulges from R to R + ΔR
    /// the inner face's share of the centre mesh's area grows from
    /// R/(R + r_m) to (R + ΔR)/(R + ΔR + r_m), and the load falls short of σ
    /// on the inner face by about r_m ΔR/R² (0.2% at ΔR/R = 10%, R/r_m =
    /// 52; test
    /// `bulged_load_falls_short_of_the_inner_face_by_at_most_r_m_b_over_r_squared`),
    /// which the consolidation calibration of the pressure factor does not
    /// see (it is made on the undeformed specimen) — see `docs/physics.md`.
    ///
    /// # Panics
    ///
    /// If `positions` or `out` does not hold one entry per ball.
    pub fn pressure_forces(
        &mut self,
        positions: &[DVec3],
        area_ratio: f64,
        sigma: f64,
        out: &mut [DVec3],
    ) {
        self.pressure_forces_with(
            positions,
            area_ratio,
            sigma,
            out,
            false,
            InstructionSet::Widest,
        );
    }

    /// As [`Self::pressure_forces`], but overwrites `out` with the load,
    /// its loops compiled for `isa`.
    pub fn set_pressure_forces(
        &mut self,
        isa: InstructionSet,
        positions: &[DVec3],
        area_ratio: f64,
        sigma: f64,
        out: &mut [DVec3],
    ) {
        self.pressure_forces_with(positions, area_ratio, sigma, out, true, isa);
    }

    /// The load added onto `out`, or written over it (`overwrite`).
    fn pressure_forces_with(
        &mut self,
        positions: &[DVec3],
        area_ratio: f64,
        sigma: f64,
        out: &mut [DVec3],
        overwrite: bool,
        isa: InstructionSet,
    ) {
        assert_eq!(out.len(), self.inner.len(), "one force per ball");
        assert_eq!(positions.len(), self.inner.len(), "one position per ball");
        self.update_area_vectors(positions, isa);
        let Self {
            adjacency_start,
            adjacency,
            doubled,
            ..
        } = self;
        let scale = load_scale(sigma, area_ratio);
        let loads = |start, out| BallLoads {
            start,
            out,
            adjacency_start,
            adjacency,
            doubled,
            scale,
            overwrite,
        };
        if serial(out.len()) {
            isa.run(loads(0, out));
        } else {
            let part = part_len(out.len());
            out.par_chunks_mut(part)
                .enumerate()
                .for_each(|(k, out)| isa.run(loads(k * part, out)));
        }
    }

    /// The volume (m³) enclosed by the inner face and the platen planes, as
    /// [`enclosed_volume`], after updating the inner face.
    ///
    /// # Panics
    ///
    /// If `positions` does not hold one centre per ball.
    pub fn enclosed_volume(
        &mut self,
        positions: &[DVec3],
        axis_centre_xy: (f64, f64),
        z_bottom_platen: f64,
        z_top_platen: f64,
    ) -> f64 {
        self.update_inner_face(positions);
        volume_from_inner_face(
            &self.inner,
            &self.triangles,
            &self.boundary,
            axis_centre_xy,
            z_bottom_platen,
            z_top_platen,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::{build_lattice, Lattice};
    use super::*;
    use std::f64::consts::PI;

    const R: f64 = 0.035;
    const H: f64 = 0.14;
    const CX: f64 = 0.012;
    const CY: f64 = -0.007;
    const ZB: f64 = 0.003;
    const RATIOS: [f64; 5] = [35.0, 44.0, 52.0, 75.0, 100.0];

    fn lattice(ratio: f64) -> Lattice {
        build_lattice(R, H, R / ratio, DVec3::new(CX, CY, ZB))
    }

    /// The load's area ratio c of the undeformed lattice.
    fn area_ratio(l: &Lattice) -> f64 {
        inner_area_ratio(&l.positions, &l.triangles, l.ball_radius)
    }

    fn radius_xy(p: DVec3) -> f64 {
        (p.x - CX).hypot(p.y - CY)
    }

    /// Moves every ball radially so that its centre is at radius
    /// `centre_radius(z)`.
    fn reshape(l: &Lattice, centre_radius: impl Fn(f64) -> f64) -> Vec<DVec3> {
        l.positions
            .iter()
            .map(|&p| {
                let r = radius_xy(p);
                let s = centre_radius(p.z) / r;
                DVec3::new(CX + (p.x - CX) * s, CY + (p.y - CY) * s, p.z)
            })
            .collect()
    }

    #[test]
    fn inner_face_lies_on_the_specimen_surface() {
        for ratio in RATIOS {
            let l = lattice(ratio);
            let mut inner = Vec::new();
            inner_face_vertices(&l.positions, &l.triangles, l.ball_radius, &mut inner);
            for (i, q) in inner.iter().enumerate() {
                let r = radius_xy(*q);
                // End-ring normals lean slightly (their triangles are on one
                // side only): r_m (1 − cos α) with α ~ r_m/R.
                let tol = if l.is_clamped(i as u32) {
                    1e-3 * R
                } else {
                    1e-12
                };
                assert!((r - R).abs() < tol, "ball {i}: {r} vs {R}");
            }
        }
    }

    #[test]
    fn undeformed_volume_matches_the_cylinder() {
        for ratio in RATIOS {
            let l = lattice(ratio);
            let v = enclosed_volume(
                &l.positions,
                &l.triangles,
                l.ball_radius,
                (CX, CY),
                ZB,
                ZB + H,
            );
            let exact = PI * R * R * H;
            assert!(
                (v / exact - 1.0).abs() < 5e-3,
                "R/r_m = {ratio}: {v} vs {exact}"
            );
        }
    }

    #[test]
    fn skirts_close_the_volume_down_to_the_platens() {
        // Platens further out than the end rings: vertical skirts at
        // radius ≈ R add π R² × the extra height.
        let l = lattice(40.0);
        let base = enclosed_volume(
            &l.positions,
            &l.triangles,
            l.ball_radius,
            (CX, CY),
            ZB,
            ZB + H,
        );
        let (below, above) = (2e-3, 3e-3);
        let v = enclosed_volume(
            &l.positions,
            &l.triangles,
            l.ball_radius,
            (CX, CY),
            ZB - below,
            ZB + H + above,
        );
        let extra = v - base;
        let polygon = base / H; // the cross-section of the polyhedral tube
        assert!((extra / (polygon * (below + above)) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn radially_scaled_membrane_gives_the_scaled_cylinder() {
        for ratio in [35.0, 60.0, 100.0] {
            let l = lattice(ratio);
            for scale in [0.9, 1.1, 1.25] {
                let p = reshape(&l, |_| scale * R + l.ball_radius);
                let v = enclosed_volume(&p, &l.triangles, l.ball_radius, (CX, CY), ZB, ZB + H);
                let exact = PI * (scale * R).powi(2) * H;
                assert!(
                    (v / exact - 1.0).abs() < 5e-3,
                    "{ratio} {scale}: {v} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn bulged_membrane_gives_the_barrel_volume() {
        // Inner radius R + b sin(π ζ/H): V = π H (R² + 4 R b/π + b²/2).
        let b = 0.1 * R;
        for ratio in [35.0, 52.0, 100.0] {
            let l = lattice(ratio);
            let p = reshape(&l, |z| R + l.ball_radius + b * (PI * (z - ZB) / H).sin());
            let mut mesh = MembraneMesh::from_lattice(&l);
            let v = mesh.enclosed_volume(&p, (CX, CY), ZB, ZB + H);
            let exact = PI * H * (R * R + 4.0 * R * b / PI + b * b / 2.0);
            assert!((v / exact - 1.0).abs() < 5e-3, "{ratio}: {v} vs {exact}");
        }
    }

    #[test]
    fn pressure_on_the_closed_cylinder_sums_to_zero() {
        let sigma = 150e3;
        for ratio in RATIOS {
            let l = lattice(ratio);
            let mut f = vec![DVec3::ZERO; l.len()];
            pressure_forces(&l.positions, &l.triangles, area_ratio(&l), sigma, &mut f);
            let net: DVec3 = f.iter().sum();
            let scale = sigma * 2.0 * PI * R * H;
            assert!(net.length() < 1e-10 * scale, "{ratio}: {net}");
        }
    }

    #[test]
    fn pressure_on_half_the_cylinder_is_sigma_times_the_projected_area() {
        // The y > cy half carries σ·2R·H along −y. Tolerance 1%: the inner
        // face is a polygon inscribed in the circle (deficit ~ (π/n)²), and
        // the triangles that straddle the plane y = cy give their thirds to
        // one side or the other (their y-loads are small, O(1/n)).
        let sigma = 150e3;
        for ratio in RATIOS {
            let l = lattice(ratio);
            let mut f = vec![DVec3::ZERO; l.len()];
            pressure_forces(&l.positions, &l.triangles, area_ratio(&l), sigma, &mut f);
            let fy: f64 = l
                .positions
                .iter()
                .zip(&f)
                .filter(|(p, _)| p.y > CY)
                .map(|(_, f)| f.y)
                .sum();
            let exact = -sigma * 2.0 * R * H;
            assert!((fy / exact - 1.0).abs() < 1e-2, "{ratio}: {fy} vs {exact}");
        }
    }

    #[test]
    fn pressure_magnitudes_sum_to_sigma_times_the_specimen_surface() {
        // Σ|F_ball| = c σ × (centre-mesh area) = σ × (inner-face area)
        // ≈ σ·2πRH (not σ·2π(R + r_m)H).
        let sigma = 150e3;
        for ratio in RATIOS {
            let l = lattice(ratio);
            let mut f = vec![DVec3::ZERO; l.len()];
            pressure_forces(&l.positions, &l.triangles, area_ratio(&l), sigma, &mut f);
            let total: f64 = f.iter().map(|f| f.length()).sum();
            let exact = sigma * 2.0 * PI * R * H;
            assert!(
                (total / exact - 1.0).abs() < 2e-3,
                "{ratio}: {total} vs {exact}"
            );
            // Every force points inward.
            for (p, f) in l.positions.iter().zip(&f) {
                let outward = DVec3::new(p.x - CX, p.y - CY, 0.0).normalize();
                assert!(f.normalize().dot(outward) < -0.99);
            }
        }
    }

    #[test]
    fn pressure_follows_the_bulge() {
        // A barrel: the lower half flares outward, so its inward normals lean
        // up. By the divergence theorem Σ σ S n over it is σ × the annulus
        // between the bulge (mid-height) and the end circle, along +z.
        let b = 0.1 * R;
        let sigma = 100e3;
        let l = lattice(50.0);
        let p = reshape(&l, |z| R + l.ball_radius + b * (PI * (z - ZB) / H).sin());
        let mut f = vec![DVec3::ZERO; l.len()];
        pressure_forces(&p, &l.triangles, area_ratio(&l), sigma, &mut f);
        let fz_lower: f64 = p
            .iter()
            .zip(&f)
            .filter(|(p, _)| p.z < ZB + 0.5 * H)
            .map(|(_, f)| f.z)
            .sum();
        let annulus = PI * ((R + b).powi(2) - R * R);
        let expected = sigma * annulus;
        assert!(
            (fz_lower / expected - 1.0).abs() < 2e-2,
            "{fz_lower} vs {expected}"
        );
    }

    #[test]
    fn area_ratio_of_the_undeformed_lattice_is_r_over_r_plus_r_m() {
        // Inner face and ball-centre mesh are similar polygons at R and
        // R + r_m, but for the end rings' leaning normals.
        for ratio_r in RATIOS {
            let l = lattice(ratio_r);
            let c = area_ratio(&l);
            let exact = R / (R + l.ball_radius);
            assert!(
                (c - exact).abs() < 1e-4 * exact,
                "{ratio_r}: {c} vs {exact}"
            );
        }
    }

    #[test]
    fn bulged_load_falls_short_of_the_inner_face_by_at_most_r_m_b_over_r_squared() {
        // The load is c·σ on the ball-centre mesh with c of the undeformed
        // membrane; where the membrane bulges by b the inner face's share of
        // the centre mesh's area grows, so the load falls short of σ on the
        // inner face by about r_m b / R² (documented bound), never more.
        let sigma = 150e3;
        for ratio_r in [35.0, 52.0, 100.0] {
            let l = lattice(ratio_r);
            for b in [0.05 * R, 0.1 * R, 0.2 * R] {
                let p = reshape(&l, |z| R + l.ball_radius + b * (PI * (z - ZB) / H).sin());
                let mut f = vec![DVec3::ZERO; l.len()];
                pressure_forces(&p, &l.triangles, area_ratio(&l), sigma, &mut f);
                let load: f64 = f.iter().map(|f| f.length()).sum();
                let mut inner = Vec::new();
                inner_face_vertices(&p, &l.triangles, l.ball_radius, &mut inner);
                let inner_area: f64 = l
                    .triangles
                    .iter()
                    .map(|&t| 0.5 * doubled_area_vector(&inner, t).length())
                    .sum();
                let shortfall = 1.0 - load / (sigma * inner_area);
                let bound = l.ball_radius * b / (R * R);
                assert!(
                    shortfall > 0.0 && shortfall < bound,
                    "R/r_m = {ratio_r}, b = {b}: short by {shortfall:.2e}, bound {bound:.2e}"
                );
            }
        }
    }

    #[test]
    fn mesh_struct_matches_the_free_functions_bit_for_bit_on_any_thread_count() {
        let l = lattice(60.0);
        let b = 0.05 * R;
        let p = reshape(&l, |z| R + l.ball_radius + b * (PI * (z - ZB) / H).sin());
        let sigma = 123.4e3;
        let mut reference = vec![DVec3::ZERO; l.len()];
        pressure_forces(&p, &l.triangles, area_ratio(&l), sigma, &mut reference);
        let v_ref = enclosed_volume(&p, &l.triangles, l.ball_radius, (CX, CY), ZB, ZB + H);
        let mut inner_ref = Vec::new();
        inner_face_vertices(&p, &l.triangles, l.ball_radius, &mut inner_ref);
        for threads in [1, 2, 5] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut mesh = MembraneMesh::from_lattice(&l);
                let mut f = vec![DVec3::ZERO; l.len()];
                mesh.pressure_forces(&p, area_ratio(&l), sigma, &mut f);
                assert!(f == reference, "{threads} threads");
                let v = mesh.enclosed_volume(&p, (CX, CY), ZB, ZB + H);
                assert_eq!(v.to_bits(), v_ref.to_bits());
                assert!(mesh.inner_face() == inner_ref.as_slice());
            });
        }
    }

    #[test]
    fn pressure_accumulates_into_out() {
        let l = lattice(35.0);
        let mut mesh = MembraneMesh::from_lattice(&l);
        let mut once = vec![DVec3::ZERO; l.len()];
        mesh.pressure_forces(&l.positions, area_ratio(&l), 1e5, &mut once);
        let mut twice = vec![DVec3::ZERO; l.len()];
        mesh.pressure_forces(&l.positions, area_ratio(&l), 1e5, &mut twice);
        mesh.pressure_forces(&l.positions, area_ratio(&l), 1e5, &mut twice);
        for (a, b) in once.iter().zip(&twice) {
            assert!((2.0 * *a - *b).length() <= 1e-12 * a.length());
        }
    }

    #[test]
    fn boundary_is_the_two_end_rings() {
        let l = lattice(35.0);
        let mesh = MembraneMesh::from_lattice(&l);
        assert_eq!(mesh.boundary_edges().len(), 2 * l.n_per_ring);
        for &[a, b] in mesh.boundary_edges() {
            assert!(l.is_clamped(a) && l.is_clamped(b));
            assert_eq!(l.ring[a as usize], l.ring[b as usize]);
        }
    }

    #[test]
    fn radial_profile_of_the_barrel() {
        let b = 0.1 * R;
        let l = lattice(52.0);
        let p = reshape(&l, |z| R + l.ball_radius + b * (PI * (z - ZB) / H).sin());
        let profile = radial_profile(&p, &l.ring, l.n_rings(), (CX, CY), l.ball_radius);
        assert_eq!(profile.len(), l.n_rings());
        for (k, &(z, r)) in profile.iter().enumerate() {
            assert!((z - l.positions[l.rings[k].start as usize].z).abs() < 1e-12);
            let exact = R + b * (PI * (z - ZB) / H).sin();
            assert!((r - exact).abs() < 1e-12, "ring {k}: {r} vs {exact}");
        }
    }

    #[test]
    fn degenerate_triangles_give_no_nan() {
        let p = vec![DVec3::ZERO; 3];
        let tri = vec![[0, 1, 2]];
        let mut f = vec![DVec3::ZERO; 3];
        pressure_forces(&p, &tri, 0.97, 1e5, &mut f);
        assert!(f.iter().all(|f| *f == DVec3::ZERO));
        assert_eq!(enclosed_volume(&p, &tri, 1e-3, (0.0, 0.0), -1.0, 1.0), 0.0);
    }
}
