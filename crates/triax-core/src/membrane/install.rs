//! Installing the bonded-ball membrane around a specimen in a [`World`]
//! (SPEC §1 stage 3, §4).
//!
//! [`install_membrane`] builds the lattice of [`super::build_lattice`] on the
//! specimen cylinder, appends its balls to the particle list (as one
//! contiguous block at the end), bonds every lattice pair with a linear
//! contact bond whose stiffness makes the lattice store the rubber sheet's
//! strain energy ([`super::bond_stiffness`]), clamps the two end rings,
//! scales the ball mass so that the membrane does not dictate the time
//! step, and installs the confining-pressure follower load
//! ([`crate::pressure::FollowerPressure`], σ = 0 until
//! [`InstalledMembrane::set_pressure`]).
//!
//! Call it after the mould has been deleted: the membrane balls sit outside
//! the specimen radius, where a mould cylinder would overlap them.

use super::{
    bond_stiffness, build_lattice, rubber_ball_mass, BondStiffness, Lattice, MembraneError,
    MembraneQuantity,
};
use crate::law::bond::BondParams;
use crate::particles::{dof, Family};
use crate::pressure::FollowerPressure;
use crate::world::World;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// How the membrane ball mass is scaled (SPEC §4.3: the mass does not
/// matter in a quasi-static test; the scaling used is reported).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MassScaling {
    /// The smallest factor ≥ 1 on the physical mass that keeps the
    /// membrane's critical time step at or above the grains' one (see
    /// [`install_membrane`]).
    Auto,
    /// This factor (dimensionless, > 0) on the physical mass.
    Factor(f64),
}

/// The membrane to install: the rubber and the lattice (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MembraneSpec {
    /// Young's modulus of the rubber E (Pa). Latex: 1.4 MPa.
    pub young_modulus: f64,
    /// Rubber thickness t (m). Default 0.3 mm.
    pub thickness: f64,
    /// Poisson's ratio ν of the rubber, −1 < ν < 1/3. Default 0.3.
    pub poisson: f64,
    /// Ball radius r_m (m), already chosen (see [`super::choose_ball_radius`]).
    pub ball_radius: f64,
    /// Rubber density ρ (kg/m³), for the physical ball mass. Default 1000.
    pub density: f64,
    /// Ball mass scaling.
    pub mass_scaling: MassScaling,
    /// Tensile strength of a bond (N); `f64::INFINITY` never breaks.
    pub tensile_strength: f64,
    /// Shear strength of a bond (N); `f64::INFINITY` never breaks.
    pub shear_strength: f64,
    /// Damping group of the membrane balls (index into
    /// [`crate::world::Settings::local_damping`]).
    pub damping_group: u16,
}

impl MembraneSpec {
    /// The latex membrane of the config defaults (E = 1.4 MPa, t = 0.3 mm,
    /// ν = 0.3, ρ = 1000 kg/m³, automatic mass scaling, unbreakable bonds,
    /// damping group 0) with balls of radius `ball_radius` (m).
    pub fn latex(ball_radius: f64) -> Self {
        MembraneSpec {
            young_modulus: 1.4e6,
            thickness: 0.3e-3,
            poisson: 0.3,
            ball_radius,
            density: 1000.0,
            mass_scaling: MassScaling::Auto,
            tensile_strength: f64::INFINITY,
            shear_strength: f64::INFINITY,
            damping_group: 0,
        }
    }
}

/// The specimen cylinder the membrane wraps (m): its surface is where the
/// membrane's inner face lies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpecimenCylinder {
    /// Specimen radius R (m).
    pub radius: f64,
    /// Height of the bottom platen plane (m).
    pub z_bottom: f64,
    /// Height of the top platen plane (m).
    pub z_top: f64,
    /// The specimen axis, (cx, cy) (m).
    pub centre_xy: (f64, f64),
}

/// Why a membrane could not be installed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstallError {
    /// A bad membrane parameter (modulus, thickness, ν, radius, density, ...).
    #[error(transparent)]
    Membrane(#[from] MembraneError),
    /// A grain centre lies outside the membrane's inner face.
    #[error(
        "grain id {id} has its centre at {radial_mm:.4} mm from the specimen axis, outside the \
         membrane's inner face (radius {radius_mm:.4} mm): the membrane would enclose it in its \
         balls; generate the specimen inside the mould of that radius"
    )]
    GrainOutside {
        /// Stable id of the first such grain (in storage order).
        id: u32,
        /// Its horizontal distance from the axis (mm).
        radial_mm: f64,
        /// The specimen radius R (mm).
        radius_mm: f64,
    },
    /// The damping group or the material does not exist in the world.
    #[error("membrane {what} = {value}: the world has only {available} (indices from 0)")]
    MissingIndex {
        /// `damping group` or `material`.
        what: &'static str,
        /// The index asked for.
        value: usize,
        /// How many the world has.
        available: usize,
    },
}

/// What [`install_membrane`] installed, with the measurements on it.
/// Storage indices stay valid as long as no particle is removed or
/// reordered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstalledMembrane {
    /// Storage indices of the membrane balls, contiguous at the end of the
    /// particle list; lattice ball k is storage index `balls.start + k`.
    pub balls: Range<usize>,
    /// Storage indices of the bottom ring (clamped to the bottom platen).
    pub bottom_ring: Range<usize>,
    /// Storage indices of the top ring (clamped to the top platen).
    pub top_ring: Range<usize>,
    /// Number of balls.
    pub n_balls: usize,
    /// Balls per ring.
    pub n_per_ring: usize,
    /// Number of rings.
    pub n_rings: usize,
    /// Index range of the membrane's bonds in [`World::bonds`].
    pub bonds: Range<usize>,
    /// Ball radius r_m (m).
    pub ball_radius: f64,
    /// Bond stiffness Kn, Ks (N/m), from [`super::bond_stiffness`].
    pub bond: BondStiffness,
    /// Physical ball mass ρ t 2√3 r_m² (kg).
    pub physical_mass: f64,
    /// Ball mass used (kg) = `physical_mass` × `mass_scale_factor`.
    pub ball_mass: f64,
    /// Factor on the physical mass (≥ 1 with [`MassScaling::Auto`]).
    pub mass_scale_factor: f64,
    /// The membrane's own critical time step (s) with the mass used:
    /// √(m / k_t), see [`install_membrane`].
    pub critical_time_step: f64,
    /// The specimen cylinder the membrane was installed on.
    pub specimen: SpecimenCylinder,
}

/// Installs the membrane on the specimen `geometry` in `world`.
///
/// - **Lattice**: [`super::build_lattice`] with r_m = `spec.ball_radius`,
///   centres at radius R + r_m, end rings on the platen planes.
/// - **Balls**: appended as [`Family::Membrane`], material
///   `membrane_material`, damping group `spec.damping_group`, new stable ids
///   after the largest existing one.
/// - **Bonds**: one linear contact bond per lattice pair,
///   Kn = E t / (√3 (1 − ν)), Ks = E t (1 − 3ν) / (√3 (1 − ν²)) (N/m),
///   strengths `spec.tensile_strength`, `spec.shear_strength` (N); the
///   reference is the current overlap, so the fresh membrane carries no
///   force. A broken bond becomes a linear contact with the constants of
///   the pair (`membrane_material`, `membrane_material`).
/// - **Clamped end rings**: every degree of freedom fixed (they move with
///   their platen at the velocity set by [`InstalledMembrane::follow_platens`],
///   no radial motion, no rotation) and no wall contact (their centres lie
///   on the platen planes by design). The other balls touch the platens
///   (which keeps the membrane from folding under them), but a wall's
///   compressive load counts grains only (see [`crate::walls::Wall`]).
/// - **Mass**: physical m₀ = ρ t 2√3 r_m² ([`super::rubber_ball_mass`]),
///   times the factor f. With [`MassScaling::Auto`],
///   f = max(1, m_req / m₀) with m_req = dt_g² · k_t, the mass for which
///   the membrane's translational critical step √(m / k_t) equals
///   dt_g = `grain_dt` (s), the critical step of SPEC §2 (translational).
///   The membrane must not be heavier than that: its inertia loads the
///   specimen in shear. (Its rotational step √(0.4 m / k_r) is then 0.63 of
///   dt_g, still 3× the time step at the default safety 0.2.) k_t = Σ max(Kn, Ks) over the bonds of the most
///   bonded free ball + an allowance for its contacts with grains,
///   2 · max(kn, ks) of the membrane–grain contact (the largest over the
///   grains present, their radii entering with the deformability method);
///   These are the sums
///   [`World::critical_time_step`] takes, so a ball with at most two grain
///   neighbours does not set the time step. Without grains the allowance is
///   zero; `grain_dt = 0` asks for no scaling (f = 1).
/// - **Pressure**: `world.pressure` = a [`FollowerPressure`] on the lattice
///   triangles, σ = 0 (replacing any previous one).
///
/// The grains are left untouched, and the neighbour lists are invalidated.
///
/// # Errors
///
/// - bad membrane parameters ([`MembraneError`]): E, t, ν via
///   [`super::bond_stiffness`]; r_m, ρ, the geometry, the mass factor or
///   `grain_dt` not positive and finite (`grain_dt` may be 0);
/// - a damping group or material the world does not have;
/// - a grain centre at a horizontal distance above R from the axis
///   ([`InstallError::GrainOutside`], naming the first such grain's id).
///
/// Nothing is changed in `world` when an error is returned.
pub fn install_membrane(
    world: &mut World,
    spec: &MembraneSpec,
    geometry: SpecimenCylinder,
    membrane_material: u16,
    grain_dt: f64,
) -> Result<InstalledMembrane, InstallError> {
    let bond = bond_stiffness(spec.young_modulus, spec.thickness, spec.poisson)?;
    let positive = |quantity: MembraneQuantity, value: f64, scale: f64| {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(MembraneError::NotPositive {
                quantity,
                value: value * scale,
            })
        }
    };
    positive(MembraneQuantity::BallRadius, spec.ball_radius, 1e3)?;
    positive(MembraneQuantity::Density, spec.density, 1.0)?;
    positive(MembraneQuantity::SpecimenDiameter, geometry.radius, 2e3)?;
    positive(
        MembraneQuantity::SpecimenHeight,
        geometry.z_top - geometry.z_bottom,
        1e3,
    )?;
    if let MassScaling::Factor(f) = spec.mass_scaling {
        positive(MembraneQuantity::MassScaling, f, 1.0)?;
    }
    if !(grain_dt.is_finite() && grain_dt >= 0.0) {
        return Err(MembraneError::NotPositive {
            quantity: MembraneQuantity::GrainTimeStep,
            value: grain_dt,
        }
        .into());
    }
    for (quantity, value) in [
        (MembraneQuantity::BondTensileStrength, spec.tensile_strength),
        (MembraneQuantity::BondShearStrength, spec.shear_strength),
    ] {
        if value.is_nan() || value <= 0.0 {
            return Err(MembraneError::NotPositive { quantity, value }.into());
        }
    }
    let n_groups = world.settings.local_damping.len();
    if spec.damping_group as usize >= n_groups {
        return Err(InstallError::MissingIndex {
            what: "damping group",
            value: spec.damping_group as usize,
            available: n_groups,
        });
    }
    let n_materials = world.materials.len();
    if membrane_material as usize >= n_materials {
        return Err(InstallError::MissingIndex {
            what: "material",
            value: membrane_material as usize,
            available: n_materials,
        });
    }

    let (cx, cy) = geometry.centre_xy;
    let r = geometry.radius;
    let r_m = spec.ball_radius;
    let p = &world.particles;
    // Grain checks and the grain-contact allowance, in storage order.
    let (mut kn_grain, mut ks_grain) = (0.0f64, 0.0f64);
    for i in 0..p.len() {
        if p.family[i] != Family::Grain {
            continue;
        }
        let radial = (p.pos[i].x - cx).hypot(p.pos[i].y - cy);
        if radial > r {
            return Err(InstallError::GrainOutside {
                id: p.id[i],
                radial_mm: radial * 1e3,
                radius_mm: r * 1e3,
            });
        }
        let (kn, ks) = world
            .materials
            .get(membrane_material, p.material[i])
            .stiffness
            .kn_ks(r_m, p.radius[i], 0.0);
        kn_grain = kn_grain.max(kn);
        ks_grain = ks_grain.max(ks);
    }

    let lattice = build_lattice(
        r,
        geometry.z_top - geometry.z_bottom,
        r_m,
        DVec3::new(cx, cy, geometry.z_bottom),
    );
    let mut degree = vec![0usize; lattice.len()];
    for &[a, b] in &lattice.bonds {
        degree[a as usize] += 1;
        degree[b as usize] += 1;
    }
    let max_free_degree = (0..lattice.len() as u32)
        .filter(|&i| !lattice.is_clamped(i))
        .map(|i| degree[i as usize])
        .max()
        .unwrap_or(0) as f64;
    let k_t = max_free_degree * bond.kn.max(bond.ks) + 2.0 * kn_grain.max(ks_grain);

    let physical_mass = rubber_ball_mass(spec.density, spec.thickness, r_m);
    let mass_scale_factor = match spec.mass_scaling {
        MassScaling::Factor(f) => f,
        MassScaling::Auto => {
            let required = grain_dt * grain_dt * k_t;
            (required / physical_mass).max(1.0)
        }
    };
    let ball_mass = physical_mass * mass_scale_factor;
    let critical_time_step = membrane_critical_step(ball_mass, k_t);

    // All checks passed: change the world.
    let first = world.particles.len();
    let next_id = world
        .particles
        .id
        .iter()
        .copied()
        .max()
        .map_or(0, |m| m + 1);
    let p = &mut world.particles;
    for (k, &x) in lattice.positions.iter().enumerate() {
        let i = p.add(x, r_m, spec.density, membrane_material, Family::Membrane);
        p.id[i] = next_id + k as u32;
        p.set_mass(i, ball_mass);
        p.group[i] = spec.damping_group;
        if lattice.is_clamped(k as u32) {
            p.fixed[i] = dof::TRANSLATION | dof::ROTATION;
            p.wall_contact[i] = false;
        }
    }
    let params = BondParams {
        kn: bond.kn,
        ks: bond.ks,
        tensile_strength: spec.tensile_strength,
        shear_strength: spec.shear_strength,
    };
    let after_break = world
        .materials
        .get(membrane_material, membrane_material)
        .constants(r_m, r_m, ball_mass, ball_mass);
    let first_bond = world.bonds.len();
    for &[a, b] in &lattice.bonds {
        let distance = lattice.positions[a as usize].distance(lattice.positions[b as usize]);
        let overlap = 2.0 * r_m - distance;
        world.bonds.add(
            first as u32 + a,
            first as u32 + b,
            params,
            overlap,
            after_break,
        );
    }
    world.pressure = Some(FollowerPressure::on_lattice(first as u32, &lattice, 0.0));
    world.invalidate();

    let shift = |range: Range<u32>| first + range.start as usize..first + range.end as usize;
    Ok(InstalledMembrane {
        balls: first..first + lattice.len(),
        bottom_ring: shift(lattice.bottom_ring()),
        top_ring: shift(lattice.top_ring()),
        n_balls: lattice.len(),
        n_per_ring: lattice.n_per_ring,
        n_rings: lattice.n_rings(),
        bonds: first_bond..world.bonds.len(),
        ball_radius: r_m,
        bond,
        physical_mass,
        ball_mass,
        mass_scale_factor,
        critical_time_step,
        specimen: geometry,
    })
}

/// √(m / k_t) (s): the critical step of SPEC §2 (translational, as
/// [`World::critical_time_step`]) of a ball of mass m (kg) under the
/// translational stiffness k_t (N/m).
fn membrane_critical_step(mass: f64, k_t: f64) -> f64 {
    if k_t > 0.0 {
        (mass / k_t).sqrt()
    } else {
        f64::INFINITY
    }
}

impl InstalledMembrane {
    /// The lattice the membrane was built from (rebuilt; same as installed).
    fn lattice(&self) -> Lattice {
        let g = &self.specimen;
        build_lattice(
            g.radius,
            g.z_top - g.z_bottom,
            self.ball_radius,
            DVec3::new(g.centre_xy.0, g.centre_xy.1, g.z_bottom),
        )
    }

    /// Sets the confining pressure σ (Pa, compression positive: σ > 0
    /// pushes the membrane inward, σ < 0 inflates it) of the follower load
    /// (SPEC §4.4). Reinstalls the load if `world.pressure` was removed.
    pub fn set_pressure(&self, world: &mut World, sigma: f64) {
        match &mut world.pressure {
            Some(load) => load.sigma = sigma,
            None => {
                world.pressure = Some(FollowerPressure::on_lattice(
                    self.balls.start as u32,
                    &self.lattice(),
                    sigma,
                ))
            }
        }
    }

    /// Makes the clamped rings follow the platens: velocity (0, 0,
    /// `v_bottom_z`) for the bottom ring and (0, 0, `v_top_z`) for the top
    /// ring (m/s), no spin. Their degrees of freedom are fixed, so they keep
    /// this velocity until changed: call it whenever the platen speeds
    /// change (every step under a servo).
    pub fn follow_platens(&self, world: &mut World, v_bottom_z: f64, v_top_z: f64) {
        let p = &mut world.particles;
        for (ring, v) in [
            (self.bottom_ring.clone(), v_bottom_z),
            (self.top_ring.clone(), v_top_z),
        ] {
            for i in ring {
                p.vel[i] = DVec3::new(0.0, 0.0, v);
                p.omega[i] = DVec3::ZERO;
            }
        }
    }

    /// The volume (m³) enclosed by the membrane's inner face and the platen
    /// planes z = `z_bottom`, z = `z_top` (m), SPEC §4.5 (divergence theorem
    /// on the current inner face, closed down to the platens).
    pub fn volume(&self, world: &mut World, z_bottom: f64, z_top: f64) -> f64 {
        let pos = &world.particles.pos;
        match &mut world.pressure {
            Some(load) => load.volume(pos, self.specimen.centre_xy, z_bottom, z_top),
            None => {
                let l = self.lattice();
                super::enclosed_volume(
                    &pos[self.balls.clone()],
                    &l.triangles,
                    self.ball_radius,
                    self.specimen.centre_xy,
                    z_bottom,
                    z_top,
                )
            }
        }
    }

    /// The bulging profile: per ring, bottom first, (mean height of its
    /// centres, mean inner radius = mean horizontal distance of its centres
    /// from the axis − r_m) (m), see [`super::radial_profile`].
    pub fn radial_profile(&self, world: &World) -> Vec<(f64, f64)> {
        let ring: Vec<u32> = (0..self.n_balls)
            .map(|k| (k / self.n_per_ring) as u32)
            .collect();
        super::radial_profile(
            &world.particles.pos[self.balls.clone()],
            &ring,
            self.n_rings,
            self.specimen.centre_xy,
            self.ball_radius,
        )
    }

    /// The largest radial expansion of the membrane (m): max over rings of
    /// (mean inner radius − R), positive when the membrane bulges out,
    /// negative when every ring has moved in.
    pub fn max_radial_expansion(&self, world: &World) -> f64 {
        self.radial_profile(world)
            .iter()
            .map(|&(_, r)| r - self.specimen.radius)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{ContactProps, MaterialTable};
    use crate::particles::Particles;
    use crate::world::Settings;

    const R: f64 = 0.01;
    const H: f64 = 0.02;

    fn geometry() -> SpecimenCylinder {
        SpecimenCylinder {
            radius: R,
            z_bottom: 0.001,
            z_top: 0.001 + H,
            centre_xy: (0.002, -0.001),
        }
    }

    /// A few grains well inside the cylinder (no grain within the skin of a
    /// membrane ball), two materials: grains 0, membrane 1.
    fn world_with_grains() -> World {
        let mut p = Particles::default();
        for (k, z) in [0.005, 0.011, 0.017].iter().enumerate() {
            p.add(
                DVec3::new(0.002 + 0.002 * k as f64, -0.001, *z),
                1.5e-3,
                2650.0,
                0,
                Family::Grain,
            );
        }
        let mut m = MaterialTable::new(2, ContactProps::linear(1e5, 1e5, 0.5));
        m.set(0, 1, ContactProps::linear(2e4, 1e4, 0.3));
        let settings = Settings {
            skin: 1e-4,
            local_damping: vec![0.7, 0.2],
            ..Settings::default()
        };
        World::new(p, m, settings, 1e-6)
    }

    fn spec() -> MembraneSpec {
        MembraneSpec {
            damping_group: 1,
            ..MembraneSpec::latex(R / 35.0)
        }
    }

    #[test]
    fn fresh_membrane_carries_no_force() {
        let mut w = world_with_grains();
        let grains_before = w.particles.pos.clone();
        let m = install_membrane(&mut w, &spec(), geometry(), 1, 1e-5).unwrap();
        assert_eq!(m.balls, 3..3 + m.n_balls);
        assert_eq!(w.particles.pos[..3], grains_before[..]);
        assert_eq!(m.bonds, 0..w.bonds.len());
        assert_eq!(
            w.bonds.len(),
            m.n_per_ring * m.n_rings + 2 * m.n_per_ring * (m.n_rings - 1)
        );
        // Ids continue after the grains'.
        assert_eq!(w.particles.id[3], 3);
        for i in m.balls.clone() {
            assert_eq!(w.particles.family[i], Family::Membrane);
            assert_eq!(w.particles.group[i], 1);
            assert_eq!(w.particles.material[i], 1);
        }
        for i in m.bottom_ring.clone().chain(m.top_ring.clone()) {
            assert_eq!(w.particles.fixed[i], dof::ALL);
            assert!(!w.particles.wall_contact[i]);
        }
        assert_eq!(w.particles.fixed[m.bottom_ring.end], 0);
        w.step().unwrap();
        let bond_forces: Vec<_> = w
            .touching()
            .filter(|c| c.body as usize >= m.balls.start)
            .collect();
        assert!(!bond_forces.is_empty());
        for c in &bond_forces {
            assert!(c.slot.force.length() < 1e-12, "{:?}", c.slot.force);
        }
        for i in m.balls.clone() {
            assert_eq!(w.particles.force[i], DVec3::ZERO);
            assert_eq!(w.particles.vel[i], DVec3::ZERO);
        }
        assert!(w.events.is_empty());
    }

    #[test]
    fn automatic_mass_factor_keeps_the_membrane_step_at_the_grains_one() {
        for grain_dt in [1e-7, 1e-6, 1e-5, 1e-4] {
            let mut w = world_with_grains();
            let m = install_membrane(&mut w, &spec(), geometry(), 1, grain_dt).unwrap();
            assert!(m.mass_scale_factor >= 1.0);
            assert!(
                m.critical_time_step >= grain_dt * (1.0 - 1e-12),
                "{grain_dt}: {}",
                m.critical_time_step
            );
            if m.mass_scale_factor > 1.0 {
                assert!((m.critical_time_step / grain_dt - 1.0).abs() < 1e-9);
            }
            assert!(
                (m.ball_mass - m.physical_mass * m.mass_scale_factor).abs() <= 1e-15 * m.ball_mass
            );
            // The engine's estimate: the grains have no neighbour, so the
            // membrane balls (bonds only) set it.
            let dt = w.critical_time_step().unwrap();
            assert!(dt >= grain_dt * (1.0 - 1e-12), "{grain_dt}: engine {dt}");
            assert!(dt >= m.critical_time_step * (1.0 - 1e-12));
        }
        // Small grain_dt: no scaling needed.
        let mut w = world_with_grains();
        let m = install_membrane(&mut w, &spec(), geometry(), 1, 1e-7).unwrap();
        assert_eq!(m.mass_scale_factor, 1.0);
        // A factor given by the user is used as it is.
        let mut w = world_with_grains();
        let s = MembraneSpec {
            mass_scaling: MassScaling::Factor(7.0),
            ..spec()
        };
        let m = install_membrane(&mut w, &s, geometry(), 1, 1e-4).unwrap();
        assert_eq!(m.mass_scale_factor, 7.0);
        assert_eq!(w.particles.mass[m.balls.start], 7.0 * m.physical_mass);
    }

    #[test]
    fn grain_outside_the_inner_face_is_an_error_naming_it() {
        let mut w = world_with_grains();
        w.particles.pos[1].x = 0.002 + 1.01 * R;
        let n = w.particles.len();
        let e = install_membrane(&mut w, &spec(), geometry(), 1, 1e-5).unwrap_err();
        assert!(
            matches!(e, InstallError::GrainOutside { id: 1, .. }),
            "{e:?}"
        );
        assert!(e.to_string().contains("grain id 1"), "{e}");
        assert_eq!(w.particles.len(), n);
        assert!(w.pressure.is_none() && w.bonds.is_empty());
    }

    #[test]
    fn bad_parameters_are_errors() {
        let mut w = world_with_grains();
        let g = geometry();
        let bad = [
            MembraneSpec {
                poisson: 0.4,
                ..spec()
            },
            MembraneSpec {
                ball_radius: 0.0,
                ..spec()
            },
            MembraneSpec {
                density: -1.0,
                ..spec()
            },
            MembraneSpec {
                mass_scaling: MassScaling::Factor(0.0),
                ..spec()
            },
            MembraneSpec {
                damping_group: 2,
                ..spec()
            },
        ];
        for s in bad {
            assert!(install_membrane(&mut w, &s, g, 1, 1e-5).is_err(), "{s:?}");
        }
        assert!(install_membrane(&mut w, &spec(), g, 2, 1e-5).is_err());
        assert!(install_membrane(&mut w, &spec(), g, 1, f64::NAN).is_err());
        assert!(w.pressure.is_none() && w.particles.len() == 3);
    }

    #[test]
    fn measurements_on_the_installed_membrane() {
        let mut w = world_with_grains();
        let g = geometry();
        let m = install_membrane(&mut w, &spec(), g, 1, 1e-5).unwrap();
        let v = m.volume(&mut w, g.z_bottom, g.z_top);
        let exact = std::f64::consts::PI * R * R * H;
        assert!((v / exact - 1.0).abs() < 5e-3, "{v} vs {exact}");
        let profile = m.radial_profile(&w);
        assert_eq!(profile.len(), m.n_rings);
        assert!(m.max_radial_expansion(&w).abs() < 1e-12);
        // Same volume without the load (rebuilt lattice).
        let load = w.pressure.take();
        assert_eq!(m.volume(&mut w, g.z_bottom, g.z_top).to_bits(), v.to_bits());
        m.set_pressure(&mut w, 5e4);
        assert_eq!(
            w.pressure.as_ref().unwrap().triangles,
            load.unwrap().triangles
        );
        m.set_pressure(&mut w, 1e5);
        assert_eq!(w.pressure.as_ref().unwrap().sigma, 1e5);
        m.follow_platens(&mut w, 0.1, -0.2);
        assert_eq!(
            w.particles.vel[m.bottom_ring.start],
            DVec3::new(0.0, 0.0, 0.1)
        );
        assert_eq!(
            w.particles.vel[m.top_ring.end - 1],
            DVec3::new(0.0, 0.0, -0.2)
        );
        let z0 = w.particles.pos[m.top_ring.start].z;
        w.step().unwrap();
        assert!((w.particles.pos[m.top_ring.start].z - (z0 - 0.2 * w.dt)).abs() < 1e-15);
        // Serde round trip (serde_json may move a float by one ulp).
        let json = serde_json::to_string(&m).unwrap();
        let back: InstalledMembrane = serde_json::from_str(&json).unwrap();
        assert_eq!(
            (back.balls.clone(), back.top_ring.clone()),
            (m.balls.clone(), m.top_ring.clone())
        );
        assert!((back.mass_scale_factor / m.mass_scale_factor - 1.0).abs() < 1e-15);
    }
}
