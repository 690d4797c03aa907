//! `triax check`: validates a configuration (every error at once, physics
//! checks included) and prints what it resolves to: particle and membrane
//! ball counts, time step, shear rate, steps and a run-time estimate.

use std::path::Path;

use anyhow::Result;
use triax_core::membrane::{lattice_shape, LatticeShape};
use triax_core::specimen::generate::Packing;
use triax_core::triaxial::{Boundary, ShearRate};

use crate::config::Config;
use crate::progress::format_duration;
use crate::resolve::Resolved;
use crate::run::{prepare_config, Prepared};

/// Wall seconds per step of one grain and of one membrane ball in a whole
/// triaxial test, measured with `triax run` (release build, 2 threads) on
/// the 2-core development machine and fitted to two tests: 232 grains of
/// 6 mm with 9379 membrane balls (3.3 ms per step) and the default test,
/// 1246 grains of 8 mm with 9266 balls (6.0 ms per step). A grain costs about
/// ten times a membrane ball (more contacts).
pub const NOMINAL_SECONDS_PER_GRAIN_STEP: f64 = 2.7e-6;
/// See [`NOMINAL_SECONDS_PER_GRAIN_STEP`].
pub const NOMINAL_SECONDS_PER_BALL_STEP: f64 = 2.9e-7;
/// Steps the confine stage takes (fixed ramp in the core).
const CONFINE_STEPS: u64 = 3000;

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
    /// Steps of shear to the final axial strain.
    pub shear_steps: u64,
    /// Nominal wall seconds per step ([`NOMINAL_SECONDS_PER_GRAIN_STEP`]).
    pub per_step: f64,
}

impl Estimate {
    /// The test's grains and balls, shear rate and steps.
    pub fn new(cfg: &Config, res: &Resolved, packing: Option<&Packing>) -> Self {
        let tx = &res.triaxial;
        let n_grains = match packing {
            Some(p) => p.radius.len() as f64,
            None => res
                .gradation
                .expected_count((1.0 - cfg.specimen.porosity) * res.generation.mould().volume()),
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
        let shear_steps = (travel / (2.0 * speed) / res.dt).ceil() as u64;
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
            per_step,
        }
    }

    /// Nominal wall seconds of the stages whose length is known beforehand
    /// (confine and shear).
    pub fn known_seconds(&self) -> f64 {
        (self.shear_steps + CONFINE_STEPS) as f64 * self.per_step
    }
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
            cfg.specimen.porosity,
            est.n_grains,
            (1.0 - cfg.specimen.porosity) * volume * 1e6,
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
         (up to {} if they run to their caps), plus generation; from nominal costs of {:.1} µs per grain-step \
         and {:.2} µs per membrane-ball-step measured at 2 threads on a 2-core machine",
        format_duration(known),
        per_step * 1e3,
        format_duration(worst),
        NOMINAL_SECONDS_PER_GRAIN_STEP * 1e6,
        NOMINAL_SECONDS_PER_BALL_STEP * 1e6
    );
    println!("\nresolved configuration:\n");
    print!("{}", cfg.to_toml());
    Ok(())
}
