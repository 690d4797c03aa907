//! System-level engine checks: the stress servo reaches its target, and
//! results are bit-identical for 1 and 2 threads and between repeated runs.

use rand::{RngExt, SeedableRng};
use triax_core::material::{ContactProps, MaterialTable};
use triax_core::particles::{Family, Particles};
use triax_core::scene::benchmark_box;
use triax_core::walls::{Wall, WallDrive};
use triax_core::world::{Settings, World};
use triax_core::DVec3;

/// A (jittered) cubic arrangement of spheres in [0, L]³, radii spacing·U(r_lo, 0.49).
fn jittered_cloud(
    seed: u64,
    per_side: usize,
    spacing: f64,
    r_lo: f64,
    jit: f64,
) -> Vec<(DVec3, f64)> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut out = Vec::new();
    for i in 0..per_side {
        for j in 0..per_side {
            for k in 0..per_side {
                let r = spacing * (r_lo + (0.49 - r_lo) * rng.random::<f64>());
                let jitter = DVec3::new(
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                ) * (jit * spacing);
                let x = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * spacing + jitter;
                out.push((x, r));
            }
        }
    }
    out
}

#[test]
fn servo_brings_a_wall_to_its_target_stress() {
    // Simple-cubic columns of equal spheres with gaps: the servo must close
    // the gaps and hold the target stress once the columns carry it.
    let spacing = 0.004;
    let n = 8;
    let side = n as f64 * spacing;
    let cloud = jittered_cloud(7, n, spacing, 0.49, 0.0);
    let mut p = Particles::default();
    for &(x, r) in &cloud {
        p.add(x, r, 2650.0, 0, Family::Grain);
    }
    let props = ContactProps::linear(1e6, 1e6, 0.5);
    let settings = Settings {
        skin: 2e-4,
        local_damping: vec![0.7],
        ..Settings::default()
    };
    let mut w = World::new(p, MaterialTable::new(1, props), settings, 1.0);
    let wall = vec![ContactProps::linear(1e6, 1e6, 0.0)];
    w.walls
        .push(Wall::plane("x-", DVec3::ZERO, DVec3::X, wall.clone()));
    w.walls.push(Wall::plane(
        "x+",
        DVec3::splat(side),
        -DVec3::X,
        wall.clone(),
    ));
    w.walls
        .push(Wall::plane("y-", DVec3::ZERO, DVec3::Y, wall.clone()));
    w.walls.push(Wall::plane(
        "y+",
        DVec3::splat(side),
        -DVec3::Y,
        wall.clone(),
    ));
    w.walls
        .push(Wall::plane("z-", DVec3::ZERO, DVec3::Z, wall.clone()));
    let mut top = Wall::plane("z+", DVec3::splat(side), -DVec3::Z, wall);
    let target = 50e3;
    top.drive = WallDrive::Servo {
        target_stress: target,
        area: side * side,
        gain: 0.5,
        max_speed: 0.05,
    };
    w.walls.push(top);
    w.dt = 0.2 * w.critical_time_step().unwrap();
    let mut settled = 0;
    for _ in 0..400 {
        w.run(500).unwrap();
        let s = w.walls[5].stress(side * side);
        if (s - target).abs() / target < 0.01 && w.unbalanced_ratio() < 1e-2 {
            settled += 1;
            if settled > 3 {
                break;
            }
        } else {
            settled = 0;
        }
    }
    let s = w.walls[5].stress(side * side);
    assert!(
        (s - target).abs() / target < 0.01,
        "servo stress {s} Pa, target {target}"
    );
    // The bottom carries the same load once static.
    let sb = w.walls[4].stress(side * side);
    assert!((sb - target).abs() / target < 0.02, "bottom stress {sb} Pa");
}

fn run_box(threads: usize, steps: u64) -> World {
    let spacing = 0.004;
    let cloud = jittered_cloud(3, 14, spacing, 0.3, 0.1);
    let side = 14.0 * spacing;
    let mut w = benchmark_box(&cloud, DVec3::ZERO, DVec3::splat(side), 2e-6, 0.5);
    w.set_threads(threads);
    w.run(steps).unwrap();
    w
}

fn bits(w: &World) -> Vec<u64> {
    let p = &w.particles;
    p.pos
        .iter()
        .chain(&p.vel)
        .chain(&p.omega)
        .chain(&p.force)
        .flat_map(|v| v.to_array())
        .chain(w.walls.iter().flat_map(|wall| wall.force.to_array()))
        .map(f64::to_bits)
        .collect()
}

#[test]
fn one_and_two_threads_are_bit_identical() {
    let a = run_box(1, 3000);
    let b = run_box(2, 3000);
    let c = run_box(2, 3000);
    assert!(
        a.timers.rebuilds > 1,
        "the test must cross neighbour rebuilds"
    );
    assert!(a.walls[5].n_contacts > 0, "the top wall must be loaded");
    assert_eq!(bits(&a), bits(&b), "1 vs 2 threads");
    assert_eq!(bits(&b), bits(&c), "repeated runs");
}

#[test]
fn a_body_attached_to_a_wall_adds_the_grains_push_to_its_load() {
    // A fixed membrane ball attached to the floor (like a clamped end ring)
    // and a grain pressing on it obliquely, beside a grain resting on the
    // floor itself: the floor's normal force is the floor contact's plus
    // the axial component of the ball–grain contact force, both exact from
    // the linear law (kn·overlap along the line of centres).
    let (r, rm, kn) = (0.002, 0.001, 1e6);
    let mut p = Particles::default();
    let ball = p.add(DVec3::new(0.0, 0.0, 0.0), rm, 2650.0, 0, Family::Membrane);
    // Oblique: the line of centres at 60° from the floor, overlap 1e-5 m.
    let d = r + rm - 1e-5;
    let (c, s) = (60f64.to_radians().cos(), 60f64.to_radians().sin());
    p.add(DVec3::new(d * c, 0.0, d * s), r, 2650.0, 0, Family::Grain);
    // Resting on the floor with overlap 2e-5 m, far from the ball.
    p.add(DVec3::new(0.05, 0.0, r - 2e-5), r, 2650.0, 0, Family::Grain);
    p.fixed[ball] = triax_core::particles::dof::ALL;
    p.wall_contact[ball] = false;
    let props = ContactProps::linear(kn, kn, 0.5);
    let mut w = World::new(p, MaterialTable::new(1, props), Settings::default(), 1e-9);
    w.walls.push(Wall::plane(
        "floor",
        DVec3::ZERO,
        DVec3::Z,
        vec![ContactProps::linear(kn, kn, 0.0)],
    ));
    w.step().unwrap();
    let floor_only = w.walls[0].normal_force;
    assert!(
        (floor_only - kn * 2e-5).abs() < 1e-9 * kn * 2e-5 + 1e-12,
        "floor contact alone: {floor_only} N"
    );
    w.attach_to_wall([ball], 0);
    w.step().unwrap();
    let expected = kn * 2e-5 + kn * 1e-5 * s;
    let got = w.walls[0].normal_force;
    assert!(
        (got - expected).abs() < 1e-6 * expected,
        "floor + attached ball: {got} N, expected {expected} N"
    );
}

/// Local damping measured from a frame (`Settings::damping_frame`): two free
/// spheres pushed by the same external force F along x, one moving with the
/// frame's velocity at its position and one at rest. The one at rest in an
/// absolute sense but behind the frame is damped as moving backwards
/// (F·(1 + α)/m); the one moving with the frame is not damped at all (F/m);
/// without a frame the moving one gets F·(1 − α)/m, PFC's local damping.
#[test]
fn local_damping_opposes_the_velocity_relative_to_the_frame() {
    use triax_core::world::MeanVelocity;
    let (m_density, r, f, alpha, dt) = (2650.0, 1e-3, 1e-3, 0.7, 1e-6);
    // The frame: v(x) = (0.1 + 2·(x − 0), 0, 0) m/s. Sphere a at x = 0.05
    // moves at the frame's 0.2 m/s; sphere b at x = 0.2 is at rest (the frame
    // there: 0.5 m/s).
    let frame = MeanVelocity {
        origin: DVec3::ZERO,
        velocity: DVec3::new(0.1, 0.0, 0.0),
        gradient: DVec3::new(2.0, 0.0, 0.0),
    };
    let build = |frame: Option<MeanVelocity>| {
        let mut p = Particles::default();
        p.add(DVec3::new(0.05, 0.0, 0.0), r, m_density, 0, Family::Grain);
        p.add(DVec3::new(0.2, 0.0, 0.0), r, m_density, 0, Family::Grain);
        p.vel[0] = DVec3::new(0.2, 0.0, 0.0);
        p.ext_force[0] = DVec3::new(f, 0.0, 0.0);
        p.ext_force[1] = DVec3::new(f, 0.0, 0.0);
        let settings = Settings {
            skin: 1e-4,
            local_damping: vec![alpha],
            damping_frame: frame,
            ..Settings::default()
        };
        let props = ContactProps::linear(1e6, 1e6, 0.5);
        World::new(p, MaterialTable::new(1, props), settings, dt)
    };
    let mass = m_density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let dv = |a: f64| a * f / mass * dt;

    let mut w = build(Some(frame));
    w.step().unwrap();
    let v = &w.particles.vel;
    assert!((v[0].x - (0.2 + dv(1.0))).abs() < 1e-15, "{}", v[0].x);
    assert!((v[1].x - dv(1.0 + alpha)).abs() < 1e-15, "{}", v[1].x);

    let mut w = build(None);
    w.step().unwrap();
    let v = &w.particles.vel;
    assert!(
        (v[0].x - (0.2 + dv(1.0 - alpha))).abs() < 1e-15,
        "{}",
        v[0].x
    );
    // At rest (sign 0): undamped, as PFC.
    assert!((v[1].x - dv(1.0)).abs() < 1e-15, "{}", v[1].x);
    assert_eq!(
        frame.at(DVec3::new(0.2, 5.0, -3.0)),
        DVec3::new(0.5, 0.0, 0.0)
    );
}
