//! Spherical bodies stored as a structure of arrays.
//!
//! Each particle has a stable `id` (its index at creation) apart from its
//! storage index, so the storage could be reordered without changing what
//! users see. Units: metres, kilograms, seconds.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Bit flags of fixed degrees of freedom: a fixed component keeps its
/// prescribed velocity; forces on it are recorded but not integrated.
pub mod dof {
    /// Translation along x.
    pub const X: u8 = 1;
    /// Translation along y.
    pub const Y: u8 = 2;
    /// Translation along z.
    pub const Z: u8 = 4;
    /// All three translations.
    pub const TRANSLATION: u8 = X | Y | Z;
    /// Rotation about x.
    pub const RX: u8 = 8;
    /// Rotation about y.
    pub const RY: u8 = 16;
    /// Rotation about z.
    pub const RZ: u8 = 32;
    /// All three rotations.
    pub const ROTATION: u8 = RX | RY | RZ;
    /// Every degree of freedom.
    pub const ALL: u8 = TRANSLATION | ROTATION;
}

/// Which family a body belongs to; contact detection uses it to skip
/// membrane–membrane pairs (those interact only through their bonds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Family {
    /// A specimen grain.
    Grain,
    /// A membrane ball.
    Membrane,
}

/// The particles of a system (structure of arrays).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Stable identifier of each particle.
    pub id: Vec<u32>,
    /// Centre position (m).
    pub pos: Vec<DVec3>,
    /// Linear velocity (m/s), at the half step in the leapfrog scheme.
    pub vel: Vec<DVec3>,
    /// Angular velocity (rad/s), at the half step.
    pub omega: Vec<DVec3>,
    /// Accumulated rotation vector since creation (rad), Σ ω dt.
    pub rotation: Vec<DVec3>,
    /// Net contact force of the current step (N).
    pub force: Vec<DVec3>,
    /// Net contact torque of the current step (N m).
    pub torque: Vec<DVec3>,
    /// Applied (non-contact) force, e.g. membrane pressure (N); kept until changed.
    pub ext_force: Vec<DVec3>,
    /// Radius (m).
    pub radius: Vec<f64>,
    /// Mass (kg), possibly scaled (membrane balls).
    pub mass: Vec<f64>,
    /// 1 / mass (1/kg).
    pub inv_mass: Vec<f64>,
    /// 1 / moment of inertia, I = 2/5 m r² (1/(kg m²)).
    pub inv_inertia: Vec<f64>,
    /// Material index into the material table.
    pub material: Vec<u16>,
    /// Damping group index (local damping coefficient per group).
    pub group: Vec<u16>,
    /// Family (grain or membrane ball).
    pub family: Vec<Family>,
    /// Fixed degrees of freedom, see [`dof`].
    pub fixed: Vec<u8>,
    /// False for bodies that never touch walls (membrane end rings, which are
    /// clamped to their platen and overlap it by design).
    pub wall_contact: Vec<bool>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there is no particle.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Adds a sphere of radius `radius` and density `density` at `pos` at rest;
    /// returns its storage index.
    pub fn add(
        &mut self,
        pos: DVec3,
        radius: f64,
        density: f64,
        material: u16,
        family: Family,
    ) -> usize {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        let idx = self.pos.len();
        self.id.push(idx as u32);
        self.pos.push(pos);
        self.vel.push(DVec3::ZERO);
        self.omega.push(DVec3::ZERO);
        self.rotation.push(DVec3::ZERO);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.ext_force.push(DVec3::ZERO);
        self.radius.push(radius);
        self.mass.push(0.0);
        self.inv_mass.push(0.0);
        self.inv_inertia.push(0.0);
        self.material.push(material);
        self.group.push(0);
        self.family.push(family);
        self.fixed.push(0);
        self.wall_contact.push(true);
        self.set_mass(idx, mass);
        idx
    }

    /// Sets the mass of particle `i` (and its inertia 2/5 m r²).
    pub fn set_mass(&mut self, i: usize, mass: f64) {
        let r = self.radius[i];
        self.mass[i] = mass;
        self.inv_mass[i] = 1.0 / mass;
        self.inv_inertia[i] = 1.0 / (0.4 * mass * r * r);
    }

    /// Sets the radius of particle `i`, keeping its density (mass ∝ r³).
    pub fn set_radius_keep_density(&mut self, i: usize, radius: f64) {
        let ratio = radius / self.radius[i];
        let mass = self.mass[i] * ratio.powi(3);
        self.radius[i] = radius;
        self.set_mass(i, mass);
    }

    /// Removes the particles for which `keep` is false, preserving the order
    /// of the others (ids are kept). Returns the map old index → new index.
    pub fn retain(&mut self, keep: &[bool]) -> Vec<Option<usize>> {
        let mut map = vec![None; self.len()];
        let mut n = 0;
        for (i, k) in keep.iter().enumerate() {
            if *k {
                map[i] = Some(n);
                n += 1;
            }
        }
        fn filter<T: Clone>(v: &mut Vec<T>, keep: &[bool]) {
            let mut it = keep.iter();
            v.retain(|_| *it.next().unwrap());
        }
        filter(&mut self.id, keep);
        filter(&mut self.pos, keep);
        filter(&mut self.vel, keep);
        filter(&mut self.omega, keep);
        filter(&mut self.rotation, keep);
        filter(&mut self.force, keep);
        filter(&mut self.torque, keep);
        filter(&mut self.ext_force, keep);
        filter(&mut self.radius, keep);
        filter(&mut self.mass, keep);
        filter(&mut self.inv_mass, keep);
        filter(&mut self.inv_inertia, keep);
        filter(&mut self.material, keep);
        filter(&mut self.group, keep);
        filter(&mut self.family, keep);
        filter(&mut self.fixed, keep);
        filter(&mut self.wall_contact, keep);
        map
    }

    /// Reorders the storage so that particles close in space are close in
    /// memory (sorted by the cell of a grid of spacing `cell`, z-major), which
    /// makes contact detection and force gathering cache-friendly. Ids are
    /// kept. Call it at set-up, before bonds, walls' contacts or any stored
    /// index refers to particles. Returns the permutation (new → old).
    pub fn sort_spatially(&mut self, cell: f64) -> Vec<usize> {
        let n = self.len();
        if n == 0 {
            return Vec::new();
        }
        let lo = self
            .pos
            .iter()
            .fold(DVec3::splat(f64::INFINITY), |a, b| a.min(*b));
        let key = |x: DVec3| -> (i64, i64, i64) {
            let c = (x - lo) / cell;
            (c.z.floor() as i64, c.y.floor() as i64, c.x.floor() as i64)
        };
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&i| (key(self.pos[i]), i));
        fn permute<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&i| v[i].clone()).collect();
        }
        permute(&mut self.id, &order);
        permute(&mut self.pos, &order);
        permute(&mut self.vel, &order);
        permute(&mut self.omega, &order);
        permute(&mut self.rotation, &order);
        permute(&mut self.force, &order);
        permute(&mut self.torque, &order);
        permute(&mut self.ext_force, &order);
        permute(&mut self.radius, &order);
        permute(&mut self.mass, &order);
        permute(&mut self.inv_mass, &order);
        permute(&mut self.inv_inertia, &order);
        permute(&mut self.material, &order);
        permute(&mut self.group, &order);
        permute(&mut self.family, &order);
        permute(&mut self.fixed, &order);
        permute(&mut self.wall_contact, &order);
        order
    }

    /// Kinetic energy, translational plus rotational (J), summed in index order.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            let inertia = 1.0 / self.inv_inertia[i];
            e += 0.5 * self.mass[i] * self.vel[i].length_squared()
                + 0.5 * inertia * self.omega[i].length_squared();
        }
        e
    }
}
