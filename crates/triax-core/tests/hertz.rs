//! Hertz–Mindlin against what must be true: the normal force is Hertz's
//! (4/3)·E*·sqrt(R*)·δ^(3/2); two spheres collide for the analytic Hertz
//! time and, undamped, rebound at the speed they came in with; with the
//! δ^(1/4) dashpot the restitution does not depend on the impact speed
//! (and is about the linear dashpot's for the same β);
//! the no-slip tangential stiffness is Mindlin's 8·G*·sqrt(R*δ); a sphere
//! on a rigid wall sees the wall's moduli; the result does not depend on
//! the thread count.

use triax_core::law::Law;
use triax_core::material::{ContactProps, MaterialTable, Stiffness};
use triax_core::particles::{dof, Family, Particles};
use triax_core::walls::Wall;
use triax_core::world::{Settings, World};
use triax_core::DVec3;

const G_MOD: f64 = 1.0e8;
const NU: f64 = 0.25;
const RHO: f64 = 2650.0;

fn hertz(friction: f64, damping: f64) -> ContactProps {
    ContactProps {
        stiffness: Stiffness::HertzMindlin {
            shear_modulus: G_MOD,
            poisson_ratio: NU,
        },
        friction,
        damping_normal: damping,
        damping_shear: 0.0,
        rolling_friction: 0.0,
    }
}

/// E* and G* of two spheres of the same solid.
fn moduli() -> (f64, f64) {
    // 1/E* = 2(1 − ν²)/E with E = 2G(1 + ν); 1/G* = 2(2 − ν)/G.
    let e = 2.0 * G_MOD * (1.0 + NU);
    (e / (2.0 * (1.0 - NU * NU)), G_MOD / (2.0 * (2.0 - NU)))
}

/// Two spheres of radii r1, r2 on the x axis, `gap` apart (negative:
/// overlapping), no gravity, no damping but the contact's.
fn pair(r1: f64, r2: f64, gap: f64, props: ContactProps) -> World {
    let mut p = Particles::default();
    p.add(DVec3::ZERO, r1, RHO, 0, Family::Grain);
    p.add(
        DVec3::new(r1 + r2 + gap, 0.0, 0.0),
        r2,
        RHO,
        0,
        Family::Grain,
    );
    World::new(
        p,
        MaterialTable::new(1, props),
        Settings {
            skin: 1e-4,
            ..Settings::default()
        },
        1e-8,
    )
}

#[test]
fn the_normal_force_is_hertz_at_every_overlap() {
    let (r1, r2) = (1e-3, 1.5e-3);
    let (e_star, _) = moduli();
    let r_star = r1 * r2 / (r1 + r2);
    let mut forces = Vec::new();
    for delta in [1e-7, 4e-7, 1.6e-6, 6.4e-6] {
        let mut w = pair(r1, r2, -delta, hertz(0.5, 0.0));
        for b in 0..2 {
            w.particles.fixed[b] = dof::ALL;
        }
        w.step().unwrap();
        let f = -w.particles.force[0].x;
        let expected = 4.0 / 3.0 * e_star * r_star.sqrt() * delta.powf(1.5);
        assert!(
            (f / expected - 1.0).abs() < 1e-6,
            "δ = {delta:e}: Fn = {f:e} N, Hertz {expected:e} N"
        );
        forces.push(f);
    }
    // Each fourfold overlap: eightfold force (δ^(3/2)).
    for k in 1..forces.len() {
        let ratio = forces[k] / forces[k - 1];
        assert!((ratio / 8.0 - 1.0).abs() < 1e-6, "F ratio {ratio}");
    }
}

/// ∫₀¹ dx / sqrt(1 − x^(5/2)), by x = 1 − u² (a smooth integrand) and
/// Simpson's rule.
fn hertz_time_integral() -> f64 {
    let f = |u: f64| {
        if u == 0.0 {
            2.0 / (2.5f64).sqrt()
        } else {
            2.0 * u / (1.0 - (1.0 - u * u).powf(2.5)).sqrt()
        }
    };
    let n = 20_000;
    let h = 1.0 / n as f64;
    let mut s = f(0.0) + f(1.0);
    for k in 1..n {
        s += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// A head-on collision at `v0` (m/s): (contact time, rebound speed over
/// impact speed, largest relative energy gain seen).
fn collide(v0: f64, damping: f64) -> (f64, f64, f64, World) {
    let (r1, r2) = (1e-3, 1.5e-3);
    let mut w = pair(r1, r2, 1e-6, hertz(0.5, damping));
    w.particles.vel[0] = DVec3::new(0.5 * v0, 0.0, 0.0);
    w.particles.vel[1] = DVec3::new(-0.5 * v0, 0.0, 0.0);
    // About 2000 steps through the contact.
    let (e_star, _) = moduli();
    let r_star = r1 * r2 / (r1 + r2);
    let m = [0, 1].map(|b| w.particles.mass[b]);
    let m_star = m[0] * m[1] / (m[0] + m[1]);
    let delta_max = (15.0 * m_star * v0 * v0 / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let t_c = 2.0 * delta_max / v0 * hertz_time_integral();
    w.dt = t_c / 2000.0;
    let e0 = w.particles.kinetic_energy();
    let mut touching_steps = 0u64;
    let mut gain: f64 = 0.0;
    for _ in 0..200_000 {
        w.step().unwrap();
        let p = &w.particles;
        let overlap = r1 + r2 - (p.pos[1] - p.pos[0]).length();
        if overlap > 0.0 {
            touching_steps += 1;
            // Kinetic plus the Hertz spring's energy (8/15)E*√R*δ^(5/2).
            let e = p.kinetic_energy() + 8.0 / 15.0 * e_star * r_star.sqrt() * overlap.powf(2.5);
            gain = gain.max(e / e0 - 1.0);
        } else if touching_steps > 0 {
            break;
        }
    }
    let p = &w.particles;
    let rebound = (p.vel[1].x - p.vel[0].x) / v0;
    (touching_steps as f64 * w.dt / t_c, rebound, gain, w)
}

#[test]
fn two_spheres_touch_for_the_hertz_collision_time_and_rebound_undamped() {
    for v0 in [0.01, 0.1, 1.0] {
        let (time, rebound, gain, _) = collide(v0, 0.0);
        assert!(
            (time - 1.0).abs() < 0.01,
            "v0 = {v0}: contact time {time:.5} of Hertz's"
        );
        assert!(
            (rebound - 1.0).abs() < 1e-3,
            "v0 = {v0}: rebound speed {rebound:.6} of the impact speed"
        );
        assert!(gain < 1e-3, "v0 = {v0}: energy grew by {gain:e}");
    }
}

#[test]
fn with_the_hertz_dashpot_the_restitution_does_not_depend_on_the_speed() {
    let e: Vec<f64> = [0.01, 0.1, 1.0]
        .iter()
        .map(|&v0| {
            let (_, rebound, gain, _) = collide(v0, 0.3);
            assert!(gain < 1e-3, "v0 = {v0}: energy grew by {gain:e}");
            rebound
        })
        .collect();
    // Tsuji's mapping (the √(5/6) factor) is meant to give the linear
    // dashpot's restitution exp(−πβ/√(1 − β²)) for the same β: an
    // approximation, found within 0.1% at β = 0.3.
    let linear = (-std::f64::consts::PI * 0.3 / (1.0f64 - 0.09).sqrt()).exp();
    assert!(
        (e[0] / linear - 1.0).abs() < 0.01,
        "restitution {e:?}, linear dashpot's {linear}"
    );
    for k in 1..e.len() {
        assert!(
            (e[k] / e[0] - 1.0).abs() < 2e-3,
            "restitution changes with the speed: {e:?}"
        );
    }
}

#[test]
fn the_no_slip_tangential_stiffness_is_mindlin() {
    let (r1, r2) = (1e-3, 1.5e-3);
    let (_, g_star) = moduli();
    let r_star = r1 * r2 / (r1 + r2);
    for delta in [2e-7, 2e-6] {
        let mut w = pair(r1, r2, -delta, hertz(10.0, 0.0));
        for b in 0..2 {
            w.particles.fixed[b] = dof::ALL;
        }
        // Body 2 slides along y by 1e-4 of the overlap.
        let (v, steps) = (1e-4, 100u64);
        w.dt = 1e-4 * delta / (v * steps as f64);
        w.particles.vel[1] = DVec3::new(0.0, v, 0.0);
        w.run(steps).unwrap();
        let shift = w.particles.pos[1].y;
        let fs = w.particles.force[0].y;
        let expected = 8.0 * g_star * (r_star * delta).sqrt();
        assert!(
            (fs / shift / expected - 1.0).abs() < 1e-3,
            "δ = {delta:e}: Fs/s = {:e} N/m, Mindlin 8G*a = {expected:e}",
            fs / shift
        );
        // The law's tangent stiffnesses are those at this overlap.
        let c = hertz(10.0, 0.0).constants(r1, r2, 1.0, 1.0);
        let ks = Law::HertzMindlin.tangent_ks(&c, delta);
        assert!((ks / expected - 1.0).abs() < 1e-12);
        let (e_star, _) = moduli();
        let kn = Law::HertzMindlin.tangent_kn(&c, delta);
        assert!((kn / (2.0 * e_star * (r_star * delta).sqrt()) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn against_a_rigid_wall_only_the_sphere_deforms() {
    let r = 1e-3;
    let delta = 1e-6;
    let mut p = Particles::default();
    p.add(DVec3::new(0.0, 0.0, r - delta), r, RHO, 0, Family::Grain);
    p.fixed[0] = dof::ALL;
    let props = hertz(0.5, 0.0);
    let mut w = World::new(p, MaterialTable::new(1, props), Settings::default(), 1e-8);
    w.walls
        .push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, vec![props]));
    w.step().unwrap();
    // 1/E* = (1 − ν²)/E of the sphere alone, R* = r.
    let e_star = 2.0 * G_MOD * (1.0 + NU) / (1.0 - NU * NU);
    let expected = 4.0 / 3.0 * e_star * r.sqrt() * delta.powf(1.5);
    let f = w.particles.force[0].z;
    assert!((f / expected - 1.0).abs() < 1e-6, "{f:e} vs {expected:e}");
    // The wall's servo stiffness is the tangent 2E*·sqrt(rδ).
    let k = w.walls[0].contact_stiffness;
    assert!((k / (2.0 * e_star * (r * delta).sqrt()) - 1.0).abs() < 1e-6);
}

/// A box of 1500 spheres settling under gravity, Hertz–Mindlin with
/// dashpots: bit-identical for 1 and 3 threads, and the critical time step
/// taken from the current overlaps keeps it stable.
#[test]
fn hertz_mindlin_does_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let r = 1e-3;
        let mut p = Particles::default();
        for k in 0..1500 {
            let (i, j, l) = (k % 10, (k / 10) % 10, k / 100);
            let jitter = 1e-5 * ((k * 7919) % 13) as f64;
            p.add(
                DVec3::new(
                    2.05 * r * i as f64 + jitter,
                    2.05 * r * j as f64,
                    1.5 * r + 2.05 * r * l as f64,
                ),
                r * (1.0 - 0.02 * ((k * 31) % 5) as f64),
                RHO,
                0,
                Family::Grain,
            );
        }
        let props = ContactProps {
            damping_shear: 0.2,
            ..hertz(0.5, 0.2)
        };
        let mut w = World::new(
            p,
            MaterialTable::new(1, props),
            Settings {
                skin: 2e-4,
                gravity: DVec3::new(0.0, 0.0, -9.81),
                local_damping: vec![0.1],
                ..Settings::default()
            },
            1.0,
        );
        for (point, normal) in [
            (DVec3::new(0.0, 0.0, 0.0), DVec3::Z),
            (DVec3::new(-1.5 * r, 0.0, 0.0), DVec3::X),
            (DVec3::new(20.0 * r, 0.0, 0.0), -DVec3::X),
            (DVec3::new(0.0, -1.5 * r, 0.0), DVec3::Y),
            (DVec3::new(0.0, 20.0 * r, 0.0), -DVec3::Y),
        ] {
            w.walls
                .push(Wall::plane("wall", point, normal, vec![props]));
        }
        w.set_threads(threads);
        // No contact yet: the Rayleigh time step of a grain.
        w.dt = 0.2 * triax_core::triaxial::rayleigh_time_step(0.9 * r, RHO, G_MOD, NU);
        w.run(6000).unwrap();
        let pairs = w.n_pairs();
        (w.particles.pos.clone(), w.particles.vel.clone(), pairs)
    };
    let one = run(1);
    let three = run(3);
    assert!(one.2 > 2048, "{} pairs: too few to split", one.2);
    assert!(one.0 == three.0, "positions differ between 1 and 3 threads");
    assert!(
        one.1 == three.1,
        "velocities differ between 1 and 3 threads"
    );
}

/// Rolling resistance on a Hertz–Mindlin contact: a sphere rolling on a
/// rigid floor stops at 7 v0² / (10 μ_r g), the limit μ_r·R̄·Fn being the
/// same whatever the law, and its energy never grows.
#[test]
fn a_rolling_sphere_on_a_hertz_contact_stops_where_the_model_predicts() {
    let (r, g, mu_r, v0): (f64, f64, f64, f64) = (2e-3, 9.81, 0.05, 0.05);
    let props = ContactProps {
        rolling_friction: mu_r,
        ..hertz(1.0, 0.3)
    };
    let mass = RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    // At rest on the floor: (4/3) E* √r δ^(3/2) = m g.
    let e_star = 2.0 * G_MOD * (1.0 + NU) / (1.0 - NU * NU);
    let delta = (0.75 * mass * g / (e_star * r.sqrt())).powf(2.0 / 3.0);
    let mut p = Particles::default();
    p.add(DVec3::new(0.0, 0.0, r - delta), r, RHO, 0, Family::Grain);
    p.vel[0] = DVec3::new(v0, 0.0, 0.0);
    p.omega[0] = DVec3::new(0.0, v0 / r, 0.0);
    let mut w = World::new(
        p,
        MaterialTable::new(1, props),
        Settings {
            gravity: DVec3::new(0.0, 0.0, -g),
            ..Settings::default()
        },
        1.0,
    );
    w.walls
        .push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, vec![props]));
    w.dt = 0.05 * w.critical_time_step().unwrap();
    let energy = |w: &World| {
        let p = &w.particles;
        p.kinetic_energy() + p.mass[0] * g * p.pos[0].z
    };
    let e0 = energy(&w);
    let expected = 7.0 * v0 * v0 / (10.0 * mu_r * g);
    let steps = (3.0 * v0 / ((5.0 / 7.0) * mu_r * g) / w.dt) as u64;
    let mut x_max: f64 = 0.0;
    let mut e_prev = e0;
    for k in 0..steps {
        w.step().unwrap();
        x_max = x_max.max(w.particles.pos[0].x);
        if k % 1000 == 0 {
            // Kinetic and gravitational only: the springs' few µJ aside.
            let e = energy(&w);
            assert!(e <= e_prev + 1e-4 * e0, "energy grew: {e_prev} → {e}");
            e_prev = e;
        }
    }
    assert!(
        (x_max / expected - 1.0).abs() < 0.02,
        "stopped after {x_max:.6} m, expected {expected:.6} m"
    );
    assert!(w.particles.vel[0].length() < 1e-2 * v0, "still moving");
}
