//! The triaxial procedure with a servoed rigid cylinder on a small specimen
//! (fast enough for CI): frictionless grains give a small friction angle;
//! friction raises φ but hardly the initial modulus; halving the shear speed
//! at the default inertial number leaves q_peak unchanged (the default shear
//! protocol: contact dashpots, no local damping in shear); the rigid-cylinder
//! and membrane tests share the code path and both consolidate at σ3; a
//! rigid box (a packing from the generator's box mould) holds each side wall at σ3 through shear, and its platen stress
//! agrees with the contact stress tensor's σ1.

use triax_core::analysis::{analyse_test, AnalysisOptions, Series};
use triax_core::membrane::MassScaling;
use triax_core::specimen::generate::{generate, GenerationFriction, GenerationSpec, Packing};
use triax_core::specimen::gradation::Gradation;
use triax_core::specimen::mould::MouldShape;
use triax_core::triaxial::{
    contact, Boundary, MembraneParams, Progress, Record, ShearRate, Stage, Triaxial, TriaxialSpec,
};
use triax_core::walls::WallShape;

const D: f64 = 0.028;
const H: f64 = 0.056;
const S3: f64 = 100e3;

fn packing() -> Packing {
    let spec = GenerationSpec {
        diameter: D,
        mould: MouldShape::Cylinder,
        height: H,
        porosity: 0.38,
        porosity_above_jamming: None,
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
        // The default shear protocol (docs/validation.md, "Quasi-static
        // convergence"): contact dashpots at 0.2 of critical, the local
        // damping of 0.7 before shear only. PFC's local damping through
        // shear is rate-dependent at this rate by design and is not what
        // the halving test is about.
        grain_contact: contact(1e6, 1e6, friction, 0.2, 0.2),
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
        shear_damping: triax_core::triaxial::ShearDamping {
            local_damping: 0.0,
            velocity: triax_core::triaxial::DampedVelocity::Absolute,
        },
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
    // higher (8.6°; 11.1° with PFC's local damping through shear), still
    // far below any frictional assembly.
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
    // SPEC §5.3: halving the default protocol's rate moves q_peak by ≤ 2%
    // and φ by ≤ 0.3°.
    let p = packing();
    let (phi_fast, _, q_fast) = strength(&p, 0.5, ShearRate::InertialNumber(1e-3), 0.02);
    let (phi_slow, _, q_slow) = strength(&p, 0.5, ShearRate::InertialNumber(0.5e-3), 0.02);
    eprintln!("q_peak {q_fast:.0} / {q_slow:.0} Pa, φ {phi_fast:.2}° / {phi_slow:.2}°");
    assert!(
        (q_fast - q_slow).abs() / q_slow <= 0.02,
        "q_peak {q_fast:.0} Pa at I = 1e-3, {q_slow:.0} Pa at 5e-4"
    );
    assert!(
        (phi_fast - phi_slow).abs() <= 0.3,
        "φ {phi_fast:.2}° at I = 1e-3, {phi_slow:.2}° at 5e-4"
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

/// A box packing: the generator's square box mould of side D and height H,
/// the same gradation, porosity and seed as [`packing`].
fn box_packing() -> Packing {
    let spec = GenerationSpec {
        diameter: D,
        mould: MouldShape::SquareBox,
        height: H,
        porosity: 0.38,
        porosity_above_jamming: None,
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

/// Stress of each side wall of a rigid box (x−, x+, y−, y+), Pa.
fn side_wall_stresses(t: &Triaxial) -> [f64; 4] {
    let w = &t.world.walls;
    let at = |k: usize| match w[k].shape {
        WallShape::Plane { point, .. } => point,
        _ => unreachable!("box walls are planes"),
    };
    let h = t.height();
    let (wx, wy) = (at(3).x - at(2).x, at(5).y - at(4).y);
    [
        w[2].normal_force / (wy * h),
        w[3].normal_force / (wy * h),
        w[4].normal_force / (wx * h),
        w[5].normal_force / (wx * h),
    ]
}

#[test]
fn rigid_box_holds_sigma3_on_each_side_wall_and_its_platen_stress_matches_the_tensor() {
    let p = box_packing();
    let s = spec(
        0.5,
        Boundary::RigidBox,
        ShearRate::InertialNumber(0.5e-3),
        0.03,
    );
    let mut t = Triaxial::new(s, &p).unwrap();
    let mut shear = Vec::new();
    let mut walls = Vec::new();
    while t.stage != Stage::Done {
        for e in t.advance(20_000).unwrap() {
            match e {
                Progress::Record(r) if r.stage == Stage::Shear => {
                    walls.push(side_wall_stresses(&t));
                    shear.push(r);
                }
                Progress::StageEnded(s) => {
                    assert!(s.converged, "stage {:?} hit its cap: {}", s.stage, s.reason)
                }
                _ => {}
            }
        }
    }
    assert!(shear.len() > 250, "{} shear records", shear.len());
    // The servo holds every side wall at σ3 through shear.
    let worst = walls
        .iter()
        .flatten()
        .map(|s| (s - S3).abs() / S3)
        .fold(0.0, f64::max);
    assert!(
        worst < 0.01,
        "a side wall strayed {:.2}% from σ3",
        100.0 * worst
    );
    // The grains feel it too: the tensor's lateral stress stays within the
    // quasi-static criterion's 2% of σ3 (SPEC §5.3).
    for r in &shear {
        assert!(
            (r.sigma3 - S3).abs() / S3 <= 0.02,
            "ε1 = {:.4}: tensor σ3 = {:.2} kPa",
            r.axial_strain,
            r.sigma3 * 1e-3
        );
    }
    // Platen stress (platen force / box section) against the tensor's σ1,
    // once the start-up wave has crossed the specimen a few times (the platens
    // start at full speed; at ~200 m/s a crossing takes ~0.2 ms, 0.02% of
    // strain here). The gap that remains is rate-dependent, larger at
    // I = 1e-3 than at I = 5e-4, hence the slower shear of this test; it
    // must stay within the quasi-static criterion's 2% (SPEC §5.3).
    let worst_axial = shear
        .iter()
        .filter(|r| r.axial_strain >= 5e-4)
        .map(|r| (r.platen_stress - r.sigma1).abs() / r.sigma1)
        .fold(0.0, f64::max);
    assert!(
        worst_axial <= 0.02,
        "platen stress and tensor σ1 differ by {:.2}%",
        100.0 * worst_axial
    );
    // A frictional assembly sheared to 3%: q well above zero, peak φ of a dense
    // packing of spheres at μ = 0.5 (20–35° in the literature for rigid walls).
    let q_peak = shear.iter().map(|r| r.q).fold(0.0, f64::max);
    let k = shear.iter().position(|r| r.q == q_peak).unwrap();
    let (s1, s3) = (shear[k].sigma1, shear[k].sigma3);
    let phi = ((s1 - s3) / (s1 + s3)).asin().to_degrees();
    eprintln!(
        "rigid box: q_peak {:.1} kPa at ε1 = {:.4}, φ = {phi:.1}°, worst side wall {:.2}%, worst platen/tensor {:.2}%",
        q_peak * 1e-3,
        shear[k].axial_strain,
        100.0 * worst,
        100.0 * worst_axial
    );
    assert!((15.0..40.0).contains(&phi), "φ = {phi:.1}°");
}
