//! Criterion micro-benchmarks of the engine's pieces: the linear and bond
//! contact kernels, the contact geometry functions, the neighbour grid and
//! one `World::step` of the peers' 10k benchmark scene.
//!
//! Run with `cargo bench -p triax-core` (a few minutes; every group uses 10
//! samples and a short measurement time). Kernels are timed over a batch of
//! inputs so the per-call cost is well above the timer resolution; criterion
//! reports it per element. Timing is never a pass/fail test (see
//! `docs/benchmarks.md` for the scene throughput against LAMMPS, LIGGGHTS and
//! YADE).

// `criterion_group!` generates an undocumented public function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;
use triax_core::geometry::{
    contact_sphere_cylinder_inside, contact_sphere_plane, contact_sphere_sphere,
};
use triax_core::law::bond::{bond_force, BondParams};
use triax_core::law::linear::linear_force;
use triax_core::law::{ContactKinematics, ShearHistory};
use triax_core::material::ContactProps;
use triax_core::particles::{Family, Particles};
use triax_core::world::Other;

/// Inputs per kernel batch.
const BATCH: usize = 4096;

/// A fixed seed, so the inputs are the same on every run.
fn rng() -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(0x5eed)
}

fn unit(r: &mut Xoshiro256PlusPlus) -> DVec3 {
    loop {
        let v = DVec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        let l2 = v.length_squared();
        if l2 > 1e-6 && l2 <= 1.0 {
            return v / l2.sqrt();
        }
    }
}

/// Contacts as the benchmark scene has them: d = 4 mm spheres, kn = ks = 1e6
/// N/m, overlaps of a few µm, relative speeds of mm/s, a history that is a
/// fraction of the Coulomb limit, so most contacts stick and some slide.
struct ContactBatch {
    kin: Vec<ContactKinematics>,
    hist: Vec<ShearHistory>,
    twist: Vec<f64>,
}

fn contact_batch() -> ContactBatch {
    let mut r = rng();
    let mut kin = Vec::with_capacity(BATCH);
    let mut hist = Vec::with_capacity(BATCH);
    let mut twist = Vec::with_capacity(BATCH);
    for _ in 0..BATCH {
        let n = unit(&mut r);
        let overlap = r.random_range(0.1e-6..10e-6);
        let rel_vel = unit(&mut r) * r.random_range(0.0..5e-3);
        // The previous normal a few µrad away, the stored force in its plane.
        let n_old = (n + unit(&mut r) * 1e-5).normalize();
        let t = unit(&mut r);
        let t = (t - n_old * t.dot(n_old)).normalize_or_zero();
        let shear = t * r.random_range(0.0..0.4) * 1e6 * overlap;
        kin.push(ContactKinematics {
            normal: n,
            overlap,
            rel_vel,
        });
        hist.push(ShearHistory {
            shear,
            normal: n_old,
        });
        twist.push(r.random_range(-1e-5..1e-5));
    }
    ContactBatch { kin, hist, twist }
}

fn bench_linear(c: &mut Criterion) {
    let b = contact_batch();
    let consts = ContactProps::linear(1e6, 1e6, 0.3)
        .with_damping(0.2, 0.2)
        .constants(0.002, 0.002, 8.9e-5, 8.9e-5);
    let dt = 2e-6;
    let mut g = c.benchmark_group("law");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("linear_force + rotate_into", |bench| {
        bench.iter_batched_ref(
            || b.hist.clone(),
            |hist| {
                let mut acc = DVec3::ZERO;
                for k in 0..BATCH {
                    let kin = &b.kin[k];
                    hist[k].rotate_into(kin.normal, b.twist[k]);
                    acc += linear_force(&consts, kin, dt, &mut hist[k]).force;
                }
                black_box(acc)
            },
            BatchSize::LargeInput,
        )
    });
    let bond = BondParams {
        kn: 1e6,
        ks: 1e6,
        tensile_strength: f64::INFINITY,
        shear_strength: f64::INFINITY,
    };
    let ref_overlap: Vec<f64> = b.kin.iter().map(|k| 0.5 * k.overlap).collect();
    g.bench_function("bond_force", |bench| {
        bench.iter_batched_ref(
            || b.hist.clone(),
            |hist| {
                let mut acc = DVec3::ZERO;
                for k in 0..BATCH {
                    if let Ok(f) = bond_force(&bond, &b.kin[k], ref_overlap[k], dt, &mut hist[k]) {
                        acc += f.force;
                    }
                }
                black_box(acc)
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn bench_geometry(c: &mut Criterion) {
    let mut r = rng();
    // Pairs of 4 mm spheres at centre distances of 3.9–4.4 mm: half touch.
    let pairs: Vec<(DVec3, DVec3)> = (0..BATCH)
        .map(|_| {
            let x1 = DVec3::new(r.random(), r.random(), r.random()) * 0.05;
            (x1, x1 + unit(&mut r) * r.random_range(3.9e-3..4.4e-3))
        })
        .collect();
    let centres: Vec<DVec3> = (0..BATCH)
        .map(|_| DVec3::new(r.random(), r.random(), r.random()) * 0.05)
        .collect();
    let mut g = c.benchmark_group("geometry");
    g.throughput(Throughput::Elements(BATCH as u64));
    g.bench_function("contact_sphere_sphere", |bench| {
        bench.iter(|| {
            let mut acc = 0.0;
            for &(x1, x2) in black_box(&pairs) {
                let cg = contact_sphere_sphere(x1, 0.002, x2, 0.002);
                acc += cg.overlap + cg.arm2.x;
            }
            black_box(acc)
        })
    });
    g.bench_function("contact_sphere_plane", |bench| {
        bench.iter(|| {
            let mut acc = 0.0;
            for &x in black_box(&centres) {
                let cg = contact_sphere_plane(x, 0.002, DVec3::ZERO, DVec3::Z);
                acc += cg.overlap + cg.point.x;
            }
            black_box(acc)
        })
    });
    g.bench_function("contact_sphere_cylinder_inside", |bench| {
        bench.iter(|| {
            let mut acc = 0.0;
            for &x in black_box(&centres) {
                let cg =
                    contact_sphere_cylinder_inside(x, 0.002, DVec3::splat(0.025), DVec3::Z, 0.025);
                acc += cg.overlap + cg.point.x;
            }
            black_box(acc)
        })
    });
    g.finish();
}

/// A random polydisperse cloud: `n` grains of diameters 1–12 mm (uniform in
/// diameter), in a cube sized for a solid fraction of 0.4 (overlaps allowed).
fn polydisperse_cloud(n: usize) -> Particles {
    let mut r = rng();
    let radii: Vec<f64> = (0..n).map(|_| 0.5 * r.random_range(1e-3..12e-3)).collect();
    let solid: f64 = radii
        .iter()
        .map(|&a| 4.0 / 3.0 * std::f64::consts::PI * a * a * a)
        .sum();
    let side = (solid / 0.4).cbrt();
    let mut p = Particles::default();
    for &a in &radii {
        p.add(
            DVec3::new(r.random(), r.random(), r.random()) * side,
            a,
            2650.0,
            0,
            Family::Grain,
        );
    }
    p.sort_spatially(12e-3);
    p
}

fn bench_grid(c: &mut Criterion) {
    let p = polydisperse_cloud(10_000);
    let skin = 1e-4;
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let pool2 = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool");
    let n_pairs = triax_core::grid::build_pairs(&p, skin).len();
    eprintln!("grid: 10000 grains, d = 1-12 mm, {n_pairs} pairs within skin {skin} m");
    let mut g = c.benchmark_group("grid");
    g.throughput(Throughput::Elements(p.len() as u64));
    g.bench_function("build_pairs 10k polydisperse, 1 thread", |bench| {
        bench.iter(|| pool1.install(|| black_box(triax_core::grid::build_pairs(&p, skin)).len()))
    });
    g.bench_function("build_pairs 10k polydisperse, 2 threads", |bench| {
        bench.iter(|| pool2.install(|| black_box(triax_core::grid::build_pairs(&p, skin)).len()))
    });
    g.finish();
}

fn packing_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/data/packing_10000.txt")
}

fn bench_step(c: &mut Criterion) {
    let path = packing_path();
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("skipping world/step: cannot read {} ({e})", path.display());
            return;
        }
    };
    let (spheres, lo, hi) = triax_core::scene::parse_packing(&text).expect("peer packing parses");
    let mut g = c.benchmark_group("world");
    g.throughput(Throughput::Elements(spheres.len() as u64));
    for threads in [1, 2] {
        let mut w = triax_core::scene::benchmark_box(&spheres, lo, hi, 2e-6, 0.05);
        w.set_threads(threads);
        w.run(200).expect("warm-up steps");
        let contacts = w
            .touching()
            .filter(|t| matches!(t.other, Other::Particle(_)))
            .count();
        eprintln!(
            "world: {} spheres, {} listed pairs, {:.3} contacts per particle",
            w.particles.len(),
            w.n_pairs(),
            2.0 * contacts as f64 / w.particles.len() as f64
        );
        g.bench_function(format!("step peers 10k, {threads} thread(s)"), |bench| {
            bench.iter(|| w.step().expect("step"))
        });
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
    name = kernels;
    config = short();
    targets = bench_linear, bench_geometry, bench_grid, bench_step
}
criterion_main!(kernels);
