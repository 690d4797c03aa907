//! Specimen generation (SPEC §3, issue 3) on small moulds, fast enough for CI:
//! every gradation kind and both mould shapes meet the quality rules —
//! porosity within ±0.002 of the target, mean overlap below 0.5% of the mean
//! radius, every grain inside the mould — checked on the packing itself by
//! brute force (not on the generator's own report, which must agree);
//! generation is reproducible (same seed: bit-identical; another seed: a
//! different packing with the same statistics) and independent of the
//! thread count; a target that frictionless grains cannot reach in the mould
//! is said so, with the porosity at which they jam.
//!
//! The moulds are 24 mm x 48 mm for grains of 3–5 mm (D/d ≈ 5–8), where
//! grains jam near n ≈ 0.43 (the wall layers are loose), so the targets
//! are n = 0.44 and the generation friction is found by bisection.

use triax_core::measure::{cap_volume, lens_volume};
use triax_core::specimen::generate::{
    generate, GenerationFriction, GenerationReport, GenerationSpec, Packing,
};
use triax_core::specimen::gradation::Gradation;
use triax_core::specimen::mould::MouldShape;
use triax_core::DVec3;

const D: f64 = 0.024;
const H: f64 = 0.048;
const TARGET: f64 = 0.44;

/// One worker thread: the tests run side by side on a small machine.
const THREADS: usize = 1;

fn spec(gradation: Gradation, mould: MouldShape, seed: u64, threads: usize) -> GenerationSpec {
    GenerationSpec {
        diameter: D,
        mould,
        height: H,
        porosity: TARGET,
        porosity_above_jamming: None,
        gradation,
        density: 2650.0,
        seed,
        grain_kn: 1e6,
        grain_ks: 1e6,
        wall_kn: 1e6,
        friction: GenerationFriction::Auto,
        target_stress: 10e3,
        unbalanced_ratio: 1e-2,
        max_steps: 100_000,
        time_step_safety: 0.2,
        threads,
    }
}

fn run(spec: &GenerationSpec) -> (Packing, GenerationReport) {
    generate(spec, &mut |_| {}).expect("generation succeeds")
}

/// Overlaps of every grain with the mould walls (m, positive when it
/// presses into a wall), from the geometry alone.
fn wall_overlaps(shape: MouldShape, x: DVec3, r: f64) -> Vec<f64> {
    let h = 0.5 * D;
    let mut o = vec![r - x.z, x.z + r - H];
    match shape {
        MouldShape::Cylinder => o.push(x.x.hypot(x.y) + r - h),
        MouldShape::SquareBox => {
            o.extend([r - (x.x + h), x.x + r - h, r - (x.y + h), x.y + r - h]);
        }
    }
    o
}

/// What the packing itself says, by brute force over all pairs.
struct Measured {
    porosity: f64,
    mean_overlap_ratio: f64,
    /// Largest distance a grain reaches beyond the mould, / mean radius.
    protrusion_ratio: f64,
}

fn measure(shape: MouldShape, p: &Packing) -> Measured {
    let n = p.pos.len();
    let r_mean = p.radius.iter().sum::<f64>() / n as f64;
    let solid: f64 = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let (mut lens, mut sum, mut contacts) = (0.0, 0.0, 0usize);
    for i in 0..n {
        for j in i + 1..n {
            let d = (p.pos[i] - p.pos[j]).length();
            let overlap = p.radius[i] + p.radius[j] - d;
            if overlap > 0.0 {
                lens += lens_volume(p.radius[i], p.radius[j], d);
                sum += overlap;
                contacts += 1;
            }
        }
    }
    let mut protrusion: f64 = f64::NEG_INFINITY;
    for (x, &r) in p.pos.iter().zip(&p.radius) {
        for o in wall_overlaps(shape, *x, r) {
            protrusion = protrusion.max(o);
            if o > 0.0 {
                lens += cap_volume(r, o);
                sum += o;
                contacts += 1;
            }
        }
    }
    let volume = match shape {
        MouldShape::Cylinder => 0.25 * std::f64::consts::PI * D * D * H,
        MouldShape::SquareBox => D * D * H,
    };
    Measured {
        porosity: 1.0 - (solid - lens) / volume,
        mean_overlap_ratio: sum / contacts.max(1) as f64 / r_mean,
        protrusion_ratio: protrusion / r_mean,
    }
}

/// The SPEC §3 quality rules, on the packing and in the report.
fn assert_quality(what: &str, spec: &GenerationSpec, p: &Packing, r: &GenerationReport) {
    let m = measure(spec.mould, p);
    assert!(
        (m.porosity - spec.porosity).abs() <= 0.002,
        "{what}: porosity {} vs target {}",
        m.porosity,
        spec.porosity
    );
    assert!(
        m.mean_overlap_ratio < 0.005,
        "{what}: mean overlap {}% of the mean radius",
        100.0 * m.mean_overlap_ratio
    );
    // Inside the mould: at most a grain's (small) overlap with a wall.
    assert!(
        m.protrusion_ratio < 0.005,
        "{what}: a grain reaches {}% of the mean radius beyond the mould",
        100.0 * m.protrusion_ratio
    );
    // The report says the same (it measures the contacts of the last step,
    // before the last, tiny, move of the grains at rest).
    assert!(
        (r.porosity - m.porosity).abs() < 1e-7,
        "{what}: reported porosity"
    );
    assert!(
        (r.mean_overlap_ratio - m.mean_overlap_ratio).abs() < 0.02 * m.mean_overlap_ratio + 1e-9,
        "{what}: reported mean overlap {} vs {}",
        r.mean_overlap_ratio,
        m.mean_overlap_ratio
    );
    assert!(
        (r.max_protrusion / (p.radius.iter().sum::<f64>() / p.radius.len() as f64)
            - m.protrusion_ratio)
            .abs()
            < 1e-9,
        "{what}: reported protrusion"
    );
    // At rest, carrying a stress in the window around the target, no warning
    // that the target is out of reach.
    assert!(r.converged, "{what}: not at rest");
    let s = spec.target_stress;
    assert!(
        (0.3 * s..=3.0 * s).contains(&r.isotropic_stress),
        "{what}: isotropic stress {} kPa",
        r.isotropic_stress * 1e-3
    );
    assert!(r.jamming.is_none(), "{what}: {:?}", r.warnings);
    assert_eq!(r.n_particles, p.pos.len());
}

/// Generates `g` in the cylinder and checks the rules, and that every grain
/// lies between the platens and inside the cylinder.
fn cylinder_quality(what: &str, g: Gradation) {
    let s = spec(g, MouldShape::Cylinder, 1, THREADS);
    let (p, r) = run(&s);
    assert_quality(what, &s, &p, &r);
    for (x, &rad) in p.pos.iter().zip(&p.radius) {
        assert!(x.z - rad > -0.005 * rad && x.z + rad < H + 0.005 * rad);
        assert!(x.x.hypot(x.y) + rad < 0.5 * D + 0.005 * rad);
    }
}

#[test]
fn uniform_gradation_meets_the_quality_rules() {
    cylinder_quality("uniform", Gradation::Uniform { diameter: 0.004 });
}

#[test]
fn range_gradation_meets_the_quality_rules() {
    cylinder_quality(
        "range",
        Gradation::Range {
            min: 0.003,
            max: 0.005,
        },
    );
}

#[test]
fn mixture_gradation_meets_the_quality_rules() {
    cylinder_quality(
        "mixture",
        Gradation::Mixture {
            diameters: vec![0.003, 0.005],
            volume_fractions: vec![0.8, 0.2],
        },
    );
}

#[test]
fn table_gradation_meets_the_quality_rules() {
    cylinder_quality(
        "table",
        Gradation::Table {
            sieve: vec![0.0025, 0.0035, 0.005],
            passing_percent: vec![0.0, 40.0, 100.0],
        },
    );
}

#[test]
fn box_mould_packing_meets_the_quality_rules() {
    let s = spec(
        Gradation::Uniform { diameter: 0.004 },
        MouldShape::SquareBox,
        1,
        THREADS,
    );
    let (p, r) = run(&s);
    assert_quality("box", &s, &p, &r);
    // The solid volume of the box, (1 − n)·W²·H, fixes the count; the grains
    // fill its corners (outside the inscribed cylinder) too.
    let grain = std::f64::consts::PI / 6.0 * 0.004f64.powi(3);
    let expected = ((1.0 - TARGET) * D * D * H / grain).round() as usize;
    assert_eq!(r.n_particles, expected);
    let in_corners = p
        .pos
        .iter()
        .zip(&p.radius)
        .filter(|(x, r)| x.x.hypot(x.y) + **r > 0.5 * D)
        .count();
    assert!(in_corners > 20, "{in_corners} grains in the corners");
}

#[test]
fn same_seed_same_packing_other_seed_same_statistics() {
    let g = Gradation::Range {
        min: 0.003,
        max: 0.005,
    };
    let s1 = spec(g.clone(), MouldShape::Cylinder, 7, THREADS);
    let (a, ra) = run(&s1);
    let (b, _) = run(&s1);
    assert_eq!(a, b, "same seed: bit-identical packing");

    let s2 = spec(g, MouldShape::Cylinder, 8, THREADS);
    let (c, rc) = run(&s2);
    assert_ne!(a.pos, c.pos);
    assert_quality("seed 7", &s1, &a, &ra);
    assert_quality("seed 8", &s2, &c, &rc);
    // The same grading within the sampling error of a few hundred grains.
    let (ga, gc) = (&ra.grading, &rc.grading);
    for (x, y) in [(ga.d10, gc.d10), (ga.d50, gc.d50), (ga.d60, gc.d60)] {
        assert!((x / y - 1.0).abs() < 0.03, "{x} vs {y}");
    }
    let count = (ra.n_particles as f64 / rc.n_particles as f64 - 1.0).abs();
    assert!(
        count < 0.05,
        "{} vs {} grains",
        ra.n_particles,
        rc.n_particles
    );
}

#[test]
fn result_does_not_depend_on_the_thread_count() {
    let g = Gradation::Mixture {
        diameters: vec![0.003, 0.005],
        volume_fractions: vec![0.8, 0.2],
    };
    let (a, ra) = run(&spec(g.clone(), MouldShape::Cylinder, 3, 1));
    let (b, rb) = run(&spec(g, MouldShape::Cylinder, 3, 2));
    assert_eq!(a, b, "1 and 2 threads: bit-identical packing");
    assert_eq!(ra.steps, rb.steps);
    assert_eq!(ra.friction.to_bits(), rb.friction.to_bits());
}

/// A target denser than frictionless grains can reach in the mould is not
/// met silently: the packing is at the target with the overlaps it forces,
/// and a warning names the gradation, the mould ratio and the porosity at
/// which the grains jam — measured, and consistent with the overlaps.
#[test]
fn out_of_reach_target_is_said_with_the_jamming_porosity() {
    let mut s = spec(
        Gradation::Uniform { diameter: 0.004 },
        MouldShape::Cylinder,
        1,
        THREADS,
    );
    s.porosity = 0.40;
    let (p, r) = run(&s);
    let m = measure(s.mould, &p);
    assert!(
        (m.porosity - 0.40).abs() <= 0.002,
        "at the target: {}",
        m.porosity
    );
    assert_eq!(r.friction, 0.0);
    let j = r.jamming.as_ref().expect("a jamming estimate");
    assert!(
        j.porosity > 0.40 + 0.01 && j.porosity < 0.47,
        "jamming porosity {}",
        j.porosity
    );
    // Shrunk to the jamming porosity's solid fraction (plus a margin), the
    // probes carry (almost) no load; denser, they do.
    for q in &j.points {
        if q.porosity > j.porosity + 0.003 {
            assert!(q.stress < 0.1 * r.isotropic_stress, "{q:?}");
        }
        if q.porosity < j.porosity - 0.003 {
            assert!(q.stress > 0.1 * s.target_stress, "{q:?}");
        }
    }
    // The overlaps are the price of the target: well above the SPEC limit.
    assert!(m.mean_overlap_ratio > 0.005, "{}", m.mean_overlap_ratio);
    assert!(r.isotropic_stress > 10.0 * s.target_stress);
    let w = r
        .warnings
        .iter()
        .find(|w| w.contains("out of reach"))
        .expect("a warning");
    for part in [
        "uniform 4 mm",
        "D/d_max = 6.00",
        &format!("{:.4}", j.porosity),
        &format!("{:.2}%", 100.0 * r.mean_overlap_ratio),
    ] {
        assert!(w.contains(part), "warning lacks `{part}`: {w}");
    }
}

/// A target relative to jamming (issue 18 item 5): the jamming porosity
/// measured by `jamming_porosity` — frictionless grains generated at a
/// porosity they cannot reach, then unloaded, twice — agrees with the one a
/// generation measures when its own target is out of reach (the test
/// above's, 0.40): two measurements from different starts and grain
/// samples. In this small mould (about 390 grains) the sample alone moves
/// the jamming porosity by up to ±0.005 (seeds 1–3: 0.4324, 0.4288,
/// 0.4326; from the 0.40 target 0.4280 and 0.4197 for seeds 1 and 2), so
/// they must agree within 0.006; a single far start would miss by 0.015
/// (0.413 from 0.34). Then the specimen asked for at n_jam + Δn is
/// generated there, to SPEC §3's tolerance, at rest and without the
/// overlaps of a target beyond jamming.
#[test]
fn a_target_relative_to_jamming_is_met_where_the_grains_jam() {
    let base = spec(
        Gradation::Uniform { diameter: 0.004 },
        MouldShape::Cylinder,
        1,
        THREADS,
    );
    let beyond = GenerationSpec {
        porosity: 0.40,
        ..base.clone()
    };
    let (_, r) = run(&beyond);
    let from_target = r.jamming.expect("out of reach at 0.40").porosity;
    let measured = triax_core::specimen::generate::jamming_porosity(&base, &mut |_| {})
        .expect("measured")
        .porosity;
    assert!(
        (measured - from_target).abs() <= 0.006,
        "jamming porosity {measured} from its own starts, {from_target} from the 0.40 target"
    );

    let relative = GenerationSpec {
        porosity_above_jamming: Some(0.01),
        ..base.clone()
    };
    let (p, r) = run(&relative);
    let jam = r
        .jamming
        .as_ref()
        .expect("the measurement that set the target");
    assert_eq!(jam.porosity, measured, "the same seed measures the same");
    assert!((r.target_porosity - (jam.porosity + 0.01)).abs() < 1e-12);
    let m = measure(base.mould, &p);
    assert!(
        (m.porosity - r.target_porosity).abs() <= 0.002,
        "porosity {} against the target {}",
        m.porosity,
        r.target_porosity
    );
    assert!(
        r.converged,
        "looser than jamming, the packing comes to rest"
    );
    assert!(m.mean_overlap_ratio < 0.005, "{}", m.mean_overlap_ratio);
    assert!(!r.warnings.iter().any(|w| w.contains("out of reach")));

    // Past jamming by request: at the target, with the overlaps it costs,
    // and without the warning that advises a looser target.
    let past = GenerationSpec {
        porosity_above_jamming: Some(-0.005),
        ..base.clone()
    };
    let (p, r) = run(&past);
    assert_eq!(r.jamming.as_ref().map(|j| j.porosity), Some(measured));
    let m = measure(base.mould, &p);
    assert!(
        (m.porosity - (measured - 0.005)).abs() <= 0.002,
        "porosity {} against {}",
        m.porosity,
        measured - 0.005
    );
    assert!(m.mean_overlap_ratio > 0.0);
    assert!(
        !r.warnings.iter().any(|w| w.contains("out of reach")),
        "{:?}",
        r.warnings
    );
}
