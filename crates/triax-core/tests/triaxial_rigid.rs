//! The triaxial procedure with a servoed rigid cylinder on a small specimen
//! (fast enough for CI): frictionless grains give a small friction angle;
//! friction raises φ but hardly the initial modulus; halving the shear speed
//! at the default inertial number leaves q_peak unchanged; the rigid-cylinder
//! and membrane tests share the code path and both consolidate at σ3.

use triax_core::analysis::{analyse_test, AnalysisOptions, Series};
use triax_core::membrane::MassScaling;
use triax_core::specimen::generate::{generate, GenerationFriction, GenerationSpec, Packing};
use triax_core::specimen::gradation::Gradation;
use triax_core::triaxial::{
    contact, Boundary, MembraneParams, Progress, Record, ShearRate, Stage, Triaxial, TriaxialSpec,
};

const D: f64 = 0.028;
const H: f64 = 0.056;
const S3: f64 = 100e3;

fn packing() -> Packing {
    let spec = GenerationSpec {
        diameter: D,
        height: H,
        porosity: 0.38,
        gradation: Gradation::Range {
            min: 0.0035,
            max: 0.0045,
        },
        density: 2650.0,
        seed: 5,
        grain_kn: 1e6,
        grain_ks: 1e6,
        wall_kn: 1e6,
        friction: GenerationFriction::Auto,
        target_stress: 10e3,
        unbalanced_ratio: 1e-2,
        max_steps: 100_000,
        time_step_safety: 0.2,
        threads: 2,
    };
    generate(&spec, &mut |_| {}).unwrap().0
}

fn spec(friction: f64, boundary: Boundary, rate: ShearRate, final_strain: f64) -> TriaxialSpec {
    TriaxialSpec {
        diameter: D,
        height: H,
        density: 2650.0,
        grain_contact: contact(1e6, 1e6, friction, 0.0, 0.0),
        platen_contact: contact(1e6, 1e6, 0.0, 0.0, 0.0),
        membrane: MembraneParams {
            young_modulus: 1.4e6,
            thickness: 3e-4,
            poisson: 0.3,
            ball_radius: 0.5 * D / 35.0,
            density: 1000.0,
            mass_scaling: MassScaling::Auto,
            tensile_strength: f64::INFINITY,
            shear_strength: f64::INFINITY,
            grain_contact: contact(1e6, 1e6, 0.0, 0.0, 0.0),
        },
        boundary,
        confining_pressure: S3,
        final_axial_strain: final_strain,
        rate,
        local_damping: 0.7,
        time_step_safety: 0.2,
        time_step: None,
        unbalanced_ratio: 1e-3,
        record_every_axial_strain: 1e-4,
        snapshots: 0,
        max_steps_per_stage: 200_000,
        threads: 2,
    }
}

fn run(t: &mut Triaxial, until: Stage) -> Vec<Record> {
    let mut recs = Vec::new();
    while t.stage != Stage::Done && t.stage != until {
        for e in t.advance(20_000).unwrap() {
            match e {
                Progress::Record(r) => recs.push(r),
                Progress::StageEnded(s) => {
                    assert!(s.converged, "stage {:?} hit its cap: {}", s.stage, s.reason)
                }
                _ => {}
            }
        }
    }
    recs
}

/// (φ_peak °, initial modulus Pa, q_peak Pa) of a rigid-cylinder test.
fn strength(p: &Packing, friction: f64, rate: ShearRate, final_strain: f64) -> (f64, f64, f64) {
    let mut t = Triaxial::new(
        spec(friction, Boundary::RigidCylinder, rate, final_strain),
        p,
    )
    .unwrap();
    let recs = run(&mut t, Stage::Done);
    let shear: Vec<&Record> = recs.iter().filter(|r| r.stage == Stage::Shear).collect();
    let col = |f: fn(&Record) -> f64| shear.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let (e1, ev, s1, s3) = (
        col(|r| r.axial_strain),
        col(|r| r.volumetric_strain),
        col(|r| r.sigma1),
        col(|r| r.sigma3),
    );
    let a = analyse_test(
        &Series {
            axial_strain: &e1,
            volumetric_strain: &ev,
            sigma1: &s1,
            sigma3: &s3,
        },
        &AnalysisOptions {
            initial_window: 5e-4,
            ..AnalysisOptions::default()
        },
    );
    (
        a.friction_angle_deg.unwrap(),
        a.initial_modulus_pa.unwrap(),
        a.q_peak_pa.unwrap(),
    )
}

#[test]
fn frictionless_grains_have_a_small_friction_angle_and_friction_raises_it() {
    let p = packing();
    let rate = ShearRate::InertialNumber(1e-3);
    let (phi0, _, _) = strength(&p, 0.0, rate, 0.02);
    // Frictionless spheres: about 5–8° in the literature at the critical
    // state; this small, dense specimen between rigid walls peaks a little
    // higher (≈ 10–11°), still far below any frictional assembly.
    assert!((3.0..12.0).contains(&phi0), "μ = 0: φ = {phi0:.2}°");
    let (phi1, e1, _) = strength(&p, 0.1, rate, 0.02);
    let (phi5, e5, _) = strength(&p, 0.5, rate, 0.02);
    assert!(
        phi5 > phi1 + 5.0,
        "φ(μ=0.1) = {phi1:.2}°, φ(μ=0.5) = {phi5:.2}°"
    );
    assert!(
        (e5 - e1).abs() / e1 < 0.10,
        "initial modulus {e1:.3e} → {e5:.3e} Pa"
    );
    eprintln!("φ: μ=0 {phi0:.2}°, μ=0.1 {phi1:.2}°, μ=0.5 {phi5:.2}°; E_i {e1:.3e} / {e5:.3e} Pa");
}

#[test]
fn halving_the_shear_speed_leaves_q_peak_unchanged() {
    let p = packing();
    let (_, _, q_fast) = strength(&p, 0.5, ShearRate::InertialNumber(1e-3), 0.02);
    let (_, _, q_slow) = strength(&p, 0.5, ShearRate::InertialNumber(0.5e-3), 0.02);
    assert!(
        (q_fast - q_slow).abs() / q_slow < 0.03,
        "q_peak {q_fast:.0} Pa at I = 1e-3, {q_slow:.0} Pa at 5e-4"
    );
}

#[test]
#[ignore = "minutes (a membrane consolidation): cargo test --release -p triax-core --test triaxial_rigid -- --ignored"]
fn rigid_cylinder_and_membrane_consolidate_at_sigma3_through_the_same_stages() {
    let p = packing();
    for boundary in [Boundary::RigidCylinder, Boundary::Membrane] {
        let mut t = Triaxial::new(
            spec(0.5, boundary, ShearRate::InertialNumber(1e-3), 0.001),
            &p,
        )
        .unwrap();
        let recs = run(&mut t, Stage::Shear);
        let c = recs
            .iter()
            .rev()
            .find(|r| r.stage == Stage::Consolidate)
            .unwrap();
        assert!(
            (c.sigma3 - S3).abs() / S3 < 0.01,
            "{boundary:?}: radial {:.2} kPa",
            c.sigma3 * 1e-3
        );
        assert!(
            (c.platen_stress - S3).abs() / S3 < 0.01,
            "{boundary:?}: axial {:.2} kPa",
            c.platen_stress * 1e-3
        );
        let stages: Vec<Stage> = t.stage_log.iter().map(|s| s.stage).collect();
        assert_eq!(
            stages,
            vec![Stage::Settle, Stage::Confine, Stage::Consolidate]
        );
    }
}
