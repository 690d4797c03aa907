//! `triax check`: validates a configuration (every error at once, physics
//! checks included) and prints what it resolves to: particle and membrane
//! ball counts, time step, shear rate, steps and a run-time estimate.

use std::path::Path;

use anyhow::Result;
use triax_core::membrane::build_lattice;
use triax_core::triaxial::{Boundary, ShearRate};

use crate::progress::format_duration;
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
    let n_grains = match &packing {
        Some(p) => {
            println!(
                "specimen: from {} ({} grains)",
                cfg.specimen.packing_file,
                p.radius.len()
            );
            p.radius.len() as f64
        }
        None => {
            let n = res
                .gradation
                .expected_count((1.0 - cfg.specimen.porosity) * volume);
            println!(
                "specimen: {} {:.1} mm x {:.1} mm, porosity {}, expected {:.0} grains (solid volume {:.3} cm³), d50 {:.3} mm",
                mould.shape.name(),
                mould.width * 1e3,
                mould.height * 1e3,
                cfg.specimen.porosity,
                n,
                (1.0 - cfg.specimen.porosity) * volume * 1e6,
                res.d50 * 1e3
            );
            n
        }
    };
    let n_balls = if tx.boundary == Boundary::Membrane {
        let r_m = tx.membrane.ball_radius;
        let lattice = build_lattice(radius, tx.height, r_m, triax_core::DVec3::ZERO);
        println!(
            "membrane: {} balls ({} rings of {}), r_m = {:.4} mm, R/r_m = {:.1}",
            lattice.len(),
            lattice.n_rings(),
            lattice.n_per_ring,
            r_m * 1e3,
            radius / r_m
        );
        if let Some(note) = &res.ball_radius_note {
            println!("  {note}");
        }
        lattice.len()
    } else {
        println!("lateral boundary: {:?} (no membrane)", tx.boundary);
        0
    };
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
    let root = (tx.density / tx.confining_pressure).sqrt();
    let (speed, rate) = match tx.rate {
        ShearRate::InertialNumber(i) => {
            let rate = i / (res.d50 * root);
            (0.5 * rate * tx.height, rate)
        }
        ShearRate::PlatenSpeed(v) => (v, 2.0 * v / tx.height),
    };
    let inertial = rate * res.d50 * root;
    println!(
        "shear: platen speed {:.4} mm/s each, strain rate {:.4e} /s, inertial number {:.2e}{}",
        speed * 1e3,
        rate,
        inertial,
        if inertial > crate::resolve::QUASI_STATIC_INERTIAL_NUMBER {
            " (> 1e-3: may not be quasi-static)"
        } else {
            ""
        }
    );
    let travel = tx.height * (1.0 - (-tx.final_axial_strain).exp());
    let shear_steps = (travel / (2.0 * speed) / res.dt).ceil() as u64;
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
    let per_step =
        n_grains * NOMINAL_SECONDS_PER_GRAIN_STEP + n_balls as f64 * NOMINAL_SECONDS_PER_BALL_STEP;
    let known = (shear_steps + CONFINE_STEPS) as f64 * per_step;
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
