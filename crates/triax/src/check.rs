//! `triax check`: validates a configuration (every error at once, physics
//! checks included) and prints what it resolves to: particle and membrane
//! ball counts, time step, shear rate, steps and a run-time estimate; and
//! [`prepare_config`], the same checks before `triax run` (and every other
//! way of starting a test) does any work.

use std::path::Path;

use anyhow::{anyhow, Result};
use triax_core::membrane::{lattice_shape, LatticeShape};
use triax_core::specimen::generate::Packing;
use triax_core::triaxial::{Boundary, ShearRate};

use crate::config::{self, Config, ConfigError, ConfigErrors, PorosityTarget, MAX_STEPS};
use crate::progress::format_duration;
use crate::resolve::{self, Resolved};

/// Engine seconds per step of one grain and of one membrane ball in a whole
/// triaxial test (the step timers' total over the steps), release build, 2
/// threads, on the 2-core development machine (AMD EPYC guest, AVX2: the
/// step's lanes run), refitted on 2026-12-24 (commit `303c611`) by
/// `tools/bench/triaxial_cost.sh` (least squares, no intercept) to five
/// quiet runs: the default test (1246 grains of 8 mm, 9266 membrane balls,
/// 0.55 ms per step), the paper's uniform 4 mm test to the end (9968
/// grains, 20 496 balls, 2.25 ms), the 4 mm specimen in a rigid cylinder
/// (0.59 ms) and the 6 and 8 mm specimens in the membrane (0.62 and 0.53
/// ms). The fit gives those within −10% to +30% (docs/benchmarks.md). The
/// constants before it were 0.19 and 0.11 µs (`8c61e2d`, before the
/// lanes); a CPU without AVX2 runs the one-contact kernels and is nearer
/// those.
pub const NOMINAL_SECONDS_PER_GRAIN_STEP: f64 = 7.1e-8;
/// See [`NOMINAL_SECONDS_PER_GRAIN_STEP`].
pub const NOMINAL_SECONDS_PER_BALL_STEP: f64 = 6.5e-8;
/// Steps the confine stage takes (fixed ramp in the core).
const CONFINE_STEPS: u64 = 3000;

/// Peak resident memory of a test: a fixed part and bytes per grain and per
/// membrane ball, fitted to the maximum resident set (`/usr/bin/time -v`)
/// of short runs (release build, one thread) of the default specimen and
/// of the 4 mm one inside a rigid cylinder (25.9 and 61.7 MB: 4.2 kB per
/// grain) and inside the membrane (56.8 and 144.7 MB: 3.4 and 4.2 kB per
/// ball); the fit predicts the two membrane tests within +12% and +1%
/// (docs/benchmarks.md).
pub const NOMINAL_BYTES_FIXED: f64 = 21e6;
/// See [`NOMINAL_BYTES_FIXED`].
pub const NOMINAL_BYTES_PER_GRAIN: f64 = 4.2e3;
/// See [`NOMINAL_BYTES_FIXED`].
pub const NOMINAL_BYTES_PER_BALL: f64 = 4.2e3;
/// The most grains, and the most membrane balls, of one test (the
/// generator's own limit).
pub const MAX_BODIES: f64 = triax_core::specimen::gradation::MAX_SAMPLED_PARTICLES as f64;

/// What `triax check` predicts of a test before it runs.
pub struct Estimate {
    /// Grains (from the packing file, else expected from the gradation).
    pub n_grains: f64,
    /// The membrane lattice's size, for a membrane test.
    pub lattice: Option<LatticeShape>,
    /// Platen speed (m/s, each) and axial strain rate (1/s) in shear.
    pub speed: f64,
    /// See `speed`.
    pub rate: f64,
    /// The inertial number of that rate, rate · d50 · √(ρ/σ3).
    pub inertial_number: f64,
    /// Steps of shear to the final axial strain (at most [`MAX_STEPS`]).
    pub shear_steps: u64,
    /// The same, unbounded (may be huge or not finite before [`limits`]).
    pub shear_steps_f: f64,
    /// Membrane balls.
    pub n_balls: f64,
    /// Nominal wall seconds per step ([`NOMINAL_SECONDS_PER_GRAIN_STEP`]).
    pub per_step: f64,
}

impl Estimate {
    /// The test's grains and balls, shear rate and steps.
    pub fn new(cfg: &Config, res: &Resolved, packing: Option<&Packing>) -> Self {
        let tx = &res.triaxial;
        let n_grains = match packing {
            Some(p) => p.radius.len() as f64,
            None => res.gradation.expected_count(
                (1.0 - cfg.specimen.porosity_estimate()) * res.generation.mould().volume(),
            ),
        };
        let lattice = (tx.boundary == Boundary::Membrane)
            .then(|| lattice_shape(0.5 * tx.diameter, tx.height, tx.membrane.ball_radius));
        let root = (tx.density / tx.confining_pressure).sqrt();
        let (speed, rate) = match tx.rate {
            ShearRate::InertialNumber(i) => {
                let rate = i / (res.d50 * root);
                (0.5 * rate * tx.height, rate)
            }
            ShearRate::PlatenSpeed(v) => (v, 2.0 * v / tx.height),
        };
        let travel = tx.height * (1.0 - (-tx.final_axial_strain).exp());
        let shear_steps_f = (travel / (2.0 * speed) / res.dt).ceil();
        // Saturating: [`limits`] refuses what does not fit.
        let shear_steps = if shear_steps_f.is_finite() {
            shear_steps_f.min(MAX_STEPS as f64) as u64
        } else {
            MAX_STEPS
        };
        let n_balls = lattice.as_ref().map_or(0, |l| l.len());
        let per_step = n_grains * NOMINAL_SECONDS_PER_GRAIN_STEP
            + n_balls as f64 * NOMINAL_SECONDS_PER_BALL_STEP;
        Self {
            n_grains,
            lattice,
            speed,
            rate,
            inertial_number: rate * res.d50 * root,
            shear_steps,
            shear_steps_f,
            per_step,
            n_balls: n_balls as f64,
        }
    }

    /// Nominal peak memory of the run, bytes.
    pub fn memory_bytes(&self) -> f64 {
        NOMINAL_BYTES_FIXED
            + self.n_grains * NOMINAL_BYTES_PER_GRAIN
            + self.n_balls * NOMINAL_BYTES_PER_BALL
    }

    /// Nominal wall seconds of the stages whose length is known beforehand
    /// (confine and shear).
    pub fn known_seconds(&self) -> f64 {
        (self.shear_steps + CONFINE_STEPS) as f64 * self.per_step
    }
}

/// The key that sets the grain size, and its value as text.
fn size_key(cfg: &Config) -> (&'static str, String) {
    use crate::config::{fmt_float, Gradation};
    match &cfg.specimen.gradation {
        Gradation::Uniform { diameter_mm } => {
            ("specimen.gradation.diameter_mm", fmt_float(*diameter_mm))
        }
        Gradation::Range { min_mm, .. } => ("specimen.gradation.min_mm", fmt_float(*min_mm)),
        Gradation::Mixture { diameters_mm, .. } => (
            "specimen.gradation.diameters_mm",
            format!("{diameters_mm:?}"),
        ),
        Gradation::Table { sieve_mm, .. } => {
            ("specimen.gradation.sieve_mm", format!("{sieve_mm:?}"))
        }
    }
}

/// Total memory of this machine, bytes (Linux: /proc/meminfo), if known.
fn machine_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// What a configuration implies, checked before any work (by `check` and
/// `run` alike): finite, and within what one test can hold — grains and
/// membrane balls, the time step, the shear's steps, the memory.
pub fn limits(cfg: &Config, res: &Resolved, est: &Estimate) -> Vec<ConfigError> {
    let mut errors = Vec::new();
    let (size_key, size_value) = size_key(cfg);
    if !(est.n_grains.is_finite() && est.n_grains <= MAX_BODIES) {
        errors.push(ConfigError::invalid(
            size_key,
            &size_value,
            format!(
                "a specimen of at most {MAX_BODIES:.0e} grains; this gradation in a {:.1} mm x \
                 {:.1} mm mould at porosity {} needs about {:.3e}: a coarser gradation or a \
                 smaller specimen",
                cfg.specimen.diameter_mm,
                cfg.specimen.height_mm,
                porosity_text(cfg),
                est.n_grains
            ),
        ));
    }
    if !(est.n_balls.is_finite() && est.n_balls <= MAX_BODIES) {
        errors.push(ConfigError::invalid(
            "membrane.ball_radius_mm",
            format!("{:?}", cfg.membrane.ball_radius_mm),
            format!(
                "a membrane of at most {MAX_BODIES:.0e} balls; this one needs {:.3e}",
                est.n_balls
            ),
        ));
    }
    if !(res.dt.is_finite() && res.dt > 0.0 && res.critical_dt.is_finite()) {
        errors.push(ConfigError::invalid(
            "run.time_step_s",
            format!("{:e} (critical {:e})", res.dt, res.critical_dt),
            "a finite time step > 0: check the stiffnesses and densities",
        ));
    }
    let rate_key = match res.triaxial.rate {
        ShearRate::InertialNumber(_) => "test.inertial_number",
        ShearRate::PlatenSpeed(_) => "test.platen_speed_mm_s",
    };
    if !(est.speed.is_finite() && est.speed > 0.0) {
        errors.push(ConfigError::invalid(
            rate_key,
            format!("(platen speed {:e} m/s)", est.speed),
            "a finite platen speed > 0",
        ));
    } else if !(est.shear_steps_f.is_finite() && est.shear_steps_f <= MAX_STEPS as f64) {
        errors.push(ConfigError::invalid(
            rate_key,
            format!(
                "(platen speed {:.3e} mm/s, time step {:.3e} s)",
                est.speed * 1e3,
                res.dt
            ),
            format!(
                "a shear of at most {MAX_STEPS:.0e} steps; this one needs {:.3e}: a faster rate, \
                 a smaller test.final_axial_strain, or a larger time step",
                est.shear_steps_f
            ),
        ));
    }
    let threads = res.triaxial.threads;
    if threads > cores() {
        errors.push(ConfigError::invalid(
            "run.threads",
            threads,
            format!(
                "0 (all cores) or 1 to {} (this machine's cores; more threads than cores only \
                 slow a run down); --threads overrides it",
                cores()
            ),
        ));
    }
    let memory = est.memory_bytes();
    let too_many = !(est.n_grains <= MAX_BODIES && est.n_balls <= MAX_BODIES);
    if let Some(total) = machine_memory().filter(|_| !too_many) {
        if !memory.is_finite() || memory > total {
            errors.push(ConfigError::invalid(
                size_key,
                &size_value,
                format!(
                    "a test that fits this machine's memory ({:.1} GiB); this one needs about \
                     {:.1} GiB ({:.3e} grains, {:.3e} membrane balls): a coarser gradation or \
                     a smaller specimen",
                    total / GIB,
                    memory / GIB,
                    est.n_grains,
                    est.n_balls
                ),
            ));
        }
    }
    errors
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// This machine's cores (those this process may use).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |c| c.get())
}

/// A count of threads (or of tests at a time) for `what`, checked against
/// this machine's cores: `zero_means_all` when 0 stands for all cores.
pub fn threads_error(n: usize, what: &str, zero_means_all: bool) -> Option<String> {
    let cores = cores();
    let low = if zero_means_all {
        "0 (all cores) or 1"
    } else {
        "1"
    };
    let bad = if zero_means_all {
        n > cores
    } else {
        n == 0 || n > cores
    };
    bad.then(|| {
        format!(
            "{what} = {n}: allowed {low} to {cores} (this machine's cores; more threads than \
             cores only slow the work down)"
        )
    })
}

/// `triax check CONFIG`.
pub fn command(path: &Path, sets: &[String], threads: Option<usize>) -> Result<()> {
    let Prepared { cfg, res, packing } = prepare_config(Some(path), sets, threads)?;
    for w in cfg.warnings().iter().chain(&res.warnings) {
        eprintln!("warning: {w}");
    }
    println!("{}: valid", path.display());
    let tx = &res.triaxial;
    let radius = 0.5 * tx.diameter;
    let mould = res.generation.mould();
    let volume = mould.volume();
    let est = Estimate::new(&cfg, &res, packing.as_ref());
    match &packing {
        Some(p) => println!(
            "specimen: from {} ({} grains)",
            cfg.specimen.packing_file,
            p.radius.len()
        ),
        None => println!(
            "specimen: {} {:.1} mm x {:.1} mm, porosity {}, expected {:.0} grains (solid volume {:.3} cm³), d50 {:.3} mm",
            mould.shape.name(),
            mould.width * 1e3,
            mould.height * 1e3,
            porosity_text(&cfg),
            est.n_grains,
            (1.0 - cfg.specimen.porosity_estimate()) * volume * 1e6,
            res.d50 * 1e3
        ),
    }
    match &est.lattice {
        Some(lattice) => {
            let r_m = tx.membrane.ball_radius;
            println!(
                "membrane: {} balls ({} rings of {}), r_m = {:.4} mm, R/r_m = {:.1}",
                lattice.len(),
                lattice.n_rings,
                lattice.n_per_ring,
                r_m * 1e3,
                radius / r_m
            );
            if let Some(note) = &res.ball_radius_note {
                println!("  {note}");
            }
        }
        None => println!("lateral boundary: {:?} (no membrane)", tx.boundary),
    }
    println!(
        "time step: {:.4e} s (critical {:.4e} s{})",
        res.dt,
        res.critical_dt,
        if tx.time_step.is_some() {
            ", given".to_string()
        } else {
            format!(", safety {}", tx.time_step_safety)
        }
    );
    println!(
        "shear: platen speed {:.4} mm/s each, strain rate {:.4e} /s, inertial number {:.2e}{}",
        est.speed * 1e3,
        est.rate,
        est.inertial_number,
        if est.inertial_number > crate::resolve::QUASI_STATIC_INERTIAL_NUMBER {
            " (> 1e-3: may not be quasi-static)"
        } else {
            ""
        }
    );
    let shear_steps = est.shear_steps;
    let cap = tx.max_steps_per_stage;
    println!("steps:");
    println!("  generate     until equilibrium, at most {cap} steps (per friction trial)");
    println!("  settle       until equilibrium, at most {cap} steps");
    println!("  confine      {CONFINE_STEPS} steps (pressure ramp)");
    println!("  consolidate  until equilibrium at σ3, at most {cap} steps");
    println!(
        "  shear        about {shear_steps} steps to ε1 = {}",
        tx.final_axial_strain
    );
    let per_step = est.per_step;
    let known = est.known_seconds();
    let worst = known + 2.0 * cap as f64 * per_step;
    println!(
        "expected time: about {} for confine and shear ({:.2} ms per step), plus settle and consolidate \
         (up to {} if they run to their caps), plus generation; from nominal costs of {:.2} µs per grain-step \
         and {:.2} µs per membrane-ball-step measured at 2 threads on a 2-core machine",
        format_duration(known),
        per_step * 1e3,
        format_duration(worst),
        NOMINAL_SECONDS_PER_GRAIN_STEP * 1e6,
        NOMINAL_SECONDS_PER_BALL_STEP * 1e6
    );
    println!(
        "memory: about {:.0} MB ({:.1} kB per grain, {:.1} kB per membrane ball, plus {:.0} MB){}",
        est.memory_bytes() * 1e-6,
        NOMINAL_BYTES_PER_GRAIN * 1e-3,
        NOMINAL_BYTES_PER_BALL * 1e-3,
        NOMINAL_BYTES_FIXED * 1e-6,
        machine_memory().map_or(String::new(), |t| format!(
            " of this machine's {:.1} GiB",
            t / GIB
        ))
    );
    println!("\nresolved configuration:\n");
    print!("{}", cfg.to_toml());
    Ok(())
}

/// The target porosity as `check` says it: the value, or for a target
/// relative to jamming the rule and the guess the estimates use.
fn porosity_text(cfg: &Config) -> String {
    match cfg.specimen.porosity_target() {
        PorosityTarget::Porosity(n) => format!("{n}"),
        PorosityTarget::AboveJamming(dn) => format!(
            "jamming porosity {} {} (measured at generation; estimated here at {:.3})",
            if dn < 0.0 { "-" } else { "+" },
            dn.abs(),
            cfg.specimen.porosity_estimate()
        ),
    }
}

/// What `triax check` derives from a checked configuration, as JSON with
/// SI-suffixed names (those of `summary.json`'s `derived` block where the
/// quantity is the same): the specimen's expected grains, the membrane's
/// lattice, the time step, the shear rate and steps, the run time and
/// memory estimates, and the warnings.
pub fn derived(prep: &Prepared) -> serde_json::Value {
    let Prepared { cfg, res, packing } = prep;
    let tx = &res.triaxial;
    let mould = res.generation.mould();
    let est = Estimate::new(cfg, res, packing.as_ref());
    let lattice = est.lattice.as_ref();
    let r_m = tx.membrane.ball_radius;
    let mut warnings = cfg.warnings();
    warnings.extend(res.warnings.iter().cloned());
    serde_json::json!({
        "n_grains": est.n_grains,
        "n_grains_from": if packing.is_some() { "packing_file" } else { "expected from the gradation" },
        "mould": {
            "shape": mould.shape.name(),
            "width_mm": mould.width * 1e3,
            "height_mm": mould.height * 1e3,
        },
        "porosity_estimate": cfg.specimen.porosity_estimate(),
        "solid_volume_m3": (1.0 - cfg.specimen.porosity_estimate()) * mould.volume(),
        "d50_mm": res.d50 * 1e3,
        "n_membrane_balls": est.n_balls,
        "membrane_rings": lattice.map(|l| l.n_rings),
        "membrane_balls_per_ring": lattice.map(|l| l.n_per_ring),
        "membrane_ball_radius_mm": lattice.map(|_| r_m * 1e3),
        "membrane_radius_ratio": lattice.map(|_| 0.5 * tx.diameter / r_m),
        "time_step_s": res.dt,
        "critical_time_step_s": res.critical_dt,
        "time_step_safety": if tx.time_step.is_some() { None } else { Some(tx.time_step_safety) },
        "platen_speed_mm_s": est.speed * 1e3,
        "strain_rate_per_s": est.rate,
        "inertial_number": est.inertial_number,
        "confine_steps": CONFINE_STEPS,
        "shear_steps_estimate": est.shear_steps,
        "max_steps_per_stage": tx.max_steps_per_stage,
        "seconds_per_step_estimate": est.per_step,
        "confine_and_shear_seconds_estimate": est.known_seconds(),
        "memory_bytes_estimate": est.memory_bytes(),
        "warnings": warnings,
    })
}

/// A loaded and fully checked configuration, ready to run.
pub struct Prepared {
    /// The configuration.
    pub cfg: Config,
    /// Its resolution into the core's specs.
    pub res: Resolved,
    /// The saved packing, when `specimen.packing_file` is set.
    pub packing: Option<Packing>,
}

/// Loads, validates and resolves a configuration: every error at once,
/// before any work. `origin` names the source in messages.
pub fn prepare_config(
    path: Option<&Path>,
    sets: &[String],
    threads: Option<usize>,
) -> Result<Prepared> {
    let origin = path.map_or_else(
        || "<built-in default test>".to_string(),
        |p| p.display().to_string(),
    );
    let cfg =
        config::load(path, sets).map_err(|e| anyhow!("invalid configuration {origin}:\n{e}"))?;
    prepare_loaded(cfg, &origin, threads)
}

/// [`prepare_config`] of a loaded configuration (`origin` names it in
/// messages).
pub(crate) fn prepare_loaded(
    cfg: Config,
    origin: &str,
    threads: Option<usize>,
) -> Result<Prepared> {
    let mut errors: Vec<ConfigError> = Vec::new();
    let packing = if cfg.specimen.packing_file.is_empty() {
        None
    } else {
        match resolve::read_packing(Path::new(&cfg.specimen.packing_file)) {
            Ok(p) => Some(p),
            Err(e) => {
                errors.push(e);
                None
            }
        }
    };
    let res = match resolve::resolve(&cfg, threads, packing.as_ref()) {
        Ok(r) => Some(r),
        Err(ConfigErrors(e)) => {
            errors.extend(e);
            None
        }
    };
    // What the configuration implies (grains, steps, memory), the same
    // limits for `check` and `run`, before anything is written.
    if let Some(res) = &res {
        let est = Estimate::new(&cfg, res, packing.as_ref());
        errors.extend(limits(&cfg, res, &est));
    }
    if !errors.is_empty() {
        return Err(anyhow!(
            "invalid configuration {origin}:\n{}",
            ConfigErrors(errors)
        ));
    }
    Ok(Prepared {
        cfg,
        res: res.expect("resolved when no error"),
        packing,
    })
}
