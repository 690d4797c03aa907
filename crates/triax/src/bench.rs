//! `triax bench`: the peer benchmark scene (see `shared/peers/`), timed.

use anyhow::{Context, Result};
use std::path::Path;
use std::time::Instant;
use triax_core::scene::{benchmark_box, parse_packing};

/// Options of `triax bench`.
pub struct BenchOptions<'a> {
    /// Packing file (`# box ...` header, `x y z r` lines).
    pub packing: &'a Path,
    /// Timed steps.
    pub steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Time step (s).
    pub dt: f64,
    /// Untimed warm-up steps (the peers use 200).
    pub warmup: u64,
    /// Instruction set of the step's loops.
    pub isa: triax_core::isa::InstructionSet,
}

/// Runs the benchmark and prints the report; the last line is machine-readable.
pub fn run(o: &BenchOptions) -> Result<()> {
    if let Some(e) = crate::check::threads_error(o.threads, "--threads", false) {
        anyhow::bail!("{e}");
    }
    if !(o.dt.is_finite() && o.dt > 0.0 && o.dt <= 1.0) {
        anyhow::bail!("--dt = {:e}: allowed a time step 0 < dt ≤ 1 s", o.dt);
    }
    if o.steps == 0 {
        anyhow::bail!("--steps = 0: allowed 1 or more timed steps");
    }
    let text = std::fs::read_to_string(o.packing)
        .with_context(|| format!("cannot read packing file {}", o.packing.display()))?;
    let (spheres, lo, hi) =
        parse_packing(&text).map_err(|e| anyhow::anyhow!("{}: {e}", o.packing.display()))?;
    let mut w = benchmark_box(&spheres, lo, hi, o.dt, 0.05);
    w.set_threads(o.threads);
    w.isa = o.isa;
    // The peers keep the top wall fixed during warm-up.
    let top = w.walls.len() - 1;
    let drive = w.walls[top].drive;
    w.walls[top].drive = triax_core::walls::WallDrive::Velocity(triax_core::DVec3::ZERO);
    w.run(o.warmup)?;
    w.walls[top].drive = drive;
    w.timers = Default::default();
    let n = w.particles.len();
    let t0 = Instant::now();
    w.run(o.steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let contacts = w
        .touching()
        .filter(|c| matches!(c.other, triax_core::world::Other::Particle(_)))
        .count();
    let z = 2.0 * contacts as f64 / n as f64;
    let rate = n as f64 * o.steps as f64 / wall;
    println!(
        "triax bench: {} spheres, {} steps, dt = {:e} s, {} thread(s), instruction set {}",
        n,
        o.steps,
        o.dt,
        o.threads,
        o.isa.effective()
    );
    println!(
        "wall time {:.3} s, {} neighbour rebuilds",
        wall, w.timers.rebuilds
    );
    println!("{:<20} {:>10} {:>7}", "stage", "seconds", "share");
    for (name, s, share) in w.timers.table() {
        println!("{:<20} {:>10.4} {:>6.1}%", name, s, 100.0 * share);
    }
    println!(
        "particle_steps_per_s={:.0} contacts_per_particle={:.3} threads={}",
        rate, z, o.threads
    );
    Ok(())
}
