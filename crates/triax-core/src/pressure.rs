//! Follower pressure on a membrane (SPEC §4.4), applied every step as the
//! "membrane pressure" stage of [`crate::world::World::step`].
//!
//! The load is that of [`crate::membrane::MembraneMesh::pressure_forces`]:
//! triangle i of the ball-centre mesh, with inward unit normal n_i and
//! current area S_i, gives c·σ·S_i·n_i (N), one third to each of its balls,
//! where c ([`FollowerPressure::area_ratio`]) is the inner face's share of
//! the mesh's area on the undeformed membrane, so that the specimen feels σ
//! and not σ·(1 + r_m/R). σ is compression positive: σ > 0 pushes the
//! membrane inward (confinement), σ < 0 outward (inflation).
//!
//! Determinism: the mesh computes one value per triangle, then sums per ball
//! in increasing triangle order, so the load is bit-identical whatever the
//! number of threads of the pool it runs in.

use crate::isa::InstructionSet;
use crate::membrane::MembraneMesh;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A pressure σ (Pa) on the membrane's triangle mesh of ball centres.
///
/// Only the topology, r_m, c and σ are serialised; the mesh (adjacency,
/// scratch buffers) is rebuilt on the first [`Self::apply`] or [`Self::volume`]
/// after loading. No allocation per step once built. The topology is fixed:
/// to change `balls` or `triangles`, make a new load with [`Self::new`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FollowerPressure {
    /// Ball storage indices of the mesh vertices (vertex k is ball `balls[k]`).
    pub balls: Vec<u32>,
    /// Triangles over vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Ball radius r_m (m): the inner face lies this far inside the centre
    /// mesh (the volume's surface).
    pub ball_radius: f64,
    /// c: the load is c·σ on the ball-centre mesh, c the inner face's share
    /// of its area on the undeformed membrane
    /// ([`crate::membrane::inner_area_ratio`]), so that the specimen feels σ.
    pub area_ratio: f64,
    /// Pressure σ (Pa), positive pushing inward.
    pub sigma: f64,
    /// Topology and scratch; empty until first use (and after loading).
    #[serde(skip)]
    mesh: MembraneMesh,
    /// Vertex positions, gathered when `balls` is not one contiguous range.
    #[serde(skip)]
    gathered: Vec<DVec3>,
    /// Per-vertex load of the current step (N).
    #[serde(skip)]
    forces: Vec<DVec3>,
    /// Ball radius the mesh was built for (NaN: not built).
    #[serde(skip, default = "not_built")]
    mesh_radius: f64,
}

fn not_built() -> f64 {
    f64::NAN
}

impl FollowerPressure {
    /// A pressure `sigma` σ (Pa, compression positive) on the mesh of the
    /// balls `balls` (storage indices) and `triangles` (over vertex indices
    /// into `balls`, outward as [`crate::membrane::Lattice::triangles`]),
    /// for balls of radius `ball_radius` r_m (m), with the area ratio c
    /// ([`Self::area_ratio`]).
    ///
    /// # Panics
    ///
    /// If a triangle refers to a vertex ≥ `balls.len()`.
    pub fn new(
        balls: Vec<u32>,
        triangles: Vec<[u32; 3]>,
        ball_radius: f64,
        area_ratio: f64,
        sigma: f64,
    ) -> Self {
        let mut load = FollowerPressure {
            balls,
            triangles,
            ball_radius,
            area_ratio,
            sigma,
            mesh: MembraneMesh::default(),
            gathered: Vec::new(),
            forces: Vec::new(),
            mesh_radius: f64::NAN,
        };
        load.ensure_mesh();
        load
    }

    /// The load on an installed membrane: the lattice `lattice`, undeformed,
    /// stored as the balls `first..first + lattice.len()`, with the area
    /// ratio of its undeformed mesh ([`crate::membrane::inner_area_ratio`]).
    pub fn on_lattice(first: u32, lattice: &crate::membrane::Lattice, sigma: f64) -> Self {
        Self::new(
            (first..first + lattice.len() as u32).collect(),
            lattice.triangles.clone(),
            lattice.ball_radius,
            crate::membrane::inner_area_ratio(
                &lattice.positions,
                &lattice.triangles,
                lattice.ball_radius,
            ),
            sigma,
        )
    }

    /// Builds the mesh if it is missing (after deserialisation) or visibly
    /// stale (sizes or `ball_radius` changed by hand).
    fn ensure_mesh(&mut self) {
        let n = self.balls.len();
        let stale = self.mesh.inner_face().len() != n
            || self.mesh.triangles().len() != self.triangles.len()
            || self.mesh_radius != self.ball_radius;
        if stale {
            self.mesh = MembraneMesh::new(n, self.triangles.clone(), self.ball_radius);
            self.forces = vec![DVec3::ZERO; n];
            self.mesh_radius = self.ball_radius;
        }
    }

    /// The first storage index when the balls are the contiguous range
    /// `first..first + n` (the installed membrane), so that their positions
    /// can be used in place.
    fn contiguous_start(&self) -> Option<usize> {
        let first = *self.balls.first()? as usize;
        let last = *self.balls.last()? as usize;
        (last >= first
            && last - first + 1 == self.balls.len()
            && self.balls.windows(2).all(|w| w[1] == w[0] + 1))
        .then_some(first)
    }

    /// The current vertex positions, in place when possible.
    fn vertices<'a>(
        balls: &[u32],
        contiguous: Option<usize>,
        pos: &'a [DVec3],
        gathered: &'a mut Vec<DVec3>,
    ) -> &'a [DVec3] {
        match contiguous {
            Some(first) => &pos[first..first + balls.len()],
            None => {
                gathered.clear();
                gathered.extend(balls.iter().map(|&b| pos[b as usize]));
                gathered
            }
        }
    }

    /// Overwrites the external force (N) of the mesh balls with the pressure
    /// load computed from the current positions `pos` (m, all particles).
    /// The clamped end rings receive their share too (it is recorded but not
    /// integrated, their translations being fixed).
    ///
    /// # Panics
    ///
    /// If a ball index is out of `pos` or `ext_force`.
    pub fn apply(&mut self, pos: &[DVec3], ext_force: &mut [DVec3]) {
        self.apply_in(InstructionSet::Widest, pos, ext_force);
    }

    /// As [`Self::apply`], the mesh's loops compiled for `isa`.
    pub(crate) fn apply_in(&mut self, isa: InstructionSet, pos: &[DVec3], ext_force: &mut [DVec3]) {
        self.ensure_mesh();
        let n = self.balls.len();
        match self.contiguous_start() {
            // The installed membrane: positions read and loads written in place.
            Some(first) => self.mesh.set_pressure_forces(
                isa,
                &pos[first..first + n],
                self.area_ratio,
                self.sigma,
                &mut ext_force[first..first + n],
            ),
            None => {
                let vertices = Self::vertices(&self.balls, None, pos, &mut self.gathered);
                self.mesh.set_pressure_forces(
                    isa,
                    vertices,
                    self.area_ratio,
                    self.sigma,
                    &mut self.forces,
                );
                for (k, &b) in self.balls.iter().enumerate() {
                    ext_force[b as usize] = self.forces[k];
                }
            }
        }
    }

    /// The volume (m³) enclosed by the membrane's inner face and the platen
    /// planes z = `z_bottom` and z = `z_top` (m), for the specimen axis
    /// through `axis_xy` = (cx, cy) (m): SPEC §4.5, see
    /// [`crate::membrane::enclosed_volume`] (divergence theorem, exact for
    /// the polyhedral inner face).
    pub fn volume(&mut self, pos: &[DVec3], axis_xy: (f64, f64), z_bottom: f64, z_top: f64) -> f64 {
        self.ensure_mesh();
        let contiguous = self.contiguous_start();
        let vertices = Self::vertices(&self.balls, contiguous, pos, &mut self.gathered);
        self.mesh
            .enclosed_volume(vertices, axis_xy, z_bottom, z_top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::membrane::{build_lattice, enclosed_volume, inner_area_ratio, pressure_forces};

    #[test]
    fn matches_the_free_functions_in_place_and_gathered() {
        let l = build_lattice(0.035, 0.07, 0.001, DVec3::new(0.001, 0.002, -0.01));
        let n = l.len();
        // Membrane at the end of a particle list of 5 others, then shuffled.
        let mut pos = vec![DVec3::splat(9.0); 5];
        pos.extend(l.positions.iter().map(|p| *p * 1.01));
        let sigma = 1.5e5;
        let c = inner_area_ratio(&l.positions, &l.triangles, l.ball_radius);
        let mut expected = vec![DVec3::ZERO; n];
        pressure_forces(&pos[5..], &l.triangles, c, sigma, &mut expected);
        let v_expected = enclosed_volume(
            &pos[5..],
            &l.triangles,
            l.ball_radius,
            (0.001, 0.002),
            -0.01,
            0.06,
        );

        let balls: Vec<u32> = (5..5 + n as u32).collect();
        let mut load = FollowerPressure::new(balls, l.triangles.clone(), l.ball_radius, c, sigma);
        let mut ext = vec![DVec3::ONE; pos.len()];
        load.apply(&pos, &mut ext);
        assert!(ext[..5].iter().all(|f| *f == DVec3::ONE));
        assert!(ext[5..] == expected[..]);
        let v = load.volume(&pos, (0.001, 0.002), -0.01, 0.06);
        assert_eq!(v.to_bits(), v_expected.to_bits());

        // The same membrane stored in reverse order, interleaved.
        let mut pos2 = vec![DVec3::ZERO; 2 * n];
        let balls2: Vec<u32> = (0..n as u32).map(|k| 2 * (n as u32 - 1 - k) + 1).collect();
        for (k, &b) in balls2.iter().enumerate() {
            pos2[b as usize] = pos[5 + k];
        }
        let mut load2 =
            FollowerPressure::new(balls2.clone(), l.triangles.clone(), l.ball_radius, c, sigma);
        let mut ext2 = vec![DVec3::ZERO; 2 * n];
        load2.apply(&pos2, &mut ext2);
        for (k, &b) in balls2.iter().enumerate() {
            assert_eq!(ext2[b as usize], expected[k]);
        }
        assert_eq!(
            load2.volume(&pos2, (0.001, 0.002), -0.01, 0.06).to_bits(),
            v_expected.to_bits()
        );
    }

    #[test]
    fn serde_round_trip_rebuilds_the_mesh() {
        let l = build_lattice(0.02, 0.03, 0.0005, DVec3::ZERO);
        let balls: Vec<u32> = (0..l.len() as u32).collect();
        let mut load = FollowerPressure::new(balls, l.triangles.clone(), l.ball_radius, 0.97, -2e4);
        let json = serde_json::to_string(&load).unwrap();
        let mut back: FollowerPressure = serde_json::from_str(&json).unwrap();
        let mut a = vec![DVec3::ZERO; l.len()];
        let mut b = vec![DVec3::ZERO; l.len()];
        load.apply(&l.positions, &mut a);
        back.apply(&l.positions, &mut b);
        assert!(a == b);
        // σ < 0 pushes outward.
        assert!(a
            .iter()
            .zip(&l.positions)
            .all(|(f, p)| f.dot(p.with_z(0.0)) > 0.0));
    }

    #[test]
    fn bit_identical_on_any_thread_count() {
        let l = build_lattice(0.035, 0.14, 0.35e-3, DVec3::ZERO);
        let pos: Vec<DVec3> = l
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| *p * (1.0 + 1e-3 * ((i % 7) as f64)))
            .collect();
        let balls: Vec<u32> = (0..l.len() as u32).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut load = FollowerPressure::new(
                    balls.clone(),
                    l.triangles.clone(),
                    l.ball_radius,
                    0.99,
                    1e5,
                );
                let mut f = vec![DVec3::ZERO; pos.len()];
                load.apply(&pos, &mut f);
                (f, load.volume(&pos, (0.0, 0.0), 0.0, 0.14).to_bits())
            })
        };
        let one = run(1);
        for threads in [2, 4] {
            assert!(run(threads) == one, "{threads} threads");
        }
    }
}
