//! Rolling resistance (PFC `rrlinear`) against what must be true: a sphere
//! on an incline stays at rest when μ_r ≥ tan θ and rolls with the
//! acceleration (5/7) g (sin θ − μ_r cos θ) when μ_r < tan θ; a sphere
//! rolling on a plane stops at 7 v0² / (10 μ_r g); energy never grows; the
//! result does not depend on the thread count; without rolling friction the
//! step is the one without the model.

use triax_core::material::{ContactProps, MaterialTable};
use triax_core::particles::{Family, Particles};
use triax_core::walls::Wall;
use triax_core::world::{Settings, World};
use triax_core::DVec3;

const R: f64 = 0.002;
const RHO: f64 = 2650.0;
const G: f64 = 9.81;
const KN: f64 = 1e5;

/// One sphere resting on the plane z = 0 (its equilibrium overlap under
/// gravity), gravity tilted by θ about y (an incline of angle θ; the tests
/// tilt it further as they go, [`tilt_and_hold`]), sliding
/// friction 1 (ample for tan θ < 1), rolling friction `mu_r`, with a
/// normal dashpot so that the normal oscillation dies out.
fn sphere_on_incline(theta: f64, mu_r: f64) -> World {
    let mut p = Particles::default();
    let mass = RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let overlap = mass * G * theta.cos() / KN;
    p.add(DVec3::new(0.0, 0.0, R - overlap), R, RHO, 0, Family::Grain);
    let props = ContactProps::linear(KN, KN, 1.0)
        .with_damping(0.3, 0.0)
        .with_rolling(mu_r);
    let mut w = World::new(
        p,
        MaterialTable::new(1, props),
        Settings {
            skin: 1e-4,
            gravity: DVec3::new(G * theta.sin(), 0.0, -G * theta.cos()),
            ..Settings::default()
        },
        1.0,
    );
    w.walls
        .push(Wall::plane("floor", DVec3::ZERO, DVec3::Z, vec![props]));
    let dt = w.critical_time_step().unwrap();
    w.dt = 0.05 * dt;
    w
}

fn potential_and_kinetic(w: &World) -> f64 {
    let p = &w.particles;
    p.kinetic_energy() - p.mass[0] * w.settings.gravity.dot(p.pos[0])
}

/// Tilts gravity from 0 to θ over `ramp` seconds (so that the springs load
/// quasi-statically), then holds it: returns the (position, velocity) along
/// the slope at the end of the ramp, after `t` more, and after `2t` more.
fn tilt_and_hold(w: &mut World, theta: f64, ramp: f64, t: f64) -> [(f64, f64); 3] {
    let n_ramp = (ramp / w.dt).round() as u64;
    for k in 1..=n_ramp {
        let a = theta * k as f64 / n_ramp as f64;
        w.settings.gravity = DVec3::new(G * a.sin(), 0.0, -G * a.cos());
        w.step().unwrap();
    }
    let state = |w: &World| (w.particles.pos[0].x, w.particles.vel[0].x);
    let s0 = state(w);
    let n = (t / w.dt).round() as u64;
    w.run(n).unwrap();
    let s1 = state(w);
    w.run(n).unwrap();
    [s0, s1, state(w)]
}

#[test]
fn a_sphere_on_an_incline_stays_when_mu_r_reaches_tan_theta() {
    let mu_r = 0.3;
    for (tan, rolls) in [(0.2, false), (0.28, false), (0.32, true), (0.45, true)] {
        let theta: f64 = f64::atan(tan);
        let mut w = sphere_on_incline(0.0, mu_r);
        let e0 = potential_and_kinetic(&w);
        let t = 0.02;
        let [s0, s1, s2] = tilt_and_hold(&mut w, theta, 0.05, t);
        let e1 = potential_and_kinetic(&w);
        assert!(e1 <= e0 + 1e-6 * e0.abs(), "energy grew: {e0} → {e1}");
        if rolls {
            let a = (5.0 / 7.0) * G * (theta.sin() - mu_r * theta.cos());
            let a_measured = (s2.1 - s1.1) / t;
            assert!(
                (a_measured / a - 1.0).abs() < 0.02,
                "tan θ = {tan} > μ_r = {mu_r}: acceleration {a_measured:.5} m/s², expected {a:.5}"
            );
            assert!(
                s2.0 - s0.0 > 0.5 * a * (2.0 * t).powi(2) * 0.9,
                "it rolls down"
            );
        } else {
            // At rest but for the springs' elastic give: the shear spring's
            // F_t/ks and the rolling spring's R·M/k_r (rrlinear has no
            // rolling dashpot: what is left is an undamped rocking).
            let m = w.particles.mass[0];
            let elastic = m * G * theta.sin() / KN;
            for s in [s1, s2] {
                let moved = s.0 - s0.0;
                assert!(
                    moved.abs() < 4.0 * elastic,
                    "tan θ = {tan} ≤ μ_r = {mu_r}: moved {moved:e} m after the ramp \
                     (elastic bound {:e})",
                    4.0 * elastic
                );
            }
        }
    }
}

#[test]
fn without_rolling_friction_a_sphere_rolls_down_at_five_sevenths_g_sin_theta() {
    let theta: f64 = f64::atan(0.2);
    let mut w = sphere_on_incline(0.0, 0.0);
    let t = 0.02;
    let [_, s1, s2] = tilt_and_hold(&mut w, theta, 0.02, t);
    let a = (5.0 / 7.0) * G * theta.sin();
    let a_measured = (s2.1 - s1.1) / t;
    assert!(
        (a_measured / a - 1.0).abs() < 0.01,
        "acceleration {a_measured}, expected {a}"
    );
}

#[test]
fn a_rolling_sphere_stops_at_the_distance_the_model_predicts() {
    let mu_r = 0.05;
    let v0 = 0.05;
    let mut w = sphere_on_incline(0.0, mu_r);
    // Rolling without slip from the start.
    w.particles.vel[0] = DVec3::new(v0, 0.0, 0.0);
    w.particles.omega[0] = DVec3::new(0.0, v0 / R, 0.0);
    let e0 = potential_and_kinetic(&w);
    let expected = 7.0 * v0 * v0 / (10.0 * mu_r * G);
    let mut x_max: f64 = 0.0;
    let mut e_prev = e0;
    let steps = (3.0 * v0 / ((5.0 / 7.0) * mu_r * G) / w.dt) as u64;
    for k in 0..steps {
        w.step().unwrap();
        x_max = x_max.max(w.particles.pos[0].x);
        if k % 1000 == 0 {
            let e = potential_and_kinetic(&w);
            assert!(e <= e_prev + 1e-6 * e0, "energy grew: {e_prev} → {e}");
            e_prev = e;
        }
    }
    assert!(
        (x_max / expected - 1.0).abs() < 0.02,
        "stopped after {x_max:.6} m, expected {expected:.6} m"
    );
    assert!(w.particles.vel[0].length() < 1e-2 * v0, "still moving");
}

/// A few spheres dropped into a box with rolling resistance: bit-identical
/// for 1 and 3 threads.
#[test]
fn rolling_resistance_does_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let mut p = Particles::default();
        for k in 0..300 {
            let (i, j, l) = (k % 6, (k / 6) % 6, k / 36);
            let jitter = 1e-4 * ((k * 7919) % 13) as f64;
            p.add(
                DVec3::new(
                    0.0045 * i as f64 + jitter,
                    0.0045 * j as f64,
                    0.003 + 0.0045 * l as f64,
                ),
                R * (1.0 + 0.1 * ((k * 31) % 5) as f64),
                RHO,
                0,
                Family::Grain,
            );
        }
        let props = ContactProps::linear(KN, KN, 0.5)
            .with_damping(0.2, 0.2)
            .with_rolling(0.2);
        let mut w = World::new(
            p,
            MaterialTable::new(1, props),
            Settings {
                skin: 2e-4,
                gravity: DVec3::new(0.0, 0.0, -G),
                local_damping: vec![0.1],
                ..Settings::default()
            },
            1.0,
        );
        for (point, normal) in [
            (DVec3::new(0.0, 0.0, 0.0), DVec3::Z),
            (DVec3::new(-0.003, 0.0, 0.0), DVec3::X),
            (DVec3::new(0.026, 0.0, 0.0), -DVec3::X),
            (DVec3::new(0.0, -0.003, 0.0), DVec3::Y),
            (DVec3::new(0.0, 0.026, 0.0), -DVec3::Y),
        ] {
            w.walls
                .push(Wall::plane("wall", point, normal, vec![props]));
        }
        w.set_threads(threads);
        w.dt = 0.2 * w.critical_time_step().unwrap();
        w.run(4000).unwrap();
        (
            w.particles.pos.clone(),
            w.particles.omega.clone(),
            w.walls[0].moment,
        )
    };
    let one = run(1);
    let three = run(3);
    assert!(one == three, "results differ between 1 and 3 threads");
    // The grains did settle and roll: some spin and some wall moment.
    assert!(one.1.iter().any(|w| w.length() > 0.0));
}
