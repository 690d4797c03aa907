//! From the user's configuration (mm, kPa, MPa, keys of SPEC §8.1) to the
//! core's SI specifications, with the physics checks that can be made before
//! any work (SPEC §9): membrane ball radius range, explicit time step against
//! the critical one. A rigid box (`test.boundary = "rigid-box"`) is generated
//! in a square box mould of side `test.box_width_mm` and tested in it.

use std::path::Path;

use triax_core::material::{ContactProps, Stiffness};
use triax_core::membrane::{
    choose_ball_radius, BallRadius, MassScaling, MembraneError, MembraneQuantity,
};
use triax_core::specimen::generate::{GenerationFriction, GenerationSpec, Packing};
use triax_core::specimen::gradation::Gradation;
use triax_core::specimen::mould::{Mould, MouldShape};
use triax_core::triaxial::{
    membrane_load_ratio, Boundary, DampedVelocity, MembraneParams, ShearDamping, ShearRate,
    TriaxialSpec, STABLE_MEMBRANE_LOAD_RATIO,
};

use crate::config::{
    self, AutoOr, Config, ConfigError, ConfigErrors, ContactStiffness, LoadingRate, PorosityTarget,
};

/// Inertial number above which a test is not considered quasi-static (SPEC §5.3).
pub const QUASI_STATIC_INERTIAL_NUMBER: f64 = 1.0e-3;

/// The inertial number below which local damping in shear was found
/// converged by the study of docs/validation.md ("Quasi-static
/// convergence"): at 1e-4 the plateau strength of the default specimen is
/// within a few percent whatever the damping; at 3e-4 and above local
/// damping raises it by 5–15%.
pub const LOCAL_DAMPING_CONVERGED_INERTIAL_NUMBER: f64 = 1.0e-4;

/// The warning of a shear-stage damping that the convergence study found
/// not quasi-static at this inertial number, if any.
fn shear_damping_warning(cfg: &Config, inertial_number: f64) -> Option<String> {
    let alpha = cfg.test.shear_local_damping;
    let dashpots = cfg.contact.damping_normal > 0.0 || cfg.contact.damping_shear > 0.0;
    let key = "test.shear_local_damping";
    if alpha > 0.0 && inertial_number > LOCAL_DAMPING_CONVERGED_INERTIAL_NUMBER * (1.0 + 1e-9) {
        Some(format!(
            "local damping in shear ({key} = {alpha}) at I = {inertial_number:.2e}: the convergence \
             study (docs/validation.md, \"Quasi-static convergence\") found local damping, on the \
             absolute or the fluctuating velocity, rate-dependent above I = 1e-4 (default specimen: \
             q_peak 257.5 → 225.5 kPa from I = 1e-3 to 3e-4 at α = 0.7; the strength 5–15% above \
             I = 1e-4's); the default shears with contact dashpots and no local damping \
             (test.shear_local_damping = 0, contact.damping_normal = contact.damping_shear = 0.2), \
             which halving I = 1e-3 moves by 1.3% in q_peak and 0.2° in φ"
        ))
    } else if alpha == 0.0 && !dashpots {
        Some(format!(
            "the shear stage is undamped (no local damping, {key} = 0, and no contact dashpots, \
             contact.damping_normal = contact.damping_shear = 0): on the default specimen the \
             unbalanced ratio reached 0.12 in shear at I = 1e-3 (docs/validation.md, \
             \"Quasi-static convergence\"); give the contacts dashpots (the default 0.2)"
        ))
    } else {
        None
    }
}
/// Upper bound on the stress the generated packing should carry (Pa).
const GENERATION_STRESS_CAP: f64 = 10.0e3;
/// Fraction of σ3 used as the generation stress when that is smaller.
const GENERATION_STRESS_FRACTION: f64 = 0.2;

/// The configuration resolved into the core's specifications.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The specimen generation.
    pub generation: GenerationSpec,
    /// The test.
    pub triaxial: TriaxialSpec,
    /// The gradation in metres.
    pub gradation: Gradation,
    /// A note from the automatic ball-radius rule (clamping), for the log.
    pub ball_radius_note: Option<String>,
    /// Critical time step of the test (s), computed as `Triaxial::new` does.
    pub critical_dt: f64,
    /// Time step the test will use (s).
    pub dt: f64,
    /// Grain D50 the rates are computed with (m).
    pub d50: f64,
    /// Warnings found while resolving (beyond [`Config::warnings`]).
    pub warnings: Vec<String>,
}

/// The gradation in metres.
pub fn gradation_si(g: &config::Gradation) -> Gradation {
    let m = |v: &f64| v * 1e-3;
    match g {
        config::Gradation::Uniform { diameter_mm } => Gradation::Uniform {
            diameter: m(diameter_mm),
        },
        config::Gradation::Range { min_mm, max_mm } => Gradation::Range {
            min: m(min_mm),
            max: m(max_mm),
        },
        config::Gradation::Mixture {
            diameters_mm,
            volume_fractions,
        } => Gradation::Mixture {
            diameters: diameters_mm.iter().map(m).collect(),
            volume_fractions: volume_fractions.clone(),
        },
        config::Gradation::Table {
            sieve_mm,
            passing_percent,
        } => Gradation::Table {
            sieve: sieve_mm.iter().map(m).collect(),
            passing_percent: passing_percent.clone(),
        },
    }
}

/// The grain–grain stiffness law.
pub fn grain_stiffness(cfg: &Config) -> Stiffness {
    match cfg.contact.stiffness() {
        ContactStiffness::Direct {
            kn_n_per_m,
            ks_n_per_m,
        } => Stiffness::Direct {
            kn: kn_n_per_m,
            ks: ks_n_per_m,
        },
        ContactStiffness::Deformability {
            effective_modulus_pa,
            stiffness_ratio,
        } => Stiffness::Deformability {
            effective_modulus: effective_modulus_pa,
            stiffness_ratio,
        },
        ContactStiffness::HertzMindlin {
            shear_modulus_mpa,
            poisson_ratio,
        } => Stiffness::HertzMindlin {
            shear_modulus: shear_modulus_mpa * 1e6,
            poisson_ratio,
        },
    }
}

/// The specimen's mould (SI): the cylinder D x H, or for a rigid box the
/// square box of side `test.box_width_mm` (default D) and height H.
pub fn mould(cfg: &Config) -> Mould {
    let s = &cfg.specimen;
    match cfg.test.boundary {
        config::Boundary::RigidBox => Mould {
            shape: MouldShape::SquareBox,
            width: cfg.test.box_width_or(s.diameter_mm) * 1e-3,
            height: s.height_mm * 1e-3,
        },
        config::Boundary::Membrane | config::Boundary::RigidCylinder => Mould {
            shape: MouldShape::Cylinder,
            width: s.diameter_mm * 1e-3,
            height: s.height_mm * 1e-3,
        },
    }
}

/// Worker threads: the command line wins over `run.threads`.
pub fn threads(cfg: &Config, cli: Option<usize>) -> usize {
    cli.unwrap_or(cfg.run.threads)
}

/// The smallest and the median grain diameter (m): from the packing when one
/// is given, else from the gradation.
fn grain_sizes(gradation: &Gradation, packing: Option<&Packing>) -> (f64, f64) {
    match packing {
        Some(p) if !p.radius.is_empty() => {
            let d: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
            let stats = triax_core::specimen::stats::GradingStats::from_diameters(&d);
            let d_min = d.iter().cloned().fold(f64::INFINITY, f64::min);
            (d_min, stats.map_or(d_min, |s| s.d50))
        }
        _ => (gradation.d_min(), gradation.volume_quantile(0.5)),
    }
}

/// A saved packing against the configuration's mould. The mould is the
/// config's (`specimen.diameter_mm`, `height_mm`, or the box): the packing
/// must fill it — every grain inside it, up to its top — or the test would
/// start from a specimen of another size (platens, membrane and shear rate
/// are set from the mould). The porosity and the gradation are the
/// packing's own; the config's are reported as unused where they differ.
/// Grains outside by orders of magnitude (millimetres written for metres),
/// all at one point, or overlapping beyond any packing of spheres are
/// named as such.
fn check_packing(
    cfg: &Config,
    mould: &Mould,
    gradation: &Gradation,
    p: &Packing,
    errors: &mut Vec<ConfigError>,
    warnings: &mut Vec<String>,
) {
    let key = "specimen.packing_file";
    let shown = format!("\"{}\"", cfg.specimen.packing_file);
    let n = p.radius.len();
    let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
    let (half, height) = (0.5 * mould.width, mould.height);
    // Lateral reach (radius of a cylinder, half side of a box) and the z range.
    let mut reach = 0.0f64;
    let (mut z_lo, mut z_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut c_lo, mut c_hi) = (
        triax_core::DVec3::splat(f64::INFINITY),
        triax_core::DVec3::splat(f64::NEG_INFINITY),
    );
    for (x, &r) in p.pos.iter().zip(&p.radius) {
        let lateral = match mould.shape {
            MouldShape::Cylinder => x.x.hypot(x.y),
            MouldShape::SquareBox => x.x.abs().max(x.y.abs()),
        };
        reach = reach.max(lateral + r);
        z_lo = z_lo.min(x.z - r);
        z_hi = z_hi.max(x.z + r);
        c_lo = c_lo.min(*x);
        c_hi = c_hi.max(*x);
    }
    let mm = |v: f64| format!("{:.2}", v * 1e3);
    let mould_text = format!(
        "the config's mould ({} {} mm x {} mm: specimen.diameter_mm, specimen.height_mm{})",
        mould.shape.name(),
        mm(mould.width),
        mm(height),
        if mould.shape == MouldShape::SquareBox {
            ", test.box_width_mm"
        } else {
            ""
        }
    );
    if n > 1 && (c_hi - c_lo).max_element() < 1e-12 {
        errors.push(ConfigError::invalid(
            key,
            &shown,
            format!("a packing of distinct grains; its {n} grain centres are all at one point"),
        ));
        return;
    }
    let size = reach.max(z_hi.abs()).max(z_lo.abs());
    if size > 100.0 * half.max(height) {
        errors.push(ConfigError::invalid(
            key,
            &shown,
            format!(
                "coordinates and radii in metres (packing.csv's unit); its grains reach {} m \
                 from the axis, {} times {mould_text}: written in millimetres?",
                reach,
                (reach / half).round()
            ),
        ));
        return;
    }
    // Grains may press into the mould's walls by a fraction of a radius.
    let tol = 0.5 * r_max;
    let outside = reach > half + tol || z_lo < -tol || z_hi > height + tol;
    let short = z_hi < height - 2.0 * r_max || reach < half - 2.0 * r_max;
    if outside || short {
        errors.push(ConfigError::invalid(
            key,
            &shown,
            format!(
                "a packing that fills {mould_text}; its grains reach {} mm from the axis and \
                 span z = {} to {} mm{}: set specimen.diameter_mm and specimen.height_mm to the \
                 mould it was generated in (its specimen.json says)",
                mm(reach),
                mm(z_lo),
                mm(z_hi),
                if outside {
                    ", outside it"
                } else {
                    ", short of its walls or top"
                }
            ),
        ));
        return;
    }
    let solid: f64 = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let volume = match mould.shape {
        MouldShape::Cylinder => std::f64::consts::PI * half * half * height,
        MouldShape::SquareBox => mould.width * mould.width * height,
    };
    let fraction = solid / volume;
    if fraction > 0.74 {
        errors.push(ConfigError::invalid(
            key,
            &shown,
            format!(
                "a packing of spheres; its solid fraction in the mould is {fraction:.3}, above \
                 0.74 (the densest packing of equal spheres): its grains overlap"
            ),
        ));
        return;
    }
    let porosity = 1.0 - fraction;
    match cfg.specimen.porosity_target() {
        PorosityTarget::Porosity(n) if (porosity - n).abs() > 0.005 => warnings.push(format!(
            "specimen.porosity = {n} is not used: the test starts from the packing's porosity, \
             {porosity:.4} in the mould"
        )),
        PorosityTarget::AboveJamming(dn) => warnings.push(format!(
            "specimen.porosity_above_jamming = {dn} is not used: the test starts from the \
             packing's porosity, {porosity:.4} in the mould"
        )),
        PorosityTarget::Porosity(_) => {}
    }
    let d: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
    if let Some(stats) = triax_core::specimen::stats::GradingStats::from_diameters(&d) {
        let target = gradation.volume_quantile(0.5);
        if (stats.d50 / target - 1.0).abs() > 0.02 {
            warnings.push(format!(
                "specimen.gradation (d50 {} mm) is not used: the test's grains are the \
                 packing's (d50 {} mm)",
                mm(target),
                mm(stats.d50)
            ));
        }
    }
}

/// Critical time step of a test: the core's, so `check`, `run` and
/// `Triaxial::new` agree (SPEC §2).
pub use triax_core::triaxial::critical_time_step;

/// Resolves a validated configuration. `packing` is the saved packing the test
/// will start from, when `specimen.packing_file` is set. Every problem found is
/// returned at once, each naming its key.
pub fn resolve(
    cfg: &Config,
    threads_cli: Option<usize>,
    packing: Option<&Packing>,
) -> Result<Resolved, ConfigErrors> {
    let mut errors = Vec::new();
    let mut warnings = Vec::new();
    let s = &cfg.specimen;
    let mould = mould(cfg);
    // The specimen's diameter, or the side of a box.
    let diameter = mould.width;
    let height = mould.height;
    let radius = 0.5 * diameter;
    let gradation = gradation_si(&s.gradation);
    let threads = threads(cfg, threads_cli);
    let sigma3 = cfg.test.confining_pressure_kpa * 1e3;
    let (d_min, d50) = grain_sizes(&gradation, packing);
    if let Some(p) = packing {
        check_packing(cfg, &mould, &gradation, p, &mut errors, &mut warnings);
    }

    let boundary = match cfg.test.boundary {
        config::Boundary::Membrane => Boundary::Membrane,
        config::Boundary::RigidCylinder => Boundary::RigidCylinder,
        config::Boundary::RigidBox => Boundary::RigidBox,
    };

    // Membrane ball radius (SPEC §4.2).
    let requested = match cfg.membrane.ball_radius_mm {
        AutoOr::Auto => BallRadius::Auto,
        AutoOr::Value(v) => BallRadius::Explicit(v * 1e-3),
    };
    let (ball_radius, ball_radius_note) = match choose_ball_radius(requested, radius, d_min) {
        // The note on the automatic rule concerns the membrane only.
        Ok((r, note)) => (r, note.filter(|_| boundary == Boundary::Membrane)),
        Err(e) => {
            if boundary == Boundary::Membrane {
                errors.push(membrane_error(&e));
            }
            // A placeholder inside the allowed range, so the other checks go on.
            (radius / 35.0, None)
        }
    };

    let grain_contact = ContactProps {
        stiffness: grain_stiffness(cfg),
        friction: cfg.contact.friction,
        damping_normal: cfg.contact.damping_normal,
        damping_shear: cfg.contact.damping_shear,
        rolling_friction: cfg.contact.rolling_friction,
    };
    let platen_contact = ContactProps::linear(
        cfg.platen.kn_n_per_m,
        cfg.platen.ks_n_per_m,
        cfg.platen.friction,
    );
    let membrane_kn = cfg.membrane.kn_n_per_m;
    let membrane = MembraneParams {
        young_modulus: cfg.membrane.young_modulus_mpa * 1e6,
        thickness: cfg.membrane.thickness_mm * 1e-3,
        poisson: cfg.membrane.poisson_ratio,
        ball_radius,
        density: cfg.membrane.density_kg_m3,
        mass_scaling: match cfg.membrane.mass_scaling {
            AutoOr::Auto => MassScaling::Auto,
            AutoOr::Value(f) => MassScaling::Factor(f),
        },
        tensile_strength: cfg.membrane.bond_normal_strength_n,
        shear_strength: cfg.membrane.bond_shear_strength_n,
        grain_contact: ContactProps::linear(membrane_kn, membrane_kn, cfg.membrane.friction),
    };

    if boundary == Boundary::Membrane {
        let ratio = membrane_load_ratio(sigma3, d50, membrane.young_modulus, membrane.thickness);
        if ratio > STABLE_MEMBRANE_LOAD_RATIO {
            warnings.push(format!(
                "σ3·d50/(E·t) = {ratio:.2} (test.confining_pressure_kpa = {}, d50 = {:.3} mm, \
                 membrane E·t = {:.3} N/m) is above {STABLE_MEMBRANE_LOAD_RATIO}: the pressure \
                 may push the membrane into the pores and under the edge grains until it runs \
                 away (the run then stops with a diagnostic); a thicker or stiffer membrane \
                 (membrane.thickness_mm, membrane.young_modulus_mpa) keeps it below",
                sigma3 * 1e-3,
                d50 * 1e3,
                membrane.young_modulus * membrane.thickness
            ));
        }
    }

    let (rate, shear_inertial_number) = match cfg.test.loading_rate() {
        LoadingRate::InertialNumber(i) => (ShearRate::InertialNumber(i), i),
        LoadingRate::PlatenSpeedMmS(v) => {
            let i = 2.0 * v * 1e-3 / height * d50 * (s.density_kg_m3 / sigma3).sqrt();
            if i > QUASI_STATIC_INERTIAL_NUMBER {
                warnings.push(format!(
                    "test.platen_speed_mm_s = {v} gives an inertial number I = {i:.2e} > 1e-3: \
                     the test may not be quasi-static (set test.inertial_number instead, or a \
                     lower speed)"
                ));
            }
            (ShearRate::PlatenSpeed(v * 1e-3), i)
        }
    };
    warnings.extend(shear_damping_warning(cfg, shear_inertial_number));

    let triaxial = TriaxialSpec {
        diameter,
        height,
        density: s.density_kg_m3,
        grain_contact,
        platen_contact,
        membrane,
        boundary,
        confining_pressure: sigma3,
        final_axial_strain: cfg.test.final_axial_strain,
        rate,
        local_damping: cfg.test.local_damping,
        shear_damping: ShearDamping {
            local_damping: cfg.test.shear_local_damping,
            velocity: match cfg.test.shear_damping_velocity {
                config::DampingVelocity::Absolute => DampedVelocity::Absolute,
                config::DampingVelocity::Fluctuating => DampedVelocity::Fluctuating,
            },
        },
        time_step_safety: cfg.run.time_step_safety,
        time_step: cfg.run.time_step_s,
        unbalanced_ratio: cfg.run.unbalanced_ratio,
        record_every_axial_strain: cfg.run.record_every_axial_strain,
        snapshots: cfg.run.snapshots as usize,
        max_steps_per_stage: cfg.run.max_steps_per_stage,
        threads,
    };

    let critical_dt = critical_time_step(&triaxial, 0.5 * d_min);
    let auto_dt = cfg.run.time_step_safety * critical_dt;
    let dt = match cfg.run.time_step_s {
        Some(given) if given > critical_dt => {
            errors.push(ConfigError::invalid(
                "run.time_step_s",
                format!("{given:e}"),
                format!(
                    "at most the critical time step {critical_dt:.4e} s ({} of the lightest \
                     grain, d_min = {:.4} mm); or leave it out for {auto_dt:.4e} s \
                     (run.time_step_safety = {})",
                    match cfg.contact.model {
                        config::ContactModel::Linear => "sqrt(m_min/(12 k_max))",
                        config::ContactModel::HertzMindlin =>
                            "sqrt(m_min/(12 k_max)) of its linear contacts, or its Rayleigh time step",
                    },
                    d_min * 1e3,
                    cfg.run.time_step_safety
                ),
            ));
            given
        }
        Some(given) => given,
        None => auto_dt,
    };

    // Generation at the test's stiffness, so overlaps match (deformability:
    // the stiffness of two median grains; Hertz–Mindlin: their tangent
    // stiffness under σ3·d50², the order of a contact's mean force).
    let (grain_kn, grain_ks) =
        grain_contact
            .stiffness
            .kn_ks(0.5 * d50, 0.5 * d50, sigma3 * d50 * d50);
    let generation = GenerationSpec {
        diameter,
        mould: mould.shape,
        height,
        porosity: s.porosity_estimate(),
        porosity_above_jamming: s.porosity_above_jamming,
        gradation: gradation.clone(),
        density: s.density_kg_m3,
        seed: s.seed,
        grain_kn,
        grain_ks,
        wall_kn: cfg.platen.kn_n_per_m,
        friction: match cfg.run.generation_friction {
            AutoOr::Auto => GenerationFriction::Auto,
            AutoOr::Value(mu) => GenerationFriction::Fixed(mu),
        },
        target_stress: GENERATION_STRESS_CAP.min(GENERATION_STRESS_FRACTION * sigma3),
        // Generation only has to hand a packing at rest to the test: it stops
        // at ten times the run's threshold, and the settle stage then brings
        // the specimen to the run's threshold with the test's friction.
        unbalanced_ratio: 10.0 * cfg.run.unbalanced_ratio,
        max_steps: cfg.run.max_steps_per_stage,
        time_step_safety: cfg.run.time_step_safety,
        threads,
    };

    if errors.is_empty() {
        Ok(Resolved {
            generation,
            triaxial,
            gradation,
            ball_radius_note,
            critical_dt,
            dt,
            d50,
            warnings,
        })
    } else {
        Err(ConfigErrors(errors))
    }
}

/// A membrane parameter error as a config error: the key the quantity is
/// read from, the value in that key's unit, and what is allowed.
fn membrane_error(e: &MembraneError) -> ConfigError {
    let key = match e {
        MembraneError::PoissonRatio { .. } => "membrane.poisson_ratio",
        MembraneError::BallRadius { .. } => "membrane.ball_radius_mm",
        MembraneError::NotPositive { quantity, .. } => match quantity {
            MembraneQuantity::YoungModulus => "membrane.young_modulus_mpa",
            MembraneQuantity::Thickness => "membrane.thickness_mm",
            MembraneQuantity::Density => "membrane.density_kg_m3",
            MembraneQuantity::BallRadius => "membrane.ball_radius_mm",
            MembraneQuantity::MassScaling => "membrane.mass_scaling",
            MembraneQuantity::BondTensileStrength => "membrane.bond_normal_strength_n",
            MembraneQuantity::BondShearStrength => "membrane.bond_shear_strength_n",
            MembraneQuantity::SpecimenDiameter => "specimen.diameter_mm",
            MembraneQuantity::SpecimenHeight => "specimen.height_mm",
            MembraneQuantity::SmallestGrainDiameter => "specimen.gradation",
            // Not read from a key: derived from the contacts.
            MembraneQuantity::GrainTimeStep => "contact",
        },
    };
    ConfigError::invalid(key, e.value().to_string(), e.allowed())
}

/// Reads a packing file: a `packing.csv` written by `triax generate`
/// (`id,x,y,z,r`), a YADE `textExt` file or a LAMMPS/LIGGGHTS dump (metres;
/// [`crate::packing_io`]). Errors name `specimen.packing_file`.
pub fn read_packing(path: &Path) -> Result<Packing, ConfigError> {
    let key = "specimen.packing_file";
    let shown = format!("\"{}\"", path.display());
    crate::packing_io::read(path).map_err(|e| {
        ConfigError::invalid(
            key,
            &shown,
            format!(
                "a packing in metres: a packing.csv from `triax generate` (id,x,y,z,r), a YADE \
                 textExt file (x y z r) or a LAMMPS dump (ITEM: ATOMS with x y z radius); {e:#}"
            ),
        )
    })
}
