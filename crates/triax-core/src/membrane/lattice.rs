//! The membrane lattice: rings of balls on the cylinder, its bonds and its
//! triangle mesh (SPEC §4.1).
//!
//! Geometry, with R the specimen radius, H its height, r_m the ball radius,
//! the specimen axis the line x = cx, y = cy:
//!
//! - ball centres lie on the cylinder of radius R_c = R + r_m, so that the
//!   inner face of the membrane (R_c − r_m) lies on the specimen surface;
//! - ring k (k = 0..=m) has its centres at z_k = z_bottom + k·s. The end rings
//!   sit **on the platen planes** (z_0 = z_bottom, z_m = z_top) so that the
//!   membrane, and the pressure it carries, covers the full height H; the
//!   ideal spacing √3·r_m is stretched or shrunk to s = H/m with
//!   m = round(H / (√3 r_m)) gaps, a change of at most 1/(2m);
//! - each ring holds n balls at angles θ_j = (j + o_k/2)·2π/n, with the offset
//!   o_k = k mod 2 (alternate rings shifted by half a ball). n is the integer
//!   that makes the chord between neighbours, 2 R_c sin(π/n), closest to the
//!   contact distance 2 r_m (n ≈ π R_c / r_m).
//!
//! The end rings (0 and m) are the clamped ones: they move with their platen.
//! Because their centres lie on the platen planes, half of each end ball is
//! "inside" the platen: the engine must not make clamped balls interact with
//! the platens (they move with them anyway).

use glam::DVec3;
use std::f64::consts::PI;
use std::ops::Range;

/// The membrane's balls, bonds and triangle mesh, in their installed state.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lattice {
    /// Ball centres (m), ring by ring, ring 0 (bottom) first; ball j of ring k
    /// has index k·n_per_ring + j.
    pub positions: Vec<DVec3>,
    /// Ring index of each ball (0 = bottom).
    pub ring: Vec<u32>,
    /// Index range of the balls of each ring, bottom ring first.
    pub rings: Vec<Range<u32>>,
    /// Number of balls in each ring, n.
    pub n_per_ring: usize,
    /// Triangles of the ball-centre mesh, counter-clockwise seen from outside
    /// (so (b − a) × (c − a) points **outward**, away from the axis); two
    /// triangles per ball of every ring but the top one.
    pub triangles: Vec<[u32; 3]>,
    /// Lattice neighbours, each pair once as `[low, high]`, the list sorted:
    /// the two in-ring neighbours and the two neighbours in the ring above.
    /// An interior ball has 6 bonds, an end-ring ball 4.
    pub bonds: Vec<[u32; 2]>,
    /// Centre-to-centre distance between rings, s = H/m (m).
    pub ring_spacing: f64,
    /// Ball radius r_m (m).
    pub ball_radius: f64,
    /// Radius of the cylinder of ball centres, R_c = R + r_m (m).
    pub centre_radius: f64,
}

impl Lattice {
    /// Number of balls.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether the lattice has no balls (never true for a built lattice).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Number of rings, m + 1.
    pub fn n_rings(&self) -> usize {
        self.rings.len()
    }

    /// Indices of the balls of the bottom ring (clamped to the bottom platen).
    pub fn bottom_ring(&self) -> Range<u32> {
        self.rings[0].clone()
    }

    /// Indices of the balls of the top ring (clamped to the top platen).
    pub fn top_ring(&self) -> Range<u32> {
        self.rings[self.rings.len() - 1].clone()
    }

    /// Whether ball `i` belongs to an end ring (clamped to a platen).
    pub fn is_clamped(&self, i: u32) -> bool {
        let r = self.ring[i as usize] as usize;
        r == 0 || r + 1 == self.rings.len()
    }
}

/// The number of balls that closes a ring of centre radius `centre_radius`
/// with the smallest change of the neighbour distance (the chord
/// 2 R_c sin(π/n)) from the contact distance 2 r_m. At least 3.
pub fn balls_per_ring(centre_radius: f64, ball_radius: f64) -> usize {
    let ideal = PI / (ball_radius / centre_radius).min(1.0).asin();
    let chord_change = |n: usize| (centre_radius * (PI / n as f64).sin() - ball_radius).abs();
    let lo = (ideal.floor() as usize).max(3);
    let hi = (ideal.ceil() as usize).max(3);
    if chord_change(lo) <= chord_change(hi) {
        lo
    } else {
        hi
    }
}

/// The size of the lattice [`build_lattice`] makes, without building it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LatticeShape {
    /// Balls per ring.
    pub n_per_ring: usize,
    /// Rings, bottom to top (the ring spacing is the nearest to √3·r_m that
    /// divides the height).
    pub n_rings: usize,
}

impl LatticeShape {
    /// Number of balls.
    pub fn len(&self) -> usize {
        self.n_per_ring * self.n_rings
    }

    /// True when the lattice has no ball (never, for a valid specimen).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The shape of the lattice of [`build_lattice`] for the same R, H and r_m
/// (m): what `triax check` and a study's ordering need, at no cost.
pub fn lattice_shape(specimen_radius: f64, height: f64, ball_radius: f64) -> LatticeShape {
    let gaps = ((height / (3f64.sqrt() * ball_radius)).round() as usize).max(1);
    LatticeShape {
        n_per_ring: balls_per_ring(specimen_radius + ball_radius, ball_radius),
        n_rings: gaps + 1,
    }
}

/// Builds the membrane lattice around a cylindrical specimen.
///
/// - `specimen_radius`: R (m), the radius of the specimen surface, where the
///   membrane's inner face lies;
/// - `height`: H (m), the distance between the platens;
/// - `ball_radius`: r_m (m);
/// - `centre`: (cx, cy, z_bottom), the axis and the bottom platen plane.
///
/// See the module documentation for the layout; the end rings' centres lie on
/// the platen planes z_bottom and z_bottom + H.
///
/// # Panics
///
/// If R, H or r_m is not positive and finite (the config is validated before,
/// see [`super::choose_ball_radius`]).
pub fn build_lattice(
    specimen_radius: f64,
    height: f64,
    ball_radius: f64,
    centre: DVec3,
) -> Lattice {
    for (name, v) in [
        ("specimen radius", specimen_radius),
        ("height", height),
        ("ball radius", ball_radius),
    ] {
        assert!(
            v.is_finite() && v > 0.0,
            "build_lattice: {name} must be positive and finite, got {v}"
        );
    }
    let centre_radius = specimen_radius + ball_radius;
    let LatticeShape {
        n_per_ring: n,
        n_rings,
    } = lattice_shape(specimen_radius, height, ball_radius);
    let gaps = n_rings - 1;
    let ring_spacing = height / gaps as f64;
    let dtheta = 2.0 * PI / n as f64;

    let total = n * n_rings;
    assert!(
        total <= u32::MAX as usize,
        "build_lattice: {total} balls do not fit u32 indices"
    );
    let mut positions = Vec::with_capacity(total);
    let mut ring = Vec::with_capacity(total);
    let mut rings = Vec::with_capacity(n_rings);
    for k in 0..n_rings {
        let z = if k == gaps {
            centre.z + height // exactly on the top platen plane
        } else {
            centre.z + k as f64 * ring_spacing
        };
        let offset = 0.5 * (k % 2) as f64;
        let first = positions.len() as u32;
        for j in 0..n {
            let theta = (j as f64 + offset) * dtheta;
            positions.push(DVec3::new(
                centre.x + centre_radius * theta.cos(),
                centre.y + centre_radius * theta.sin(),
                z,
            ));
            ring.push(k as u32);
        }
        rings.push(first..positions.len() as u32);
    }

    let id = |k: usize, j: usize| (k * n + j % n) as u32;
    // Ball j of ring k lies between balls a and a+1 of ring k+1, with
    // a = j − 1 for an unshifted ring k and a = j for a shifted one.
    let above_left = |k: usize, j: usize| j + n + (k % 2) - 1;

    let mut triangles = Vec::with_capacity(2 * n * gaps);
    let mut bonds = Vec::with_capacity(3 * n * n_rings);
    for k in 0..n_rings {
        for j in 0..n {
            let me = id(k, j);
            bonds.push(sorted(me, id(k, j + 1)));
            if k < gaps {
                let a = above_left(k, j);
                bonds.push(sorted(me, id(k + 1, a)));
                bonds.push(sorted(me, id(k + 1, a + 1)));
                // "up" triangle on the in-ring edge (j, j+1), apex above both;
                // "down" triangle with apex j under the edge (a, a+1).
                triangles.push([me, id(k, j + 1), id(k + 1, a + 1)]);
                triangles.push([me, id(k + 1, a + 1), id(k + 1, a)]);
            }
        }
    }
    bonds.sort_unstable();
    bonds.dedup(); // only matters for n = 3, where in-ring pairs repeat

    Lattice {
        positions,
        ring,
        rings,
        n_per_ring: n,
        triangles,
        bonds,
        ring_spacing,
        ball_radius,
        centre_radius,
    }
}

fn sorted(a: u32, b: u32) -> [u32; 2] {
    if a < b {
        [a, b]
    } else {
        [b, a]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.035;
    const H: f64 = 0.14;

    fn lattice(ratio: f64) -> Lattice {
        build_lattice(R, H, R / ratio, DVec3::new(0.01, -0.02, 0.005))
    }

    #[test]
    fn counts_and_end_rings_on_the_platens() {
        for ratio in [35.0, 52.0, 100.0] {
            let l = lattice(ratio);
            let n = l.n_per_ring;
            assert_eq!(l.len(), n * l.n_rings());
            let shape = lattice_shape(R, H, R / ratio);
            assert_eq!((shape.n_per_ring, shape.n_rings), (n, l.n_rings()));
            assert_eq!(shape.len(), l.len());
            assert_eq!(l.triangles.len(), 2 * n * (l.n_rings() - 1));
            assert_eq!(l.bonds.len(), n * l.n_rings() + 2 * n * (l.n_rings() - 1));
            for i in l.bottom_ring() {
                assert_eq!(l.positions[i as usize].z, 0.005);
                assert!(l.is_clamped(i));
            }
            for i in l.top_ring() {
                assert_eq!(l.positions[i as usize].z, 0.005 + H);
                assert!(l.is_clamped(i));
            }
            assert!(!l.is_clamped(l.rings[1].start));
            let ideal = 3f64.sqrt() * l.ball_radius;
            assert!((l.ring_spacing / ideal - 1.0).abs() <= 0.5 / (l.n_rings() - 1) as f64);
            for (i, p) in l.positions.iter().enumerate() {
                let rc = ((p.x - 0.01).powi(2) + (p.y + 0.02).powi(2)).sqrt();
                assert!((rc - (R + l.ball_radius)).abs() < 1e-12);
                assert!(l.rings[l.ring[i] as usize].contains(&(i as u32)));
            }
        }
    }

    #[test]
    fn ring_closure_is_the_best_integer() {
        for ratio in [35.0, 41.3, 52.0, 77.7, 100.0] {
            let l = lattice(ratio);
            let change = |n: f64| (l.centre_radius * (PI / n).sin() / l.ball_radius - 1.0).abs();
            let n = l.n_per_ring as f64;
            assert!(change(n) <= change(n - 1.0) && change(n) <= change(n + 1.0));
            assert!(change(n) < 0.5 / n * PI); // less than half a ball per ring
        }
    }

    #[test]
    fn every_interior_ball_has_six_neighbours_end_balls_four() {
        let l = lattice(40.0);
        let mut degree = vec![0usize; l.len()];
        for w in l.bonds.windows(2) {
            assert!(w[0] < w[1], "bonds sorted and unique");
        }
        for &[a, b] in &l.bonds {
            assert!(a < b);
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        }
        for i in 0..l.len() {
            let expected = if l.is_clamped(i as u32) { 4 } else { 6 };
            assert_eq!(degree[i], expected, "ball {i}");
        }
    }

    #[test]
    fn bonds_are_about_one_ball_diameter_long() {
        for ratio in [35.0, 52.0, 100.0] {
            let l = lattice(ratio);
            let d = 2.0 * l.ball_radius;
            let closure =
                (l.centre_radius * (PI / l.n_per_ring as f64).sin() / l.ball_radius - 1.0).abs();
            let stretch = (l.ring_spacing / (3f64.sqrt() * l.ball_radius) - 1.0).abs();
            // A diagonal bond mixes a quarter of the closure change and three
            // quarters of the spacing change, to first order.
            let tol = closure.max(stretch) + 1e-3;
            for &[a, b] in &l.bonds {
                let len = l.positions[a as usize].distance(l.positions[b as usize]);
                assert!((len / d - 1.0).abs() <= tol, "bond {a}-{b}: {len} vs {d}");
            }
        }
    }

    #[test]
    fn triangles_point_outward_and_their_edges_are_bonds() {
        let l = lattice(35.0);
        let axis = DVec3::new(0.01, -0.02, 0.0);
        for t in &l.triangles {
            let [a, b, c] = t.map(|i| l.positions[i as usize]);
            let normal = (b - a).cross(c - a);
            let centroid = (a + b + c) / 3.0;
            let radial = (centroid - axis).with_z(0.0).normalize();
            assert!(normal.normalize().dot(radial) > 0.99);
            for (p, q) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                assert!(l.bonds.binary_search(&sorted(p, q)).is_ok());
            }
        }
        // Each ball of all rings but the top one starts two triangles.
        let mut first = vec![0usize; l.len()];
        for t in &l.triangles {
            first[t[0] as usize] += 1;
        }
        for i in 0..l.len() {
            let top = l.ring[i] as usize == l.n_rings() - 1;
            assert_eq!(first[i], if top { 0 } else { 2 });
        }
    }

    #[test]
    fn ball_counts_for_the_default_specimen() {
        // R = 35 mm, H = 140 mm. n: π / asin(r_m/R_c) = 113.08, 166.49, 317.30
        // (the nearer integer by chord change); gaps: H/(√3 r_m) = 80.83,
        // 120.09, 230.94, rounded; balls = n × (gaps + 1).
        let counts: Vec<(usize, usize, usize)> = [35.0, 52.0, 100.0]
            .iter()
            .map(|&ratio| {
                let l = lattice(ratio);
                (l.n_per_ring, l.n_rings(), l.len())
            })
            .collect();
        assert_eq!(
            counts,
            vec![(113, 82, 9266), (166, 121, 20086), (317, 232, 73544)]
        );
    }
}
