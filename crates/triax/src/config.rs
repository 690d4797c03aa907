//! The TOML configuration of one test (SPEC §8.1) and its validation (SPEC §9).
//!
//! Loading goes through four passes so that the user sees *every* mistake at
//! once, not one per attempt:
//!
//! 1. the file is parsed as a plain [`toml::Value`] (malformed TOML is reported
//!    with line and column);
//! 2. `--set key=value` overrides are applied to that tree;
//! 3. the tree is walked against the key schema [`SCHEMA`]: unknown keys (with
//!    the nearest valid key as a suggestion) and values of the wrong type are
//!    reported and removed, so that the rest can still be read;
//! 4. the cleaned tree is deserialized into [`Config`] and
//!    [`Config::validate`] checks every value.
//!
//! The schema is also the single source of the commented default file printed
//! by `triax config` ([`default_toml_with_comments`]) and of the resolved
//! `config.toml` written into each run folder ([`Config::to_toml`]).

// Part of the CLI's public surface; the lead wires the remaining users.
#![allow(dead_code)]
// `!(v > 0.0)` is deliberate throughout the checks: it rejects NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer, Serialize, Serializer};

// ---------------------------------------------------------------------------
// The configuration structs
// ---------------------------------------------------------------------------

/// The whole configuration of one triaxial test (SPEC §8.1). All lengths in
/// the key names' units (mm), converted to SI by the caller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The granular specimen.
    pub specimen: SpecimenConfig,
    /// Particle–particle contacts (linear model).
    pub contact: ContactConfig,
    /// Platens and mould against particles.
    pub platen: PlatenConfig,
    /// The flexible membrane of bonded balls.
    pub membrane: MembraneConfig,
    /// The loading: confinement, shear rate, stop strain.
    pub test: TestConfig,
    /// Numerical and bookkeeping settings.
    pub run: RunConfig,
}

/// `[specimen]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpecimenConfig {
    /// Specimen (mould) diameter D, mm.
    pub diameter_mm: f64,
    /// Specimen (mould) height H, mm.
    pub height_mm: f64,
    /// Target porosity n (void volume / total volume); default 0.38.
    /// Absent when `porosity_above_jamming` is given. Use
    /// [`SpecimenConfig::porosity_target`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub porosity: Option<f64>,
    /// Instead of `porosity`: the target as the gradation's jamming porosity
    /// in the mould (measured first, at generation) plus this Δn.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub porosity_above_jamming: Option<f64>,
    /// Grain density, kg/m³.
    pub density_kg_m3: f64,
    /// Seed of the random generator; the same seed gives the same specimen.
    pub seed: u64,
    /// A saved `packing.csv` to start from instead of generating; empty = generate.
    /// A relative path in a config file is resolved against the file's folder.
    pub packing_file: String,
    /// The grain-size distribution.
    pub gradation: Gradation,
}

impl Default for SpecimenConfig {
    fn default() -> Self {
        Self {
            diameter_mm: 70.0,
            height_mm: 140.0,
            porosity: Some(DEFAULT_POROSITY),
            porosity_above_jamming: None,
            density_kg_m3: 2650.0,
            seed: 1,
            packing_file: String::new(),
            gradation: Gradation::default(),
        }
    }
}

/// The target porosity when none is given.
pub const DEFAULT_POROSITY: f64 = 0.38;

/// What `triax check` assumes for a specimen whose target is relative to its
/// jamming porosity, before that is measured: the jamming porosity of the
/// reference study's gradations in its 70 mm × 140 mm mould lies between
/// 0.383 and 0.423 (docs/validation.md, "Specimen generation").
pub const JAMMING_POROSITY_GUESS: f64 = 0.40;

/// How the target porosity is given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PorosityTarget {
    /// A porosity n.
    Porosity(f64),
    /// The gradation's jamming porosity in the mould plus Δn.
    AboveJamming(f64),
}

impl SpecimenConfig {
    /// The target porosity in use.
    pub fn porosity_target(&self) -> PorosityTarget {
        match (self.porosity_above_jamming, self.porosity) {
            (Some(dn), None) => PorosityTarget::AboveJamming(dn),
            (_, n) => PorosityTarget::Porosity(n.unwrap_or(DEFAULT_POROSITY)),
        }
    }

    /// The target porosity, or before generation a guess of it for a
    /// target relative to jamming ([`JAMMING_POROSITY_GUESS`] + Δn): what
    /// estimates of the grain count use.
    pub fn porosity_estimate(&self) -> f64 {
        match self.porosity_target() {
            PorosityTarget::Porosity(n) => n,
            PorosityTarget::AboveJamming(dn) => JAMMING_POROSITY_GUESS + dn,
        }
    }

    fn normalize(&mut self) {
        if self.porosity_above_jamming.is_none() {
            self.porosity.get_or_insert(DEFAULT_POROSITY);
        }
    }
}

/// `[specimen.gradation]`: the grain-size distribution, by volume (as a sieve
/// analysis). The `kind` key selects the variant; each variant has its own keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Gradation {
    /// One diameter.
    Uniform {
        /// Grain diameter, mm.
        #[serde(default = "default_uniform_diameter_mm")]
        diameter_mm: f64,
    },
    /// Diameters drawn between `min_mm` and `max_mm`, uniform by volume.
    Range {
        /// Smallest diameter, mm.
        min_mm: f64,
        /// Largest diameter, mm.
        max_mm: f64,
    },
    /// Several diameters with their volume fractions.
    Mixture {
        /// The diameters, mm.
        diameters_mm: Vec<f64>,
        /// Volume fraction of each diameter; they sum to 1.
        volume_fractions: Vec<f64>,
    },
    /// A grain-size distribution curve: sieve sizes (increasing) with the
    /// percentage (by volume) passing each.
    Table {
        /// Sieve openings, mm, strictly increasing.
        sieve_mm: Vec<f64>,
        /// Percent passing each sieve, non-decreasing from 0 to 100.
        passing_percent: Vec<f64>,
    },
}

fn default_uniform_diameter_mm() -> f64 {
    8.0
}

impl Default for Gradation {
    fn default() -> Self {
        Gradation::Uniform {
            diameter_mm: default_uniform_diameter_mm(),
        }
    }
}

impl Gradation {
    /// The `kind` string of this variant.
    pub fn kind(&self) -> &'static str {
        match self {
            Gradation::Uniform { .. } => "uniform",
            Gradation::Range { .. } => "range",
            Gradation::Mixture { .. } => "mixture",
            Gradation::Table { .. } => "table",
        }
    }

    /// Largest grain diameter present, mm (NaN for an empty list).
    pub fn d_max_mm(&self) -> f64 {
        match self {
            Gradation::Uniform { diameter_mm } => *diameter_mm,
            Gradation::Range { max_mm, .. } => *max_mm,
            Gradation::Mixture { diameters_mm, .. } => {
                diameters_mm.iter().copied().fold(f64::NAN, f64::max)
            }
            Gradation::Table { sieve_mm, .. } => sieve_mm.last().copied().unwrap_or(f64::NAN),
        }
    }

    /// Smallest grain diameter present, mm (NaN for an empty list).
    pub fn d_min_mm(&self) -> f64 {
        match self {
            Gradation::Uniform { diameter_mm } => *diameter_mm,
            Gradation::Range { min_mm, .. } => *min_mm,
            Gradation::Mixture { diameters_mm, .. } => {
                diameters_mm.iter().copied().fold(f64::NAN, f64::min)
            }
            Gradation::Table { sieve_mm, .. } => sieve_mm.first().copied().unwrap_or(f64::NAN),
        }
    }
}

/// The keys each gradation kind accepts (besides `kind`), in file order.
fn gradation_keys(kind: &str) -> &'static [&'static str] {
    match kind {
        "uniform" => &["diameter_mm"],
        "range" => &["min_mm", "max_mm"],
        "mixture" => &["diameters_mm", "volume_fractions"],
        "table" => &["sieve_mm", "passing_percent"],
        _ => &[],
    }
}

/// `[contact]`: specimen particle against specimen particle.
///
/// The linear model (`model = "linear"`, the default) takes its stiffness in
/// one of two ways, chosen by which keys are present:
/// - **direct**: `kn_n_per_m`, `ks_n_per_m` (each defaults to 1e6 N/m);
/// - **deformability**: `effective_modulus_pa` and `stiffness_ratio`, both
///   required, and then `kn_n_per_m`/`ks_n_per_m` must be absent.
///
/// Hertz–Mindlin (`model = "hertz-mindlin"`) takes the grains' solid
/// `shear_modulus_mpa` and `poisson_ratio`, both required, and none of the
/// linear stiffness keys.
///
/// Use [`ContactConfig::stiffness`] for the resolved choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactConfig {
    /// The contact law.
    pub model: ContactModel,
    /// Normal stiffness kn, N/m (direct method).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kn_n_per_m: Option<f64>,
    /// Shear stiffness ks, N/m (direct method).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks_n_per_m: Option<f64>,
    /// Effective modulus E*, Pa (deformability method: kn = π r² E* / (R1 + R2)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effective_modulus_pa: Option<f64>,
    /// Normal-to-shear stiffness ratio κ* = kn/ks (deformability method).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness_ratio: Option<f64>,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Normal critical-damping ratio βn.
    pub damping_normal: f64,
    /// Shear critical-damping ratio βs.
    pub damping_shear: f64,
    /// Rolling friction coefficient μ_r (PFC `rrlinear`); 0 = none.
    pub rolling_friction: f64,
    /// Shear modulus G of the grains' solid, MPa (Hertz–Mindlin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_modulus_mpa: Option<f64>,
    /// Poisson's ratio ν of the grains' solid (Hertz–Mindlin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poisson_ratio: Option<f64>,
}

/// The grain–grain contact law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ContactModel {
    /// PFC's linear model (constant kn, ks).
    #[default]
    Linear,
    /// Hertz–Mindlin (PFC `hertz`, YADE `HertzMindlin`).
    HertzMindlin,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            model: ContactModel::Linear,
            kn_n_per_m: Some(DEFAULT_STIFFNESS_N_PER_M),
            ks_n_per_m: Some(DEFAULT_STIFFNESS_N_PER_M),
            effective_modulus_pa: None,
            stiffness_ratio: None,
            friction: 0.5,
            damping_normal: DEFAULT_CONTACT_DAMPING,
            damping_shear: DEFAULT_CONTACT_DAMPING,
            rolling_friction: 0.0,
            shear_modulus_mpa: None,
            poisson_ratio: None,
        }
    }
}

const DEFAULT_STIFFNESS_N_PER_M: f64 = 1.0e6;

/// How the particle contact stiffness is specified (resolved from [`ContactConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactStiffness {
    /// kn and ks in N/m.
    Direct {
        /// Normal stiffness, N/m.
        kn_n_per_m: f64,
        /// Shear stiffness, N/m.
        ks_n_per_m: f64,
    },
    /// kn = π r² E*/(R1 + R2), r the smaller radius; ks = kn/κ*.
    Deformability {
        /// E*, Pa.
        effective_modulus_pa: f64,
        /// κ* = kn/ks.
        stiffness_ratio: f64,
    },
    /// Hertz–Mindlin: the grains' solid.
    HertzMindlin {
        /// G, MPa.
        shear_modulus_mpa: f64,
        /// ν.
        poisson_ratio: f64,
    },
}

impl ContactConfig {
    /// The stiffness method in use. Call on a loaded (or default) config; a
    /// hand-built config with a missing deformability key falls back to direct
    /// defaults for the missing direct keys.
    pub fn stiffness(&self) -> ContactStiffness {
        if self.model == ContactModel::HertzMindlin {
            return ContactStiffness::HertzMindlin {
                shear_modulus_mpa: self.shear_modulus_mpa.unwrap_or(f64::NAN),
                poisson_ratio: self.poisson_ratio.unwrap_or(f64::NAN),
            };
        }
        match (self.effective_modulus_pa, self.stiffness_ratio) {
            (Some(e), Some(k)) => ContactStiffness::Deformability {
                effective_modulus_pa: e,
                stiffness_ratio: k,
            },
            _ => ContactStiffness::Direct {
                kn_n_per_m: self.kn_n_per_m.unwrap_or(DEFAULT_STIFFNESS_N_PER_M),
                ks_n_per_m: self.ks_n_per_m.unwrap_or(DEFAULT_STIFFNESS_N_PER_M),
            },
        }
    }

    fn uses_deformability(&self) -> bool {
        self.effective_modulus_pa.is_some() || self.stiffness_ratio.is_some()
    }

    /// Fill the direct-method defaults when the linear model's deformability
    /// method is not used.
    fn normalize(&mut self) {
        if self.model == ContactModel::Linear && !self.uses_deformability() {
            self.kn_n_per_m.get_or_insert(DEFAULT_STIFFNESS_N_PER_M);
            self.ks_n_per_m.get_or_insert(DEFAULT_STIFFNESS_N_PER_M);
        }
    }
}

/// `[platen]`: platens (and the mould during generation) against particles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlatenConfig {
    /// Normal stiffness, N/m.
    pub kn_n_per_m: f64,
    /// Shear stiffness, N/m.
    pub ks_n_per_m: f64,
    /// Friction coefficient.
    pub friction: f64,
}

impl Default for PlatenConfig {
    fn default() -> Self {
        Self {
            kn_n_per_m: 1.0e6,
            ks_n_per_m: 1.0e6,
            friction: 0.0,
        }
    }
}

/// `[membrane]`: the flexible membrane (SPEC §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MembraneConfig {
    /// Young's modulus of the rubber E, MPa (1.4 MPa: latex).
    pub young_modulus_mpa: f64,
    /// Rubber thickness t, mm.
    pub thickness_mm: f64,
    /// Poisson's ratio ν of the rubber; the lattice needs −1 < ν < 1/3.
    pub poisson_ratio: f64,
    /// Membrane ball radius r_m, mm, or `auto` (one third of the smallest
    /// grain diameter, clamped so that R/r_m lies in [35, 100]).
    pub ball_radius_mm: AutoOr,
    /// Membrane ball against particle friction.
    pub friction: f64,
    /// Membrane ball against particle normal (and shear) stiffness, N/m.
    pub kn_n_per_m: f64,
    /// Membrane ball material density, kg/m³ (before mass scaling).
    pub density_kg_m3: f64,
    /// Membrane ball mass factor, or `auto` (chosen so that the membrane does
    /// not dictate the time step; the factor used is reported).
    pub mass_scaling: AutoOr,
    /// Tensile strength of a membrane bond, N (`inf` = never breaks).
    pub bond_normal_strength_n: f64,
    /// Shear strength of a membrane bond, N (`inf` = never breaks).
    pub bond_shear_strength_n: f64,
}

impl Default for MembraneConfig {
    fn default() -> Self {
        Self {
            young_modulus_mpa: 1.4,
            thickness_mm: 0.3,
            poisson_ratio: 0.3,
            ball_radius_mm: AutoOr::Auto,
            friction: 0.0,
            kn_n_per_m: 1.0e6,
            density_kg_m3: 1000.0,
            mass_scaling: AutoOr::Auto,
            bond_normal_strength_n: f64::INFINITY,
            bond_shear_strength_n: f64::INFINITY,
        }
    }
}

/// The lateral boundary of the specimen during consolidation and shear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    /// The flexible bonded-ball membrane (SPEC §4).
    #[default]
    Membrane,
    /// A rigid cylindrical wall, servo-controlled in radius to σ3.
    RigidCylinder,
    /// Four rigid planar walls (a square box of side `box_width_mm`), servo-controlled to σ3.
    RigidBox,
}

/// What velocity the local damping of the shear stage opposes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DampingVelocity {
    /// The absolute velocity (PFC's local damping).
    #[default]
    Absolute,
    /// The velocity relative to the specimen's mean deformation field.
    Fluctuating,
}

/// `[test]`: the loading.
///
/// The shear rate is given either by `inertial_number` (default 1e-3) or by
/// `platen_speed_mm_s`, never both. Use [`TestConfig::loading_rate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TestConfig {
    /// Confining pressure σ3, kPa.
    pub confining_pressure_kpa: f64,
    /// Axial strain ε1 at which shear stops (fraction).
    pub final_axial_strain: f64,
    /// Target inertial number I = ε̇ d50 sqrt(ρ/σ3); sets the platen speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertial_number: Option<f64>,
    /// Speed of each platen, mm/s (instead of `inertial_number`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platen_speed_mm_s: Option<f64>,
    /// PFC local non-viscous damping α of the stages before shear.
    pub local_damping: f64,
    /// Local damping α of the shear stage (default 0: the contact dashpots
    /// damp the shear).
    pub shear_local_damping: f64,
    /// What velocity the local damping opposes in shear.
    pub shear_damping_velocity: DampingVelocity,
    /// Lateral boundary.
    pub boundary: Boundary,
    /// Side of the square box, mm (rigid-box only; default: the specimen diameter).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_width_mm: Option<f64>,
}

const DEFAULT_INERTIAL_NUMBER: f64 = 1.0e-3;
/// The default shear protocol (docs/validation.md, "Quasi-static
/// convergence"): contact dashpots and no local damping in shear.
const DEFAULT_SHEAR_LOCAL_DAMPING: f64 = 0.0;
/// See [`DEFAULT_SHEAR_LOCAL_DAMPING`].
pub const DEFAULT_CONTACT_DAMPING: f64 = 0.2;

impl Default for TestConfig {
    fn default() -> Self {
        Self {
            confining_pressure_kpa: 150.0,
            final_axial_strain: 0.06,
            inertial_number: Some(DEFAULT_INERTIAL_NUMBER),
            platen_speed_mm_s: None,
            local_damping: 0.7,
            shear_local_damping: DEFAULT_SHEAR_LOCAL_DAMPING,
            shear_damping_velocity: DampingVelocity::Absolute,
            boundary: Boundary::Membrane,
            box_width_mm: None,
        }
    }
}

/// How the shear rate is specified (resolved from [`TestConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadingRate {
    /// Target inertial number.
    InertialNumber(f64),
    /// Speed of each platen, mm/s.
    PlatenSpeedMmS(f64),
}

impl TestConfig {
    /// The shear-rate specification in use.
    pub fn loading_rate(&self) -> LoadingRate {
        match (self.platen_speed_mm_s, self.inertial_number) {
            (Some(v), None) => LoadingRate::PlatenSpeedMmS(v),
            (_, i) => LoadingRate::InertialNumber(i.unwrap_or(DEFAULT_INERTIAL_NUMBER)),
        }
    }

    /// Side of the rigid box, mm (the specimen diameter unless given).
    pub fn box_width_or(&self, specimen_diameter_mm: f64) -> f64 {
        self.box_width_mm.unwrap_or(specimen_diameter_mm)
    }

    fn normalize(&mut self) {
        if self.platen_speed_mm_s.is_none() {
            self.inertial_number.get_or_insert(DEFAULT_INERTIAL_NUMBER);
        }
    }
}

/// `[run]`: numerics and bookkeeping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Name of the test (output folder `runs/<name>-<time>`).
    pub name: String,
    /// Safety factor on the critical time step.
    pub time_step_safety: f64,
    /// Explicit time step, s (must not exceed the critical one); absent = automatic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_s: Option<f64>,
    /// Unbalanced-force ratio below which a stage is in equilibrium.
    pub unbalanced_ratio: f64,
    /// Axial-strain interval between two records of `timeseries.csv` during shear.
    pub record_every_axial_strain: f64,
    /// Number of VTK snapshots during shear.
    pub snapshots: u32,
    /// Minutes of wall time between checkpoints (0 = no periodic checkpoint).
    pub checkpoint_every_min: f64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// Friction used while generating the specimen, or `auto` (bisection).
    pub generation_friction: AutoOr,
    /// Step limit of any stage; reaching it is reported as not converged.
    pub max_steps_per_stage: u64,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            name: "triaxial".to_string(),
            time_step_safety: 0.2,
            time_step_s: None,
            unbalanced_ratio: 1.0e-3,
            record_every_axial_strain: 1.0e-3,
            snapshots: 12,
            checkpoint_every_min: 5.0,
            threads: 0,
            generation_friction: AutoOr::Auto,
            max_steps_per_stage: 2_000_000,
        }
    }
}

/// A value that is either `"auto"` or a number.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AutoOr {
    /// Chosen by the program (and reported).
    #[default]
    Auto,
    /// Given by the user.
    Value(f64),
}

impl AutoOr {
    /// The number, if one was given.
    pub fn value(self) -> Option<f64> {
        match self {
            AutoOr::Auto => None,
            AutoOr::Value(v) => Some(v),
        }
    }
}

impl Serialize for AutoOr {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            AutoOr::Auto => s.serialize_str("auto"),
            AutoOr::Value(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for AutoOr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = AutoOr;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"auto\" or a number")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<AutoOr, E> {
                if v == "auto" {
                    Ok(AutoOr::Auto)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<AutoOr, E> {
                Ok(AutoOr::Value(v as f64))
            }
        }
        d.deserialize_any(Visitor)
    }
}

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

/// What is wrong with one key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The value is out of its allowed range or inconsistent with others.
    Invalid,
    /// No such key; `allowed` carries the suggestion.
    UnknownKey,
    /// The value has the wrong TOML type; `allowed` says which is expected.
    WrongType,
    /// A required key is absent.
    Missing,
    /// Malformed TOML; `key` is `file:line:col`, `allowed` the parser's message.
    Syntax,
    /// The file cannot be read; `key` is the path.
    Io,
}

/// One bad input: the key, the value given, and what is allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    /// Dotted key path (`specimen.porosity`), or the file location for syntax/io errors.
    pub key: String,
    /// The value as written (TOML syntax), empty when not applicable.
    pub value: String,
    /// What is allowed (or the suggestion, for unknown keys).
    pub allowed: String,
    /// The kind of problem; selects the wording of the message.
    pub kind: ErrorKind,
}

impl ConfigError {
    /// An out-of-range or inconsistent value.
    pub fn invalid(key: &str, value: impl fmt::Display, allowed: impl Into<String>) -> Self {
        Self {
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
            kind: ErrorKind::Invalid,
        }
    }

    fn with_kind(
        kind: ErrorKind,
        key: &str,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self {
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
            kind,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self.kind {
            ErrorKind::Invalid => {
                write!(f, "{} = {}: allowed {}", self.key, self.value, self.allowed)
            }
            ErrorKind::UnknownKey => {
                write!(
                    f,
                    "{} = {}: unknown key; {}",
                    self.key, self.value, self.allowed
                )
            }
            ErrorKind::WrongType => write!(
                f,
                "{} = {}: wrong type, expected {}",
                self.key, self.value, self.allowed
            ),
            ErrorKind::Missing => write!(f, "{} is missing: {}", self.key, self.allowed),
            ErrorKind::Syntax => write!(f, "{}: malformed TOML: {}", self.key, self.allowed),
            ErrorKind::Io => write!(f, "{}: cannot read: {}", self.key, self.allowed),
        }
    }
}

/// Every error found in a configuration, displayed one per line.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigErrors(pub Vec<ConfigError>);

impl ConfigErrors {
    /// Whether some error concerns `key`.
    pub fn mentions(&self, key: &str) -> bool {
        self.0.iter().any(|e| e.key == key)
    }
}

impl fmt::Display for ConfigErrors {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        for (i, e) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ConfigErrors {}

// ---------------------------------------------------------------------------
// The key schema
// ---------------------------------------------------------------------------

/// The TOML type a key expects.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Ty {
    Float,
    UInt,
    Str,
    Enum(&'static [&'static str]),
    AutoOrFloat,
    FloatArray,
}

impl Ty {
    fn describe(self) -> String {
        match self {
            Ty::Float => "a number".into(),
            Ty::UInt => "a non-negative integer".into(),
            Ty::Str => "a string".into(),
            Ty::Enum(names) => format!("one of {}", quoted_list(names)),
            Ty::AutoOrFloat => "\"auto\" or a number".into(),
            Ty::FloatArray => "an array of numbers".into(),
        }
    }
}

fn quoted_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// One key, declared once: its path, TOML type, meaning (the comment of
/// `triax config` and the line of docs/config.md), example value and
/// allowed range. Its default is [`Config::default`]'s value; its unit is in
/// its name ([`unit_of`]).
struct KeySpec {
    path: &'static str,
    ty: Ty,
    doc: &'static str,
    /// Value shown (commented out) when the key has no default.
    example: &'static str,
    /// What a number must be: its sign and its physically sensible range,
    /// checked for every key present by `Config::validate` (the rules that
    /// involve other keys are written there).
    rule: Rule,
}

/// The allowed values of a numeric key.
#[derive(Debug, Clone, Copy)]
enum Rule {
    /// No rule of its own: text, a choice, an integer, or one checked
    /// together with other keys.
    Free,
    /// Above 0 (the noun says what must be positive), within the range when
    /// one is given; without one, `inf` is allowed where it means something
    /// (the bond strengths: unbreakable).
    Positive(&'static str, Option<Range>),
    /// 0 or above (the noun says what cannot be negative), within the range
    /// when one is given.
    NonNegative(&'static str, Option<Range>),
    /// 0 ≤ value < 1, the symbol naming it (a damping ratio).
    Fraction(&'static str),
    /// Within an interval whose ends are open or closed, `allowed` saying it.
    Interval {
        lo: f64,
        lo_open: bool,
        hi: f64,
        hi_open: bool,
        allowed: &'static str,
    },
}

impl Rule {
    /// The range, for the keys whose rule has one.
    fn range(self) -> Option<Range> {
        match self {
            Rule::Positive(_, r) | Rule::NonNegative(_, r) => r,
            _ => None,
        }
    }

    /// What the rule allows, in docs/config.md's words.
    fn allowed(self) -> Option<String> {
        Some(match self {
            Rule::Free => return None,
            Rule::Positive(_, Some(r)) | Rule::NonNegative(_, Some(r)) => {
                format!("{} … {}", fmt_bound(r.lo), fmt_bound(r.hi))
            }
            Rule::Positive(_, None) => "> 0".into(),
            Rule::NonNegative(_, None) => "≥ 0".into(),
            Rule::Fraction(symbol) => format!("0 ≤ {symbol} < 1"),
            Rule::Interval { allowed, .. } => allowed.into(),
        })
    }
}

/// An allowed range, in the key's unit, with what it spans.
#[derive(Debug, Clone, Copy)]
struct Range {
    lo: f64,
    hi: f64,
    why: &'static str,
}

const GRADATION_KINDS: &[&str] = &["uniform", "range", "mixture", "table"];
const BOUNDARIES: &[&str] = &["membrane", "rigid-cylinder", "rigid-box"];
const DAMPING_VELOCITIES: &[&str] = &["absolute", "fluctuating"];
const CONTACT_MODELS: &[&str] = &["linear", "hertz-mindlin"];

/// The tables, in file order, with their comment.
const TABLES: &[(&str, &str)] = &[
    ("specimen", "The granular specimen (SPEC §3)."),
    (
        "specimen.gradation",
        "Grain-size distribution, by volume. `kind` selects which other keys apply; \
         setting `kind` with --set drops the keys of the other kinds (likewise a --set \
         of one stiffness method or shear-rate key drops its alternative).",
    ),
    (
        "contact",
        "Grain against grain: the contact law (`model`) and its parameters. The linear \
         law's stiffness either directly (kn_n_per_m, ks_n_per_m) or by the deformability \
         method (effective_modulus_pa and stiffness_ratio, then kn/ks must be absent); \
         Hertz–Mindlin's from shear_modulus_mpa and poisson_ratio. Friction, dashpots and \
         rolling resistance apply to either.",
    ),
    (
        "platen",
        "Platens (and the generation mould) against particles.",
    ),
    (
        "membrane",
        "Flexible membrane of bonded balls (SPEC §4). Bond stiffness follows from the \
         rubber: Kn = E t/(√3(1−ν)), Ks = E t(1−3ν)/(√3(1−ν²)).",
    ),
    (
        "test",
        "The loading. The shear rate is set by inertial_number or by platen_speed_mm_s, \
         not both.",
    ),
    ("run", "Numerics and bookkeeping."),
];

/// Every key, in file order. Defaults come from [`Config::default`].
const SCHEMA: &[KeySpec] = &[
    KeySpec { path: "specimen.diameter_mm", ty: Ty::Float, example: "", doc: "Specimen diameter D, mm (> 0). The mould and membrane diameter.", rule: Rule::Positive("a size", Some(Range { lo: 1.0, hi: 2000.0, why: "1 mm to a 2 m large-scale cell" })) },
    KeySpec { path: "specimen.height_mm", ty: Ty::Float, example: "", doc: "Specimen height H, mm (> 0).", rule: Rule::Positive("a size", Some(Range { lo: 1.0, hi: 4000.0, why: "1 mm to 4 m" })) },
    KeySpec { path: "specimen.porosity", ty: Ty::Float, example: "0.38", doc: "Target porosity n, 0.26 ≤ n ≤ 0.60; reached within ±0.002 in solid volume.", rule: Rule::Interval { lo: 0.26, lo_open: false, hi: 0.60, hi_open: false, allowed: "0.26 ≤ n ≤ 0.60 (spheres cannot be packed outside this range)" } },
    KeySpec { path: "specimen.porosity_above_jamming", ty: Ty::Float, example: "-0.005", doc: "Instead of porosity: the target as the gradation's own jamming porosity in this mould plus Δn (negative: denser than jamming), so that specimens of different gradations share one state relative to their packing limit (issue 18; at n = 0.38 the reference study's uniform specimens lie 0.005 (4 mm) to about 0.055 (12 mm: jamming at 0.434–0.437, docs/config.md) below their jamming porosity in the 70 × 140 mm mould). The jamming porosity is measured first, at generation (frictionless grains generated at a porosity they cannot reach, then unloaded; about the cost of a second generation) and reported in specimen.json. Excludes porosity.", rule: Rule::Interval { lo: -0.04, lo_open: false, hi: 0.15, hi_open: false, allowed: "-0.04 ≤ Δn ≤ 0.15 (spheres jam in a mould between about n = 0.30 and 0.45, so that n_jam + Δn stays within 0.26–0.60; denser than jamming by more than 0.04 the grains overlap by percents)" } },
    KeySpec { path: "specimen.density_kg_m3", ty: Ty::Float, example: "", doc: "Grain density, kg/m³ (> 0). 2650 for quartz, 7850 for steel.", rule: Rule::Positive("a density", Some(Range { lo: 100.0, hi: 25000.0, why: "cork to osmium" })) },
    KeySpec { path: "specimen.seed", ty: Ty::UInt, example: "", doc: "Random seed (integer ≥ 0); the same seed gives the same specimen.", rule: Rule::Free },
    KeySpec { path: "specimen.packing_file", ty: Ty::Str, example: "", doc: "Start from a saved packing instead of generating; \"\" = generate. A packing.csv from `triax generate` (id,x,y,z,r), a YADE textExt file (x y z r) or a LAMMPS/LIGGGHTS dump (ITEM: ATOMS with x y z radius), in metres, told apart by their first line. A relative path is taken from the config file's folder.", rule: Rule::Free },
    KeySpec { path: "specimen.gradation.kind", ty: Ty::Enum(GRADATION_KINDS), example: "", doc: "\"uniform\" (diameter_mm) | \"range\" (min_mm, max_mm) | \"mixture\" (diameters_mm, volume_fractions) | \"table\" (sieve_mm, passing_percent).", rule: Rule::Free },
    KeySpec { path: "specimen.gradation.diameter_mm", ty: Ty::Float, example: "8.0", doc: "uniform: grain diameter, mm (> 0, < D/2).", rule: Rule::Positive("a size", Some(Range { lo: 1e-3, hi: 1000.0, why: "1 µm to 1 m" })) },
    KeySpec { path: "specimen.gradation.min_mm", ty: Ty::Float, example: "6.0", doc: "range: smallest diameter, mm (> 0).", rule: Rule::Positive("a size", Some(Range { lo: 1e-3, hi: 1000.0, why: "1 µm to 1 m" })) },
    KeySpec { path: "specimen.gradation.max_mm", ty: Ty::Float, example: "12.0", doc: "range: largest diameter, mm (> min_mm, < D/2); drawn uniform by volume in between.", rule: Rule::Positive("a size", Some(Range { lo: 1e-3, hi: 1000.0, why: "1 µm to 1 m" })) },
    KeySpec { path: "specimen.gradation.diameters_mm", ty: Ty::FloatArray, example: "[4.0, 12.0]", doc: "mixture: the diameters, mm (each > 0, < D/2).", rule: Rule::Free },
    KeySpec { path: "specimen.gradation.volume_fractions", ty: Ty::FloatArray, example: "[0.9, 0.1]", doc: "mixture: volume fraction of each diameter, in (0, 1], summing to 1 (±1e-6).", rule: Rule::Free },
    KeySpec { path: "specimen.gradation.sieve_mm", ty: Ty::FloatArray, example: "[4.0, 6.0, 8.0, 12.0]", doc: "table: sieve openings, mm, strictly increasing, at least two.", rule: Rule::Free },
    KeySpec { path: "specimen.gradation.passing_percent", ty: Ty::FloatArray, example: "[0.0, 30.0, 60.0, 100.0]", doc: "table: percent (by volume) passing each sieve, non-decreasing from 0 (first) to 100 (last).", rule: Rule::Free },
    KeySpec { path: "contact.model", ty: Ty::Enum(CONTACT_MODELS), example: "", doc: "The grain–grain contact law: `\"linear\"` (PFC's linear model: kn, ks, or the deformability method) | `\"hertz-mindlin\"` (Hertz's normal force and Mindlin's no-slip shear stiffness from the grains' `shear_modulus_mpa` and `poisson_ratio`; no kn/ks/deformability keys). Platens and membrane stay linear. docs/physics.md, \"Hertz–Mindlin\".", rule: Rule::Free },
    KeySpec { path: "contact.kn_n_per_m", ty: Ty::Float, example: "1.0e6", doc: "Normal stiffness kn, N/m (> 0). Direct method.", rule: Rule::Positive("a stiffness", Some(Range { lo: 1.0, hi: 1e12, why: "a rubber bead to a steel ball" })) },
    KeySpec { path: "contact.ks_n_per_m", ty: Ty::Float, example: "1.0e6", doc: "Shear stiffness ks, N/m (> 0). Direct method.", rule: Rule::Positive("a stiffness", Some(Range { lo: 1.0, hi: 1e12, why: "a rubber bead to a steel ball" })) },
    KeySpec { path: "contact.effective_modulus_pa", ty: Ty::Float, example: "1.0e8", doc: "Deformability method: effective modulus E*, Pa (> 0); kn = π r² E*/(R1 + R2), r the smaller radius. Requires stiffness_ratio; excludes kn/ks.", rule: Rule::Positive("a modulus", Some(Range { lo: 1e3, hi: 1e13, why: "a gel to diamond" })) },
    KeySpec { path: "contact.stiffness_ratio", ty: Ty::Float, example: "1.0", doc: "Deformability method: κ* = kn/ks (> 0). Requires effective_modulus_pa.", rule: Rule::Positive("a stiffness ratio", Some(Range { lo: 0.01, hi: 100.0, why: "kn/ks" })) },
    KeySpec { path: "contact.friction", ty: Ty::Float, example: "", doc: "Coulomb friction coefficient μ (≥ 0; above 1 is legitimate for spheres).", rule: Rule::NonNegative("a friction coefficient", Some(Range { lo: 0.0, hi: 100.0, why: "above 100 no contact slides" })) },
    KeySpec { path: "contact.damping_normal", ty: Ty::Float, example: "", doc: "Normal dashpot, critical-damping ratio βn, 0 ≤ βn < 1 (restitution e = exp(−πβ/√(1−β²)) ≈ 0.53 at 0.2). With no local damping in shear (`test.shear_local_damping = 0`), the dashpots are what damps the shear: the default protocol, chosen by the convergence study (docs/validation.md, \"Quasi-static convergence\": halving I = 1e-3 moves q_peak by 1.3% and φ by 0.2° on the default test). Until issue 18 the default was 0.", rule: Rule::Fraction("βn") },
    KeySpec { path: "contact.damping_shear", ty: Ty::Float, example: "", doc: "Shear dashpot, critical-damping ratio βs, 0 ≤ βs < 1 (see `damping_normal`).", rule: Rule::Fraction("βs") },
    KeySpec { path: "contact.shear_modulus_mpa", ty: Ty::Float, example: "2000.0", doc: "Hertz–Mindlin: shear modulus G of the grains' solid, MPa (quartz about 31 000; DEM studies often lower it for a larger time step). Requires contact.model = \"hertz-mindlin\" and poisson_ratio.", rule: Rule::Positive("a modulus", Some(Range { lo: 0.001, hi: 1.0e6, why: "a gel to diamond" })) },
    KeySpec { path: "contact.poisson_ratio", ty: Ty::Float, example: "0.25", doc: "Hertz–Mindlin: Poisson's ratio ν of the grains' solid, 0 ≤ ν ≤ 0.5 (quartz about 0.08–0.25). Requires contact.model = \"hertz-mindlin\" and shear_modulus_mpa.", rule: Rule::NonNegative("a Poisson's ratio of grains", Some(Range { lo: 0.0, hi: 0.5, why: "a cork-like solid to an incompressible one" })) },
    KeySpec { path: "contact.rolling_friction", ty: Ty::Float, example: "", doc: "Rolling resistance between grains, PFC's rrlinear: rolling friction coefficient μ_r, 0 ≤ μ_r ≤ 1; the rolling moment is elastic (stiffness ks·R̄², R̄ = R1 R2/(R1 + R2)) up to μ_r·R̄·Fn. 0 = free spheres.", rule: Rule::NonNegative("a rolling friction coefficient", Some(Range { lo: 0.0, hi: 1.0, why: "above 1 no sphere rolls" })) },
    KeySpec { path: "platen.kn_n_per_m", ty: Ty::Float, example: "", doc: "Normal stiffness, N/m (> 0).", rule: Rule::Positive("a stiffness", Some(Range { lo: 1.0, hi: 1e12, why: "a rubber bead to a steel ball" })) },
    KeySpec { path: "platen.ks_n_per_m", ty: Ty::Float, example: "", doc: "Shear stiffness, N/m (> 0).", rule: Rule::Positive("a stiffness", Some(Range { lo: 1.0, hi: 1e12, why: "a rubber bead to a steel ball" })) },
    KeySpec { path: "platen.friction", ty: Ty::Float, example: "", doc: "Friction coefficient (≥ 0); 0 = lubricated ends.", rule: Rule::NonNegative("a friction coefficient", Some(Range { lo: 0.0, hi: 100.0, why: "above 100 no contact slides" })) },
    KeySpec { path: "membrane.young_modulus_mpa", ty: Ty::Float, example: "", doc: "Rubber Young's modulus E, MPa (> 0). 1.4 is latex.", rule: Rule::Positive("a modulus", Some(Range { lo: 1e-3, hi: 1e6, why: "1 kPa to steel" })) },
    KeySpec { path: "membrane.thickness_mm", ty: Ty::Float, example: "", doc: "Rubber thickness t, mm (> 0).", rule: Rule::Positive("a thickness", Some(Range { lo: 1e-3, hi: 100.0, why: "1 µm to 10 cm" })) },
    KeySpec { path: "membrane.poisson_ratio", ty: Ty::Float, example: "", doc: "Rubber Poisson's ratio ν, −1 < ν < 1/3 (what a hexagonal spring lattice can represent).", rule: Rule::Interval { lo: -1.0, lo_open: true, hi: 1.0 / 3.0, hi_open: true, allowed: "−1 < ν < 1/3 (a hexagonal lattice of normal and shear springs cannot represent other values)" } },
    KeySpec { path: "membrane.ball_radius_mm", ty: Ty::AutoOrFloat, example: "", doc: "Membrane ball radius r_m, mm, or \"auto\" (a third of the smallest grain diameter, clamped so that R/r_m lies in [35, 100]). An explicit value must give 35 ≤ R/r_m ≤ 100.", rule: Rule::Interval { lo: 1e-3, lo_open: false, hi: 1000.0, hi_open: false, allowed: "\"auto\" or a radius 0.001 ≤ r ≤ 1000 mm" } },
    KeySpec { path: "membrane.friction", ty: Ty::Float, example: "", doc: "Membrane ball against particle friction (≥ 0).", rule: Rule::NonNegative("a friction coefficient", Some(Range { lo: 0.0, hi: 100.0, why: "above 100 no contact slides" })) },
    KeySpec { path: "membrane.kn_n_per_m", ty: Ty::Float, example: "", doc: "Membrane ball against particle stiffness, N/m (> 0).", rule: Rule::Positive("a stiffness", Some(Range { lo: 1.0, hi: 1e12, why: "a rubber bead to a steel ball" })) },
    KeySpec { path: "membrane.density_kg_m3", ty: Ty::Float, example: "", doc: "Membrane ball density, kg/m³ (> 0), before mass scaling.", rule: Rule::Positive("a density", Some(Range { lo: 100.0, hi: 25000.0, why: "cork to osmium" })) },
    KeySpec { path: "membrane.mass_scaling", ty: Ty::AutoOrFloat, example: "", doc: "Factor on the membrane ball mass (> 0), or \"auto\": chosen so that the membrane does not dictate the time step (harmless in a quasi-static test; reported).", rule: Rule::Interval { lo: 0.0, lo_open: true, hi: f64::INFINITY, hi_open: true, allowed: "\"auto\" or a finite factor > 0" } },
    KeySpec { path: "membrane.bond_normal_strength_n", ty: Ty::Float, example: "", doc: "Tensile strength of a membrane bond, N (> 0; inf = never breaks).", rule: Rule::Positive("a strength", None) },
    KeySpec { path: "membrane.bond_shear_strength_n", ty: Ty::Float, example: "", doc: "Shear strength of a membrane bond, N (> 0; inf = never breaks).", rule: Rule::Positive("a strength", None) },
    KeySpec { path: "test.confining_pressure_kpa", ty: Ty::Float, example: "", doc: "Confining pressure σ3, kPa (> 0).", rule: Rule::Positive("a pressure", Some(Range { lo: 1e-3, hi: 1e6, why: "1 Pa to 1 GPa" })) },
    KeySpec { path: "test.final_axial_strain", ty: Ty::Float, example: "", doc: "Axial strain ε1 at which shear stops, fraction, 0 < ε1 ≤ 0.5.", rule: Rule::Interval { lo: 0.0, lo_open: true, hi: 0.5, hi_open: false, allowed: "0 < ε1 ≤ 0.5" } },
    KeySpec { path: "test.inertial_number", ty: Ty::Float, example: "1.0e-3", doc: "Target inertial number I = ε̇·d50·sqrt(ρ/σ3) (> 0) that sets the platen speed; ≤ 1e-3 is quasi-static.", rule: Rule::Positive("an inertial number", Some(Range { lo: 1e-8, hi: 1.0, why: "above 1 the specimen flows like a fluid" })) },
    KeySpec { path: "test.platen_speed_mm_s", ty: Ty::Float, example: "10.0", doc: "Instead of inertial_number: speed of each platen, mm/s (> 0). A warning is given when I > 1e-3.", rule: Rule::Positive("a speed", Some(Range { lo: 1e-6, hi: 1e6, why: "1 nm/s to 1 km/s" })) },
    KeySpec { path: "test.local_damping", ty: Ty::Float, example: "", doc: "PFC local non-viscous damping α of the stages before shear (settle, confine, consolidate), 0 ≤ α < 1; lower α makes the equilibrium stages longer.", rule: Rule::Fraction("α") },
    KeySpec { path: "test.shear_local_damping", ty: Ty::Float, example: "", doc: "Local damping α of the shear stage, 0 ≤ α < 1. Default 0: the contact dashpots damp the shear. PFC's local damping through the whole test is `0.7` (with `shear_damping_velocity = \"absolute\"`, the protocol of triax before issue 18): it is non-viscous, so it resists every rearrangement at any rate and inflates the strength above I = 1e-4 (default test: q_peak 257.5 → 225.5 kPa from I = 1e-3 to 3e-4; `check` and `run` warn). The stages before shear use `test.local_damping`, so tests that differ only in this key shear the same consolidated specimen.", rule: Rule::Fraction("α") },
    KeySpec { path: "test.shear_damping_velocity", ty: Ty::Enum(DAMPING_VELOCITIES), example: "", doc: "What velocity the shear stage's local damping opposes: `\"absolute\"` (PFC's local damping, which also resists the grains' drift with the imposed deformation) or `\"fluctuating\"` (the velocity relative to the specimen's mean deformation field: the mass-weighted least-squares affine fit of the grains' velocities, diagonal gradient, low-pass filtered over 0.1% of axial strain; docs/physics.md, \"Damping\").", rule: Rule::Free },
    KeySpec { path: "test.boundary", ty: Ty::Enum(BOUNDARIES), example: "", doc: "Lateral boundary: \"membrane\" (bonded balls) | \"rigid-cylinder\" | \"rigid-box\" (servo-controlled walls).", rule: Rule::Free },
    KeySpec { path: "test.box_width_mm", ty: Ty::Float, example: "70.0", doc: "rigid-box only: side of the square box, mm (> 0); default the specimen diameter.", rule: Rule::Positive("a size", Some(Range { lo: 1.0, hi: 2000.0, why: "1 mm to 2 m" })) },
    KeySpec { path: "run.name", ty: Ty::Str, example: "", doc: "Test name (letters, digits, . _ -); output folder runs/<name>-<time> by default.", rule: Rule::Free },
    KeySpec { path: "run.time_step_safety", ty: Ty::Float, example: "", doc: "Safety factor on the critical time step sqrt(m/k), 0 < s ≤ 1.", rule: Rule::Interval { lo: 0.0, lo_open: true, hi: 1.0, hi_open: false, allowed: "0 < safety ≤ 1" } },
    KeySpec { path: "run.time_step_s", ty: Ty::Float, example: "1.0e-6", doc: "Explicit time step, s (> 0); rejected when above the critical one. Absent = automatic.", rule: Rule::Positive("a time step", Some(Range { lo: 1e-15, hi: 1.0, why: "1 fs to 1 s" })) },
    KeySpec { path: "run.unbalanced_ratio", ty: Ty::Float, example: "", doc: "Equilibrium threshold on mean |net force| / mean |contact force|, 0 < r < 1. The settle stage of a packing that carries less than σ3 compares it times (its mean stress / σ3): the residual forces beside those σ3 will impose.", rule: Rule::Interval { lo: 0.0, lo_open: true, hi: 1.0, hi_open: true, allowed: "0 < ratio < 1" } },
    KeySpec { path: "run.record_every_axial_strain", ty: Ty::Float, example: "", doc: "Axial-strain interval between timeseries.csv rows during shear (> 0, ≤ final_axial_strain).", rule: Rule::Free },
    KeySpec { path: "run.snapshots", ty: Ty::UInt, example: "", doc: "Number of VTK snapshots during shear (integer ≥ 0).", rule: Rule::Free },
    KeySpec { path: "run.checkpoint_every_min", ty: Ty::Float, example: "", doc: "Wall-clock minutes between checkpoints (≥ 0; 0 = only at stage ends).", rule: Rule::NonNegative("an interval", Some(Range { lo: 0.0, hi: 1e6, why: "0 (stage ends only) to two years" })) },
    KeySpec { path: "run.threads", ty: Ty::UInt, example: "", doc: "Worker threads (integer ≥ 0; 0 = all cores). Results do not depend on it.", rule: Rule::Free },
    KeySpec { path: "run.generation_friction", ty: Ty::AutoOrFloat, example: "", doc: "Friction during generation (≥ 0), or \"auto\": found by bisection so that the packing is stable at the target porosity (reported).", rule: Rule::NonNegative("a friction coefficient", Some(Range { lo: 0.0, hi: 100.0, why: "above 100 no contact slides" })) },
    KeySpec { path: "run.max_steps_per_stage", ty: Ty::UInt, example: "", doc: "Step limit of any stage (integer > 0); hitting it is reported as not converged.", rule: Rule::Free },
];

fn spec_of(path: &str) -> Option<&'static KeySpec> {
    SCHEMA.iter().find(|s| s.path == path)
}

fn is_table(path: &str) -> bool {
    TABLES.iter().any(|(t, _)| *t == path)
}

fn parent_of(path: &str) -> &str {
    path.rsplit_once('.').map_or("", |(p, _)| p)
}

fn leaf_of(path: &str) -> &str {
    path.rsplit_once('.').map_or(path, |(_, l)| l)
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// The nearest known key (or table) to an unknown `path`, if reasonably close.
fn suggest(path: &str, want_table: bool) -> Option<&'static str> {
    let candidates: Vec<&'static str> = if want_table {
        TABLES.iter().map(|(t, _)| *t).collect()
    } else {
        SCHEMA.iter().map(|s| s.path).collect()
    };
    let leaf = leaf_of(path);
    let mut best: Option<(f64, &'static str)> = None;
    for cand in candidates {
        let full = strsim::normalized_damerau_levenshtein(path, cand);
        // The right name in the wrong table is a common mistake too.
        let by_leaf = strsim::normalized_damerau_levenshtein(leaf, leaf_of(cand)) - 0.05;
        let score = full.max(by_leaf);
        match best {
            Some((b, _)) if b >= score => {}
            _ => best = Some((score, cand)),
        }
    }
    best.filter(|(s, _)| *s >= 0.6).map(|(_, c)| c)
}

fn unknown_key_error(path: &str, value: &toml::Value) -> ConfigError {
    let want_table = value.is_table();
    let hint = match suggest(path, want_table) {
        Some(c) => format!("did you mean `{c}`?"),
        None => {
            let parent = parent_of(path);
            let keys: Vec<&str> = SCHEMA
                .iter()
                .filter(|s| parent_of(s.path) == parent)
                .map(|s| leaf_of(s.path))
                .collect();
            if keys.is_empty() {
                let tables: Vec<&str> = TABLES.iter().map(|(t, _)| *t).collect();
                format!("the tables are [{}]", tables.join("], ["))
            } else {
                format!("the keys of [{parent}] are {}", keys.join(", "))
            }
        }
    };
    let shown = if want_table {
        "{…}".to_string()
    } else {
        value.to_string()
    };
    ConfigError::with_kind(ErrorKind::UnknownKey, path, shown, hint)
}

/// Check (and coerce: integer → float) one value against its expected type.
fn check_type(spec: &KeySpec, value: &mut toml::Value) -> Result<(), ConfigError> {
    use toml::Value as V;
    let wrong = |v: &V| {
        ConfigError::with_kind(
            ErrorKind::WrongType,
            spec.path,
            v.to_string(),
            spec.ty.describe(),
        )
    };
    match spec.ty {
        Ty::Float => match value {
            V::Float(_) => Ok(()),
            V::Integer(i) => {
                *value = V::Float(*i as f64);
                Ok(())
            }
            v => Err(wrong(v)),
        },
        Ty::UInt => match value {
            V::Integer(i) if *i >= 0 => Ok(()),
            v => Err(wrong(v)),
        },
        Ty::Str => match value {
            V::String(_) => Ok(()),
            v => Err(wrong(v)),
        },
        Ty::Enum(names) => match value {
            V::String(s) if names.contains(&s.as_str()) => Ok(()),
            V::String(s) => {
                let near = names
                    .iter()
                    .map(|n| (strsim::normalized_damerau_levenshtein(s, n), *n))
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .filter(|(d, _)| *d >= 0.5)
                    .map(|(_, n)| format!("; did you mean \"{n}\"?"))
                    .unwrap_or_default();
                Err(ConfigError::invalid(
                    spec.path,
                    V::String(s.clone()),
                    format!("{}{near}", quoted_list(names)),
                ))
            }
            v => Err(wrong(v)),
        },
        Ty::AutoOrFloat => match value {
            V::Float(_) => Ok(()),
            V::Integer(i) => {
                *value = V::Float(*i as f64);
                Ok(())
            }
            V::String(s) if s == "auto" => Ok(()),
            v => Err(wrong(v)),
        },
        Ty::FloatArray => match value {
            V::Array(items) => {
                let mut ok = true;
                for item in items.iter_mut() {
                    match item {
                        V::Float(_) => {}
                        V::Integer(i) => *item = V::Float(*i as f64),
                        _ => ok = false,
                    }
                }
                if ok {
                    Ok(())
                } else {
                    Err(wrong(value))
                }
            }
            v => Err(wrong(v)),
        },
    }
}

/// Walk the user's tree against the schema; report and remove unknown keys and
/// values of the wrong type.
fn walk(table: &mut toml::Table, prefix: &str, errors: &mut Vec<ConfigError>) {
    let keys: Vec<String> = table.keys().cloned().collect();
    for key in keys {
        let path = join(prefix, &key);
        let value = table.get_mut(&key).expect("key listed above");
        if is_table(&path) {
            match value {
                toml::Value::Table(sub) => walk(sub, &path, errors),
                other => {
                    errors.push(ConfigError::with_kind(
                        ErrorKind::WrongType,
                        &path,
                        other.to_string(),
                        format!("a table [{path}]"),
                    ));
                    table.remove(&key);
                }
            }
        } else if let Some(spec) = spec_of(&path) {
            if let Err(e) = check_type(spec, value) {
                errors.push(e);
                table.remove(&key);
            }
        } else {
            errors.push(unknown_key_error(&path, value));
            table.remove(&key);
        }
    }
}

/// Enforce the per-kind keys of `[specimen.gradation]` (after [`walk`]).
fn check_gradation_keys(root: &mut toml::Table, errors: &mut Vec<ConfigError>) {
    let Some(toml::Value::Table(spec)) = root.get_mut("specimen") else {
        return;
    };
    let Some(toml::Value::Table(grad)) = spec.get_mut("gradation") else {
        return;
    };
    let kind = match grad.get("kind") {
        Some(toml::Value::String(k)) => k.clone(),
        // An unknown kind was already reported; a missing one means uniform.
        Some(_) => return,
        None => {
            grad.insert("kind".into(), toml::Value::String("uniform".into()));
            "uniform".to_string()
        }
    };
    if !GRADATION_KINDS.contains(&kind.as_str()) {
        spec.remove("gradation");
        return;
    }
    let allowed = gradation_keys(&kind);
    let keys: Vec<String> = grad.keys().filter(|k| *k != "kind").cloned().collect();
    for key in keys {
        if !allowed.contains(&key.as_str()) {
            let owner = GRADATION_KINDS
                .iter()
                .find(|k| gradation_keys(k).contains(&key.as_str()))
                .copied()
                .unwrap_or("?");
            errors.push(ConfigError::invalid(
                &format!("specimen.gradation.{key}"),
                &grad[&key],
                format!(
                    "only with kind = \"{owner}\"; kind = \"{kind}\" takes {}",
                    allowed.join(", ")
                ),
            ));
            grad.remove(&key);
        }
    }
    let mut complete = true;
    for key in allowed {
        // The uniform diameter has a default; the others are required.
        if !grad.contains_key(*key) && kind != "uniform" {
            errors.push(ConfigError::with_kind(
                ErrorKind::Missing,
                &format!("specimen.gradation.{key}"),
                "",
                format!("required with kind = \"{kind}\""),
            ));
            complete = false;
        }
    }
    if !complete {
        // Fall back to the default gradation so that the rest is still checked.
        spec.remove("gradation");
    }
}

/// Keys that exclude each other: a `--set` of one of the first group removes
/// the second group's keys from the same table, and vice versa.
const EXCLUSIVE_SETS: &[(&[&str], &[&str])] = &[
    (
        &["contact.effective_modulus_pa", "contact.stiffness_ratio"],
        &[
            "kn_n_per_m",
            "ks_n_per_m",
            "shear_modulus_mpa",
            "poisson_ratio",
        ],
    ),
    (
        &["contact.kn_n_per_m", "contact.ks_n_per_m"],
        &[
            "effective_modulus_pa",
            "stiffness_ratio",
            "shear_modulus_mpa",
            "poisson_ratio",
        ],
    ),
    (
        &["contact.shear_modulus_mpa", "contact.poisson_ratio"],
        &[
            "kn_n_per_m",
            "ks_n_per_m",
            "effective_modulus_pa",
            "stiffness_ratio",
        ],
    ),
    (&["specimen.porosity_above_jamming"], &["porosity"]),
    (&["specimen.porosity"], &["porosity_above_jamming"]),
    (&["test.platen_speed_mm_s"], &["inertial_number"]),
    (&["test.inertial_number"], &["platen_speed_mm_s"]),
];

/// Parse `--set` values: a TOML value, or else the raw text as a string.
fn parse_set_value(raw: &str, ty: Ty) -> toml::Value {
    let parsed = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"));
    match (ty, parsed) {
        (Ty::Str | Ty::Enum(_), Some(v @ toml::Value::String(_))) => v,
        (Ty::Str | Ty::Enum(_), _) => toml::Value::String(raw.to_string()),
        (_, Some(v)) => v,
        (_, None) => toml::Value::String(raw.to_string()),
    }
}

/// Apply `--set key=value` overrides to the tree.
fn apply_sets(root: &mut toml::Table, sets: &[String], errors: &mut Vec<ConfigError>) {
    for set in sets {
        let Some((key, raw)) = set.split_once('=') else {
            errors.push(ConfigError::invalid(
                "--set",
                set,
                "key=value, e.g. --set test.confining_pressure_kpa=100",
            ));
            continue;
        };
        let (key, raw) = (key.trim(), raw.trim());
        let Some(spec) = spec_of(key) else {
            let value = toml::Value::String(raw.to_string());
            errors.push(unknown_key_error(key, &value));
            continue;
        };
        let value = parse_set_value(raw, spec.ty);
        let mut table = &mut *root;
        for part in parent_of(key).split('.') {
            let entry = table
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if !entry.is_table() {
                *entry = toml::Value::Table(toml::Table::new());
            }
            table = entry.as_table_mut().expect("made a table above");
        }
        // An override of one alternative replaces the other (a --set cannot
        // delete a key written in the file).
        for (group, rivals) in EXCLUSIVE_SETS {
            if group.contains(&key) {
                table.retain(|k, _| !rivals.contains(&k));
            }
        }
        if key == "specimen.gradation.kind" {
            if let toml::Value::String(kind) = &value {
                let keep = gradation_keys(kind);
                table.retain(|k, _| k == "kind" || keep.contains(&k));
            }
        }
        table.insert(leaf_of(key).to_string(), value);
    }
}

/// Byte offset → 1-based (line, column in characters).
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit_once('\n')
        .map_or(before, |(_, l)| l)
        .chars()
        .count()
        + 1;
    (line, col)
}

/// Read the configuration: the TOML file (none = defaults), then `--set`
/// overrides, then validation. Every error found is returned at once.
pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Config, ConfigErrors> {
    match path {
        None => from_toml_str("", "<defaults>", None, sets),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| {
                ConfigErrors(vec![ConfigError::with_kind(
                    ErrorKind::Io,
                    &p.display().to_string(),
                    "",
                    e.to_string(),
                )])
            })?;
            from_toml_str(&text, &p.display().to_string(), p.parent(), sets)
        }
    }
}

/// Like [`load`] from text. `origin` names the source in syntax errors;
/// `base_dir` resolves a relative `specimen.packing_file` written in the text.
pub fn from_toml_str(
    text: &str,
    origin: &str,
    base_dir: Option<&Path>,
    sets: &[String],
) -> Result<Config, ConfigErrors> {
    let mut errors = Vec::new();
    let mut root = match text.parse::<toml::Table>() {
        Ok(t) => t,
        Err(e) => {
            let (line, col) = e.span().map_or((1, 1), |s| line_col(text, s.start));
            let message = e.message().trim().replace('\n', "; ");
            errors.push(ConfigError::with_kind(
                ErrorKind::Syntax,
                &format!("{origin}:{line}:{col}"),
                "",
                message,
            ));
            // Nothing of the file can be trusted; still check the overrides.
            toml::Table::new()
        }
    };
    if let Some(dir) = base_dir {
        resolve_packing_file(&mut root, dir);
    }
    apply_sets(&mut root, sets, &mut errors);
    walk(&mut root, "", &mut errors);
    check_gradation_keys(&mut root, &mut errors);

    let mut config = match Config::deserialize(toml::Value::Table(root)) {
        Ok(c) => c,
        Err(e) => {
            // The schema walk should have caught everything serde rejects.
            errors.push(ConfigError::invalid("<config>", "", e.to_string()));
            Config::default()
        }
    };
    config.normalize();
    errors.extend(config.validate());
    if errors.is_empty() {
        Ok(config)
    } else {
        Err(ConfigErrors(errors))
    }
}

fn resolve_packing_file(root: &mut toml::Table, dir: &Path) {
    if let Some(toml::Value::Table(spec)) = root.get_mut("specimen") {
        if let Some(toml::Value::String(file)) = spec.get_mut("packing_file") {
            if !file.is_empty() && Path::new(file.as_str()).is_relative() {
                let joined: PathBuf = dir.join(file.as_str());
                *file = joined.display().to_string();
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------

/// The most steps any stage (and a test's shear) may be given: about a year
/// of wall time at today's fastest step.
pub const MAX_STEPS: u64 = 100_000_000_000;

/// The allowed range of `key` in [`SCHEMA`].
fn bounds_of(key: &str) -> Option<Range> {
    spec_of(key).and_then(|s| s.rule.range())
}

/// Collects value errors with uniform wording.
struct Checker {
    errors: Vec<ConfigError>,
}

impl Checker {
    fn push(&mut self, key: &str, value: impl fmt::Display, allowed: impl Into<String>) {
        self.errors.push(ConfigError::invalid(key, value, allowed));
    }

    /// A value within the key's range, when it has one.
    fn bounded(&mut self, key: &str, v: f64) -> bool {
        let Some(Range { lo, hi, why }) = bounds_of(key) else {
            return true;
        };
        let ok = v.is_finite() && v >= lo && v <= hi;
        if !ok {
            self.push(
                key,
                fmt_float(v),
                format!("{} ≤ value ≤ {} ({why})", fmt_float(lo), fmt_float(hi)),
            );
        }
        ok
    }

    fn positive(&mut self, key: &str, v: f64, what: &str) {
        if !(v > 0.0) {
            let range = bounds_of(key).map_or(String::new(), |r| {
                format!(
                    "; at most {} and at least {}",
                    fmt_float(r.hi),
                    fmt_float(r.lo)
                )
            });
            self.push(
                key,
                fmt_float(v),
                format!("> 0 ({what} must be positive{range})"),
            );
        } else {
            self.bounded(key, v);
        }
    }

    fn non_negative(&mut self, key: &str, v: f64, what: &str) {
        if !(v >= 0.0) {
            self.push(
                key,
                fmt_float(v),
                format!("≥ 0 ({what} cannot be negative)"),
            );
        } else {
            self.bounded(key, v);
        }
    }

    /// A key that must be given with another one's choice.
    fn missing(&mut self, key: &str, why: &str) {
        self.errors
            .push(ConfigError::with_kind(ErrorKind::Missing, key, "", why));
    }

    fn ratio_below_one(&mut self, key: &str, v: f64, what: &str) {
        if !(0.0..1.0).contains(&v) {
            self.push(key, fmt_float(v), format!("0 ≤ {what} < 1"));
        }
    }

    /// `v`, the value of `key`, against the key's rule in [`SCHEMA`].
    fn rule(&mut self, key: &str, rule: Rule, v: f64) {
        match rule {
            Rule::Free => {}
            Rule::Positive(what, _) => self.positive(key, v, what),
            Rule::NonNegative(what, _) => self.non_negative(key, v, what),
            Rule::Fraction(symbol) => self.ratio_below_one(key, v, symbol),
            Rule::Interval {
                lo,
                lo_open,
                hi,
                hi_open,
                allowed,
            } => {
                let above = if lo_open { v > lo } else { v >= lo };
                let below = if hi_open { v < hi } else { v <= hi };
                if !(above && below) {
                    self.push(key, fmt_float(v), allowed);
                }
            }
        }
    }
}

impl Config {
    /// Fill the defaults that depend on which alternative keys were given
    /// (contact stiffness method, loading rate). Idempotent.
    pub fn normalize(&mut self) {
        self.specimen.normalize();
        self.contact.normalize();
        self.test.normalize();
    }

    /// Check every value; all problems are returned, none is fatal on its own.
    /// Checks that need the physics (R/r_m, critical time step) are added by
    /// `triax check` on top of this.
    pub fn validate(&self) -> Vec<ConfigError> {
        let mut c = Checker { errors: Vec::new() };
        self.validate_specimen(&mut c);
        self.validate_contact(&mut c);
        self.validate_test(&mut c);
        self.validate_run(&mut c);
        self.validate_rules(&mut c);
        self.validate_fit(&mut c);
        c.errors
    }

    /// Every numeric key present against its rule in [`SCHEMA`], but for
    /// the keys already refused above (given where they do not belong).
    fn validate_rules(&self, c: &mut Checker) {
        let mut writable = self.clone();
        // A seed above i64::MAX is not TOML; its own error is reported above.
        writable.specimen.seed = writable.specimen.seed.min(i64::MAX as u64);
        let Ok(tree) = toml::Value::try_from(&writable) else {
            return;
        };
        for spec in SCHEMA {
            if c.errors.iter().any(|e| e.key == spec.path) {
                continue;
            }
            let v = match lookup(&tree, spec.path) {
                Some(toml::Value::Float(v)) => *v,
                _ => continue,
            };
            c.rule(spec.path, spec.rule, v);
        }
    }

    fn validate_specimen(&self, c: &mut Checker) {
        let s = &self.specimen;
        if let (Some(n), Some(dn)) = (s.porosity, s.porosity_above_jamming) {
            c.push(
                "specimen.porosity_above_jamming",
                fmt_float(dn),
                format!(
                    "absent when specimen.porosity (= {}) is given: set the target porosity \
                     one way only",
                    fmt_float(n)
                ),
            );
        }
        if s.seed > i64::MAX as u64 {
            c.push(
                "specimen.seed",
                s.seed,
                "0 ≤ seed ≤ 9223372036854775807 (a TOML integer)",
            );
        }
        if !s.packing_file.is_empty() && !Path::new(&s.packing_file).is_file() {
            c.push(
                "specimen.packing_file",
                toml::Value::String(s.packing_file.clone()),
                "an existing packing.csv (file not found), or \"\" to generate",
            );
        }

        let g = "specimen.gradation";
        match &s.gradation {
            // The sizes' signs and ranges are the schema's rules; the order of
            // a range's ends is checked after them (`validate_fit`).
            Gradation::Uniform { .. } | Gradation::Range { .. } => {}
            Gradation::Mixture {
                diameters_mm,
                volume_fractions,
            } => {
                let key = format!("{g}.volume_fractions");
                if diameters_mm.is_empty() {
                    c.push(&format!("{g}.diameters_mm"), "[]", "at least one diameter");
                }
                if diameters_mm.len() != volume_fractions.len() {
                    c.push(
                        &key,
                        fmt_array(volume_fractions),
                        format!(
                            "one fraction per diameter ({} diameters, {} fractions)",
                            diameters_mm.len(),
                            volume_fractions.len()
                        ),
                    );
                }
                if diameters_mm
                    .iter()
                    .any(|d| !(d.is_finite() && (1e-3..=1000.0).contains(d)))
                {
                    c.push(
                        &format!("{g}.diameters_mm"),
                        fmt_array(diameters_mm),
                        "every diameter 0.001 ≤ d ≤ 1000 mm (1 µm to 1 m)",
                    );
                }
                if volume_fractions.iter().any(|f| !(*f > 0.0 && *f <= 1.0)) {
                    c.push(
                        &key,
                        fmt_array(volume_fractions),
                        "every fraction in (0, 1]",
                    );
                }
                let sum: f64 = volume_fractions.iter().sum();
                if !((sum - 1.0).abs() <= 1e-6) {
                    c.push(
                        &key,
                        fmt_array(volume_fractions),
                        format!("fractions summing to 1 within 1e-6 (they sum to {sum})"),
                    );
                }
            }
            Gradation::Table {
                sieve_mm,
                passing_percent,
            } => {
                let sk = format!("{g}.sieve_mm");
                let pk = format!("{g}.passing_percent");
                if sieve_mm.len() < 2 {
                    c.push(&sk, fmt_array(sieve_mm), "at least two sieves");
                }
                if sieve_mm.len() != passing_percent.len() {
                    c.push(
                        &pk,
                        fmt_array(passing_percent),
                        format!(
                            "one percentage per sieve ({} sieves, {} percentages)",
                            sieve_mm.len(),
                            passing_percent.len()
                        ),
                    );
                }
                if sieve_mm
                    .iter()
                    .any(|d| !(d.is_finite() && (1e-3..=1000.0).contains(d)))
                    || sieve_mm.windows(2).any(|w| !(w[1] > w[0]))
                {
                    c.push(
                        &sk,
                        fmt_array(sieve_mm),
                        "sizes 0.001 ≤ d ≤ 1000 mm (1 µm to 1 m), strictly increasing",
                    );
                }
                let monotonic = passing_percent.windows(2).all(|w| w[1] >= w[0]);
                let in_range = passing_percent.iter().all(|p| (0.0..=100.0).contains(p));
                if !monotonic || !in_range {
                    c.push(
                        &pk,
                        fmt_array(passing_percent),
                        "percentages in [0, 100], non-decreasing with the sieve size",
                    );
                } else if passing_percent.first() != Some(&0.0)
                    || passing_percent.last() != Some(&100.0)
                {
                    c.push(
                        &pk,
                        fmt_array(passing_percent),
                        "a curve from 0 % (first sieve: the smallest size present) to 100 % \
                         (last sieve: the largest size)",
                    );
                }
            }
        }
    }

    /// A range's ends in order, and the largest grain in the mould with room
    /// to spare: after the rules, so that an absurd size gets its rule's
    /// message too.
    fn validate_fit(&self, c: &mut Checker) {
        let s = &self.specimen;
        if let Gradation::Range { min_mm, max_mm } = &s.gradation {
            if *min_mm > 0.0 && !(max_mm > min_mm) {
                c.push(
                    "specimen.gradation.max_mm",
                    fmt_float(*max_mm),
                    format!(
                        "> min_mm = {} (for one size use kind = \"uniform\")",
                        fmt_float(*min_mm)
                    ),
                );
            }
        }
        // The largest grain must fit the mould, with room to spare.
        let d_max = s.gradation.d_max_mm();
        let width = if self.test.boundary == Boundary::RigidBox {
            self.test.box_width_or(s.diameter_mm)
        } else {
            s.diameter_mm
        };
        let room = width.min(s.height_mm) / 2.0;
        if d_max.is_finite() && d_max > 0.0 && room > 0.0 && d_max >= room {
            let key = match &s.gradation {
                Gradation::Uniform { .. } => "specimen.gradation.diameter_mm",
                Gradation::Range { .. } => "specimen.gradation.max_mm",
                Gradation::Mixture { .. } => "specimen.gradation.diameters_mm",
                Gradation::Table { .. } => "specimen.gradation.sieve_mm",
            };
            c.push(
                key,
                fmt_float(d_max),
                format!(
                    "largest diameter < {} mm (half the smallest specimen dimension), or \
                     it cannot fit the mould",
                    fmt_float(room)
                ),
            );
        }
    }

    fn validate_contact(&self, c: &mut Checker) {
        let k = &self.contact;
        if k.model == ContactModel::HertzMindlin {
            for (key, given) in [
                ("contact.kn_n_per_m", k.kn_n_per_m),
                ("contact.ks_n_per_m", k.ks_n_per_m),
                ("contact.effective_modulus_pa", k.effective_modulus_pa),
                ("contact.stiffness_ratio", k.stiffness_ratio),
            ] {
                if let Some(v) = given {
                    c.push(
                        key,
                        fmt_float(v),
                        "absent with contact.model = \"hertz-mindlin\" (its stiffness comes \
                         from shear_modulus_mpa and poisson_ratio): give one model's keys only",
                    );
                }
            }
            if k.shear_modulus_mpa.is_none() {
                c.missing(
                    "contact.shear_modulus_mpa",
                    "required with contact.model = \"hertz-mindlin\"",
                );
            }
            if k.poisson_ratio.is_none() {
                c.missing(
                    "contact.poisson_ratio",
                    "required with contact.model = \"hertz-mindlin\"",
                );
            }
        } else {
            for (key, given) in [
                ("contact.shear_modulus_mpa", k.shear_modulus_mpa),
                ("contact.poisson_ratio", k.poisson_ratio),
            ] {
                if let Some(v) = given {
                    c.push(
                        key,
                        fmt_float(v),
                        "only with contact.model = \"hertz-mindlin\" (the linear model takes \
                         kn_n_per_m and ks_n_per_m, or effective_modulus_pa and stiffness_ratio)",
                    );
                }
            }
        }
        let linear = k.model == ContactModel::Linear;
        if linear && k.uses_deformability() {
            for (key, given) in [
                ("contact.kn_n_per_m", k.kn_n_per_m),
                ("contact.ks_n_per_m", k.ks_n_per_m),
            ] {
                if let Some(v) = given {
                    c.push(
                        key,
                        fmt_float(v),
                        "absent when the deformability method (effective_modulus_pa, \
                         stiffness_ratio) is used: give one method only",
                    );
                }
            }
            if k.effective_modulus_pa.is_none() {
                c.missing(
                    "contact.effective_modulus_pa",
                    "required with contact.stiffness_ratio (deformability method)",
                );
            }
            if k.stiffness_ratio.is_none() {
                c.missing(
                    "contact.stiffness_ratio",
                    "required with contact.effective_modulus_pa (deformability method)",
                );
            }
        }
    }

    fn validate_test(&self, c: &mut Checker) {
        let t = &self.test;
        if let (Some(i), Some(v)) = (t.inertial_number, t.platen_speed_mm_s) {
            c.push(
                "test.platen_speed_mm_s",
                fmt_float(v),
                format!(
                    "absent when test.inertial_number (= {}) is given: set the shear rate \
                     one way only",
                    fmt_float(i)
                ),
            );
        }
        if let Some(w) = t.box_width_mm {
            if t.boundary != Boundary::RigidBox {
                c.push(
                    "test.box_width_mm",
                    fmt_float(w),
                    "only with test.boundary = \"rigid-box\"",
                );
            }
        }
    }

    fn validate_run(&self, c: &mut Checker) {
        let r = &self.run;
        if r.name.is_empty()
            || !r
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || "._-".contains(ch))
        {
            c.push(
                "run.name",
                toml::Value::String(r.name.clone()),
                "a non-empty name of letters, digits, '.', '_' and '-' (it names a folder)",
            );
        }
        let every = r.record_every_axial_strain;
        if !(every > 0.0 && every <= self.test.final_axial_strain) {
            c.push(
                "run.record_every_axial_strain",
                fmt_float(every),
                format!(
                    "0 < interval ≤ test.final_axial_strain (= {})",
                    fmt_float(self.test.final_axial_strain)
                ),
            );
        }
        if !(1..=MAX_STEPS).contains(&r.max_steps_per_stage) {
            c.push(
                "run.max_steps_per_stage",
                r.max_steps_per_stage,
                format!("1 ≤ steps ≤ {MAX_STEPS:e}"),
            );
        }
    }

    /// Legitimate but questionable choices, to print before running.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let d_max = self.specimen.gradation.d_max_mm();
        // A rigid box's width is its side, not the (unused) diameter.
        let (key, width) = if self.test.boundary == Boundary::RigidBox {
            (
                "test.box_width_mm",
                self.test.box_width_or(self.specimen.diameter_mm),
            )
        } else {
            ("specimen.diameter_mm", self.specimen.diameter_mm)
        };
        if d_max > 0.0 && width / d_max < 6.0 {
            w.push(format!(
                "{key} / d_max = {:.2} < 6: below the laboratory rule for \
                 triaxial specimens; results may depend on particle size",
                width / d_max
            ));
        }
        if let LoadingRate::InertialNumber(i) = self.test.loading_rate() {
            if i > 1.0e-3 {
                w.push(format!(
                    "test.inertial_number = {} > 1e-3: the test may not be quasi-static",
                    fmt_float(i)
                ));
            }
        }
        w
    }

    /// The resolved configuration as a commented TOML file (written as
    /// `config.toml` into each run folder); it loads back to the same `Config`.
    pub fn to_toml(&self) -> String {
        render_commented(
            self,
            "Resolved configuration of this test, written by triax; \
             `triax run config.toml` repeats it.",
        )
    }
}

/// The whole default configuration with a comment on every key (`triax config`).
pub fn default_toml_with_comments() -> String {
    render_commented(
        &Config::default(),
        "triax configuration (SPEC §8.1). Every key is optional; shown are the defaults. \
         Units are in the key names. Override any key on the command line with \
         --set table.key=value.",
    )
}

// ---------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------

/// A float in TOML syntax that parses back to the same bits.
pub(crate) fn fmt_float(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if a == 0.0 || (1e-2..1e6).contains(&a) {
        format!("{v:?}")
    } else {
        let s = format!("{v:e}");
        match s.split_once('e') {
            Some((mantissa, exp)) if !mantissa.contains('.') => format!("{mantissa}.0e{exp}"),
            _ => s,
        }
    }
}

fn fmt_array(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| fmt_float(*x)).collect();
    format!("[{}]", items.join(", "))
}

fn fmt_value(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) => fmt_float(*f),
        toml::Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(fmt_value).collect();
            format!("[{}]", parts.join(", "))
        }
        other => other.to_string(),
    }
}

fn wrap_comment(out: &mut String, text: &str) {
    const WIDTH: usize = 86;
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > WIDTH {
            out.push_str("# ");
            out.push_str(&line);
            out.push('\n');
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        out.push_str("# ");
        out.push_str(&line);
        out.push('\n');
    }
}

fn lookup<'a>(root: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    path.split('.').try_fold(root, |v, part| v.get(part))
}

fn render_commented(config: &Config, header: &str) -> String {
    let tree = match toml::Value::try_from(config) {
        Ok(t) => t,
        // Only an out-of-range integer (seed > i64::MAX) can fail; validate() reports it.
        Err(e) => return format!("# this configuration cannot be written as TOML: {e}\n"),
    };
    let mut out = String::new();
    wrap_comment(&mut out, header);
    for (table, doc) in TABLES {
        out.push('\n');
        wrap_comment(&mut out, doc);
        out.push_str(&format!("[{table}]\n"));
        for spec in SCHEMA.iter().filter(|s| parent_of(s.path) == *table) {
            wrap_comment(&mut out, spec.doc);
            let leaf = leaf_of(spec.path);
            match lookup(&tree, spec.path) {
                Some(v) => out.push_str(&format!("{leaf} = {}\n", fmt_value(v))),
                None => out.push_str(&format!("# {leaf} = {}\n", spec.example)),
            }
        }
    }
    out
}

// ---------------------------------------------------------------------------
// The key reference (docs/config.md)
// ---------------------------------------------------------------------------

/// The unit of a key, read from its name's suffix (the naming rule of
/// SPEC §8.1: units are in the key names); "" for a fraction, a ratio, a
/// count or a word.
fn unit_of(path: &str) -> &'static str {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_mm_s", "mm/s"),
        ("_n_per_m", "N/m"),
        ("_kg_m3", "kg/m³"),
        ("_kpa", "kPa"),
        ("_mpa", "MPa"),
        ("_pa", "Pa"),
        ("_mm", "mm"),
        ("_min", "min"),
        ("_s", "s"),
        ("_n", "N"),
    ];
    SUFFIXES
        .iter()
        .find(|(suffix, _)| path.ends_with(suffix))
        .map_or("", |(_, unit)| unit)
}

/// A range bound as docs/config.md writes it: plain below 1e5, else in
/// exponent form (`1e12`).
fn fmt_bound(v: f64) -> String {
    if v == 0.0 || (1e-3..1e5).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn md_cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// The generated parts of docs/config.md, by name: `keys` (one table per
/// configuration table, every key with its default, unit and meaning) and
/// `ranges` (the allowed ranges). `triax config --markdown` prints them; a
/// test fails when docs/config.md holds anything else between its
/// `<!-- BEGIN GENERATED name -->` and `<!-- END GENERATED name -->` lines.
pub fn reference_markdown() -> Vec<(&'static str, String)> {
    let tree = toml::Value::try_from(Config::default()).expect("the default config is TOML");
    let mut keys = String::new();
    for (i, (table, doc)) in TABLES.iter().enumerate() {
        if i > 0 {
            keys.push('\n');
        }
        keys.push_str(&format!(
            "### `[{table}]`\n\n{doc}\n\n| key | default | unit | meaning (allowed values) |\n|---|---|---|---|\n"
        ));
        for spec in SCHEMA.iter().filter(|s| parent_of(s.path) == *table) {
            let default = match lookup(&tree, spec.path) {
                Some(v) => format!("`{}`", fmt_value(v)),
                None => format!("absent (example `{}`)", spec.example),
            };
            let unit = match unit_of(spec.path) {
                "" => "–",
                u => u,
            };
            keys.push_str(&format!(
                "| `{}` | {} | {unit} | {} |\n",
                spec.path,
                md_cell(&default),
                md_cell(spec.doc)
            ));
        }
    }
    let mut ranges = String::from("| key | allowed | spans |\n|---|---|---|\n");
    for spec in SCHEMA {
        if let Some(allowed) = spec.rule.allowed() {
            let spans = spec.rule.range().map_or("", |r| r.why);
            ranges.push_str(&format!(
                "| `{}` | {} | {} |\n",
                spec.path,
                md_cell(&allowed),
                md_cell(spans)
            ));
        }
    }
    vec![("keys", keys), ("ranges", ranges)]
}

#[cfg(test)]
mod tests {
    /// docs/config.md's key tables and allowed ranges are what the schema
    /// generates (`triax config --markdown`). `TRIAX_BLESS=1 cargo test -p
    /// triax --lib docs_config` rewrites them after a change to the schema.
    #[test]
    fn docs_config_md_is_generated_from_the_schema() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md");
        let mut doc = std::fs::read_to_string(path).expect("docs/config.md");
        let mut stale = Vec::new();
        for (name, text) in super::reference_markdown() {
            let begin = format!("<!-- BEGIN GENERATED {name}: triax config --markdown -->\n");
            let end = format!("<!-- END GENERATED {name} -->");
            let a = doc
                .find(&begin)
                .unwrap_or_else(|| panic!("docs/config.md lacks {begin}"))
                + begin.len();
            let b = a + doc[a..]
                .find(&end)
                .unwrap_or_else(|| panic!("docs/config.md lacks {end}"));
            if doc[a..b] != text {
                stale.push(name);
                doc.replace_range(a..b, &text);
            }
        }
        if std::env::var("TRIAX_BLESS").as_deref() == Ok("1") {
            std::fs::write(path, doc).expect("docs/config.md written");
            return;
        }
        assert!(
            stale.is_empty(),
            "docs/config.md is stale in {stale:?}: run TRIAX_BLESS=1 cargo test -p triax --lib docs_config"
        );
    }

    /// Every key's unit is read from its name, and every dimensional key has
    /// one.
    #[test]
    fn every_key_has_its_unit_in_its_name() {
        assert_eq!(super::unit_of("specimen.diameter_mm"), "mm");
        assert_eq!(super::unit_of("test.platen_speed_mm_s"), "mm/s");
        assert_eq!(super::unit_of("membrane.bond_shear_strength_n"), "N");
        assert_eq!(super::unit_of("run.time_step_s"), "s");
        assert_eq!(super::unit_of("specimen.porosity"), "");
        for spec in super::SCHEMA {
            if super::unit_of(spec.path).is_empty() {
                assert!(
                    !spec.doc.contains(", mm")
                        && !spec.doc.contains(", kPa")
                        && !spec.doc.contains(", N/m"),
                    "{}: a unit in its doc but not in its name",
                    spec.path
                );
            }
        }
    }

    use super::*;

    /// Every number of the schema has a rule, and the rule is applied: a
    /// NaN given to any numeric key, in a test where the key belongs, is
    /// refused by that key's rule, in its words.
    #[test]
    fn every_numeric_key_has_a_rule_that_validation_applies() {
        for spec in SCHEMA {
            let numeric = matches!(spec.ty, Ty::Float | Ty::AutoOrFloat);
            if !numeric {
                continue;
            }
            // The record interval's rule involves the final strain (written
            // in validate_run); every other number's is the schema's.
            if spec.path != "run.record_every_axial_strain" {
                assert!(
                    !matches!(spec.rule, Rule::Free),
                    "{}: a number without a rule",
                    spec.path
                );
            }
            // The key in a test where it belongs (its gradation kind, its
            // contact model, its boundary), then NaN: refused by its rule.
            let context: &[&str] = match spec.path {
                "specimen.gradation.min_mm" | "specimen.gradation.max_mm" => &[
                    "specimen.gradation.kind=\"range\"",
                    "specimen.gradation.min_mm=6.0",
                    "specimen.gradation.max_mm=12.0",
                ],
                "contact.shear_modulus_mpa" | "contact.poisson_ratio" => &[
                    "contact.model=\"hertz-mindlin\"",
                    "contact.shear_modulus_mpa=2000.0",
                    "contact.poisson_ratio=0.25",
                ],
                "contact.effective_modulus_pa" | "contact.stiffness_ratio" => &[
                    "contact.effective_modulus_pa=1e8",
                    "contact.stiffness_ratio=1.0",
                ],
                "test.box_width_mm" => &["test.boundary=\"rigid-box\""],
                _ => &[],
            };
            let nan = format!("{}=nan", spec.path);
            let sets: Vec<&str> = context.iter().copied().chain([nan.as_str()]).collect();
            let errs = load_str("", &sets).expect_err(&format!("{} = nan accepted", spec.path));
            let says = match spec.rule {
                Rule::Free => "0 < interval".to_string(),
                Rule::Positive(..) => "must be positive".into(),
                Rule::NonNegative(..) => "cannot be negative".into(),
                Rule::Fraction(symbol) => format!("0 ≤ {symbol} < 1"),
                Rule::Interval { allowed, .. } => allowed.into(),
            };
            assert!(
                errs.0
                    .iter()
                    .any(|e| e.key == spec.path && e.allowed.contains(&says)),
                "{}: no `{says}` in {errs}",
                spec.path
            );
        }
        // A rule's words: the sign and the range together.
        let errs = load_str("", &["membrane.thickness_mm=-1"]).unwrap_err();
        assert_eq!(
            errs.to_string(),
            "membrane.thickness_mm = -1.0: allowed > 0 (a thickness must be positive; at \
             most 100.0 and at least 1.0e-3)"
        );
        let errs = load_str("", &["test.local_damping=1"]).unwrap_err();
        assert_eq!(
            errs.to_string(),
            "test.local_damping = 1.0: allowed 0 ≤ α < 1"
        );
    }

    fn load_str(text: &str, sets: &[&str]) -> Result<Config, ConfigErrors> {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        from_toml_str(text, "test.toml", None, &sets)
    }

    fn errors_of(text: &str, sets: &[&str]) -> ConfigErrors {
        load_str(text, sets).expect_err("expected errors")
    }

    #[test]
    fn no_file_gives_the_defaults() {
        assert_eq!(load(None, &[]).unwrap(), Config::default());
    }

    #[test]
    fn commented_default_file_parses_back_to_default() {
        let text = default_toml_with_comments();
        assert_eq!(load_str(&text, &[]).unwrap(), Config::default());
    }

    #[test]
    fn every_leaf_key_is_documented_in_the_default_file() {
        let text = default_toml_with_comments();
        // Configs that between them populate every optional key and every gradation kind.
        let mut full = Config::default();
        full.contact.effective_modulus_pa = Some(1e8);
        full.contact.stiffness_ratio = Some(2.0);
        full.contact.shear_modulus_mpa = Some(2000.0);
        full.contact.poisson_ratio = Some(0.25);
        full.test.platen_speed_mm_s = Some(1.0);
        full.specimen.porosity_above_jamming = Some(0.0);
        full.test.box_width_mm = Some(70.0);
        full.run.time_step_s = Some(1e-6);
        let gradations = [
            Gradation::default(),
            Gradation::Range {
                min_mm: 6.0,
                max_mm: 8.0,
            },
            Gradation::Mixture {
                diameters_mm: vec![4.0],
                volume_fractions: vec![1.0],
            },
            Gradation::Table {
                sieve_mm: vec![4.0, 8.0],
                passing_percent: vec![0.0, 100.0],
            },
        ];
        let mut leaves = Vec::new();
        for g in gradations {
            full.specimen.gradation = g;
            collect_leaves(&toml::Value::try_from(&full).unwrap(), "", &mut leaves);
        }
        for leaf in &leaves {
            let spec = spec_of(leaf).unwrap_or_else(|| panic!("{leaf} missing from SCHEMA"));
            let section = section_of(&text, parent_of(spec.path));
            let name = leaf_of(leaf);
            assert!(
                section.contains(&format!("\n{name} = "))
                    || section.contains(&format!("\n# {name} = ")),
                "{leaf} not shown in the default file"
            );
        }
        // And the schema lists nothing the structs do not have.
        for spec in SCHEMA {
            assert!(
                leaves.iter().any(|l| l == spec.path),
                "{} not a struct field",
                spec.path
            );
        }
    }

    fn collect_leaves(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
        if let toml::Value::Table(t) = v {
            for (k, sub) in t {
                let path = join(prefix, k);
                if sub.is_table() {
                    collect_leaves(sub, &path, out);
                } else if !out.contains(&path) {
                    out.push(path);
                }
            }
        }
    }

    fn section_of<'a>(text: &'a str, table: &str) -> &'a str {
        let start = text.find(&format!("\n[{table}]\n")).expect("table header");
        let rest = &text[start + 1..];
        let end = rest[1..].find("\n[").map_or(rest.len(), |e| e + 1);
        &rest[..end]
    }

    #[test]
    fn to_toml_round_trips_non_default_configs() {
        let mut c = Config::default();
        c.specimen.gradation = Gradation::Table {
            sieve_mm: vec![4.0, 6.0, 12.0],
            passing_percent: vec![0.0, 40.0, 100.0],
        };
        c.contact = ContactConfig {
            kn_n_per_m: None,
            ks_n_per_m: None,
            effective_modulus_pa: Some(1.23e8),
            stiffness_ratio: Some(2.5),
            ..ContactConfig::default()
        };
        c.test.inertial_number = None;
        c.test.platen_speed_mm_s = Some(12.5);
        c.membrane.ball_radius_mm = AutoOr::Value(0.35);
        c.membrane.mass_scaling = AutoOr::Value(100.0);
        c.membrane.bond_normal_strength_n = 3.3e-7;
        c.run.generation_friction = AutoOr::Value(0.1);
        c.run.time_step_s = Some(2.5e-7);
        c.run.name = "round-trip_1.0".into();
        let back = load_str(&c.to_toml(), &[]).unwrap();
        assert_eq!(back, c);
        assert_eq!(
            back.contact.stiffness(),
            ContactStiffness::Deformability {
                effective_modulus_pa: 1.23e8,
                stiffness_ratio: 2.5
            }
        );
        assert_eq!(back.test.loading_rate(), LoadingRate::PlatenSpeedMmS(12.5));
    }

    #[test]
    fn float_formatting_round_trips() {
        for v in [
            0.0,
            1.0,
            0.3,
            1e6,
            1.0e-3,
            2.5e-7,
            123456.789,
            7e5,
            -4.5,
            1.0 / 3.0,
        ] {
            let parsed: toml::Table = format!("v = {}", fmt_float(v)).parse().unwrap();
            assert_eq!(parsed["v"].as_float(), Some(v), "{v}");
        }
    }

    #[test]
    fn each_validation_rule_names_its_key() {
        let cases: &[(&str, &str)] = &[
            ("[specimen]\ndiameter_mm = 0", "specimen.diameter_mm"),
            ("[specimen]\nheight_mm = -1", "specimen.height_mm"),
            ("[specimen]\nporosity = 0.7", "specimen.porosity"),
            ("[specimen]\nporosity = 0.2", "specimen.porosity"),
            ("[specimen]\ndensity_kg_m3 = 0", "specimen.density_kg_m3"),
            ("[specimen]\npacking_file = \"/nonexistent/packing.csv\"", "specimen.packing_file"),
            ("[specimen.gradation]\ndiameter_mm = -8", "specimen.gradation.diameter_mm"),
            ("[specimen.gradation]\ndiameter_mm = 40", "specimen.gradation.diameter_mm"),
            ("[specimen.gradation]\nkind = \"range\"\nmin_mm = 8\nmax_mm = 6", "specimen.gradation.max_mm"),
            ("[specimen.gradation]\nkind = \"range\"\nmin_mm = 0\nmax_mm = 6", "specimen.gradation.min_mm"),
            ("[specimen.gradation]\nkind = \"range\"\nmin_mm = 6\nmax_mm = 36", "specimen.gradation.max_mm"),
            ("[specimen.gradation]\nkind = \"mixture\"\ndiameters_mm = [4, 12]\nvolume_fractions = [0.9, 0.2]", "specimen.gradation.volume_fractions"),
            ("[specimen.gradation]\nkind = \"mixture\"\ndiameters_mm = [4, 12]\nvolume_fractions = [1.0]", "specimen.gradation.volume_fractions"),
            ("[specimen.gradation]\nkind = \"mixture\"\ndiameters_mm = [0, 12]\nvolume_fractions = [0.5, 0.5]", "specimen.gradation.diameters_mm"),
            ("[specimen.gradation]\nkind = \"mixture\"\ndiameters_mm = []\nvolume_fractions = []", "specimen.gradation.diameters_mm"),
            ("[specimen.gradation]\nkind = \"table\"\nsieve_mm = [4, 8, 6]\npassing_percent = [0, 50, 100]", "specimen.gradation.sieve_mm"),
            ("[specimen.gradation]\nkind = \"table\"\nsieve_mm = [4, 6, 8]\npassing_percent = [0, 60, 50]", "specimen.gradation.passing_percent"),
            ("[specimen.gradation]\nkind = \"table\"\nsieve_mm = [4, 6, 8]\npassing_percent = [10, 60, 100]", "specimen.gradation.passing_percent"),
            ("[specimen.gradation]\nkind = \"table\"\nsieve_mm = [4, 6]\npassing_percent = [0, 50, 100]", "specimen.gradation.passing_percent"),
            ("[specimen.gradation]\nkind = \"table\"\nsieve_mm = [4]\npassing_percent = [100]", "specimen.gradation.sieve_mm"),
            ("[specimen.gradation]\nkind = \"range\"\ndiameter_mm = 4\nmin_mm = 4\nmax_mm = 6", "specimen.gradation.diameter_mm"),
            ("[specimen.gradation]\nkind = \"range\"\nmin_mm = 4", "specimen.gradation.max_mm"),
            ("[specimen.gradation]\nkind = \"sand\"", "specimen.gradation.kind"),
            ("[contact]\nkn_n_per_m = 0", "contact.kn_n_per_m"),
            ("[contact]\nks_n_per_m = -5", "contact.ks_n_per_m"),
            ("[contact]\neffective_modulus_pa = 1e8\nstiffness_ratio = 2\nkn_n_per_m = 1e6", "contact.kn_n_per_m"),
            ("[contact]\neffective_modulus_pa = 1e8", "contact.stiffness_ratio"),
            ("[contact]\nstiffness_ratio = 2", "contact.effective_modulus_pa"),
            ("[contact]\neffective_modulus_pa = -1\nstiffness_ratio = 2", "contact.effective_modulus_pa"),
            ("[contact]\neffective_modulus_pa = 1e8\nstiffness_ratio = 0", "contact.stiffness_ratio"),
            ("[contact]\nfriction = -0.1", "contact.friction"),
            ("[contact]\ndamping_normal = 1.0", "contact.damping_normal"),
            ("[contact]\ndamping_shear = -0.1", "contact.damping_shear"),
            ("[contact]\nmodel = \"hertz\"", "contact.model"),
            ("[contact]\nmodel = \"hertz-mindlin\"", "contact.shear_modulus_mpa"),
            ("[contact]\nmodel = \"hertz-mindlin\"\nshear_modulus_mpa = 2000", "contact.poisson_ratio"),
            ("[contact]\nmodel = \"hertz-mindlin\"\nshear_modulus_mpa = 2000\npoisson_ratio = 0.25\nkn_n_per_m = 1e6", "contact.kn_n_per_m"),
            ("[contact]\nmodel = \"hertz-mindlin\"\nshear_modulus_mpa = 2000\npoisson_ratio = 0.25\neffective_modulus_pa = 1e8\nstiffness_ratio = 2", "contact.effective_modulus_pa"),
            ("[contact]\nmodel = \"hertz-mindlin\"\nshear_modulus_mpa = 0\npoisson_ratio = 0.25", "contact.shear_modulus_mpa"),
            ("[contact]\nmodel = \"hertz-mindlin\"\nshear_modulus_mpa = 2000\npoisson_ratio = 0.6", "contact.poisson_ratio"),
            ("[contact]\nshear_modulus_mpa = 2000", "contact.shear_modulus_mpa"),
            ("[contact]\npoisson_ratio = 0.25", "contact.poisson_ratio"),
            ("[platen]\nkn_n_per_m = 0", "platen.kn_n_per_m"),
            ("[platen]\nks_n_per_m = 0", "platen.ks_n_per_m"),
            ("[platen]\nfriction = -1", "platen.friction"),
            ("[membrane]\nyoung_modulus_mpa = 0", "membrane.young_modulus_mpa"),
            ("[membrane]\nthickness_mm = 0", "membrane.thickness_mm"),
            ("[membrane]\npoisson_ratio = 0.4", "membrane.poisson_ratio"),
            ("[membrane]\npoisson_ratio = -1.0", "membrane.poisson_ratio"),
            ("[membrane]\nball_radius_mm = -0.3", "membrane.ball_radius_mm"),
            ("[membrane]\nball_radius_mm = \"big\"", "membrane.ball_radius_mm"),
            ("[membrane]\nfriction = -0.2", "membrane.friction"),
            ("[membrane]\nkn_n_per_m = 0", "membrane.kn_n_per_m"),
            ("[membrane]\ndensity_kg_m3 = 0", "membrane.density_kg_m3"),
            ("[membrane]\nmass_scaling = 0", "membrane.mass_scaling"),
            ("[membrane]\nbond_normal_strength_n = 0", "membrane.bond_normal_strength_n"),
            ("[membrane]\nbond_shear_strength_n = -1", "membrane.bond_shear_strength_n"),
            ("[test]\nconfining_pressure_kpa = 0", "test.confining_pressure_kpa"),
            ("[test]\nfinal_axial_strain = 0", "test.final_axial_strain"),
            ("[test]\nfinal_axial_strain = 0.6", "test.final_axial_strain"),
            ("[test]\ninertial_number = 1e-3\nplaten_speed_mm_s = 5", "test.platen_speed_mm_s"),
            ("[test]\ninertial_number = 0", "test.inertial_number"),
            ("[test]\nplaten_speed_mm_s = -5", "test.platen_speed_mm_s"),
            ("[test]\nlocal_damping = 1.0", "test.local_damping"),
            ("[test]\nboundary = \"rubber\"", "test.boundary"),
            ("[test]\nbox_width_mm = 70", "test.box_width_mm"),
            ("[test]\nboundary = \"rigid-box\"\nbox_width_mm = 0", "test.box_width_mm"),
            ("[run]\nname = \"a/b\"", "run.name"),
            ("[run]\ntime_step_safety = 0", "run.time_step_safety"),
            ("[run]\ntime_step_safety = 1.5", "run.time_step_safety"),
            ("[run]\ntime_step_s = 0", "run.time_step_s"),
            ("[run]\nunbalanced_ratio = 0", "run.unbalanced_ratio"),
            ("[run]\nrecord_every_axial_strain = 0", "run.record_every_axial_strain"),
            ("[run]\nrecord_every_axial_strain = 0.1", "run.record_every_axial_strain"),
            ("[run]\ncheckpoint_every_min = -1", "run.checkpoint_every_min"),
            ("[run]\ngeneration_friction = -0.5", "run.generation_friction"),
            ("[run]\nmax_steps_per_stage = 0", "run.max_steps_per_stage"),
            ("[run]\nsnapshots = -1", "run.snapshots"),
            ("[run]\nthreads = 1.5", "run.threads"),
            ("[specimen]\nseed = \"one\"", "specimen.seed"),
        ];
        for (text, key) in cases {
            let errs = errors_of(text, &[]);
            assert!(
                errs.mentions(key),
                "{text:?}: expected an error on {key}, got:\n{errs}"
            );
            let shown = errs.to_string();
            assert!(shown.contains(key), "{shown}");
        }
    }

    #[test]
    fn all_errors_are_reported_at_once() {
        let errs = errors_of(
            "[specimen]\nporosity = 0.7\ndiamter_mm = 70\n[membrane]\npoisson_ratio = 0.5\n\
             [test]\nconfining_pressure_kpa = \"high\"",
            &[],
        );
        assert_eq!(errs.0.len(), 4, "{errs}");
        assert!(errs.mentions("specimen.porosity"));
        assert!(errs.mentions("specimen.diamter_mm"));
        assert!(errs.mentions("membrane.poisson_ratio"));
        assert!(errs.mentions("test.confining_pressure_kpa"));
        assert_eq!(errs.to_string().lines().count(), 4);
    }

    #[test]
    fn porosity_message_is_as_specified() {
        let errs = errors_of("[specimen]\nporosity = 0.7", &[]);
        assert_eq!(
            errs.to_string(),
            "specimen.porosity = 0.7: allowed 0.26 ≤ n ≤ 0.60 (spheres cannot be packed outside this range)"
        );
    }

    #[test]
    fn unknown_keys_get_the_nearest_valid_key() {
        let errs = errors_of("[test]\nconfining_presure_kpa = 100", &[]);
        assert_eq!(errs.0[0].kind, ErrorKind::UnknownKey);
        assert!(
            errs.to_string()
                .contains("did you mean `test.confining_pressure_kpa`?"),
            "{errs}"
        );
        // Right name, wrong table.
        let errs = errors_of("[specimen]\nconfining_pressure_kpa = 100", &[]);
        assert!(
            errs.to_string().contains("`test.confining_pressure_kpa`"),
            "{errs}"
        );
        // Misspelt table.
        let errs = errors_of("[membrne]\nfriction = 0.1", &[]);
        assert!(errs.to_string().contains("`membrane`"), "{errs}");
        // Nothing close: list the table's keys.
        let errs = errors_of("[platen]\nxyzzy = 1", &[]);
        assert!(
            errs.to_string()
                .contains("kn_n_per_m, ks_n_per_m, friction"),
            "{errs}"
        );
    }

    #[test]
    fn malformed_toml_reports_line_and_column() {
        let errs = errors_of("[specimen]\nporosity = 0.38\nheight_mm = = 3\n", &[]);
        assert_eq!(errs.0[0].kind, ErrorKind::Syntax);
        assert!(errs.0[0].key.starts_with("test.toml:3:"), "{errs}");
        let col: usize = errs.0[0].key.rsplit(':').next().unwrap().parse().unwrap();
        assert!((11..=13).contains(&col), "{errs}");
    }

    #[test]
    fn set_overrides_nested_keys() {
        let c = load_str(
            "[test]\nconfining_pressure_kpa = 150",
            &[
                "test.confining_pressure_kpa=100",
                "specimen.gradation.kind=mixture",
                "specimen.gradation.diameters_mm=[4, 12]",
                "specimen.gradation.volume_fractions=[0.9, 0.1]",
                "run.name=sweep-7",
                "membrane.ball_radius_mm=0.4",
                "test.boundary=rigid-cylinder",
            ],
        )
        .unwrap();
        assert_eq!(c.test.confining_pressure_kpa, 100.0);
        assert_eq!(
            c.specimen.gradation,
            Gradation::Mixture {
                diameters_mm: vec![4.0, 12.0],
                volume_fractions: vec![0.9, 0.1]
            }
        );
        assert_eq!(c.run.name, "sweep-7");
        assert_eq!(c.membrane.ball_radius_mm, AutoOr::Value(0.4));
        assert_eq!(c.test.boundary, Boundary::RigidCylinder);
        // Setting the kind drops the keys of the old kind written in the file.
        let c = load_str(
            "[specimen.gradation]\nkind = \"uniform\"\ndiameter_mm = 4",
            &[
                "specimen.gradation.kind=range",
                "specimen.gradation.min_mm=6",
                "specimen.gradation.max_mm=8",
            ],
        )
        .unwrap();
        assert_eq!(
            c.specimen.gradation,
            Gradation::Range {
                min_mm: 6.0,
                max_mm: 8.0
            }
        );
    }

    #[test]
    fn set_of_one_alternative_replaces_the_other() {
        let base = default_toml_with_comments();
        let c = load_str(
            &base,
            &[
                "contact.effective_modulus_pa=1e8",
                "contact.stiffness_ratio=2",
                "test.platen_speed_mm_s=5",
            ],
        )
        .unwrap();
        assert_eq!(
            c.contact.stiffness(),
            ContactStiffness::Deformability {
                effective_modulus_pa: 1e8,
                stiffness_ratio: 2.0
            }
        );
        assert_eq!(c.test.loading_rate(), LoadingRate::PlatenSpeedMmS(5.0));
        let c = load_str(
            &c.to_toml(),
            &["contact.kn_n_per_m=3e6", "test.inertial_number=1e-4"],
        )
        .unwrap();
        assert_eq!(
            c.contact.stiffness(),
            ContactStiffness::Direct {
                kn_n_per_m: 3e6,
                ks_n_per_m: 1e6
            }
        );
        assert_eq!(c.test.loading_rate(), LoadingRate::InertialNumber(1e-4));
    }

    #[test]
    fn porosity_is_given_one_way_only() {
        // A --set of one way replaces the other, both ways round.
        let c = load_str(
            &default_toml_with_comments(),
            &["specimen.porosity_above_jamming=-0.005"],
        )
        .unwrap();
        assert_eq!(
            c.specimen.porosity_target(),
            PorosityTarget::AboveJamming(-0.005)
        );
        assert_eq!(c.specimen.porosity, None);
        assert!((c.specimen.porosity_estimate() - 0.395).abs() < 1e-12);
        let c = load_str(&c.to_toml(), &["specimen.porosity=0.41"]).unwrap();
        assert_eq!(c.specimen.porosity_target(), PorosityTarget::Porosity(0.41));
        // Both in one file: refused, naming both.
        let errs = errors_of(
            "[specimen]\nporosity = 0.4\nporosity_above_jamming = 0.01",
            &[],
        );
        assert_eq!(
            errs.to_string(),
            "specimen.porosity_above_jamming = 0.01: allowed absent when specimen.porosity \
             (= 0.4) is given: set the target porosity one way only"
        );
        // Outside its range: refused before any work.
        let errs = errors_of("[specimen]\nporosity_above_jamming = -0.1", &[]);
        assert!(
            errs.to_string()
                .starts_with("specimen.porosity_above_jamming = -0.1: allowed -0.04 ≤ Δn ≤ 0.15"),
            "{errs}"
        );
    }

    #[test]
    fn set_rejects_unknown_keys_and_bad_syntax() {
        let errs = errors_of("", &["test.confining_pressure=100", "porosity"]);
        assert!(errs.mentions("test.confining_pressure"), "{errs}");
        assert!(
            errs.to_string()
                .contains("did you mean `test.confining_pressure_kpa`?"),
            "{errs}"
        );
        assert!(errs.mentions("--set"), "{errs}");
        let errs = errors_of("", &["specimen.porosity=abc"]);
        assert_eq!(errs.0[0].kind, ErrorKind::WrongType, "{errs}");
    }

    #[test]
    fn alternatives_resolve() {
        let c = load_str(
            "[contact]\neffective_modulus_pa = 5e7\nstiffness_ratio = 1.5",
            &[],
        )
        .unwrap();
        assert_eq!(c.contact.kn_n_per_m, None);
        assert!(matches!(
            c.contact.stiffness(),
            ContactStiffness::Deformability { .. }
        ));
        let c = load_str("[contact]\nkn_n_per_m = 2e6", &[]).unwrap();
        assert_eq!(
            c.contact.stiffness(),
            ContactStiffness::Direct {
                kn_n_per_m: 2e6,
                ks_n_per_m: 1e6
            }
        );
        let c = load_str("[test]\nplaten_speed_mm_s = 3", &[]).unwrap();
        assert_eq!(c.test.loading_rate(), LoadingRate::PlatenSpeedMmS(3.0));
        assert_eq!(
            Config::default().test.loading_rate(),
            LoadingRate::InertialNumber(1e-3)
        );
    }

    #[test]
    fn warnings_flag_a_coarse_specimen() {
        let c = load_str("[specimen.gradation]\ndiameter_mm = 14", &[]).unwrap();
        assert!(c.warnings().iter().any(|w| w.contains("< 6")));
        assert!(Config::default().warnings().is_empty());
    }

    #[test]
    fn missing_file_is_an_io_error() {
        let errs = load(Some(Path::new("/nonexistent/triax.toml")), &[]).unwrap_err();
        assert_eq!(errs.0[0].kind, ErrorKind::Io);
        assert!(errs.to_string().contains("/nonexistent/triax.toml"));
    }

    #[test]
    fn relative_packing_file_is_taken_from_the_config_folder() {
        let dir = std::env::temp_dir().join(format!("triax-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("packing.csv"), "id,x\n").unwrap();
        let file = dir.join("c.toml");
        std::fs::write(&file, "[specimen]\npacking_file = \"packing.csv\"\n").unwrap();
        let c = load(Some(&file), &[]).unwrap();
        assert_eq!(Path::new(&c.specimen.packing_file), dir.join("packing.csv"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
