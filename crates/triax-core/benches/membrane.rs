//! Criterion benchmark of one `World::step` of a membrane-wrapped cylinder:
//! the membrane's own work per step (bonds, follower pressure, gather,
//! integrate), on the default specimen's membrane (R = 35 mm, H = 140 mm,
//! R/r_m = 35: r_m = 1 mm, about 9 300 balls) and on the paper-size one
//! (R/r_m = 52, about 20 600 balls).
//!
//! The membrane of [`install_membrane`] (latex defaults, clamped end rings,
//! no grains) is inflated by a follower pressure that stretches it by about
//! 1% in hoop (σ < 0 pushes outward) with local damping 0.7, and stepped
//! 200 times before timing, so every bond carries force and the pressure
//! follows a deformed mesh. Before the criterion groups, each case runs
//! 2 000 steps and prints its per-stage timers (`timers::STAGES`) to
//! stderr, the figures quoted in `docs/benchmarks.md`.
//!
//! Run with `cargo bench -p triax-core --bench membrane` (about a minute).
//! Timing is never a pass/fail test.

// `criterion_group!` generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::time::{Duration, Instant};
use triax_core::material::{ContactProps, MaterialTable};
use triax_core::membrane::{install_membrane, MembraneSpec, SpecimenCylinder};
use triax_core::particles::Particles;
use triax_core::world::{Settings, World};

const R: f64 = 0.035;
const H: f64 = 0.14;

/// A wrapped, inflated membrane of R/r_m = `ratio`, ready to step on
/// `threads` threads.
fn wrapped(ratio: f64, threads: usize) -> World {
    let r_m = R / ratio;
    let materials = MaterialTable::new(1, ContactProps::linear(1e5, 1e5, 0.5));
    let settings = Settings {
        skin: 0.1 * r_m,
        local_damping: vec![0.7],
        ..Settings::default()
    };
    let mut w = World::new(Particles::default(), materials, settings, 1.0);
    w.set_threads(threads);
    let spec = MembraneSpec::latex(r_m);
    let geometry = SpecimenCylinder {
        radius: R,
        z_bottom: 0.0,
        z_top: H,
        centre_xy: (0.0, 0.0),
    };
    let m = install_membrane(&mut w, &spec, geometry, 0, 0.0).expect("membrane");
    w.dt = 0.2 * w.critical_time_step().expect("time step");
    // Thin-shell inflation to a 1% hoop strain: p = 0.01 E t / (R (1 − ν²)).
    let et = spec.young_modulus * spec.thickness;
    let p = 0.01 * et / (R * (1.0 - spec.poisson * spec.poisson));
    m.set_pressure(&mut w, -p);
    w.run(200).expect("warm-up steps");
    w
}

fn bench_membrane_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("membrane step");
    for ratio in [35.0, 52.0] {
        for threads in [1, 2] {
            let mut w = wrapped(ratio, threads);
            let n_tri = w.pressure.as_ref().map_or(0, |p| p.triangles.len());
            // Per-stage timers over a fixed run, for the record.
            w.timers = Default::default();
            let steps = 2000;
            let t = Instant::now();
            w.run(steps).expect("steps");
            let wall = t.elapsed().as_secs_f64();
            eprintln!(
                "R/r_m = {ratio}, {threads} thread(s): {} balls, {} bonds, {n_tri} triangles; \
                 {steps} steps in {wall:.3} s ({:.1} µs per step)",
                w.particles.len(),
                w.bonds.len(),
                1e6 * wall / steps as f64
            );
            for (name, s, share) in w.timers.table() {
                eprintln!(
                    "  {name:<18} {:>8.2} µs/step {:>5.1}%",
                    1e6 * s / steps as f64,
                    100.0 * share
                );
            }
            g.throughput(Throughput::Elements(w.particles.len() as u64));
            g.bench_function(format!("R/r_m = {ratio}, {threads} thread(s)"), |b| {
                b.iter(|| w.step().expect("step"))
            });
        }
    }
    g.finish();
}

fn short() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = membrane;
    config = short();
    targets = bench_membrane_step
}
criterion_main!(membrane);
