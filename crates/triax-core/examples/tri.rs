//! Quick end-to-end check: `cargo run --release -p triax-core --example tri -- D_MM SCALE`.
use triax_core::membrane::{choose_ball_radius, BallRadius, MassScaling};
use triax_core::specimen::generate::*;
use triax_core::specimen::gradation::Gradation;
use triax_core::triaxial::*;
fn main() {
    let d: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let scale: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let boundary = match std::env::args().nth(3).as_deref() { Some("cyl") => Boundary::RigidCylinder, _ => Boundary::Membrane };
    let (dia, h) = (0.07 * scale, 0.14 * scale);
    let gspec = GenerationSpec {
        diameter: dia, height: h, porosity: 0.38,
        gradation: Gradation::Uniform { diameter: d * 1e-3 }, density: 2650.0, seed: 1,
        grain_kn: 1e6, grain_ks: 1e6, wall_kn: 1e6, friction: GenerationFriction::Auto,
        target_stress: 10e3, unbalanced_ratio: 1e-3, max_steps: 200_000, time_step_safety: 0.2, threads: 2,
    };
    let t0 = std::time::Instant::now();
    let (packing, r) = generate(&gspec, &mut |s| eprintln!("{s}")).unwrap();
    eprintln!("generated: n={} porosity={:.4} overlap={:.4} stress={:.1} kPa in {:.1}s", r.n_particles, r.porosity, r.mean_overlap_ratio, r.isotropic_stress*1e-3, r.wall_time_s);
    let (rm, note) = choose_ball_radius(BallRadius::Auto, 0.5 * dia, d * 1e-3).unwrap();
    if let Some(n) = note { eprintln!("{n}"); }
    let spec = TriaxialSpec {
        diameter: dia, height: h, density: 2650.0,
        grain_contact: contact(1e6, 1e6, 0.5, 0.0, 0.0),
        platen_contact: contact(1e6, 1e6, 0.0, 0.0, 0.0),
        membrane: MembraneParams { young_modulus: 1.4e6, thickness: 0.3e-3, poisson: 0.3, ball_radius: rm, density: 1000.0,
            mass_scaling: std::env::var("MF").ok().map(|v| MassScaling::Factor(v.parse().unwrap())).unwrap_or(MassScaling::Auto), tensile_strength: f64::INFINITY, shear_strength: f64::INFINITY,
            grain_contact: contact(1e6, 1e6, 0.0, 0.0, 0.0) },
        boundary, confining_pressure: 150e3, final_axial_strain: std::env::var("EF").ok().map(|v| v.parse().unwrap()).unwrap_or(0.06),
        rate: ShearRate::InertialNumber(1e-3), local_damping: std::env::var("ALPHA").ok().map(|v| v.parse().unwrap()).unwrap_or(0.7), time_step_safety: 0.2, time_step: None,
        unbalanced_ratio: 1e-3, record_every_axial_strain: 1e-3, snapshots: 12, max_steps_per_stage: 200_000, threads: 2,
    };
    let mut t = Triaxial::new(spec, &packing).unwrap();
    eprintln!("derived: {:?}", t.derived);
    loop {
        let ev = t.advance(5000).unwrap();
        for e in &ev {
            match e {
                Progress::Record(r) => { let mut mf = 0.0; for c in t.world.touching() { if let triax_core::world::Other::Wall(w) = c.other { if w < 2 && t.world.particles.family[c.body as usize] == triax_core::particles::Family::Membrane { mf += c.slot.normal_force(); } } } eprintln!("   membrane-platen force {mf:.3} N, pressure factor {:.4}", t.pressure_factor()); eprintln!("{:>7} {:<11} e1={:.4} ev={:+.4} s1={:.1} s3={:.1} q={:.1} platen={:.1} n={:.4} Z={:.2} ub={:.1e} bnd={:.1}",
                    r.step, r.stage.name(), r.axial_strain, r.volumetric_strain, r.sigma1*1e-3, r.sigma3*1e-3, r.q*1e-3, r.platen_stress*1e-3, r.porosity, r.coordination, r.unbalanced_ratio, r.boundary_stress*1e-3) },
                Progress::StageEnded(s) => eprintln!("stage {:?} ended at {} ({}): {}", s.stage, s.end_step, s.converged, s.reason),
                _ => {}
            }
        }
        if ev.is_empty() { let r = t.measure(); eprintln!("  .. {} {} s1={:.1} s3={:.1} ub={:.1e} t={:.0}s", r.step, r.stage.name(), r.sigma1*1e-3, r.sigma3*1e-3, r.unbalanced_ratio, t0.elapsed().as_secs_f64()); }
        if t.stage == Stage::Done { break; }
    }
    eprintln!("total {:.1}s timers {:?}", t0.elapsed().as_secs_f64(), t.world.timers.table());
}
