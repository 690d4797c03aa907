//! A membrane cylinder inflated by internal pressure matches the thin-shell
//! answer at mid-height (SPEC §4.3, §4.4).
//!
//! The membrane of [`install_membrane`] (R = 35 mm, r_m = 1 mm, i.e.
//! R/r_m = 35, the coarsest allowed; H = R), no grains, its clamped end
//! rings held fixed, is loaded by the follower pressure σ = −p (σ < 0
//! pushes outward) and cycled with local damping until static.
//!
//! Thin-shell membrane theory, the ends held so that there is no axial
//! displacement: away from the ends, ε_z = 0, the hoop resultant is
//! N_θ = p R (equilibrium of half the shell: the pressure acts on the
//! membrane's inner face, radius R) and the axial one N_z = ν N_θ (from
//! ε_z = (N_z − ν N_θ)/(E t) = 0), so
//!
//! ```text
//! ε_θ = (N_θ − ν N_z) / (E t) = p R (1 − ν²) / (E t)
//! ```
//!
//! The hoop strain is measured on the ball centres of the ring nearest
//! mid-height, ε_θ = Δr_c / (R + r_m): that is the strain of its bonds, the
//! one the lattice stiffness is calibrated on. The membrane has no bending
//! stiffness, so the clamps disturb it only over the length
//! R √(ν ε_θ) ≈ 2 mm (the axial tension N_z against the pressure) beside
//! each end, far from mid-height. p is chosen for ε_θ = 1%; the follower
//! load acting on the inflated radius adds about ε_θ (1%) to the answer of
//! the linear theory (measured: +2.1% for both ν). Tolerance 5%, for
//! ν = 0.3 (the default) and ν = 0.
//!
//! The mid-height axial strain (ring spacing) is checked to be small, not
//! zero: beside each clamp the first free ring moves out by a fifth of the
//! ring spacing, and these nonlinear end zones hold an extra axial tension
//! of order 0.1 p R, so ε_z ≈ 1e-3 (ν = 0) and 3e-4 (ν = 0.3) at mid-height;
//! it changes the hoop strain by −ν ε_z, below 0.1%.

use triax_core::material::{ContactProps, MaterialTable};
use triax_core::membrane::{install_membrane, MassScaling, MembraneSpec, SpecimenCylinder};
use triax_core::particles::Particles;
use triax_core::world::{Settings, World};

const R: f64 = 0.035;
const H: f64 = 0.035;
const R_M: f64 = 1e-3;
const HOOP_STRAIN: f64 = 0.01;

fn inflate(nu: f64) -> (f64, f64, f64) {
    let materials = MaterialTable::new(1, ContactProps::linear(1e3, 1e3, 0.5));
    let settings = Settings {
        skin: 1e-5,
        local_damping: vec![0.7],
        ..Settings::default()
    };
    let mut w = World::new(Particles::default(), materials, settings, 1.0);
    w.set_threads(1);
    let spec = MembraneSpec {
        poisson: nu,
        mass_scaling: MassScaling::Factor(1.0),
        ..MembraneSpec::latex(R_M)
    };
    let geometry = SpecimenCylinder {
        radius: R,
        z_bottom: 0.0,
        z_top: H,
        centre_xy: (0.0, 0.0),
    };
    let m = install_membrane(&mut w, &spec, geometry, 0, 0.0).unwrap();
    w.dt = 0.4 * w.critical_time_step().unwrap();
    let et = spec.young_modulus * spec.thickness;
    let p = HOOP_STRAIN * et / (R * (1.0 - nu * nu));
    m.set_pressure(&mut w, -p);

    let mid = m.n_rings / 2;
    let ring_radius = |w: &World, k: usize| {
        let range = m.balls.start + k * m.n_per_ring..m.balls.start + (k + 1) * m.n_per_ring;
        let pos = &w.particles.pos[range];
        pos.iter().map(|x| x.x.hypot(x.y)).sum::<f64>() / pos.len() as f64
    };
    let ring_z = |w: &World, k: usize| {
        let range = m.balls.start + k * m.n_per_ring..m.balls.start + (k + 1) * m.n_per_ring;
        let pos = &w.particles.pos[range];
        pos.iter().map(|x| x.z).sum::<f64>() / pos.len() as f64
    };
    let spacing0 = ring_z(&w, mid + 1) - ring_z(&w, mid - 1);
    let mut last = f64::NAN;
    for _ in 0..100 {
        w.run(1000).unwrap();
        let r = ring_radius(&w, mid);
        if ((r - last) / (r - R - R_M)).abs() < 1e-5 {
            break;
        }
        last = r;
    }
    let hoop = (ring_radius(&w, mid) - (R + R_M)) / (R + R_M);
    let theory = p * R * (1.0 - nu * nu) / et;
    let axial = (ring_z(&w, mid + 1) - ring_z(&w, mid - 1)) / spacing0 - 1.0;
    (hoop, theory, axial)
}

fn check(nu: f64) {
    let (hoop, theory, axial) = inflate(nu);
    eprintln!(
        "nu = {nu}: mid-height hoop strain {hoop:.5}, thin shell {theory:.5} ({:+.2}%), axial strain {axial:.2e}",
        100.0 * (hoop / theory - 1.0)
    );
    assert!(
        (hoop / theory - 1.0).abs() < 0.05,
        "nu = {nu}: hoop strain {hoop} vs thin shell {theory}"
    );
    assert!(
        axial.abs() < 0.15 * theory,
        "nu = {nu}: axial strain {axial} at mid-height"
    );
}

#[test]
fn inflated_membrane_matches_the_thin_shell_hoop_strain_nu_0_3() {
    check(0.3);
}

#[test]
fn inflated_membrane_matches_the_thin_shell_hoop_strain_nu_0() {
    check(0.0);
}
