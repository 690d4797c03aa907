//! Engine physics against answers that must be true: binary collisions,
//! sticking and sliding, rolling, rotation of the shear force, contact bonds.

use triax_core::law::bond::BondParams;
use triax_core::material::{ContactProps, MaterialTable, PairConstants};
use triax_core::particles::{dof, Family, Particles};
use triax_core::walls::Wall;
use triax_core::world::{Event, Settings, World};
use triax_core::DVec3;

const R: f64 = 0.002;
const RHO: f64 = 2650.0;

fn two_spheres(beta: f64, v: f64) -> World {
    let mut p = Particles::default();
    p.add(DVec3::new(-R - 1e-5, 0.0, 0.0), R, RHO, 0, Family::Grain);
    p.add(DVec3::new(R + 1e-5, 0.0, 0.0), R, RHO, 0, Family::Grain);
    p.vel[0] = DVec3::new(v, 0.0, 0.0);
    p.vel[1] = DVec3::new(-v, 0.0, 0.0);
    let props = ContactProps::linear(1e6, 1e6, 0.3).with_damping(beta, beta);
    let mut w = World::new(
        p,
        MaterialTable::new(1, props),
        Settings {
            skin: 1e-4,
            ..Settings::default()
        },
        1.0,
    );
    let dt = w.critical_time_step().unwrap();
    w.dt = 0.005 * dt;
    w
}

fn collide(w: &mut World) -> f64 {
    let v0 = (w.particles.vel[1] - w.particles.vel[0]).x;
    let mut touched = false;
    for _ in 0..2_000_000 {
        w.step().unwrap();
        let gap = (w.particles.pos[1] - w.particles.pos[0]).length() - 2.0 * R;
        if gap < 0.0 {
            touched = true;
        } else if touched && w.particles.force[0] == DVec3::ZERO {
            break;
        }
    }
    assert!(touched);
    let v1 = (w.particles.vel[1] - w.particles.vel[0]).x;
    -v1 / v0
}

#[test]
fn restitution_matches_dashpot_ratio() {
    for beta in [0.05, 0.2, 0.5] {
        let mut w = two_spheres(beta, 0.1);
        let e = collide(&mut w);
        let expected = (-std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp();
        assert!(
            (e - expected).abs() / expected < 0.01,
            "β = {beta}: e = {e}, expected {expected}"
        );
    }
}

#[test]
fn undamped_collision_conserves_kinetic_energy() {
    let mut w = two_spheres(0.0, 0.1);
    let e0 = w.particles.kinetic_energy();
    collide(&mut w);
    let e1 = w.particles.kinetic_energy();
    assert!((e1 - e0).abs() / e0 < 1e-6, "kinetic energy {e0} → {e1}");
}

/// A sphere pressed on a plane by an applied force Fn, rotation fixed so the
/// tangential force cannot make it roll.
fn pressed_sphere(fn_applied: f64, ft: f64, mu: f64) -> World {
    let mut p = Particles::default();
    let overlap = fn_applied / 1e6;
    p.add(DVec3::new(0.0, 0.0, R - overlap), R, RHO, 0, Family::Grain);
    p.ext_force[0] = DVec3::new(ft, 0.0, -fn_applied);
    p.fixed[0] = dof::ROTATION;
    let props = ContactProps::linear(1e6, 1e6, mu).with_damping(0.0, 0.7);
    let wall = ContactProps::linear(1e6, 1e6, mu).with_damping(0.7, 0.7);
    let mut w = World::new(p, MaterialTable::new(1, props), Settings::default(), 1.0);
    w.walls
        .push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, vec![wall]));
    w.dt = 0.05 * w.critical_time_step().unwrap();
    w
}

#[test]
fn sphere_sticks_below_coulomb_limit() {
    let (fnormal, mu) = (1.0, 0.5);
    let mut w = pressed_sphere(fnormal, 0.5 * mu * fnormal, mu);
    w.run(200_000).unwrap();
    // Elastic shear displacement only: F/ks = 0.25 µm; it must not grow.
    let x = w.particles.pos[0].x;
    assert!(x.abs() < 2.0 * 0.25 / 1e6, "drifted {x} m");
    assert!(w.particles.vel[0].x.abs() < 1e-6);
}

#[test]
fn sphere_slides_above_coulomb_limit_with_expected_acceleration() {
    let (fnormal, mu) = (1.0, 0.5);
    let ft = 2.0 * mu * fnormal;
    let mut w = pressed_sphere(fnormal, ft, mu);
    w.run(20_000).unwrap();
    let (v0, t0) = (w.particles.vel[0].x, w.time);
    w.run(20_000).unwrap();
    let a = (w.particles.vel[0].x - v0) / (w.time - t0);
    let expected = (ft - mu * fnormal) / w.particles.mass[0];
    assert!(
        (a - expected).abs() / expected < 1e-3,
        "a = {a}, expected {expected}"
    );
}

#[test]
fn rolling_without_slip_keeps_v_equal_omega_r() {
    let mut p = Particles::default();
    let fnormal = 0.5;
    p.add(
        DVec3::new(0.0, 0.0, R - fnormal / 1e6),
        R,
        RHO,
        0,
        Family::Grain,
    );
    p.ext_force[0] = DVec3::new(0.0, 0.0, -fnormal);
    let v = 0.05;
    // The contact point lies on the plane, r − δ below the centre.
    let arm = R - fnormal / 1e6;
    p.vel[0] = DVec3::new(v, 0.0, 0.0);
    p.omega[0] = DVec3::new(0.0, v / arm, 0.0);
    let props = ContactProps::linear(1e6, 1e6, 0.5);
    let mut w = World::new(p, MaterialTable::new(1, props), Settings::default(), 1.0);
    w.walls.push(Wall::plane(
        "floor",
        DVec3::ZERO,
        DVec3::Z,
        vec![ContactProps::linear(1e6, 1e6, 0.5).with_damping(0.7, 0.0)],
    ));
    w.dt = 0.05 * w.critical_time_step().unwrap();
    w.run(50_000).unwrap();
    let (vx, wy) = (w.particles.vel[0].x, w.particles.omega[0].y);
    // v = ω r for rolling to the +x direction about +y on a floor below.
    assert!(
        (vx - wy * arm).abs() / v < 1e-6,
        "v = {vx}, ωr = {}",
        wy * arm
    );
    assert!((vx - v).abs() / v < 1e-6, "speed changed: {vx}");
}

fn bonded_pair(kn: f64, ks: f64, tensile: f64, gap: f64) -> World {
    let mut p = Particles::default();
    p.add(DVec3::ZERO, R, RHO, 0, Family::Membrane);
    p.add(
        DVec3::new(2.0 * R + gap, 0.0, 0.0),
        R,
        RHO,
        0,
        Family::Membrane,
    );
    let props = ContactProps::linear(1e6, 1e6, 0.0);
    let mut w = World::new(p, MaterialTable::new(1, props), Settings::default(), 1.0);
    let bp = BondParams {
        kn,
        ks,
        tensile_strength: tensile,
        shear_strength: f64::INFINITY,
    };
    let after = PairConstants {
        kn: 1e6,
        ks: 1e6,
        friction: 0.0,
        cn: 0.0,
        cs: 0.0,
    };
    w.bonds.add(0, 1, bp, -gap, after);
    w.dt = 0.1 * w.critical_time_step().unwrap();
    w
}

#[test]
fn bond_carries_tension_until_strength_then_breaks() {
    let (kn, strength, gap0) = (2e3, 0.5, 1e-5);
    let mut w = bonded_pair(kn, kn, strength, gap0);
    w.particles.fixed = vec![dof::ALL, dof::ALL];
    let v = 0.01;
    w.particles.vel[1] = DVec3::new(v, 0.0, 0.0);
    let mut broke_at = None;
    for _ in 0..100_000 {
        let x_before = w.particles.pos[1].x;
        w.step().unwrap();
        let stretch = x_before - 2.0 * R - gap0;
        let tension = w.particles.force[0].x;
        if w.events.is_empty() {
            assert!(
                (tension - kn * stretch).abs() <= 1e-9 * strength,
                "tension {tension} vs Kn·Δ {}",
                kn * stretch
            );
        } else {
            broke_at.get_or_insert(stretch);
            assert_eq!(
                tension, 0.0,
                "separated pair carries no tension after breakage"
            );
        }
        if stretch > 2.0 * strength / kn {
            break;
        }
    }
    let s = broke_at.expect("the bond must break");
    assert!(
        (kn * s - strength).abs() < kn * v * w.dt * 1.01,
        "broke at {} N",
        kn * s
    );
    assert!(matches!(w.events[0], Event::BondBroken { ids: [0, 1], .. }));
}

#[test]
fn shear_force_turns_with_a_rigidly_rotated_pair() {
    let mut w = bonded_pair(1e4, 1e4, f64::INFINITY, 0.0);
    w.particles.fixed = vec![dof::ALL, dof::ALL];
    // Build a shear force: move ball 1 along +y for a while.
    w.particles.vel[1] = DVec3::new(0.0, 0.01, 0.0);
    w.run(200).unwrap();
    w.particles.vel[1] = DVec3::ZERO;
    w.step().unwrap();
    let d = w.particles.pos[1] - w.particles.pos[0];
    let fs0 = {
        let f = w.particles.force[0];
        (f - d.normalize() * f.dot(d.normalize())).length()
    };
    assert!(fs0 > 0.0);
    // Rigid rotation about z through the pair's centre, quarter turn.
    let omega = DVec3::new(0.0, 0.0, 20.0);
    let steps = ((std::f64::consts::FRAC_PI_2 / omega.z) / w.dt) as usize;
    for _ in 0..steps {
        let c = 0.5 * (w.particles.pos[0] + w.particles.pos[1]);
        for i in 0..2 {
            w.particles.vel[i] = omega.cross(w.particles.pos[i] - c);
            w.particles.omega[i] = omega;
        }
        w.step().unwrap();
    }
    let d = (w.particles.pos[1] - w.particles.pos[0]).normalize();
    let f = w.particles.force[0];
    let fs = (f - d * f.dot(d)).length();
    assert!(
        (fs - fs0).abs() / fs0 < 1e-3,
        "shear force {fs0} → {fs} after rotation"
    );
}
