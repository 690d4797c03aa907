//! Quick engine timing on a peers' packing: `cargo run --release -p triax-core --example bench_box -- FILE STEPS THREADS`.
use std::time::Instant;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&a[1]).unwrap();
    let steps: u64 = a[2].parse().unwrap();
    let threads: usize = a[3].parse().unwrap();
    let (s, lo, hi) = triax_core::scene::parse_packing(&text).unwrap();
    let mut w = triax_core::scene::benchmark_box(&s, lo, hi, 2e-6, 0.05);
    w.set_threads(threads);
    w.run(200).unwrap();
    w.timers = Default::default();
    let t = Instant::now();
    w.run(steps).unwrap();
    let el = t.elapsed().as_secs_f64();
    println!("{:.3e} psteps/s, rebuilds {}, pairs {}", s.len() as f64 * steps as f64 / el, w.timers.rebuilds, w.n_pairs());
    for (n, sec, sh) in w.timers.table() {
        println!("{n:<20} {sec:.4} {:.1}%", sh * 100.0);
    }
}
