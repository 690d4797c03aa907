//! The triaxial test as an explicit stage machine (SPEC §1):
//! generate → freeze → install membrane → settle → confine → consolidate →
//! shear → done. Generation is [`crate::specimen::generate`]; freezing is
//! building the test's world from the generated packing at rest, with the
//! test's contact properties and without the mould. Each later stage has its
//! own stop criterion and step cap, and [`Triaxial::advance`] reports what
//! happened (records, snapshots, stage ends) so the caller can write outputs
//! as the test runs.

pub mod spec;

pub use spec::{Boundary, DampedVelocity, MembraneParams, ShearDamping, ShearRate, TriaxialSpec};

use crate::material::{ContactProps, MaterialTable, Stiffness};
use crate::measure::{
    boundary_split, contact_stats, grain_volume, radial_and_axial, stress_tensor,
};
use crate::membrane::{
    install_membrane, InstallError, InstalledMembrane, MembraneSpec, SpecimenCylinder,
};
use crate::particles::{dof, Family, Particles};
use crate::specimen::generate::Packing;
use crate::specimen::stats::GradingStats;
use crate::timers;
use crate::walls::{Wall, WallDrive, WallShape};
use crate::world::{MeanVelocity, Settings, StepError, World};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// Material indices of the test's world.
const GRAIN: u16 = 0;
const MEMBRANE: u16 = 1;
/// Wall indices: the platens come first.
const BOTTOM: usize = 0;
const TOP: usize = 1;
/// Steps between checks of a stage's criterion.
const CHECK_EVERY: u64 = 100;
/// Steps of the confining ramp.
const CONFINE_RAMP_STEPS: u64 = 3000;
/// Steps between updates of the servo areas (the membrane volume is not free).
const AREA_EVERY: u64 = 10;
/// Axial strain over which the mean deformation field (the damping frame
/// of [`DampedVelocity::Fluctuating`]) is averaged: a first-order low-pass
/// filter of time constant (this strain)/ε̇. The specimen's deformation
/// rates change over a percent of strain, so the lag is small; oscillations
/// of the whole specimen (breathing against the membrane) are faster than
/// the filter and stay damped.
pub const MEAN_FIELD_STRAIN: f64 = 1e-3;
/// Relative tolerance on the stresses at the end of consolidation.
pub const CONSOLIDATION_TOLERANCE: f64 = 0.01;

/// The stages of a test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Stage {
    /// Grains cycle to equilibrium, membrane held fixed.
    Settle,
    /// The confining pressure and the platen servo ramp up to σ3.
    Confine,
    /// Cycling at σ3 until static equilibrium.
    Consolidate,
    /// Strain-controlled axial compression at constant σ3.
    Shear,
    /// Finished.
    Done,
}

impl Stage {
    /// The stage's name in logs and CSV files.
    pub fn name(&self) -> &'static str {
        match self {
            Stage::Settle => "settle",
            Stage::Confine => "confine",
            Stage::Consolidate => "consolidate",
            Stage::Shear => "shear",
            Stage::Done => "done",
        }
    }
}

/// How a stage ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StageRecord {
    /// The stage.
    pub stage: Stage,
    /// First step.
    pub start_step: u64,
    /// Last step.
    pub end_step: u64,
    /// Simulated time at start (s).
    pub start_time: f64,
    /// Simulated time at end (s).
    pub end_time: f64,
    /// Whether its criterion was met (false: the step cap ended it).
    pub converged: bool,
    /// Why it ended, in words.
    pub reason: String,
}

/// One measurement of the specimen (SPEC §5.1–5.3), SI, compression positive.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Record {
    /// Step.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Stage.
    pub stage: Stage,
    /// ε1 = ln(H0/H) (0 before shear).
    pub axial_strain: f64,
    /// εv = ln(V0/V) (0 before shear).
    pub volumetric_strain: f64,
    /// σ1 = σ_zz of the contact stress tensor (Pa).
    pub sigma1: f64,
    /// Measured σ3: mean radial (or lateral) stress of the tensor (Pa).
    pub sigma3: f64,
    /// q = σ1 − σ3 (Pa).
    pub q: f64,
    /// p = (σ1 + 2σ3)/3 (Pa).
    pub p: f64,
    /// Platen stress: mean platen force (its grain contacts and the grains' push
    /// on its clamped ring) / (V/H) (Pa).
    pub platen_stress: f64,
    /// Porosity 1 − V_solid/V.
    pub porosity: f64,
    /// Coordination number of the grains.
    pub coordination: f64,
    /// Unbalanced-force ratio.
    pub unbalanced_ratio: f64,
    /// Inertial number ε̇·d50·sqrt(ρ/σ3).
    pub inertial_number: f64,
    /// Specimen height H (m).
    pub height: f64,
    /// Specimen volume V (m³).
    pub volume: f64,
    /// Lateral stress measured on the boundary: membrane pressure or mean rigid-wall stress (Pa).
    pub boundary_stress: f64,
    /// The contact tensor's σ3 and σ1 split by where the load comes from.
    pub split: StressSplit,
}

/// The contact tensor's radial and axial stress split by where the grains'
/// load comes from ([`crate::measure::boundary_split`] about the specimen's
/// centre): `[radial, axial]` of each term (Pa); the four add up to the
/// record's `sigma3` and `sigma1`.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq)]
pub struct StressSplit {
    /// The platens' contacts with the grains.
    pub platens: [f64; 2],
    /// The lateral boundary: the membrane balls between the clamped rings,
    /// or the rigid lateral walls.
    pub lateral: [f64; 2],
    /// The clamped end rings of the membrane (attached to the platens).
    pub rings: [f64; 2],
    /// The grains' net contact forces (zero in static equilibrium).
    pub drift: [f64; 2],
}

/// What [`Triaxial::advance`] reports.
#[derive(Debug, Clone)]
pub enum Progress {
    /// A record was taken (write it).
    Record(Record),
    /// Snapshot k of the shear stage is due (write it from the current state).
    Snapshot(usize),
    /// A stage ended.
    StageEnded(StageRecord),
    /// The test is finished.
    Done,
}

/// A failure of the test.
#[derive(Debug, thiserror::Error)]
pub enum TriaxialError {
    /// The membrane could not be installed.
    #[error(transparent)]
    Install(#[from] InstallError),
    /// The dynamics failed.
    #[error(transparent)]
    Step(#[from] StepError),
    /// The time step given is above the critical one.
    #[error("the explicit time step {given:e} s is above the critical time step {critical:e} s (sqrt(m_min / k_total) of the lightest grain with twelve contacts); allowed: at most {critical:e} s, and the automatic step is {auto:e} s (safety {safety})")]
    TimeStep {
        /// Given (s).
        given: f64,
        /// Critical (s).
        critical: f64,
        /// What the safety factor would give (s).
        auto: f64,
        /// Safety factor.
        safety: f64,
    },
    /// A grain escaped the specimen.
    #[error("grain id {id} left the specimen at step {step} (position {pos:?} m, {where_}): the membrane let it through or the platens overlap it; likely cause: too large a time step or too soft a membrane contact")]
    GrainEscaped {
        /// Stable id.
        id: u32,
        /// Step.
        step: u64,
        /// Position.
        pos: [f64; 3],
        /// Where it went.
        where_: String,
    },
    /// The kinetic energy exploded.
    #[error("kinetic energy exploded at step {step}: {energy:e} J, {ratio:.1e} times the work the boundary could have put in; likely cause: time step too large for the stiffness")]
    EnergyExplosion {
        /// Step.
        step: u64,
        /// Kinetic energy (J).
        energy: f64,
        /// Ratio to the bound.
        ratio: f64,
    },
    /// A membrane bond broke.
    #[error("membrane bond between balls {ids:?} broke at step {step} ({mode:?}): the membrane tore: its bonds are weaker than the confining pressure and the grains load them")]
    MembraneTorn {
        /// Step.
        step: u64,
        /// Ball ids.
        ids: [u32; 2],
        /// Failure mode.
        mode: crate::law::bond::BondFailure,
    },
    /// A membrane bond stretched beyond what the membrane model represents.
    #[error("membrane bond between balls {ids:?} stretched to {stretch:.2} times its rest length at step {step} (limit {limit}): the confining pressure pushes the membrane into the pores and under the grains at the platens faster than its stiffness holds it back (σ3·d50/(E·t) = {load_ratio:.2}; runs stay stable below about {stable_load_ratio}): a thicker or stiffer membrane, larger grains for the same specimen or a lower confining pressure lowers that ratio")]
    MembraneOverstretched {
        /// Step.
        step: u64,
        /// Ball ids.
        ids: [u32; 2],
        /// Length / rest length of the bond.
        stretch: f64,
        /// The limit on that ratio.
        limit: f64,
        /// σ3·d50/(E·t), the pressure against the membrane's stiffness at the grain scale.
        load_ratio: f64,
        /// The load ratio below which membrane runs were found stable.
        stable_load_ratio: f64,
    },
}

/// Largest membrane bond length / rest length a run accepts. Latex is close
/// to linear up to stretches of about 3 and stiffens then tears beyond 4–6;
/// the linear bonds do not stiffen, so beyond this the membrane is no longer
/// modelled (it runs away into the pores) and the test stops with a
/// diagnostic instead of a non-finite state. In sound runs the largest
/// stretch stays below 2 (1.9 in the built-in default run).
pub const MEMBRANE_STRETCH_LIMIT: f64 = 4.0;

/// σ3·d50/(E·t) below which membrane runs were found stable (see
/// `docs/physics.md`, membrane): above it the pressure drives the membrane
/// into the surface pores and under the edge grains beyond what its
/// tension can hold.
pub const STABLE_MEMBRANE_LOAD_RATIO: f64 = 3.0;

/// σ3·d50/(E·t): the confining pressure against the membrane's in-plane
/// stiffness E·t at the scale of a grain (dimensionless).
pub fn membrane_load_ratio(sigma3: f64, d50: f64, young_modulus: f64, thickness: f64) -> f64 {
    sigma3 * d50 / (young_modulus * thickness)
}

/// Quantities derived at set-up, for reports and `triax check`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Derived {
    /// Time step used (s).
    pub dt: f64,
    /// Critical time step (s).
    pub critical_dt: f64,
    /// Number of grains.
    pub n_grains: usize,
    /// Number of membrane balls (0 for rigid boundaries).
    pub n_membrane_balls: usize,
    /// Membrane ball radius (m).
    pub membrane_ball_radius: f64,
    /// Factor on the membrane balls' physical mass.
    pub membrane_mass_scale_factor: f64,
    /// Grading of the grains.
    pub grading: GradingStats,
    /// Each platen's speed in shear (m/s).
    pub platen_speed: f64,
    /// Axial strain rate at the start of shear (1/s).
    pub strain_rate: f64,
    /// Inertial number at the start of shear.
    pub inertial_number: f64,
    /// Steps the shear stage will take (estimate from the initial height).
    pub shear_steps_estimate: u64,
}

/// The reference state at the end of consolidation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Reference {
    /// Height H0 (m).
    pub height: f64,
    /// Height of the bottom platen (m).
    pub z_bottom: f64,
    /// Volume V0 (m³).
    pub volume: f64,
    /// Step.
    pub step: u64,
    /// Grain positions at the start of shear (for displacement fields).
    pub positions: Vec<DVec3>,
    /// Grain rotations at the start of shear.
    pub rotations: Vec<DVec3>,
}

/// A triaxial test in progress; serialisable as a whole (checkpoints).
#[derive(Serialize, Deserialize)]
pub struct Triaxial {
    /// The test's parameters.
    pub spec: TriaxialSpec,
    /// The system.
    pub world: World,
    /// The membrane, when the boundary is the membrane.
    pub membrane: Option<InstalledMembrane>,
    /// Current stage.
    pub stage: Stage,
    /// Finished stages.
    pub stage_log: Vec<StageRecord>,
    /// Derived quantities.
    pub derived: Derived,
    /// Strain reference (end of consolidation).
    pub reference: Option<Reference>,
    stage_start_step: u64,
    stage_start_time: f64,
    next_record_strain: f64,
    next_snapshot: usize,
    grain_solid_volume: f64,
    /// Radial and axial stress at the end of settling: the confining ramp starts there.
    ramp_start: (f64, f64),
    /// Factor c on the membrane pressure (σ applied to the mesh = c·σ3),
    /// calibrated in consolidation so that the grains feel σ3 (contact stress
    /// tensor), then held. See [`Triaxial::pressure_factor`].
    pressure_factor: f64,
    /// Kinetic energy bound for the explosion check (J).
    energy_bound: f64,
}

impl Triaxial {
    /// Freezes the packing (grains at rest, mould gone), builds the test's
    /// world with its boundary, and starts the settle stage.
    pub fn new(spec: TriaxialSpec, packing: &Packing) -> Result<Self, TriaxialError> {
        let mut p = Particles::default();
        for (x, &r) in packing.pos.iter().zip(&packing.radius) {
            p.add(*x, r, spec.density, GRAIN, Family::Grain);
        }
        let r_max = packing.radius.iter().cloned().fold(0.0, f64::max);
        p.sort_spatially(2.0 * r_max);
        let n_grains = p.len();
        let diameters: Vec<f64> = packing.radius.iter().map(|r| 2.0 * r).collect();
        let grading = GradingStats::from_diameters(&diameters).expect("a packing with grains");
        let mut materials = MaterialTable::new(2, spec.grain_contact);
        materials.set(GRAIN, MEMBRANE, spec.membrane.grain_contact);
        let r_mean = packing.radius.iter().sum::<f64>() / n_grains as f64;
        let settings = Settings {
            skin: 0.1 * r_mean,
            gravity: DVec3::ZERO,
            // Group 0: grains; group 1: membrane balls (same α, kept apart so it can differ).
            local_damping: vec![spec.local_damping, spec.local_damping],
            damping_frame: None,
        };
        let mut world = World::new(p, materials, settings, 1.0);
        world.set_threads(spec.threads);

        let r_min = packing.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let critical = critical_time_step(&spec, r_min);
        let auto = spec.time_step_safety * critical;
        let dt = match spec.time_step {
            Some(given) if given > critical => {
                return Err(TriaxialError::TimeStep {
                    given,
                    critical,
                    auto,
                    safety: spec.time_step_safety,
                })
            }
            Some(given) => given,
            None => auto,
        };
        world.dt = dt;

        // Platens (and the lateral boundary).
        let wall_props = vec![spec.platen_contact; 2];
        let (lo, hi) = bounds(&packing.pos, &packing.radius);
        let (z0, z1) = (0.0f64.min(lo.z), spec.height.max(hi.z));
        world.walls.push(Wall::plane(
            "bottom platen",
            DVec3::new(0.0, 0.0, z0),
            DVec3::Z,
            wall_props.clone(),
        ));
        world.walls.push(Wall::plane(
            "top platen",
            DVec3::new(0.0, 0.0, z1),
            -DVec3::Z,
            wall_props.clone(),
        ));
        let radius = 0.5 * spec.diameter;
        let mut membrane = None;
        match spec.boundary {
            Boundary::Membrane => {
                let m = &spec.membrane;
                let ms = MembraneSpec {
                    young_modulus: m.young_modulus,
                    thickness: m.thickness,
                    poisson: m.poisson,
                    ball_radius: m.ball_radius,
                    density: m.density,
                    mass_scaling: m.mass_scaling,
                    tensile_strength: m.tensile_strength,
                    shear_strength: m.shear_strength,
                    damping_group: 1,
                };
                let geom = SpecimenCylinder {
                    radius,
                    z_bottom: z0,
                    z_top: z1,
                    centre_xy: (0.0, 0.0),
                };
                let installed = install_membrane(&mut world, &ms, geom, MEMBRANE, critical)?;
                membrane = Some(installed);
            }
            Boundary::RigidCylinder => {
                world.walls.push(Wall::cylinder(
                    "lateral cylinder",
                    DVec3::ZERO,
                    DVec3::Z,
                    radius,
                    wall_props.clone(),
                ));
            }
            Boundary::RigidBox => {
                let (xl, xh, yl, yh) = (
                    lo.x.min(-radius),
                    hi.x.max(radius),
                    lo.y.min(-radius),
                    hi.y.max(radius),
                );
                world.walls.push(Wall::plane(
                    "x- wall",
                    DVec3::new(xl, 0.0, 0.0),
                    DVec3::X,
                    wall_props.clone(),
                ));
                world.walls.push(Wall::plane(
                    "x+ wall",
                    DVec3::new(xh, 0.0, 0.0),
                    -DVec3::X,
                    wall_props.clone(),
                ));
                world.walls.push(Wall::plane(
                    "y- wall",
                    DVec3::new(0.0, yl, 0.0),
                    DVec3::Y,
                    wall_props.clone(),
                ));
                world.walls.push(Wall::plane(
                    "y+ wall",
                    DVec3::new(0.0, yh, 0.0),
                    -DVec3::Y,
                    wall_props,
                ));
            }
        }
        // Settle: the membrane is held fixed.
        if let Some(m) = &membrane {
            for i in m.balls.clone() {
                world.particles.fixed[i] = dof::ALL;
                world.particles.vel[i] = DVec3::ZERO;
            }
        }
        let d50 = grading.d50;
        let h0 = z1 - z0;
        let (platen_speed, strain_rate) = match spec.rate {
            ShearRate::InertialNumber(i) => {
                let rate = i / (d50 * (spec.density / spec.confining_pressure).sqrt());
                (0.5 * rate * h0, rate)
            }
            ShearRate::PlatenSpeed(v) => (v, 2.0 * v / h0),
        };
        let inertial_number = strain_rate * d50 * (spec.density / spec.confining_pressure).sqrt();
        // ε1 = ln(H0/H) reaches ε_f when H = H0·exp(−ε_f).
        let travel = h0 * (1.0 - (-spec.final_axial_strain).exp());
        let shear_steps_estimate = (travel / (2.0 * platen_speed) / dt).ceil() as u64;
        let grain_solid_volume = grain_volume(&world.particles);
        let derived = Derived {
            dt,
            critical_dt: critical,
            n_grains,
            n_membrane_balls: membrane.as_ref().map_or(0, |m| m.n_balls),
            membrane_ball_radius: membrane.as_ref().map_or(0.0, |m| m.ball_radius),
            membrane_mass_scale_factor: membrane.as_ref().map_or(1.0, |m| m.mass_scale_factor),
            grading,
            platen_speed,
            strain_rate,
            inertial_number,
            shear_steps_estimate,
        };
        // Energy bound: the work σ3-level boundary forces could do over the
        // whole test, times a generous factor; beyond it the dynamics blew up.
        let energy_bound =
            1e3 * spec.confining_pressure.max(1e3) * std::f64::consts::PI * radius * radius * h0;
        world.invalidate();
        let t = Triaxial {
            spec,
            world,
            membrane,
            stage: Stage::Settle,
            stage_log: Vec::new(),
            derived,
            reference: None,
            stage_start_step: 0,
            stage_start_time: 0.0,
            next_record_strain: 0.0,
            next_snapshot: 0,
            grain_solid_volume,
            ramp_start: (0.0, 0.0),
            pressure_factor: 1.0,
            energy_bound,
        };
        Ok(t)
    }

    /// Current specimen height: platen distance (m).
    pub fn height(&self) -> f64 {
        self.platen_z(TOP) - self.platen_z(BOTTOM)
    }

    fn platen_z(&self, k: usize) -> f64 {
        match self.world.walls[k].shape {
            WallShape::Plane { point, .. } => point.z,
            _ => unreachable!("platens are planes"),
        }
    }

    /// Current specimen volume (m³): enclosed by the membrane's inner face
    /// and the platens, or by the rigid walls.
    pub fn volume(&mut self) -> f64 {
        let (zb, zt) = (self.platen_z(BOTTOM), self.platen_z(TOP));
        match self.spec.boundary {
            Boundary::Membrane => {
                let m = self.membrane.as_ref().expect("membrane");
                let start = std::time::Instant::now();
                let v = m.volume(&mut self.world, zb, zt);
                self.world.timers.seconds[timers::MEMBRANE_VOLUME] += start.elapsed().as_secs_f64();
                v
            }
            Boundary::RigidCylinder => {
                let r = self.cylinder_radius();
                std::f64::consts::PI * r * r * (zt - zb)
            }
            Boundary::RigidBox => {
                let (wx, wy) = self.box_widths();
                wx * wy * (zt - zb)
            }
        }
    }

    fn cylinder_radius(&self) -> f64 {
        match self.world.walls[2].shape {
            WallShape::Cylinder { radius, .. } => radius,
            _ => unreachable!(),
        }
    }

    fn box_widths(&self) -> (f64, f64) {
        let at = |k: usize| match self.world.walls[k].shape {
            WallShape::Plane { point, .. } => point,
            _ => unreachable!(),
        };
        (at(3).x - at(2).x, at(5).y - at(4).y)
    }

    /// The grains' mean stress (Pa, compression positive) during the settle
    /// stage: the contact tensor over the mould's volume at the current
    /// height (a scale for the settle criterion; it changes nothing).
    fn settle_mean_stress(&self) -> f64 {
        let d = self.spec.diameter;
        let base = match self.spec.boundary {
            Boundary::Membrane | Boundary::RigidCylinder => 0.25 * std::f64::consts::PI * d * d,
            Boundary::RigidBox => d * d,
        };
        let s: DMat3 = stress_tensor(&self.world, base * self.height());
        (s.x_axis.x + s.y_axis.y + s.z_axis.z) / 3.0
    }

    /// Measures the specimen now.
    pub fn measure(&mut self) -> Record {
        let volume = self.volume();
        let height = self.height();
        let s: DMat3 = stress_tensor(&self.world, volume);
        let (radial, axial) = radial_and_axial(&s);
        let cs = contact_stats(&self.world);
        let area = volume / height;
        let platen_stress = 0.5
            * (self.world.walls[BOTTOM].normal_force + self.world.walls[TOP].normal_force)
            / area;
        let (eps1, epsv) = match &self.reference {
            Some(r) => ((r.height / height).ln(), (r.volume / volume).ln()),
            None => (0.0, 0.0),
        };
        let rate = if self.stage == Stage::Shear {
            2.0 * self.derived.platen_speed / height
        } else {
            0.0
        };
        let inertial_number = rate
            * self.derived.grading.d50
            * (self.spec.density / self.spec.confining_pressure).sqrt();
        Record {
            step: self.world.step,
            time: self.world.time,
            stage: self.stage,
            axial_strain: eps1,
            volumetric_strain: epsv,
            sigma1: axial,
            sigma3: radial,
            q: axial - radial,
            p: (axial + 2.0 * radial) / 3.0,
            platen_stress,
            porosity: 1.0 - (self.grain_solid_volume - cs.overlap_volume) / volume,
            coordination: cs.coordination,
            unbalanced_ratio: self.world.unbalanced_ratio(),
            inertial_number,
            height,
            volume,
            boundary_stress: self.boundary_stress(),
            split: self.stress_split(volume, height),
        }
    }

    /// [`StressSplit`] now, over `volume` about the specimen's centre.
    fn stress_split(&self, volume: f64, height: f64) -> StressSplit {
        use crate::world::Other;
        const PLATENS: usize = 0;
        const LATERAL: usize = 1;
        const RINGS: usize = 2;
        let origin = DVec3::new(0.0, 0.0, self.platen_z(BOTTOM) + 0.5 * height);
        let rings = self
            .membrane
            .as_ref()
            .map(|m| (m.bottom_ring.clone(), m.top_ring.clone()));
        let split = boundary_split(&self.world, volume, origin, 3, |other| match other {
            Other::Wall(w) if (w as usize) == BOTTOM || (w as usize) == TOP => Some(PLATENS),
            Other::Wall(_) => Some(LATERAL),
            Other::Particle(j) => {
                let j = j as usize;
                match &rings {
                    Some((b, t)) if b.contains(&j) || t.contains(&j) => Some(RINGS),
                    _ => Some(LATERAL),
                }
            }
        });
        let ra = |m: &DMat3| {
            let (r, a) = radial_and_axial(m);
            [r, a]
        };
        StressSplit {
            platens: ra(&split.parts[PLATENS]),
            lateral: ra(&split.parts[LATERAL]),
            rings: ra(&split.parts[RINGS]),
            drift: ra(&split.drift),
        }
    }

    fn boundary_stress(&self) -> f64 {
        match self.spec.boundary {
            Boundary::Membrane => self.world.pressure.as_ref().map_or(0.0, |p| p.sigma),
            Boundary::RigidCylinder => {
                let r = self.cylinder_radius();
                self.world.walls[2].normal_force / (2.0 * std::f64::consts::PI * r * self.height())
            }
            Boundary::RigidBox => {
                let (wx, wy) = self.box_widths();
                let h = self.height();
                let w = &self.world.walls;
                0.25 * ((w[2].normal_force + w[3].normal_force) / (wy * h)
                    + (w[4].normal_force + w[5].normal_force) / (wx * h))
            }
        }
    }

    /// Runs until something to report happens, at most `max_steps` steps.
    /// An empty list means only that the budget was spent.
    pub fn advance(&mut self, max_steps: u64) -> Result<Vec<Progress>, TriaxialError> {
        // Enter the world's thread pool once for the whole batch of steps.
        let pool = self.world.pool();
        match pool {
            Some(p) if p.current_thread_index().is_none() => {
                p.install(|| self.advance_inner(max_steps))
            }
            _ => self.advance_inner(max_steps),
        }
    }

    fn advance_inner(&mut self, max_steps: u64) -> Result<Vec<Progress>, TriaxialError> {
        let mut out = Vec::new();
        let mut done = 0;
        while done < max_steps && self.stage != Stage::Done {
            self.before_step();
            self.world.step()?;
            self.after_step()?;
            done += 1;
            if !self.world.events.is_empty() {
                self.check_faults()?;
            }
            let since = self.world.step - self.stage_start_step;
            match self.stage {
                Stage::Settle | Stage::Consolidate if since.is_multiple_of(CHECK_EVERY) => {
                    self.check_equilibrium_stage(since, &mut out)?;
                }
                Stage::Confine
                    if since.is_multiple_of(CHECK_EVERY) && since < CONFINE_RAMP_STEPS =>
                {
                    self.check_faults()?;
                }
                Stage::Confine if since >= CONFINE_RAMP_STEPS => {
                    self.end_stage(true, format!("pressure and platen servo ramped to σ3 over {CONFINE_RAMP_STEPS} steps"), &mut out);
                }
                Stage::Shear => {
                    self.check_shear(&mut out)?;
                }
                _ => {}
            }
            if !out.is_empty() {
                break;
            }
        }
        Ok(out)
    }

    fn check_equilibrium_stage(
        &mut self,
        since: u64,
        out: &mut Vec<Progress>,
    ) -> Result<(), TriaxialError> {
        self.check_faults()?;
        let ub = self.world.unbalanced_ratio();
        let thr = self.spec.unbalanced_ratio;
        if self.stage == Stage::Settle {
            if ub < thr {
                self.end_stage(true, format!("unbalanced ratio {ub:.2e} < {thr:e}"), out);
                return Ok(());
            }
            // A packing that carries less than σ3 (one generated near
            // jamming) is at rest once its residual forces are small
            // beside those the confining pressure is about to impose: its
            // own forces are then tiny, and their ratio can hover above the
            // threshold for hundreds of thousands of steps.
            let p = self.settle_mean_stress();
            let s3 = self.spec.confining_pressure;
            let ub_s3 = ub * (p / s3).min(1.0);
            if ub_s3 < thr {
                self.end_stage(
                    true,
                    format!(
                        "unbalanced ratio {ub:.2e} of the packing's forces at its mean stress {:.2} kPa, {ub_s3:.2e} < {thr:e} of those at σ3 = {:.2} kPa",
                        p * 1e-3,
                        s3 * 1e-3
                    ),
                    out,
                );
            } else if since >= self.spec.max_steps_per_stage {
                self.end_stage(
                    false,
                    format!(
                        "step cap {} reached with unbalanced ratio {ub:.2e} ≥ {thr:e}",
                        self.spec.max_steps_per_stage
                    ),
                    out,
                );
            }
            return Ok(());
        }
        // Consolidate: stresses at σ3 and static.
        if since.is_multiple_of(10 * CHECK_EVERY) || ub < thr {
            // Radial stress from the contact tensor, axial stress on the
            // platens (the tensor's σ_zz is reported beside it).
            let r = self.measure();
            let s3 = self.spec.confining_pressure;
            let (er, ea) = (
                (r.sigma3 - s3).abs() / s3,
                (r.platen_stress - s3).abs() / s3,
            );
            let ok = ub < thr && er < CONSOLIDATION_TOLERANCE && ea < CONSOLIDATION_TOLERANCE;
            if ok {
                self.end_stage(true, format!("σ_r = {:.2} kPa (contact tensor), σ_a = {:.2} kPa (platens; tensor σ_zz = {:.2} kPa), within 1% of σ3, unbalanced ratio {ub:.2e}", r.sigma3 * 1e-3, r.platen_stress * 1e-3, r.sigma1 * 1e-3), out);
            } else if since >= self.spec.max_steps_per_stage {
                self.end_stage(false, format!("step cap {} reached: σ_r = {:.2} kPa, σ_a = {:.2} kPa, target {:.2} kPa, unbalanced ratio {ub:.2e}", self.spec.max_steps_per_stage, r.sigma3 * 1e-3, r.sigma1 * 1e-3, s3 * 1e-3), out);
            } else {
                self.correct_pressure(r.sigma3);
                if since.is_multiple_of(10 * CHECK_EVERY) {
                    out.push(Progress::Record(r));
                }
            }
        }
        Ok(())
    }

    fn check_shear(&mut self, out: &mut Vec<Progress>) -> Result<(), TriaxialError> {
        let r = self.reference.as_ref().expect("reference");
        let eps1 = (r.height / self.height()).ln();
        let final_eps = self.spec.final_axial_strain;
        let snap_every = final_eps / self.spec.snapshots.max(1) as f64;
        if eps1 + 1e-12 >= self.next_record_strain || eps1 >= final_eps {
            self.check_faults()?;
            out.push(Progress::Record(self.measure()));
            while self.next_record_strain <= eps1 + 1e-12 {
                self.next_record_strain += self.spec.record_every_axial_strain;
            }
        }
        if self.spec.snapshots > 0
            && self.next_snapshot < self.spec.snapshots
            && eps1 + 1e-12 >= snap_every * (self.next_snapshot + 1) as f64
        {
            self.next_snapshot += 1;
            out.push(Progress::Snapshot(self.next_snapshot));
        }
        if eps1 >= final_eps {
            self.end_stage(true, format!("axial strain {eps1:.4} ≥ {final_eps}"), out);
        } else if self.world.step - self.stage_start_step
            >= self
                .spec
                .max_steps_per_stage
                .max(4 * self.derived.shear_steps_estimate)
        {
            self.end_stage(
                false,
                format!("step cap reached at axial strain {eps1:.4} < {final_eps}"),
                out,
            );
        }
        Ok(())
    }

    /// The factor c on the membrane pressure: the mesh carries c·σ3 so that
    /// the contact stress tensor's radial stress is σ3 (SPEC §4.4 "or
    /// correct otherwise"). The area ratio of the load already removes the r_m/R
    /// excess of the ball-centre mesh; what remains (load taken by the
    /// clamped rings, contact points off the inner face where the membrane
    /// wraps into the surface pores) is a percent or two, found by a slow
    /// servo during consolidation and then held through shear. 1 for rigid
    /// boundaries.
    pub fn pressure_factor(&self) -> f64 {
        self.pressure_factor
    }

    fn correct_pressure(&mut self, measured_radial: f64) {
        if self.spec.boundary != Boundary::Membrane || measured_radial <= 0.0 {
            return;
        }
        let s3 = self.spec.confining_pressure;
        let error = (s3 - measured_radial) / s3;
        // Within half the tolerance, leave the load alone: every change of it
        // stirs the specimen and delays its equilibrium.
        if error.abs() < 0.5 * CONSOLIDATION_TOLERANCE {
            return;
        }
        // Half the relative error per check, at most 1%; c stays within ±10%.
        let step = (0.5 * error).clamp(-0.01, 0.01);
        self.pressure_factor = (self.pressure_factor * (1.0 + step)).clamp(0.9, 1.1);
        if let Some(load) = &mut self.world.pressure {
            load.sigma = self.pressure_factor * s3;
        }
    }

    /// The membrane's most stretched intact bond against
    /// [`MEMBRANE_STRETCH_LIMIT`].
    fn check_membrane_stretch(&self) -> Result<(), TriaxialError> {
        let Some(m) = &self.membrane else {
            return Ok(());
        };
        let w = &self.world;
        let p = &w.particles;
        let b = &w.bonds;
        let mut worst = (0.0f64, 0usize);
        for k in m.bonds.clone() {
            if b.broken[k] {
                continue;
            }
            let [i, j] = b.pairs[k];
            let (i, j) = (i as usize, j as usize);
            let rest = p.radius[i] + p.radius[j] - b.ref_overlap[k];
            let stretch = (p.pos[j] - p.pos[i]).length() / rest;
            if stretch > worst.0 {
                worst = (stretch, k);
            }
        }
        if worst.0 <= MEMBRANE_STRETCH_LIMIT {
            return Ok(());
        }
        let [i, j] = b.pairs[worst.1];
        let ms = &self.spec.membrane;
        Err(TriaxialError::MembraneOverstretched {
            step: w.step,
            ids: [p.id[i as usize], p.id[j as usize]],
            stretch: worst.0,
            limit: MEMBRANE_STRETCH_LIMIT,
            load_ratio: membrane_load_ratio(
                self.spec.confining_pressure,
                self.derived.grading.d50,
                ms.young_modulus,
                ms.thickness,
            ),
            stable_load_ratio: STABLE_MEMBRANE_LOAD_RATIO,
        })
    }

    /// Runtime faults the engine cannot see: escaped grains, energy, torn membrane.
    fn check_faults(&mut self) -> Result<(), TriaxialError> {
        // An energy explosion first: a blown-up body also tears or
        // overstretches the membrane it flies through, and the membrane's
        // diagnosis (overload by the pressure) would then name the wrong cause.
        let ke = self.world.particles.kinetic_energy();
        if ke > self.energy_bound {
            return Err(TriaxialError::EnergyExplosion {
                step: self.world.step,
                energy: ke,
                ratio: ke / self.energy_bound,
            });
        }
        if let Some(crate::world::Event::BondBroken {
            step, ids, mode, ..
        }) = self.world.events.first().cloned()
        {
            return Err(TriaxialError::MembraneTorn { step, ids, mode });
        }
        self.check_membrane_stretch()?;
        let (zb, zt) = (self.platen_z(BOTTOM), self.platen_z(TOP));
        let p = &self.world.particles;
        let r_lat = match self.spec.boundary {
            Boundary::Membrane => {
                let m = self.membrane.as_ref().unwrap();
                // Outside the membrane's ball centres (with margin): through the membrane.
                let mut r_out: f64 = 0.0;
                for i in m.balls.clone() {
                    r_out = r_out.max(DVec3::new(p.pos[i].x, p.pos[i].y, 0.0).length());
                }
                Some(r_out + m.ball_radius)
            }
            _ => None,
        };
        for i in 0..p.len() {
            if p.family[i] != Family::Grain {
                continue;
            }
            let x = p.pos[i];
            let where_ = if x.z < zb - p.radius[i] || x.z > zt + p.radius[i] {
                Some("beyond a platen")
            } else if r_lat.is_some_and(|r| DVec3::new(x.x, x.y, 0.0).length() > r) {
                Some("outside the membrane")
            } else {
                None
            };
            if let Some(w) = where_ {
                return Err(TriaxialError::GrainEscaped {
                    id: p.id[i],
                    step: self.world.step,
                    pos: x.to_array(),
                    where_: w.to_string(),
                });
            }
        }
        Ok(())
    }

    fn end_stage(&mut self, converged: bool, reason: String, out: &mut Vec<Progress>) {
        let rec = StageRecord {
            stage: self.stage,
            start_step: self.stage_start_step,
            end_step: self.world.step,
            start_time: self.stage_start_time,
            end_time: self.world.time,
            converged,
            reason,
        };
        self.stage_log.push(rec.clone());
        // A final record of the stage, then the next stage.
        let next = match self.stage {
            Stage::Settle => Stage::Confine,
            Stage::Confine => Stage::Consolidate,
            Stage::Consolidate => Stage::Shear,
            Stage::Shear | Stage::Done => Stage::Done,
        };
        if self.stage != Stage::Shear {
            let r = self.measure();
            if self.stage == Stage::Settle {
                // Never above σ3: a membrane loaded far above the pressure it
                // is meant for would be pushed deep into the pores.
                let s3 = self.spec.confining_pressure;
                self.ramp_start = (r.sigma3.clamp(0.0, s3), r.sigma1.clamp(0.0, s3));
            }
            out.push(Progress::Record(r));
        }
        out.push(Progress::StageEnded(rec));
        self.enter(next);
        if next == Stage::Done {
            out.push(Progress::Done);
        }
    }

    fn enter(&mut self, stage: Stage) {
        self.stage = stage;
        self.stage_start_step = self.world.step;
        self.stage_start_time = self.world.time;
        let s3 = self.spec.confining_pressure;
        match stage {
            Stage::Confine => {
                if let Some(m) = &self.membrane {
                    for i in m.balls.clone() {
                        self.world.particles.fixed[i] = 0;
                    }
                    for i in m.bottom_ring.clone().chain(m.top_ring.clone()) {
                        self.world.particles.fixed[i] = dof::ALL;
                    }
                    // The clamped rings are part of their platens: what the
                    // grains push on them reaches the platen (servo, stress).
                    self.world.attach_to_wall(m.bottom_ring.clone(), BOTTOM);
                    self.world.attach_to_wall(m.top_ring.clone(), TOP);
                }
                self.set_servos(0.0);
            }
            Stage::Consolidate => self.set_servos(s3),
            Stage::Shear => {
                let volume = self.volume();
                let p = &self.world.particles;
                self.reference = Some(Reference {
                    height: self.height(),
                    z_bottom: self.platen_z(BOTTOM),
                    volume,
                    step: self.world.step,
                    positions: p.pos.clone(),
                    rotations: p.rotation.clone(),
                });
                let v = self.derived.platen_speed;
                self.world.walls[BOTTOM].drive = WallDrive::Velocity(DVec3::new(0.0, 0.0, v));
                self.world.walls[TOP].drive = WallDrive::Velocity(DVec3::new(0.0, 0.0, -v));
                let d = self.spec.shear_damping;
                let groups = self.world.settings.local_damping.len();
                self.world.settings.local_damping = vec![d.local_damping; groups];
                if d.velocity == DampedVelocity::Fluctuating {
                    // At rest at the end of consolidation: the frame starts
                    // at rest and follows the grains from there.
                    self.world.settings.damping_frame = Some(MeanVelocity {
                        origin: DVec3::ZERO,
                        velocity: DVec3::ZERO,
                        gradient: DVec3::ZERO,
                    });
                }
                self.next_record_strain = 0.0;
                self.next_snapshot = 0;
            }
            Stage::Settle | Stage::Done => {}
        }
    }

    /// Servo targets of platens and rigid lateral walls at stress `sigma`,
    /// and the membrane pressure.
    fn set_servos(&mut self, sigma: f64) {
        let max_speed = 10.0 * self.derived.platen_speed.max(1e-4);
        let servo = WallDrive::Servo {
            target_stress: sigma,
            area: 1.0,
            gain: 0.5,
            max_speed,
        };
        let n = self.world.walls.len();
        for k in 0..n {
            self.world.walls[k].drive = servo;
        }
        if let (Some(m), Boundary::Membrane) = (&self.membrane, self.spec.boundary) {
            m.set_pressure(&mut self.world, sigma * self.pressure_factor);
        }
        self.update_servo_areas();
    }

    fn update_servo_areas(&mut self) {
        // In shear the platens are driven at a speed: with a membrane no
        // wall is a servo, and the volume is not needed.
        if !self
            .world
            .walls
            .iter()
            .any(|w| matches!(w.drive, WallDrive::Servo { .. }))
        {
            return;
        }
        let h = self.height();
        let v = self.volume();
        let lateral: Vec<f64> = match self.spec.boundary {
            Boundary::Membrane => vec![],
            Boundary::RigidCylinder => {
                vec![2.0 * std::f64::consts::PI * self.cylinder_radius() * h]
            }
            Boundary::RigidBox => {
                let (wx, wy) = self.box_widths();
                vec![wy * h, wy * h, wx * h, wx * h]
            }
        };
        let mut areas = vec![v / h, v / h];
        areas.extend(lateral);
        for (k, a) in areas.into_iter().enumerate() {
            if let WallDrive::Servo { area, .. } = &mut self.world.walls[k].drive {
                *area = a;
            }
        }
    }

    /// The specimen's mean deformation field, the frame of the fluctuating
    /// velocity that [`DampedVelocity::Fluctuating`] damps: the
    /// mass-weighted least-squares affine fit of the grains' velocities with
    /// a diagonal gradient (mean velocity and ∂v_k/∂x_k about the grains'
    /// centroid, each axis on its own), blended into the previous field with
    /// weight `blend` (the low-pass filter of [`MEAN_FIELD_STRAIN`]). The
    /// frame is the grains' own mean motion, not the platens' imposed one: a
    /// frame ahead of the grains (the platens start at full speed on a
    /// specimen at rest) would push them along it, a frame behind them would
    /// drag them as the absolute damping does.
    fn update_damping_frame(&mut self, blend: f64) {
        let Some(old) = self.world.settings.damping_frame else {
            return;
        };
        let p = &self.world.particles;
        let (mut m_sum, mut mx, mut mv) = (0.0, DVec3::ZERO, DVec3::ZERO);
        for i in 0..p.len() {
            if p.family[i] == Family::Grain {
                m_sum += p.mass[i];
                mx += p.mass[i] * p.pos[i];
                mv += p.mass[i] * p.vel[i];
            }
        }
        if m_sum <= 0.0 {
            return;
        }
        let (centroid, mean_v) = (mx / m_sum, mv / m_sum);
        let (mut sxx, mut sxv) = (DVec3::ZERO, DVec3::ZERO);
        for i in 0..p.len() {
            if p.family[i] == Family::Grain {
                let dx = p.pos[i] - centroid;
                sxx += p.mass[i] * dx * dx;
                sxv += p.mass[i] * dx * (p.vel[i] - mean_v);
            }
        }
        let fit = DVec3::select(sxx.cmpgt(DVec3::ZERO), sxv / sxx, DVec3::ZERO);
        self.world.settings.damping_frame = Some(MeanVelocity {
            origin: centroid,
            velocity: old.velocity + blend * (mean_v - old.velocity),
            gradient: old.gradient + blend * (fit - old.gradient),
        });
    }

    fn before_step(&mut self) {
        let since = self.world.step - self.stage_start_step;
        let s3 = self.spec.confining_pressure;
        if self.stage == Stage::Shear
            && self.world.settings.damping_frame.is_some()
            && since.is_multiple_of(AREA_EVERY)
        {
            // Low-pass filter over MEAN_FIELD_STRAIN of axial strain.
            let interval = AREA_EVERY as f64 * self.world.dt;
            let tau = MEAN_FIELD_STRAIN / self.derived.strain_rate.max(f64::MIN_POSITIVE);
            self.update_damping_frame((interval / tau).min(1.0));
        }
        if self.stage == Stage::Confine {
            // Linear ramp to σ3 from the stresses the settled specimen carries
            // (capped at σ3), so that a packing generated below σ3 is not shocked.
            let f = ((since + 1) as f64 / CONFINE_RAMP_STEPS as f64).min(1.0);
            let (r0, a0) = self.ramp_start;
            let radial = r0 + f * (s3 - r0);
            let axial = a0 + f * (s3 - a0);
            for (k, w) in self.world.walls.iter_mut().enumerate() {
                if let WallDrive::Servo { target_stress, .. } = &mut w.drive {
                    *target_stress = if k < 2 { axial } else { radial };
                }
            }
            if let Some(load) = &mut self.world.pressure {
                load.sigma = radial;
            }
        }
        if matches!(
            self.stage,
            Stage::Confine | Stage::Consolidate | Stage::Shear
        ) && since.is_multiple_of(AREA_EVERY)
        {
            self.update_servo_areas();
        }
    }

    /// Clamped rings move with their platens: same height, same velocity.
    /// (The grains' push on them is added to their platen's load by the
    /// world, `World::attach_to_wall`: the platen stress and the servo see the
    /// whole end assembly, platen and clamped ring.)
    fn after_step(&mut self) -> Result<(), TriaxialError> {
        if let Some(m) = &self.membrane {
            let zb = self.platen_z(BOTTOM);
            let zt = self.platen_z(TOP);
            let vb = self.world.walls[BOTTOM].velocity.z;
            let vt = self.world.walls[TOP].velocity.z;
            let p = &mut self.world.particles;
            for i in m.bottom_ring.clone() {
                p.pos[i].z = zb;
                p.vel[i] = DVec3::new(0.0, 0.0, vb);
            }
            for i in m.top_ring.clone() {
                p.pos[i].z = zt;
                p.vel[i] = DVec3::new(0.0, 0.0, vt);
            }
        }
        Ok(())
    }
}

/// The critical time step of a test (SPEC §2): sqrt(m_min / k_total) of the
/// lightest grain (radius `r_min`, m) with twelve contacts — the most equal
/// spheres can have — at the largest stiffness it can meet (grain, platen,
/// membrane ball). A bound on the contacts it will have, known before any
/// contact exists, so `triax check` and the run agree.
///
/// Hertz–Mindlin grains have no stiffness before they touch: their bound
/// is the Rayleigh time step of the lightest grain,
/// T_R = π r √(ρ/G) / (0.1631 ν + 0.8766), the time a Rayleigh wave takes
/// to cross it (the usual bound of Hertzian DEM, LIGGGHTS's and EDEM's
/// check). It lies below the twelve-contact Hertz bound sqrt(m/(12 kn(δ)))
/// up to overlaps δ/r ≈ 2e-4 and above it beyond (kn grows as δ^(1/2)); the
/// safety factor (0.2 by default) keeps the step below that bound up to δ/r ≈ 0.1, far
/// past any overlap a test reaches. The platen and membrane contacts, linear,
/// keep their twelve-contact bound.
pub fn critical_time_step(spec: &TriaxialSpec, r_min: f64) -> f64 {
    let m_min = spec.density * 4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3);
    let linear = |s: &Stiffness, r2: f64| match s {
        Stiffness::HertzMindlin { .. } => 0.0,
        _ => {
            let (a, b) = s.kn_ks(r_min, r2, 0.0);
            a.max(b)
        }
    };
    let k_max = [
        linear(&spec.grain_contact.stiffness, r_min),
        linear(&spec.platen_contact.stiffness, f64::INFINITY),
        linear(
            &spec.membrane.grain_contact.stiffness,
            spec.membrane.ball_radius,
        ),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    let mut dt = (m_min / (12.0 * k_max)).sqrt();
    if let Stiffness::HertzMindlin {
        shear_modulus,
        poisson_ratio,
    } = spec.grain_contact.stiffness
    {
        dt = dt.min(rayleigh_time_step(
            r_min,
            spec.density,
            shear_modulus,
            poisson_ratio,
        ));
    }
    // Rolling resistance adds k_r = ks·R̄² to a grain's rotational stiffness
    // ks·r² per contact; R̄ < r, so at most doubles it: the step by √2.
    let rolling = if spec.grain_contact.rolling_friction > 0.0 {
        std::f64::consts::SQRT_2
    } else {
        1.0
    };
    dt / rolling
}

/// The Rayleigh time step (s) of a sphere of radius `r`, density `rho`,
/// shear modulus `g` and Poisson's ratio `nu`:
/// π r √(ρ/G) / (0.1631 ν + 0.8766).
pub fn rayleigh_time_step(r: f64, rho: f64, g: f64, nu: f64) -> f64 {
    std::f64::consts::PI * r * (rho / g).sqrt() / (0.1631 * nu + 0.8766)
}

fn bounds(pos: &[DVec3], radius: &[f64]) -> (DVec3, DVec3) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for (x, r) in pos.iter().zip(radius) {
        lo = lo.min(*x - DVec3::splat(*r));
        hi = hi.max(*x + DVec3::splat(*r));
    }
    (lo, hi)
}

/// Linear contact properties helper for specs: direct stiffness, friction, dashpots.
pub fn contact(
    kn: f64,
    ks: f64,
    friction: f64,
    damping_normal: f64,
    damping_shear: f64,
) -> ContactProps {
    ContactProps::linear(kn, ks, friction).with_damping(damping_normal, damping_shear)
}
