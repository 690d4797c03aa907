//! Follower pressure on a membrane (SPEC §4.4), applied every step as the
//! "membrane pressure" stage of [`crate::world::World::step`].

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A pressure σ on a triangle mesh of ball centres: each triangle of current
/// area S and inward unit normal n gives σ·S·n, one third to each corner.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FollowerPressure {
    /// Ball storage indices of the mesh vertices (vertex k is ball `balls[k]`).
    pub balls: Vec<u32>,
    /// Triangles over vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Ball radius (m): the inner face lies this far inside the centre mesh.
    pub ball_radius: f64,
    /// Pressure (Pa), positive pushing inward.
    pub sigma: f64,
    #[serde(skip)]
    scratch: Vec<DVec3>,
    #[serde(skip)]
    forces: Vec<DVec3>,
}

impl FollowerPressure {
    /// A pressure load on the given mesh.
    pub fn new(balls: Vec<u32>, triangles: Vec<[u32; 3]>, ball_radius: f64, sigma: f64) -> Self {
        FollowerPressure { balls, triangles, ball_radius, sigma, scratch: Vec::new(), forces: Vec::new() }
    }

    /// Overwrites the external force of the mesh balls with the pressure load
    /// computed from the current positions.
    pub fn apply(&mut self, pos: &[DVec3], ext_force: &mut [DVec3]) {
        self.scratch.clear();
        self.scratch.extend(self.balls.iter().map(|&b| pos[b as usize]));
        self.forces.clear();
        self.forces.resize(self.balls.len(), DVec3::ZERO);
        // Interim: centre-mesh area (replaced by the inner-face version of membrane::mesh).
        for t in &self.triangles {
            let (a, b, c) = (self.scratch[t[0] as usize], self.scratch[t[1] as usize], self.scratch[t[2] as usize]);
            let f = -(b - a).cross(c - a) * (0.5 * self.sigma / 3.0);
            for &v in t {
                self.forces[v as usize] += f;
            }
        }
        for (k, &b) in self.balls.iter().enumerate() {
            ext_force[b as usize] = self.forces[k];
        }
    }
}
