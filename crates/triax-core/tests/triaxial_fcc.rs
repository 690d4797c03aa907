//! Thornton's face-centred cubic array (as in PFC's verification examples):
//! equal spheres in an FCC array, rigid frictionless walls, lateral stress
//! held at σ3 by the servo, axial compression along a cube axis. At peak the
//! contacts on the inclined planes slide and σzz/σxx = 2(1 + f)/(1 − f),
//! f the interparticle friction: 3.714 at f = 0.3, 2.560 at f = tan 7°.
//!
//! The analysis is for the infinite array; the layers against the
//! frictionless walls fail earlier, so the ratio is measured on the
//! interior (Love–Weber over the spheres at least two half-cells from every
//! wall, in the volume they fill, a³/4 per sphere). The whole-specimen ratio
//! approaches the same value as 1/size (−5% for 7 layers, −2% for 13).

use triax_core::measure::stress_tensor_of;
use triax_core::membrane::MassScaling;
use triax_core::specimen::generate::Packing;
use triax_core::triaxial::{
    contact, Boundary, MembraneParams, Progress, ShearRate, Stage, Triaxial, TriaxialSpec,
};
use triax_core::{DMat3, DVec3};

const R: f64 = 0.002;

/// FCC points (a/2)(p, q, s), p + q + s even, 0 ≤ p, q, s ≤ m.
fn fcc(m: i32) -> Packing {
    let a = 2.0 * std::f64::consts::SQRT_2 * R;
    let mut pos = Vec::new();
    for p in 0..=m {
        for q in 0..=m {
            for s in 0..=m {
                if (p + q + s) % 2 == 0 {
                    pos.push(DVec3::new(p as f64, q as f64, s as f64) * (0.5 * a));
                }
            }
        }
    }
    let radius = vec![R; pos.len()];
    Packing { pos, radius }
}

const M: i32 = 8;

fn peak_ratio(friction: f64) -> f64 {
    let packing = fcc(M);
    let spec = TriaxialSpec {
        // Tiny nominal sizes: the box and platens are placed on the packing's bounds.
        diameter: 1e-6,
        height: 0.0,
        density: 2650.0,
        grain_contact: contact(1e6, 1e6, friction, 0.0, 0.0),
        platen_contact: contact(1e6, 1e6, 0.0, 0.0, 0.0),
        membrane: MembraneParams {
            young_modulus: 1.4e6,
            thickness: 3e-4,
            poisson: 0.3,
            ball_radius: 1e-3,
            density: 1000.0,
            mass_scaling: MassScaling::Auto,
            tensile_strength: f64::INFINITY,
            shear_strength: f64::INFINITY,
            grain_contact: contact(1e6, 1e6, 0.0, 0.0, 0.0),
        },
        boundary: Boundary::RigidBox,
        confining_pressure: 100e3,
        final_axial_strain: 0.004,
        rate: ShearRate::InertialNumber(1e-4),
        local_damping: 0.7,
        shear_damping: triax_core::triaxial::ShearDamping {
            local_damping: 0.7,
            velocity: triax_core::triaxial::DampedVelocity::Absolute,
        },
        time_step_safety: 0.2,
        time_step: None,
        unbalanced_ratio: 1e-4,
        record_every_axial_strain: 2e-5,
        snapshots: 0,
        max_steps_per_stage: 200_000,
        threads: 1,
    };
    let mut t = Triaxial::new(spec, &packing).unwrap();
    let a = 2.0 * std::f64::consts::SQRT_2 * R;
    let (lo, hi) = (a - 1e-9, 0.5 * a * (M - 2) as f64 + 1e-9);
    let inside: Vec<bool> = packing
        .pos
        .iter()
        .map(|x| x.min_element() >= lo && x.max_element() <= hi)
        .collect();
    let mut best: f64 = 0.0;
    while t.stage != Stage::Done {
        for e in t.advance(10_000).unwrap() {
            match e {
                Progress::Record(r) if r.stage == Stage::Shear => {
                    let s = interior_stress(&t, &inside, r.volume);
                    best = best.max(s.z_axis.z / (0.5 * (s.x_axis.x + s.y_axis.y)));
                    // The whole specimen is quasi-static: boundary and tensor agree.
                    assert!((r.platen_stress - r.sigma1).abs() / r.sigma1 < 0.01);
                    assert!((r.boundary_stress - r.sigma3).abs() / r.sigma3 < 0.01);
                }
                Progress::StageEnded(s) => assert!(
                    s.converged,
                    "stage {:?} did not converge: {}",
                    s.stage, s.reason
                ),
                _ => {}
            }
        }
    }
    best
}

/// Love–Weber stress of the interior spheres, chosen by their lattice
/// position (ids are the packing order).
fn interior_stress(t: &Triaxial, inside: &[bool], specimen_volume: f64) -> DMat3 {
    let n = inside.iter().filter(|b| **b).count();
    let a = 2.0 * std::f64::consts::SQRT_2 * R;
    let p = &t.world.particles;
    let volume = n as f64 * a.powi(3) / 4.0;
    // Current volume per sphere: scale by the specimen's volume change.
    // The interior deforms with the specimen: scale by its volume change
    // since the undeformed array (whose volume is a³/4 per sphere).
    let scale = specimen_volume / t.reference.as_ref().unwrap().volume;
    stress_tensor_of(&t.world, volume * scale, |i| {
        (p.id[i] as usize) < inside.len() && inside[p.id[i] as usize]
    })
}

#[test]
fn fcc_peak_stress_ratio_matches_thornton() {
    for f in [0.3f64, 7f64.to_radians().tan()] {
        let expected = 2.0 * (1.0 + f) / (1.0 - f);
        let got = peak_ratio(f);
        eprintln!("f = {f:.4}: peak interior σzz/σxx = {got:.4}, Thornton {expected:.4}");
        assert!(
            (got - expected).abs() / expected < 0.02,
            "f = {f:.4}: peak σzz/σxx = {got:.4}, Thornton {expected:.4}"
        );
    }
}
