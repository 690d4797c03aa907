//! Quick generation check: `cargo run --release -p triax-core --example gen -- D_MM`.
use triax_core::specimen::generate::*;
use triax_core::specimen::gradation::Gradation;
fn main() {
    let d: f64 = std::env::args().nth(1).unwrap().parse().unwrap();
    let scale: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1.0);
    let spec = GenerationSpec {
        diameter: 0.07 * scale, height: 0.14 * scale, porosity: 0.38,
        gradation: Gradation::Uniform { diameter: d * 1e-3 }, density: 2650.0, seed: 1,
        grain_kn: 1e6, grain_ks: 1e6, wall_kn: 1e6, friction: GenerationFriction::Auto,
        target_stress: 10e3, unbalanced_ratio: std::env::var("UB").ok().map(|v| v.parse().unwrap()).unwrap_or(1e-3), max_steps: 200_000, time_step_safety: 0.2, threads: 2,
    };
    let (_p, r) = generate(&spec, &mut |s| eprintln!("{s}")).unwrap();
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
}
