//! The triaxial test with the flexible membrane on a small specimen, end to
//! end through the stage machine: consolidation at σ3 (contact tensor and
//! platens), quasi-static shear (platen stress against the tensor's σ1), a
//! peak and dilation; the membrane holds its grains at high pressure; the
//! membrane's mass scaling does not change the confinement; an overloaded
//! membrane stops the test with a diagnostic.
//!
//! Every membrane test carries about 9 000 balls (R/r_m ≥ 35 whatever the
//! specimen size) and tens of thousands of steps. The first (consolidation,
//! quasi-static shear, peak, dilation) runs in CI: about 60 s in release on
//! this 2-core machine. The other two take minutes; run them with
//! `cargo test --release -p triax-core --test triaxial_membrane -- --ignored`.

use triax_core::membrane::{choose_ball_radius, BallRadius, MassScaling};
use triax_core::specimen::generate::{generate, GenerationFriction, GenerationSpec, Packing};
use triax_core::specimen::gradation::Gradation;
use triax_core::specimen::mould::MouldShape;
use triax_core::triaxial::{
    contact, membrane_load_ratio, Boundary, MembraneParams, Progress, Record, ShearRate, Stage,
    StageRecord, Triaxial, TriaxialError, TriaxialSpec, MEMBRANE_STRETCH_LIMIT,
    STABLE_MEMBRANE_LOAD_RATIO,
};

const D: f64 = 0.03;
const H: f64 = 0.06;
const GRAIN: f64 = 0.005;

fn packing() -> Packing {
    packing_at(10e3)
}

/// The test's packing generated at mean stress `target_stress` (Pa).
fn packing_at(target_stress: f64) -> Packing {
    let spec = GenerationSpec {
        diameter: D,
        mould: MouldShape::Cylinder,
        height: H,
        porosity: 0.38,
        porosity_above_jamming: None,
        gradation: Gradation::Uniform { diameter: GRAIN },
        density: 2650.0,
        seed: 3,
        grain_kn: 2e5,
        grain_ks: 2e5,
        wall_kn: 2e5,
        friction: GenerationFriction::Auto,
        target_stress,
        unbalanced_ratio: 1e-2,
        max_steps: 100_000,
        time_step_safety: 0.2,
        threads: 2,
    };
    generate(&spec, &mut |_| {}).unwrap().0
}

fn spec(sigma3: f64, final_strain: f64, mass: MassScaling) -> TriaxialSpec {
    let (r_m, _) = choose_ball_radius(BallRadius::Auto, 0.5 * D, GRAIN).unwrap();
    TriaxialSpec {
        diameter: D,
        height: H,
        density: 2650.0,
        grain_contact: contact(2e5, 2e5, 0.5, 0.0, 0.0),
        platen_contact: contact(2e5, 2e5, 0.0, 0.0, 0.0),
        membrane: MembraneParams {
            young_modulus: 1.4e6,
            thickness: 3e-4,
            poisson: 0.3,
            ball_radius: r_m,
            density: 1000.0,
            mass_scaling: mass,
            tensile_strength: f64::INFINITY,
            shear_strength: f64::INFINITY,
            grain_contact: contact(2e5, 2e5, 0.0, 0.0, 0.0),
        },
        boundary: Boundary::Membrane,
        confining_pressure: sigma3,
        final_axial_strain: final_strain,
        rate: ShearRate::InertialNumber(1e-3),
        local_damping: 0.7,
        shear_damping: triax_core::triaxial::ShearDamping {
            local_damping: 0.7,
            velocity: triax_core::triaxial::DampedVelocity::Absolute,
        },
        time_step_safety: 0.2,
        time_step: None,
        unbalanced_ratio: 2e-3,
        record_every_axial_strain: 1e-3,
        snapshots: 0,
        max_steps_per_stage: 100_000,
        threads: 2,
    }
}

/// Runs to the end (or to the end of `until`), collecting records and stage ends.
fn run(t: &mut Triaxial, until: Stage) -> (Vec<Record>, Vec<StageRecord>) {
    let (mut recs, mut stages) = (Vec::new(), Vec::new());
    while t.stage != Stage::Done && t.stage != until {
        for e in t.advance(20_000).unwrap() {
            match e {
                Progress::Record(r) => recs.push(r),
                Progress::StageEnded(s) => stages.push(s),
                _ => {}
            }
        }
    }
    (recs, stages)
}

/// Every stage ended on its criterion, and the last consolidation record
/// has the tensor's radial stress and the platen stress within 1% of `s3`.
fn consolidated_at<'a>(recs: &'a [Record], stages: &[StageRecord], s3: f64) -> &'a Record {
    for s in stages {
        assert!(s.converged, "stage {:?} hit its cap: {}", s.stage, s.reason);
    }
    let consolidated = recs
        .iter()
        .rev()
        .find(|r| r.stage == Stage::Consolidate)
        .unwrap();
    assert!(
        (consolidated.sigma3 - s3).abs() / s3 < 0.01,
        "radial {}",
        consolidated.sigma3
    );
    assert!(
        (consolidated.platen_stress - s3).abs() / s3 < 0.01,
        "axial {}",
        consolidated.platen_stress
    );
    consolidated
}

/// A packing near jamming carries almost nothing once its mould is gone
/// (the test's packing, generated at 0.63 MPa, with every radius 80 µm smaller, about its mean
/// overlap: a few contacts left, with tiny and unbalanced forces). Its
/// settle stage ends on those residual forces beside the ones σ3 will
/// impose, not on their ratio to its own (which a mixture generated near
/// jamming kept above 1e-3 for 235 000 steps), and the consolidation still
/// brings it to static equilibrium at σ3 (stresses within 1%, the ratio
/// below the threshold).
#[test]
fn a_packing_near_jamming_settles_against_the_confining_pressure_then_consolidates() {
    let mut p = packing();
    for r in &mut p.radius {
        *r -= 8e-5;
    }
    let s3 = 100e3;
    let mut t = Triaxial::new(spec(s3, 0.04, MassScaling::Auto), &p).unwrap();
    let (recs, stages) = run(&mut t, Stage::Shear);
    let settle = &stages[0];
    assert_eq!(settle.stage, Stage::Settle);
    assert!(
        settle.converged && settle.reason.contains("of those at σ3"),
        "{}",
        settle.reason
    );
    let consolidated = consolidated_at(&recs, &stages, s3);
    assert!(consolidated.unbalanced_ratio < 2e-3);
}

#[test]
fn consolidation_then_quasi_static_shear_with_peak_and_dilation() {
    let p = packing();
    let s3 = 100e3;
    let mut t = Triaxial::new(spec(s3, 0.04, MassScaling::Auto), &p).unwrap();
    let (recs, stages) = run(&mut t, Stage::Done);
    consolidated_at(&recs, &stages, s3);
    let shear: Vec<&Record> = recs.iter().filter(|r| r.stage == Stage::Shear).collect();
    for r in shear.iter().filter(|r| r.axial_strain > 0.005) {
        let gap = (r.platen_stress - r.sigma1).abs() / r.sigma1;
        assert!(
            gap < 0.03,
            "ε1 = {:.4}: platen {:.1} kPa vs tensor σ1 {:.1} kPa",
            r.axial_strain,
            r.platen_stress * 1e-3,
            r.sigma1 * 1e-3
        );
    }
    let (i_peak, peak) = shear
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.q.total_cmp(&b.1.q))
        .unwrap();
    assert!(
        peak.q > 1.5 * s3,
        "q rises to a peak: q_peak = {:.1} kPa",
        peak.q * 1e-3
    );
    assert!(i_peak > 0);
    // Dense specimen: contracts first (εv > 0), then dilates (εv falls below its maximum).
    let max_ev = shear
        .iter()
        .map(|r| r.volumetric_strain)
        .fold(f64::MIN, f64::max);
    let last = shear.last().unwrap();
    assert!(max_ev > 0.0, "contracts first");
    assert!(
        last.volumetric_strain < max_ev - 1e-3,
        "then dilates: εv max {max_ev}, final {}",
        last.volumetric_strain
    );
}

#[test]
#[ignore = "minutes (9 000 membrane balls, ~40 000 steps): cargo test --release -p triax-core --test triaxial_membrane -- --ignored"]
fn membrane_holds_its_grains_at_500_kpa_to_ten_percent() {
    // At 500 kPa on 5 mm grains a 0.3 mm latex membrane is overloaded
    // (σ3·d50/(E·t) = 5.95, see the next test); a laboratory would use a
    // thicker one, and so does this test: 0.8 mm, ratio 2.23.
    let p = packing();
    let mut s = spec(500e3, 0.10, MassScaling::Auto);
    s.membrane.thickness = 0.8e-3;
    assert!(
        membrane_load_ratio(5e5, GRAIN, s.membrane.young_modulus, s.membrane.thickness)
            < STABLE_MEMBRANE_LOAD_RATIO
    );
    let mut t = Triaxial::new(s, &p).unwrap();
    // check_faults (escaped grain beyond the membrane or a platen, an
    // overstretched membrane) runs at every record.
    let (recs, stages) = run(&mut t, Stage::Done);
    for st in &stages {
        assert!(
            st.converged,
            "stage {:?} hit its cap: {}",
            st.stage, st.reason
        );
    }
    let last = recs.last().unwrap();
    assert!(last.axial_strain >= 0.10 - 1e-9);
    let n = t.derived.n_grains;
    let p = &t.world.particles;
    let grains: Vec<usize> = (0..p.len())
        .filter(|&i| p.family[i] == triax_core::particles::Family::Grain)
        .collect();
    assert_eq!(grains.len(), n);
    // Every grain still inside the membrane's ball centres and between the platens.
    let r_membrane = (0..p.len())
        .filter(|&i| p.family[i] == triax_core::particles::Family::Membrane)
        .map(|i| p.pos[i].truncate().length())
        .fold(0.0f64, f64::max);
    for &i in &grains {
        assert!(
            p.pos[i].truncate().length() < r_membrane,
            "grain {} outside",
            p.id[i]
        );
    }
}

#[test]
fn an_overloaded_membrane_stops_with_a_diagnostic_not_a_non_finite_state() {
    // 0.15 mm latex at 500 kPa on 5 mm grains: σ3·d50/(E·t) = 11.9. The
    // membrane is pushed under the edge grains at the platens and runs away
    // while the pressure ramps up; the test must stop on the stretch limit,
    // naming the bond, before any state becomes non-finite. (0.3 mm, ratio
    // 5.95, holds to 10% since the load is carried by the ball-centre mesh;
    // docs/physics.md.)
    let p = packing();
    let mut s = spec(500e3, 0.10, MassScaling::Auto);
    s.membrane.thickness = 1.5e-4;
    let ratio = membrane_load_ratio(5e5, GRAIN, s.membrane.young_modulus, s.membrane.thickness);
    assert!(ratio > STABLE_MEMBRANE_LOAD_RATIO);
    let mut t = Triaxial::new(s, &p).unwrap();
    let err = loop {
        match t.advance(20_000) {
            Ok(_) if t.stage == Stage::Done => panic!("the overloaded membrane held to the end"),
            Ok(_) => continue,
            Err(e) => break e,
        }
    };
    match err {
        TriaxialError::MembraneOverstretched {
            stretch,
            limit,
            load_ratio,
            ..
        } => {
            assert!(stretch > limit && limit == MEMBRANE_STRETCH_LIMIT);
            assert!(
                (load_ratio - ratio).abs() < 1e-3 * ratio,
                "{load_ratio} vs {ratio}"
            );
        }
        other => panic!("expected MembraneOverstretched, got {other}"),
    }
    assert!(t
        .world
        .particles
        .pos
        .iter()
        .chain(&t.world.particles.vel)
        .all(|x| x.is_finite()));
}

#[test]
#[ignore = "minutes (9 000 membrane balls, ~40 000 steps): cargo test --release -p triax-core --test triaxial_membrane -- --ignored"]
fn doubling_the_membrane_mass_leaves_the_confinement_unchanged() {
    let p = packing();
    let consolidated = |mass| {
        let mut t = Triaxial::new(spec(100e3, 0.01, mass), &p).unwrap();
        let factor = t.derived.membrane_mass_scale_factor;
        let (recs, _) = run(&mut t, Stage::Shear);
        (
            factor,
            recs.iter()
                .rev()
                .find(|r| r.stage == Stage::Consolidate)
                .unwrap()
                .sigma3,
        )
    };
    let (f, a) = consolidated(MassScaling::Auto);
    let (_, b) = consolidated(MassScaling::Factor(2.0 * f));
    assert!(
        (a - b).abs() / a < 0.01,
        "confinement {a} Pa with factor {f}, {b} Pa with {}",
        2.0 * f
    );
}

/// Shear with the local damping on the fluctuating velocity: the damping
/// frame (the grains' filtered affine velocity field) is the grains' own
/// mean motion — at the end its axial gradient is within 5% of the
/// least-squares fit of the grains' velocities then — and that motion is
/// the imposed compression: within 15% of the platens' −2v/H (the fit is
/// 0.92 of it at 1% of strain, the frame 0.90) — and the test is
/// bit-identical on one and two threads.
#[test]
fn fluctuating_damping_frame_follows_the_platens_and_is_thread_independent() {
    let p = packing();
    let mut s = spec(100e3, 0.01, MassScaling::Auto);
    s.shear_damping.velocity = triax_core::triaxial::DampedVelocity::Fluctuating;
    let mut records = Vec::new();
    let mut frames = Vec::new();
    for threads in [1, 2] {
        let mut s = s.clone();
        s.threads = threads;
        let mut t = Triaxial::new(s, &p).unwrap();
        let (recs, stages) = run(&mut t, Stage::Done);
        assert!(stages.iter().all(|s| s.converged), "{stages:?}");
        records.push(recs);
        frames.push(t.world.settings.damping_frame.unwrap());
        let imposed = -2.0 * t.derived.platen_speed / t.height();
        let got = frames.last().unwrap().gradient.z;
        let grains = grains_axial_gradient(&t.world.particles);
        assert!(
            (got / grains - 1.0).abs() < 0.05,
            "frame's axial gradient {got:.4e} /s against the grains' {grains:.4e} /s"
        );
        assert!(
            (grains / imposed - 1.0).abs() < 0.15,
            "grains' axial gradient {grains:.4e} /s against the platens' {imposed:.4e} /s"
        );
    }
    assert_eq!(records[0], records[1], "1 and 2 threads differ");
    assert_eq!(frames[0], frames[1]);
}

/// The grains' axial velocity gradient, ∂v_z/∂z, by the mass-weighted
/// least-squares fit of v_z against z over the grains.
fn grains_axial_gradient(p: &triax_core::particles::Particles) -> f64 {
    let grains: Vec<usize> = (0..p.len())
        .filter(|&i| p.family[i] == triax_core::particles::Family::Grain)
        .collect();
    let m: f64 = grains.iter().map(|&i| p.mass[i]).sum();
    let z0 = grains.iter().map(|&i| p.mass[i] * p.pos[i].z).sum::<f64>() / m;
    let v0 = grains.iter().map(|&i| p.mass[i] * p.vel[i].z).sum::<f64>() / m;
    let (mut szz, mut szv) = (0.0, 0.0);
    for &i in &grains {
        let dz = p.pos[i].z - z0;
        szz += p.mass[i] * dz * dz;
        szv += p.mass[i] * dz * (p.vel[i].z - v0);
    }
    szv / szz
}
